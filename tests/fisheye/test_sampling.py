"""Bilinear sampling (``fisheye.remap_linear``, ``fisheye.kernels.warp_linear``) against a closed form and OpenCV."""

import cv2
import numpy as np
import pytest

import fisheye
from fisheye.kernels import warp_linear

OPENCV_5 = int(cv2.__version__.split(".")[0]) >= 5


def _image(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.integers(0, 256, (120, 170), dtype=np.uint8), (5, 5), 0)
    img[40:60, 30:150] = 255  # saturated and flat parts, and sharp edges
    img[70:72, :] = 0
    return img


def _lerp(img: np.ndarray, x: np.ndarray, y: np.ndarray, replicate: bool) -> np.ndarray:
    """The closed form in numpy: single-precision lerps along x then y, rounded half to even."""
    f32 = np.float32
    H, W = img.shape
    x = np.where(np.abs(x) < 1e7, x, f32(-1e7)).astype(f32)
    y = np.where(np.abs(y) < 1e7, y, f32(-1e7)).astype(f32)
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)

    def at(yy, xx):
        if replicate:
            return img[np.clip(yy, 0, H - 1), np.clip(xx, 0, W - 1)].astype(f32)
        ok = (xx >= 0) & (xx < W) & (yy >= 0) & (yy < H)
        return np.where(ok, img[np.clip(yy, 0, H - 1), np.clip(xx, 0, W - 1)], 0).astype(f32)

    top = at(y0, x0) + fx * (at(y0, x0 + 1) - at(y0, x0))
    bot = at(y0 + 1, x0) + fx * (at(y0 + 1, x0 + 1) - at(y0 + 1, x0))
    return np.clip(np.rint(top + fy * (bot - top)), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("border", ["replicate", "constant"])
def test_samples_are_the_closed_form_everywhere_in_and_around_the_image(border):
    """200 x 300 samples, a fifth of them outside the image, some on whole and half pixels, a few NaN: each equal to
    the closed form; on a strided view of the image as on a copy."""
    img = _image()
    rng = np.random.default_rng(1)
    x = rng.uniform(-20, 190, (200, 300)).astype(np.float32)
    y = rng.uniform(-15, 135, (200, 300)).astype(np.float32)
    x[:20] = np.round(x[:20] * 2) / 2
    y[20:40] = np.round(y[20:40])
    x[50, :5] = np.nan
    got = fisheye.remap_linear(img, x, y, border=border)
    assert got.dtype == np.uint8 and got.shape == x.shape
    assert np.array_equal(got, _lerp(img, x, y, border == "replicate"))
    view = img[::2, ::3]
    assert np.array_equal(fisheye.remap_linear(view, x / 3, y / 2, border=border),
                          _lerp(np.ascontiguousarray(view), x / 3, y / 2, border == "replicate"))


@pytest.mark.parametrize("border", ["replicate", "constant"])
def test_samples_are_opencv_5s_remap(border):
    """Equal to ``cv2.remap(..., INTER_LINEAR)`` of OpenCV 5 sample for sample; OpenCV 4 rounds its weights to 1/32
    first, so there they are within 4 gray levels and differ on at most a fifth of the samples (on this textured image)."""
    img = _image(2)
    rng = np.random.default_rng(3)
    x = rng.uniform(-10, 180, (300, 300)).astype(np.float32)
    y = rng.uniform(-10, 130, (300, 300)).astype(np.float32)
    ref = cv2.remap(img, x, y, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE if border == "replicate" else cv2.BORDER_CONSTANT, borderValue=0)
    got = fisheye.remap_linear(img, x, y, border=border)
    d = np.abs(got.astype(int) - ref)
    if OPENCV_5:
        assert d.max() == 0
    else:
        assert d.max() <= 4 and np.mean(d > 0) < 0.2


def test_warp_samples_the_homography_and_marks_the_pixels_on_the_image():
    """``warp_linear``: each sample is the closed form at ``M @ (j, i, 1)``; ``valid`` is OpenCV's nearest-pixel
    warp of a frame of ones, and the count its sum. Against ``cv2.warpPerspective``: OpenCV 5 differs by a gray level
    on at most 1 sample in 10,000 (it rounds the coordinates once more), OpenCV 4 as ``cv2.remap`` does."""
    img = _image(4)
    M = np.array([[0.8, 0.3, 60.0], [-0.2, 1.1, 30.0], [4e-4, -9e-4, 1.0]])
    n = 101
    out = np.empty((n, n), np.uint8)
    valid = np.empty((n, n), np.uint8)
    count = warp_linear(img, M, out, valid)
    jj, ii = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
    w = 1 / ((M[2, 1] * ii + M[2, 2]) + M[2, 0] * jj)
    X, Y = ((M[0, 1] * ii + M[0, 2]) + M[0, 0] * jj) * w, ((M[1, 1] * ii + M[1, 2]) + M[1, 0] * jj) * w
    assert np.array_equal(out, _lerp(img, X.astype(np.float32), Y.astype(np.float32), True))
    ones = cv2.warpPerspective(np.ones_like(img), M, (n, n), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    assert np.array_equal(valid, ones) and count == int(ones.sum()) and 0 < count < n * n
    ref = cv2.warpPerspective(img, M, (n, n), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_REPLICATE)
    d = np.abs(out.astype(int) - ref)
    if OPENCV_5:
        assert d.max() <= 1 and np.count_nonzero(d) <= max(1, n * n // 10_000)
    else:
        assert d.max() <= 4 and np.mean(d > 0) < 0.2


def test_bad_input_is_a_type_or_value_error_naming_it():
    img = _image()
    m = np.zeros((3, 4), np.float32)
    with pytest.raises(TypeError, match="uint8"):
        fisheye.remap_linear(img.astype(np.float32), m, m)
    with pytest.raises(TypeError, match="2-D"):
        fisheye.remap_linear(np.dstack([img, img]), m, m)
    with pytest.raises(ValueError, match="pixels"):
        fisheye.remap_linear(img[:0], m, m)
    with pytest.raises(ValueError, match="border"):
        fisheye.remap_linear(img, m, m, border="reflect")
    with pytest.raises(ValueError, match="one shape"):
        fisheye.remap_linear(img, m, m[:2])
    assert fisheye.remap_linear(img, m[:0], m[:0]).shape == (0, 4)
