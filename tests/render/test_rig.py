"""The cube-face rig's resolution: faces sized from the camera sample it at least as finely as its pixels."""

import numpy as np
import pytest

import fisheye

render = pytest.importorskip("render")
from render import SceneParams  # noqa: E402
from render.rig import FACE_PX_PER_PIXEL, face_sizes, rig_for  # noqa: E402


def _face_px_per_pixel(rig):
    """Face pixels per output pixel along each pixel's most squeezed direction, from the rig's own atlas
    coordinates (finite differences of ``map_x``/``map_y``), and each pixel's off-axis angle (deg); pixels whose
    neighbours read another face are left out (NaN)."""
    mx, my = rig.map_x.astype(np.float64), rig.map_y.astype(np.float64)
    face = np.full(my.shape, -1)
    for k, n in enumerate(rig.faces_used):
        lo = rig.offsets[n]
        face[(my >= lo) & (my <= lo + rig.sizes[n] - 1)] = k
    J = np.stack([np.stack([(mx[1:-1, 2:] - mx[1:-1, :-2]) / 2, (mx[2:, 1:-1] - mx[:-2, 1:-1]) / 2], axis=-1),
                  np.stack([(my[1:-1, 2:] - my[1:-1, :-2]) / 2, (my[2:, 1:-1] - my[:-2, 1:-1]) / 2], axis=-1)], axis=-2)
    smin = np.linalg.svd(J, compute_uv=False)[..., -1]
    f = face[1:-1, 1:-1]
    same = (f >= 0) & (f == face[1:-1, 2:]) & (f == face[1:-1, :-2]) & (f == face[2:, 1:-1]) & (f == face[:-2, 1:-1])
    same &= rig.valid[1:-1, 1:-1]
    # a sample clipped to its face's edge has no derivative there
    inside = np.zeros_like(same)
    for k, n in enumerate(rig.faces_used):
        lo, S = rig.offsets[n], rig.sizes[n]
        inner = (mx > 0.5) & (mx < S - 1.5) & (my > lo + 0.5) & (my < lo + S - 1.5)
        inside |= (f == k) & inner[1:-1, 1:-1]
    smin[~(same & inside)] = np.nan
    return smin, np.degrees(rig.theta[1:-1, 1:-1])


@pytest.mark.parametrize("preset", sorted(fisheye.CAMERA_PRESETS))
def test_faces_from_the_camera_sample_as_finely_as_its_pixels(preset):
    cam = fisheye.camera_preset(preset)
    front, side = face_sizes(cam)
    assert front % 64 == 0 and side % 64 == 0 and 64 <= min(front, side) and max(front, side) <= 2048
    s, theta = _face_px_per_pixel(rig_for(cam, 1, front, side))
    sel = np.isfinite(s) & (theta <= 80.0)
    assert sel.sum() > 0.5 * np.isfinite(theta).sum()
    # the sizes ask for 1.5 face px per output px at the 90th percentile of each face's pixels
    assert np.quantile(s[sel], 0.10) >= 0.95 * FACE_PX_PER_PIXEL
    assert np.median(s[sel]) >= FACE_PX_PER_PIXEL


def test_old_fixed_faces_were_coarser_than_the_default_camera():
    """512 and 320 px faces (the sizes before they came from the camera): coarser than the default camera's own
    pixels 65-80 degrees off-axis, where the oblique spec's far rings are."""
    cam = fisheye.default_camera()
    s, theta = _face_px_per_pixel(rig_for(cam, 1, 512, 320))
    band = np.isfinite(s) & (theta >= 65.0) & (theta <= 80.0)
    assert np.median(s[band]) < 1.0
    s2, theta2 = _face_px_per_pixel(rig_for(cam, 1, *face_sizes(cam)))
    band2 = np.isfinite(s2) & (theta2 >= 65.0) & (theta2 <= 80.0)
    assert np.median(s2[band2]) >= FACE_PX_PER_PIXEL


def test_face_sizes_validation():
    cam = fisheye.default_camera()
    with pytest.raises(ValueError, match="per_pixel"):
        face_sizes(cam, per_pixel=0.0)
    assert face_sizes(cam, per_pixel=3.0)[1] > face_sizes(cam)[1]
    for bad in (True, "512", 10, 5000, 512.5):
        with pytest.raises(ValueError, match="face_px"):
            SceneParams(face_px=bad)
    assert SceneParams().face_px is None and SceneParams(side_face_px=256).side_face_px == 256


@pytest.mark.render
def test_ring_far_off_axis_is_as_sharp_as_with_a_fine_rig():
    """A ring 72 degrees off-axis rendered with the camera's faces is close to the same scene with 2048 px faces,
    and closer than with 320 px side faces (which blurred its strokes)."""
    base = SceneParams(height_above_board_m=5.0, offset_x_m=5.0 * np.tan(np.radians(72.0)), noise=0.0, photons=0.0,
                       vignetting=0.0, lane_lines=False, drone_shadow=False, exposure=1.0)
    cam = fisheye.default_camera()
    ref, label = render.render(base.replace(face_px=2048, side_face_px=2048), cam)
    auto, _ = render.render(base, cam)
    old, _ = render.render(base.replace(face_px=512, side_face_px=320), cam)
    cx, cy = (int(round(v)) for v in label["center_px"])
    r = int(np.ceil(label["ring_diameter_px"]))
    win = (slice(max(cy - r, 0), cy + r + 1), slice(max(cx - r, 0), cx + r + 1))
    err = {k: float(np.abs(img[win].astype(float) - ref[win].astype(float)).mean()) for k, img in
           (("auto", auto), ("old", old))}
    assert err["auto"] < 0.6 * err["old"], err
    # the strokes' depth: the darkest pixels of the ring's window as dark as in the fine render, within 20 %
    depth = {k: float(np.percentile(img[win], 95) - np.percentile(img[win], 2)) for k, img in
             (("ref", ref), ("auto", auto), ("old", old))}
    assert depth["auto"] >= 0.8 * depth["ref"] and depth["old"] < depth["auto"], depth
