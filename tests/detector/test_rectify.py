"""The rectified patch: two-circle rectification, conics, the interpolated patch map, virtual views, ring edges."""

import cv2
import numpy as np
import pytest

import fisheye
from crossdet.detector.rectify import concentric_rectification, conic, ellipse_affine


def _project(H, pts):
    q = np.column_stack([pts, np.ones(len(pts))]) @ H.T
    return q[:, :2] / q[:, 2:3]


def _ellipse_of(H, r):
    a = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    return cv2.fitEllipse(_project(H, r * np.column_stack([np.cos(a), np.sin(a)])).astype(np.float32))


@pytest.mark.parametrize("seed", range(5))
def test_two_circle_rectification_recovers_projected_centre(seed):
    """Images of two concentric circles under a random homography: the recovered centre is the projected centre."""
    rng = np.random.default_rng(seed)
    H = np.array([[1.0, 0.2, 0.0], [-0.1, 0.8, 0.0], [0.0, 0.0, 1.0]]) + rng.normal(0, 0.05, (3, 3))
    H[2, :2] = rng.uniform(-0.25, 0.25, 2)  # strong perspective
    H[2, 2] = 1.0
    outer, inner = _ellipse_of(H, 1.0), _ellipse_of(H, 0.8)
    centre_img = _project(H, np.zeros((1, 2)))[0]
    # the ellipse centre is biased under perspective; the pole of the vanishing line is not
    assert np.hypot(*(np.array(outer[0]) - centre_img)) > 1e-3
    Hr = concentric_rectification(outer, inner)
    assert Hr is not None
    # Hr maps the vanishing line to infinity: the rectified conics are concentric, centred on Hr(c)
    Ci = np.linalg.inv(Hr).T @ conic(outer) @ np.linalg.inv(Hr)
    Ci2 = np.linalg.inv(Hr).T @ conic(inner) @ np.linalg.inv(Hr)
    c1 = -np.linalg.solve(Ci[:2, :2], Ci[:2, 2])
    c2 = -np.linalg.solve(Ci2[:2, :2], Ci2[:2, 2])
    np.testing.assert_allclose(c1, c2, atol=1e-3)
    np.testing.assert_allclose(_project(np.linalg.inv(Hr), c1[None])[0], centre_img, atol=2e-3)


@pytest.mark.parametrize("seed", range(5))
def test_two_circle_frame_maps_the_unit_circle_onto_the_projected_ring(seed):
    """Edge points of two concentric circles (radii 1 and 0.8) under a random homography, 100 px across: the frame
    from them sends the unit circle onto the outer circle's image and its centre onto the projected centre, up
    to a rotation of the plane (the frame's only freedom)."""
    from crossdet.detector.rectify import _two_circle_frame

    rng = np.random.default_rng(seed)
    H = np.array([[50.0, 8.0, 300.0], [-4.0, 42.0, 200.0], [0.0, 0.0, 1.0]]) + rng.normal(0, 2.0, (3, 3)) * [[1, 1, 0], [1, 1, 0], [0, 0, 0]]
    H[2, :2] = rng.uniform(-0.002, 0.002, 2) * 50  # strong perspective (in the circle's unit coordinates)
    a = rng.uniform(0, 2 * np.pi, 48)
    unit = np.column_stack([np.cos(a), np.sin(a)])
    outer, inner = _project(H, unit), _project(H, 0.8 * unit)
    G = _two_circle_frame(outer, inner)
    assert G is not None
    np.testing.assert_allclose(_project(G, np.zeros((1, 2)))[0], _project(H, np.zeros((1, 2)))[0], atol=1e-3)
    # G^-1 H is a rotation: it keeps the unit circle and the centre
    Q = np.linalg.inv(G) @ H
    Q = Q / Q[2, 2]
    np.testing.assert_allclose(Q[2, :2], 0.0, atol=1e-5)
    np.testing.assert_allclose(Q[:2, :2] @ Q[:2, :2].T, np.eye(2), atol=1e-4)
    assert _two_circle_frame(outer, 0.5 * (inner - inner.mean(axis=0)) + inner.mean(axis=0)) is None  # inner too small


def _vanishing_line_by_eig(outer, inner):
    """Reference: LAPACK eigen-decomposition of C_inner^-1 C_outer (the detector's earlier numpy code)."""
    C1, C2 = conic(outer), conic(inner)
    w, V = np.linalg.eig(np.linalg.solve(C2, C1))
    if np.max(np.abs(w.imag)) > 1e-6 * np.max(np.abs(w)):
        return None
    w = w.real
    k = int(np.argmax([min(abs(w[i] - w[j]) for j in range(3) if j != i) for i in range(3)]))
    c = V[:, k].real
    c = c / c[2]
    line = C1 @ c
    return line / (line @ c)


