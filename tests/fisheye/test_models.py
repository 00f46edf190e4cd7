import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fisheye


def random_rays(rng, n, max_deg):
    """Unit rays uniformly over directions up to ``max_deg`` off-axis."""
    cos_lim = np.cos(np.radians(max_deg))
    z = rng.uniform(cos_lim, 1.0, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    s = np.sqrt(1 - z * z)
    return np.column_stack([s * np.cos(phi), s * np.sin(phi), z])


def cv_ok(camera, rays):
    """Where OpenCV's fisheye model is right: theta_d < pi/2 (it clamps there) and < 85 deg."""
    theta = np.arccos(rays[:, 2])
    return (camera._distort_radius(theta) < np.pi / 2 - 1e-3) & (theta < np.radians(85))


class TestKannalaBrandtAgainstOpenCV:
    def test_project(self, kb_camera, rng):
        rays = random_rays(rng, 5000, 85) * rng.uniform(0.5, 20, (5000, 1))
        ours = kb_camera.project(rays)
        ref, _ = cv2.fisheye.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), kb_camera.K, kb_camera.D)
        np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6, rtol=0)

    def test_undistort(self, kb_camera, rng):
        rays = random_rays(rng, 5000, 85)
        ok = cv_ok(kb_camera, rays)
        px = kb_camera.project(rays[ok])
        ours = kb_camera.undistort_points(px)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
        ref = cv2.fisheye.undistortPoints(px.reshape(-1, 1, 2), kb_camera.K, kb_camera.D, criteria=crit).reshape(-1, 2)
        # compare in pixels of an ideal pinhole with the same focal length
        np.testing.assert_allclose(ours * kb_camera.fx, ref * kb_camera.fx, atol=1e-6, rtol=0)
        np.testing.assert_allclose(ours, rays[ok, :2] / rays[ok, 2:], atol=1e-8, rtol=1e-9)

    def test_distort(self, kb_camera, rng):
        rays = random_rays(rng, 5000, 85)
        norm = rays[:, :2] / rays[:, 2:]
        ours = kb_camera.distort_points(norm)
        ref = cv2.fisheye.distortPoints(norm.reshape(-1, 1, 2), kb_camera.K, kb_camera.D).reshape(-1, 2)
        np.testing.assert_allclose(ours, ref, atol=1e-6, rtol=0)

    def test_opencv_shape_accepted(self, kb_camera):
        px = np.array([[[100.0, 120.0]], [[300.0, 200.0]]])
        assert kb_camera.undistort_points(px).shape == (2, 2)


