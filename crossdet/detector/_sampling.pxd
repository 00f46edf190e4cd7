# Image sampling shared by the compiled kernels (``cimport crossdet.detector._sampling``).


cdef struct Image:
    const unsigned char* data
    Py_ssize_t H
    Py_ssize_t W


cdef inline Image image_of(const unsigned char[:, ::1] gray) noexcept nogil:
    """A C-contiguous uint8 image as a pointer and its size (no per-sample memoryview cost)."""
    cdef Image im
    im.data = &gray[0, 0]
    im.H = gray.shape[0]
    im.W = gray.shape[1]
    return im


cdef inline double bilinear(Image gray, double x, double y) noexcept nogil:
    """Bilinear sample of ``gray`` at (x, y), clamped to the image (border replicated)."""
    cdef Py_ssize_t H = gray.H, W = gray.W, j0, i0
    cdef double fx, fy
    cdef const unsigned char* r0
    cdef const unsigned char* r1
    x = min(max(x, 0.0), W - 1.0)
    y = min(max(y, 0.0), H - 1.0)
    j0 = min(<Py_ssize_t>x, W - 2)
    i0 = min(<Py_ssize_t>y, H - 2)
    fx = x - j0
    fy = y - i0
    r0 = gray.data + i0 * W + j0
    r1 = r0 + W
    return ((1 - fy) * ((1 - fx) * r0[0] + fx * r0[1])
            + fy * ((1 - fx) * r1[0] + fx * r1[1]))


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