def test_closed_form_vanishing_line_matches_lapack_on_random_conic_pairs():
    """The compiled closed form (Cardano) decides like LAPACK's eigenvalues on random ellipse pairs (some
    with complex eigenvalues: not concentric circles' images, rejected) and gives the same line."""
    rng = np.random.default_rng(1)
    rejected = 0
    for _ in range(2000):
        outer = ((rng.normal(0, 0.05), rng.normal(0, 0.05)), tuple(2 * rng.uniform(0.8, 1.2, 2)), rng.uniform(0, 180))
        inner = ((rng.normal(0, 0.1), rng.normal(0, 0.1)), tuple(2 * rng.uniform(0.5, 1.0, 2)), rng.uniform(0, 180))
        ref = _vanishing_line_by_eig(outer, inner)
        H = concentric_rectification(outer, inner)
        assert (H is None) == (ref is None)
        if ref is None:
            rejected += 1
            continue
        np.testing.assert_allclose(H[2], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
        np.testing.assert_array_equal(H[:2], np.eye(3)[:2])
    assert 200 < rejected < 1800   # both outcomes exercised


def test_conic_of_ellipse():
    e = ((3.0, -2.0), (8.0, 4.0), 30.0)
    C = conic(e)
    a = np.linspace(0, 2 * np.pi, 20)
    pts = _project(ellipse_affine(e), np.column_stack([np.cos(a), np.sin(a)]))
    vals = np.einsum("ni,ij,nj->n", np.column_stack([pts, np.ones(20)]), C, np.column_stack([pts, np.ones(20)]))
    np.testing.assert_allclose(vals, 0.0, atol=1e-9)


@pytest.mark.parametrize("centre", [(376.0, 240.0), (120.0, 240.0), (40.0, 240.0), (650.0, 420.0), (740.0, 470.0)])
def test_interpolated_patch_map_matches_the_exact_map(centre):
    """The fisheye patch map is evaluated on a coarse grid and interpolated: within 1.5 times its error bound (0.02 image
    px or 0.05 patch px, whichever is larger) of every pixel's exact value, and valid exactly where the exact map is."""
    import fisheye
    from crossdet.detector._rectify_kernels import patch_map_kb
    from crossdet.detector.rectify import Patch, ViewGeometry, _kb_map

    cam = fisheye.default_camera()
    view = ViewGeometry(cam, fisheye.LutUndistorter(cam)).virtual(np.array(centre))
    gray = np.zeros((480, 752), np.uint8)
    for R, ext in [(16, 1.75), (28, 1.3), (40, 1.3)]:
        for ell in [((0.0, 0.0), (60.0, 50.0), 20.0), ((5.0, -3.0), (12.0, 8.0), 70.0), ((0.0, 0.0), (200.0, 120.0), 0.0)]:
            p = Patch(gray, view, ell, R, extent=ext)
            M = p.G @ np.array([[1.0 / p.R, 0, -p.c / p.R], [0, 1.0 / p.R, -p.c / p.R], [0, 0, 1.0]])
            mx, my, count = _kb_map(M, view, cam, p.n, 752, 480)
            ex, ey = np.empty_like(mx), np.empty_like(my)
            exact = patch_map_kb(M, view.R, float(view.f), cam.K, cam.D, float(cam.theta_max), 752, 480, ex, ey)
            assert count == exact
            ok = ex > -9
            np.testing.assert_array_equal(mx > -9, ok)
            # tolerance: 0.02 image px or 0.05 patch px, whichever is larger (with a margin for the bound's estimate)
            gx, gy = np.gradient(ex.astype(np.float64))[1], np.gradient(ey.astype(np.float64))[1]
            bound = np.maximum(0.02, 0.05 * np.hypot(gx, gy))
            err = np.hypot(mx - ex, my - ey) / bound
            assert np.max(err[ok], initial=0.0) < 1.5


@pytest.mark.parametrize("camera", ["fisheye", "none"])
def test_patch_validity_mask_is_read_only_whether_or_not_the_patch_leaves_the_frame(camera):
    """The compiled kernels see one array type for the mask (a writable one would compile, or load, a second
    specialisation of each in mid-flight, ~20 ms on the first border-cut ring)."""
    import fisheye
    from crossdet.detector.rectify import Patch, ViewGeometry

    cam = fisheye.default_camera() if camera == "fisheye" else None
    geo = ViewGeometry(cam, None if cam is None else fisheye.LutUndistorter(cam))
    gray = np.zeros((480, 752), np.uint8)
    for centre, inside in [((376.0, 240.0), True), ((745.0, 475.0), False)]:
        view = geo.virtual(np.array(centre))
        ell = ((0.0, 0.0), (40.0, 30.0), 10.0) if cam is not None else (centre, (40.0, 30.0), 10.0)
        p = Patch(gray, view, ell, 16)
        assert p.valid.all() == inside
        assert not p.valid.flags.writeable


def test_virtual_view_from_pixels_compiled_matches_rays_and_exact_inverse_beyond_the_table():
    """The compiled lookup-table path of ``VirtualView.from_pixels`` gives what rotating the undistorted
    rays gives, with the exact inverse at pixels beyond the table (the frame corners, beyond 89.5 deg and
    even 90 deg off-axis) and NaN where a ray points away from the view."""
    import fisheye
    from crossdet.detector.rectify import ViewGeometry

    cam = fisheye.default_camera()
    lut = fisheye.LutUndistorter(cam)
    geo = ViewGeometry(cam, lut)
    rng = np.random.default_rng(0)
    corners = np.array([[0.0, 0.0], [751.0, 479.0], [0.0, 479.0], [751.0, 0.0]])
    assert np.isnan(lut(corners)).all()                    # beyond the table
    for centre in ([376.0, 240.0], [20.0, 30.0], [700.0, 400.0]):
        view = geo.virtual(np.array(centre))
        pts = np.vstack([corners, np.column_stack([rng.uniform(0, 751, 300), rng.uniform(0, 479, 300)])])
        got = view.from_pixels(pts)
        rays = cam.unproject(pts) @ view.R                 # exact rays, camera -> virtual
        ok = rays[:, 2] > 1e-6
        np.testing.assert_array_equal(np.isnan(got).any(axis=1), ~ok)
        ref = cam.fx * rays[ok, :2] / rays[ok, 2:3]
        np.testing.assert_allclose(got[ok], ref, rtol=2e-4, atol=1e-6)  # the table's own accuracy (1e-4)
        if centre[0] < 100:
            assert np.isfinite(got[0]).all()               # the corner next to it: served by the exact inverse


def test_compiled_patch_projection_matches_patch_to_pixels():
    """``Patch.to_pixels`` (one compiled pass for a Kannala-Brandt camera) against the numpy chain through the
    virtual view and the camera model (``view.to_pixels(patch.to_virtual(...))``) on random patch points, far
    off-axis included: the same pixels to 1e-9, and NaN exactly where the chain has none finite."""
    import fisheye
    from crossdet.detector.rectify import Patch, ViewGeometry

    cam = fisheye.default_camera()
    geo = ViewGeometry(cam, fisheye.LutUndistorter(cam))
    img = np.full((480, 752), 128, np.uint8)
    rng = np.random.default_rng(0)
    for centre in ((376.0, 240.0), (60.0, 30.0), (700.0, 460.0)):
        view = geo.virtual(np.array(centre))
        patch = Patch(img, view, ((0.0, 0.0), (60.0, 40.0), 30.0), 22)
        pts = rng.uniform(-200, 250, (500, 2))
        a, b = patch.to_pixels(pts), view.to_pixels(patch.to_virtual(pts))
        fa, fb = np.isfinite(a).all(axis=1), np.isfinite(b).all(axis=1)
        assert (fa == fb).all() and fa.any()
        assert np.abs(a[fa] - b[fb]).max() < 1e-9


def _fisheye_ring(cam, off_axis_deg: float, *, radius_m: float = 0.5, dist_m: float = 3.0, tilt_deg: float = 25.0,
                  ss: int = 3):
    """A black ring (0.8-1.0 radii) on a white plane, imaged exactly through ``cam`` (each of ``ss`` x ``ss``
    sub-pixels unprojected onto the plane), and the plane's ring frame: centre and in-plane axes scaled by
    the outer radius (camera frame)."""
    a = np.radians(off_axis_deg)
    d = np.array([np.sin(a), 0.0, np.cos(a)])                  # the ring centre's direction
    P0 = dist_m * d
    t = np.radians(tilt_deg)
    n = -np.array([np.sin(a + t), 0.0, np.cos(a + t)])         # the plane's normal, tilted from the view ray
    e1 = np.cross(n, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    W, H = cam.size
    ang = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    rim = cam.project(P0 + 1.1 * radius_m * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2))
    x0, y0 = np.maximum(np.floor(rim.min(axis=0)).astype(int) - 2, 0)
    x1, y1 = np.minimum(np.ceil(rim.max(axis=0)).astype(int) + 3, (W, H))
    ys, xs = np.mgrid[y0 * ss:y1 * ss, x0 * ss:x1 * ss]
    px = (np.column_stack([xs.ravel(), ys.ravel()]) + 0.5) / ss - 0.5
    rays = cam.unproject(px)
    s = (P0 @ n) / (rays @ n)
    rho = np.linalg.norm(rays * s[:, None] - P0, axis=1) / radius_m
    val = np.where((rho >= 0.8) & (rho <= 1.0), 25.0, 230.0).reshape(ys.shape)
    img = np.full((H, W), 230, np.uint8)
    img[y0:y1, x0:x1] = np.rint(val.reshape(y1 - y0, ss, x1 - x0, ss).mean(axis=(1, 3))).astype(np.uint8)
    return img, P0, radius_m * e1, radius_m * e2


@pytest.mark.parametrize("camera, off_axis", [("default", 0.0), ("default", 45.0), ("default", 70.0), ("long", 0.0),
                                              ("long", 30.0), ("long", 55.0)])
def test_ring_edge_sampled_in_the_frame_lies_on_the_true_ring_edges(camera, off_axis):
    """``ring_edge`` (spokes sampled in the frame, no patch) against the exactly imaged ring (optics blur 0.7 px):
    given the plane's own unit-circle frame, its outer and inner edge points map back to 1.0 and 0.8 radii (median
    within 0.005, every point within 0.015), as close as the patch's own edges (``Patch.edge``, resampled from a
    22 px patch) or closer."""
    from tests.conftest import kb_cameras
    from crossdet.detector.rectify import Patch, ViewGeometry, ring_edge

    cam = kb_cameras()[camera]
    img, P0, a1, a2 = _fisheye_ring(cam, off_axis, ss=2)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    view = ViewGeometry(cam, fisheye.LutUndistorter(cam)).virtual(cam.project(P0[None])[0])
    # unit circle -> virtual view: the plane's ring frame seen by the virtual pinhole (focal view.f)
    G = np.diag([view.f, view.f, 1.0]) @ view.R.T @ np.column_stack([a1, a2, P0])
    G /= G[2, 2]
    Ginv = np.linalg.inv(G)

    def radii(pts):
        q = np.column_stack([pts, np.ones(len(pts))]) @ Ginv.T
        return np.hypot(q[:, 0] / q[:, 2], q[:, 1] / q[:, 2])

    patch = Patch(img, view, G, 22)
    for kw, r_true in ((dict(rising=True), 1.0), (dict(rising=False, r_lo=0.4, r_hi=0.95), 0.8)):
        direct = ring_edge(img, view, G, 22, **kw)
        assert direct is not None and len(direct) >= 40
        err = np.abs(radii(direct) - r_true)
        assert np.median(err) < 0.005 and err.max() < 0.015
        via_patch = patch.edge(**kw)
        assert np.median(err) <= np.median(np.abs(radii(via_patch) - r_true)) + 0.002


def test_ring_edge_skips_spokes_off_the_frame():
    """A ring cut by the frame's left edge: the spokes that would leave the frame are dropped, the rest are on the ring."""
    from crossdet.detector.rectify import ViewGeometry, ring_edge

    img = np.full((240, 320), 230, np.uint8)
    cv2.circle(img, (20, 120), 45, 25, 10)  # outer radius 50, inner 40: cut by the border at x = 0
    view = ViewGeometry(None, None).virtual(np.array([20.0, 120.0]))
    pts = ring_edge(img, view, ((20.0, 120.0), (100.0, 100.0), 0.0), 22, rising=True)
    assert pts is not None
    assert 12 <= len(pts) < 40  # about the half of the 48 spokes that stay on the frame, not all
    assert pts[:, 0].min() >= -0.5
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 20, pts[:, 1] - 120), 50.0, atol=0.75)


def test_virtual_view_of_one_pixel_through_the_table_is_the_rays_view():
    """A candidate's virtual view takes its pixel through the compiled table directly: the same rotation as from
    ``ViewGeometry.rays`` (table, or the exact inverse beyond it: the frame's corners)."""
    from crossdet.detector.rectify import ViewGeometry, _rotation_to

    cam = fisheye.default_camera()
    geo = ViewGeometry(cam, fisheye.LutUndistorter(cam))
    for px in ((376.0, 240.0), (100.5, 33.25), (700.0, 460.0), (0.0, 0.0), (751.0, 479.0)):
        c = np.array(px)
        np.testing.assert_allclose(geo.virtual(c).R, _rotation_to(geo.rays(c[None])[0]), atol=1e-12)