class TestKannalaBrandtBeyondOpenCV:
    def test_round_trip_whole_default_image(self):
        cam = fisheye.default_camera()
        u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
        px = np.column_stack([u.ravel(), v.ravel()])
        rays = cam.unproject(px)
        assert np.isfinite(rays).all(), "every pixel of the default camera is within theta_max"
        np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
        assert (rays[:, 2] < 0).any(), "the default lens sees beyond 90 deg"
        back = cam.project(rays)
        assert np.abs(back - px).max() < 1e-6

    def test_behind_image_plane(self, rng):
        cam = fisheye.default_camera()
        theta = rng.uniform(np.radians(90), np.radians(93), 500)
        phi = rng.uniform(0, 2 * np.pi, 500)
        rays = np.column_stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
        px = cam.project(rays)
        assert np.isfinite(px).all()
        # closed form: the pixel radius is f * theta_d(theta)
        r = np.hypot(px[:, 0] - cam.cx, px[:, 1] - cam.cy)
        np.testing.assert_allclose(r, 180.0 * cam._distort_radius(theta), rtol=1e-12)
        np.testing.assert_allclose(cam.unproject(px), rays, atol=1e-9)

    def test_fov_and_theta_max(self):
        cam = fisheye.default_camera()
        assert 183 < cam.fov_deg < 187  # PATTERN.md: 185 deg, ~92 deg at the image edges
        # theta_max is where d theta_d / d theta first reaches 0 (closed form from the coefficients)
        k1, k2, k3, k4 = 0.1, -0.2, 0.0, 0.0
        c = fisheye.KannalaBrandt(np.eye(3) * [100, 100, 1] + [[0, 0, 50], [0, 0, 50], [0, 0, 0]], [k1, k2, k3, k4], (100, 100))
        s = np.roots([5 * k2, 3 * k1, 1])
        s = s[s > 0].min()
        assert c.theta_max == pytest.approx(np.sqrt(s))
        deriv = c._distort_radius_deriv(np.array([c.theta_max - 1e-4, c.theta_max + 1e-4]))
        assert deriv[0] > 0 > deriv[1]

    def test_outside_valid_range_is_nan(self):
        c = fisheye.KannalaBrandt(np.array([[100.0, 0, 50], [0, 100, 50], [0, 0, 1]]), [0.1, -0.2, 0, 0], (100, 100))
        rho_max = c._distort_radius(np.array(c.theta_max))
        px = np.array([[50 + 100 * rho_max * 1.01, 50.0], [50 + 100 * rho_max * 0.5, 50.0]])
        rays = c.unproject(px)
        assert np.isnan(rays[0]).all() and np.isfinite(rays[1]).all()
        proj = c.project(np.array([[np.sin(c.theta_max + 0.05), 0, np.cos(c.theta_max + 0.05)]]))
        assert np.isnan(proj).all()

    def test_compiled_unproject_matches_the_numpy_newton_inverse(self, rng):
        """unproject runs per point in compiled code: same rays and the same invalid rows as the
        vectorised Newton inverse (_solve_theta), inside and beyond theta_max."""
        c = fisheye.KannalaBrandt(np.array([[100.0, 0, 50], [0, 100, 50], [0, 0, 1]]), [0.1, -0.2, 0, 0], (100, 100))
        invalid = 0
        for cam in (fisheye.default_camera(), c):
            px = np.column_stack([rng.uniform(-3, 4, 4000), rng.uniform(-3, 4, 4000)]) * cam.size[0] / 2
            px = np.vstack([px, [[cam.cx, cam.cy]]])
            x, y = cam._normalize(px)
            rho = np.hypot(x, y)
            theta = cam._solve_theta(rho)
            s = np.sin(theta) / np.where(rho > 0, rho, 1.0)
            s[rho == 0] = 1.0
            ref = np.column_stack([x * s, y * s, np.cos(theta)])
            got = cam.unproject(px)
            invalid += np.isnan(got[:, 0]).sum()
            np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
            np.testing.assert_allclose(got, ref, atol=1e-14, rtol=0)
        assert invalid > 100  # rows beyond theta_max are exercised too

    def test_undistort_nan_beyond_90(self):
        cam = fisheye.default_camera()
        out, mask = cam.undistort_points([[0.0, 240.0], [376.0, 240.0]], return_mask=True)
        assert np.isnan(out[0]).all() and not mask[0]
        assert mask[1] and out[1].tolist() == [0.0, 0.0]

    def test_input_not_modified(self):
        cam = fisheye.default_camera()
        px = np.array([[10.0, 20.0], [300.0, 200.0]])
        keep = px.copy()
        cam.unproject(px)
        cam.undistort_points(px)
        np.testing.assert_array_equal(px, keep)

    @pytest.mark.parametrize("order", ["F", "strided"])
    def test_any_memory_layout_of_K_and_D(self, order, rng):
        ref = fisheye.default_camera()
        if order == "F":
            K, D = np.array(ref.K, order="F"), np.array(ref.D)
        else:  # every other element of larger arrays
            big = np.zeros((6, 6))
            big[::2, ::2] = ref.K
            K = big[::2, ::2]
            D = np.repeat(ref.D, 2)[::2]
        assert not K.flags.c_contiguous or not D.flags.c_contiguous
        cam = fisheye.KannalaBrandt(K, D, ref.size)
        px = rng.uniform(0, 1, (500, 2)) * ref.size
        np.testing.assert_array_equal(cam.unproject(px), ref.unproject(px))
        rays = random_rays(rng, 500, 80)
        np.testing.assert_array_equal(cam.project(rays), ref.project(rays))
        # the camera keeps its own copy: the caller's arrays stay writeable and do not change the camera
        assert K.flags.writeable and D.flags.writeable
        K[0, 0] += 100.0
        D[0] += 0.5
        np.testing.assert_array_equal(cam.K, ref.K)
        np.testing.assert_array_equal(cam.D, ref.D)


