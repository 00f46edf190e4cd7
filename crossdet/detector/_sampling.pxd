# Image sampling shared by the compiled kernels (``cimport crossdet.detector._sampling``).


cdef inline double bilinear(const unsigned char[:, ::1] gray, double x, double y) noexcept nogil:
    """Bilinear sample of ``gray`` at (x, y), clamped to the image (border replicated)."""
    cdef Py_ssize_t H = gray.shape[0], W = gray.shape[1], j0, i0
    cdef double fx, fy
    x = min(max(x, 0.0), W - 1.0)
    y = min(max(y, 0.0), H - 1.0)
    j0 = min(<Py_ssize_t>x, W - 2)
    i0 = min(<Py_ssize_t>y, H - 2)
    fx = x - j0
    fy = y - i0
    return ((1 - fy) * ((1 - fx) * gray[i0, j0] + fx * gray[i0, j0 + 1])
            + fy * ((1 - fx) * gray[i0 + 1, j0] + fx * gray[i0 + 1, j0 + 1]))


cdef inline double median_of(double* v, Py_ssize_t n) noexcept nogil:
    """``np.median`` of ``v[:n]`` (sorted in place; 0 for n = 0)."""
    cdef Py_ssize_t i, j
    cdef double t
    for i in range(1, n):
        t = v[i]
        j = i - 1
        while j >= 0 and v[j] > t:
            v[j + 1] = v[j]
            j -= 1
        v[j + 1] = t
    if n == 0:
        return 0.0
    if n % 2 == 1:
        return v[n // 2]
    return (v[n // 2 - 1] + v[n // 2]) / 2
