import cv2
import numpy as np
import pytest

import fisheye


def every_pixel(cam):
    u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
    return np.column_stack([u.ravel(), v.ravel()])


class TestLutUndistorter:
    def test_reprojection_every_pixel_default(self):
        cam = fisheye.default_camera()
        lut = fisheye.LutUndistorter(cam)
        px = every_pixel(cam)
        ang = cam.off_axis_deg(px)
        keep = ang < 88
        und = lut(px[keep])
        assert np.isfinite(und).all()
        back = cam.distort_points(und)
        err = np.hypot(*(back - px[keep]).T)
        assert err.max() <= 0.02, err.max()

    def test_agrees_with_exact(self, kb_camera):
        lut = fisheye.LutUndistorter(kb_camera)
        px = every_pixel(kb_camera)[::7]
        keep = kb_camera.off_axis_deg(px) < 80
        exact = kb_camera.undistort_points(px[keep])
        np.testing.assert_allclose(lut(px[keep]), exact, rtol=1e-4, atol=1e-6)

    def test_nan_outside_range(self):
        cam = fisheye.default_camera()
        lut = fisheye.LutUndistorter(cam)
        out = lut([[0.0, 240.0], [376.0, 240.0]])  # left edge is ~92 deg off-axis
        assert np.isnan(out[0]).all() and out[1].tolist() == [0.0, 0.0]

    def test_table_generation(self):
        """The table equals tan(theta)/theta_d computed independently from the forward model."""
        cam = fisheye.default_camera()
        lut = fisheye.LutUndistorter(cam, bins=200)
        theta = np.linspace(1e-6, lut.theta_max, 200001)
        rho = cam._distort_radius(theta)  # forward polynomial, monotonic
        k = np.arange(1, 201)
        rho_k = np.sqrt(k * lut.rho2_max / 200)
        theta_k = np.interp(rho_k, rho, theta)
        np.testing.assert_allclose(lut.table[1:], np.tan(theta_k) / rho_k, rtol=1e-5)
        assert lut.table[0] == 1.0 and lut.table.shape == (201,)

    def test_accuracy_improves_with_bins(self):
        cam = fisheye.default_camera()
        px = every_pixel(cam)[::13]
        px = px[cam.off_axis_deg(px) < 85]
        errs = []
        for bins in (50, 200, 1000):
            back = cam.distort_points(fisheye.LutUndistorter(cam, bins=bins)(px))
            errs.append(np.abs(back - px).max())
        assert errs[0] > errs[1] > errs[2]

    def test_pinhole_radial(self):
        cam = fisheye.Pinhole(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), [-0.2, 0.05, 0, 0], (640, 480))
        lut = fisheye.LutUndistorter(cam)
        px = every_pixel(cam)[::11]
        np.testing.assert_allclose(lut(px), cam.undistort_points(px), atol=1e-6)

    def test_rejects_tangential_and_bad_bins(self):
        cam = fisheye.Pinhole(np.diag([500.0, 500, 1]), [-0.2, 0.05, 0.01, 0], (640, 480))
        with pytest.raises(ValueError, match="tangential"):
            fisheye.LutUndistorter(cam)
        with pytest.raises(ValueError, match="bins"):
            fisheye.LutUndistorter(fisheye.default_camera(), bins=1)
        with pytest.raises(TypeError):
            fisheye.LutUndistorter("camera")

    def test_input_not_modified(self):
        lut = fisheye.LutUndistorter(fisheye.default_camera())
        px = np.array([[10.0, 200.0]])
        keep = px.copy()
        lut(px)
        np.testing.assert_array_equal(px, keep)


class TestUndistortMap:
    def test_against_opencv(self, kb_camera):
        newK = np.array([[150.0, 0, 320], [0, 150.0, 240], [0, 0, 1]])
        mx, my = fisheye.init_undistort_map(kb_camera, newK, (640, 480))
        rx, ry = cv2.fisheye.initUndistortRectifyMap(kb_camera.K, kb_camera.D, np.eye(3), newK, (640, 480), cv2.CV_32FC1)
        np.testing.assert_allclose(mx, rx, atol=2e-3)
        np.testing.assert_allclose(my, ry, atol=2e-3)

    def test_remap_straightens(self):
        """A straight world line is straight after remapping the fisheye image."""
        cam = fisheye.default_camera()
        newK = np.array([[120.0, 0, 300], [0, 120.0, 300], [0, 0, 1]])
        mx, my = fisheye.init_undistort_map(cam, newK, (600, 600))
        img = np.zeros((cam.height, cam.width), np.uint8)
        pts = np.column_stack([np.linspace(-3, 3, 2000), np.full(2000, 0.7), np.ones(2000)])
        px = cam.project(pts)
        for p in px.round().astype(int):
            cv2.circle(img, tuple(p), 1, 255, -1)
        out = cv2.remap(img, mx, my, cv2.INTER_LINEAR)
        ys, xs = np.nonzero(out > 100)
        expected = 300 + 120 * 0.7
        assert abs(np.median(ys) - expected) < 1.0 and np.abs(ys - expected).max() < 4

    def test_pinhole_map(self):
        cam = fisheye.Pinhole(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), [-0.2, 0.05, 0.001, 0.001], (640, 480))
        mx, my = fisheye.init_undistort_map(cam, cam.K, (640, 480))
        rx, ry = cv2.initUndistortRectifyMap(cam.K, cam.D, np.eye(3), cam.K, (640, 480), cv2.CV_32FC1)
        np.testing.assert_allclose(mx, rx, atol=2e-3)
        np.testing.assert_allclose(my, ry, atol=2e-3)