class TestPinholeAgainstOpenCV:
    K = np.array([[520.0, 0, 318], [0, 515.0, 242], [0, 0, 1]])

    @pytest.mark.parametrize("dist", [None, [-0.28, 0.07, 0.001, -0.0005], [-0.25, 0.09, 0.0008, 0.0004, -0.01]])
    def test_project_and_undistort(self, dist, rng):
        cam = fisheye.Pinhole(self.K, dist, (640, 480))
        d = np.zeros(5) if dist is None else np.asarray(dist, float)
        rays = random_rays(rng, 3000, 35)
        ours = cam.project(rays)
        ref, _ = cv2.projectPoints(rays.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K, d)
        np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6, rtol=0)
        und = cam.undistort_points(ours)
        np.testing.assert_allclose(und, rays[:, :2] / rays[:, 2:], atol=1e-9)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
        if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4 takes the stopping criteria there
            refu = cv2.undistortPointsIter(ours.reshape(-1, 1, 2), self.K, d, None, None, crit)
        else:  # OpenCV 5, in undistortPoints
            refu = cv2.undistortPoints(ours.reshape(-1, 1, 2), self.K, d, None, None, None, crit)
        refu = refu.reshape(-1, 2)
        np.testing.assert_allclose(und * 520, refu * 520, atol=1e-5, rtol=0)

    def test_behind_camera_is_nan(self):
        cam = fisheye.Pinhole(self.K, None, (640, 480))
        assert np.isnan(cam.project([[0.0, 0.0, -1.0]])).all()

    def test_bad_dist(self):
        with pytest.raises(ValueError, match="4 or 5"):
            fisheye.Pinhole(self.K, [0.1, 0.2, 0.3], (640, 480))


class TestBadInput:
    def test_bad_K(self):
        with pytest.raises(ValueError, match="3x3"):
            fisheye.KannalaBrandt(np.eye(2), [0, 0, 0, 0], (10, 10))
        with pytest.raises(ValueError, match="positive"):
            fisheye.KannalaBrandt(np.diag([-1.0, 1, 1]), [0, 0, 0, 0], (10, 10))
        with pytest.raises(ValueError, match="NaN"):
            fisheye.KannalaBrandt(np.diag([np.nan, 1, 1]), [0, 0, 0, 0], (10, 10))

    def test_bad_D_and_size(self):
        K = np.diag([100.0, 100, 1])
        with pytest.raises(ValueError, match="4 coefficients"):
            fisheye.KannalaBrandt(K, [0, 0, 0], (10, 10))
        with pytest.raises(ValueError, match="size"):
            fisheye.KannalaBrandt(K, [0, 0, 0, 0], (0, 10))

    @pytest.mark.parametrize("bad", [np.zeros((5, 3)), np.zeros(7), "abc"])
    def test_bad_pixels(self, bad):
        with pytest.raises((ValueError, TypeError)):
            fisheye.default_camera().unproject(bad)


finite = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(x=finite, y=finite, z=st.floats(min_value=-0.04, max_value=1.0), scale=st.floats(0.1, 100.0))
def test_property_project_unproject(x, y, z, scale):
    cam = fisheye.default_camera()
    p = np.array([[x, y, z]]) * scale
    n = np.linalg.norm(p)
    if n < 1e-6 or np.arccos(p[0, 2] / n) > np.radians(100):  # the lens sees 92.5 deg; allow margin
        return
    px = cam.project(p)
    ray = cam.unproject(px)
    np.testing.assert_allclose(ray[0], p[0] / n, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(u=st.floats(0, 751), v=st.floats(0, 479))
def test_property_unproject_project(u, v):
    cam = fisheye.default_camera()
    px = np.array([[u, v]])
    back = cam.project(cam.unproject(px))
    np.testing.assert_allclose(back, px, atol=1e-6)
