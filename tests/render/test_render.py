"""Renders checked against their own labels (geometry, not image heuristics)."""

from pathlib import Path

import cv2
import numpy as np
import pytest

import fisheye

render = pytest.importorskip("render")
from render import SceneParams  # noqa: E402

from crossdet.dataset.spec import spec_names  # noqa: E402
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def draw():
    return render.render


def _dot_centroid(img, label, win=8):
    """Intensity-weighted centroid of the dark dot (2 cm) at the pattern centre."""
    cx, cy = label["center_px"]
    x0, y0 = int(round(cx)) - win, int(round(cy)) - win
    patch = img[y0:y0 + 2 * win + 1, x0:x0 + 2 * win + 1].astype(float)
    w = np.clip(np.percentile(patch, 90) - patch, 0, None)
    w[w < 0.3 * w.max()] = 0
    yy, xx = np.mgrid[0:patch.shape[0], 0:patch.shape[1]]
    return x0 + (w * xx).sum() / w.sum(), y0 + (w * yy).sum() / w.sum()


@pytest.mark.parametrize("h, off_deg, pitch", [(2.0, 0.0, 0.0), (1.5, 30.0, 0.0), (1.0, 45.0, 0.0), (0.6, 60.0, 0.0),
                                                (1.0, 15.0, -60.0), (1.0, 25.0, -60.0)])
@pytest.mark.render
def test_label_center_matches_rendered_dot(draw, h, off_deg, pitch):
    """Off-axis angles up to 85 deg (offset + camera tilt, so the board is not seen at a grazing angle)."""
    off = h * np.tan(np.radians(off_deg))
    p = SceneParams(height_above_board_m=h, offset_x_m=off, pitch_deg=pitch, pattern="dot", noise=0.0, photons=0.0,
                    vignetting=0.0, lane_lines=False, drone_shadow=False, face_px=1024, side_face_px=1024, supersample=3,
                    board_frame=False)
    img, lab = draw(p)
    u, v = _dot_centroid(img, lab)
    assert abs(lab["off_axis_deg"] - (off_deg - pitch)) < 0.5
    assert np.hypot(u - lab["center_px"][0], v - lab["center_px"][1]) <= 0.3


@pytest.mark.render
def test_label_geometry_closed_form(draw):
    """Nadir view from 5 m: centre at the principal point, ring diameter f * theta_d(atan(0.5/5)) * 2."""
    img, lab = draw(SceneParams())
    cam = fisheye.default_camera()
    assert lab["center_px"] == pytest.approx([cam.cx, cam.cy], abs=1e-6)
    d = 2 * cam.fx * cam._distort_radius(np.arctan(0.5 / 5.0))
    assert lab["ring_diameter_px"] == pytest.approx(d, rel=1e-3)
    assert lab["in_view"] == "full"
    # the rendered ring really is where the label says: dark on the label's ellipse, white just outside
    e = lab["ring_outer_ellipse"]
    r_mid = 0.45 / 0.5 * e["axes"][0] / 2
    a = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    ring = img[np.rint(cam.cy + r_mid * np.sin(a)).astype(int), np.rint(cam.cx + r_mid * np.cos(a)).astype(int)]
    out = img[np.rint(cam.cy + 1.2 * r_mid * np.sin(a)).astype(int), np.rint(cam.cx + 1.2 * r_mid * np.cos(a)).astype(int)]
    assert np.median(out) - np.median(ring) > 60


@pytest.mark.render
def test_deterministic(draw):
    p = SceneParams(height_above_board_m=3.0, seed=7, blur_px=1.5, distractors=("ring", "tyre_marks"))
    a, la = draw(p)
    b, lb = draw(p)
    assert a.tobytes() == b.tobytes() and la == lb
    c, _ = draw(p.replace(seed=8))
    assert c.tobytes() != a.tobytes()


@pytest.mark.render
def test_drone_shadow_edge_is_sharp(draw):
    """Penumbra across the drone's body shadow on the board is a few cm, as the 0.53 deg sun gives."""
    p = SceneParams(height_above_board_m=1.0, sun_elevation_deg=89.0, sun_azimuth_deg=0.0, noise=0.0, photons=0.0,
                    vignetting=0.0, pattern="none", board_frame=False, lane_lines=False, face_px=1024, supersample=3,
                    exposure=0.6)
    img, lab = draw(p)
    no, _ = draw(p.replace(drone_shadow=False))
    cam = fisheye.default_camera()
    # sun near zenith: the body disc (r = 11 cm) shadows the board under the camera
    row = img[int(cam.cy), int(cam.cx) - 60:int(cam.cx) + 60].astype(float)
    ref = no[int(cam.cy), int(cam.cx) - 60:int(cam.cx) + 60].astype(float)
    assert row[60] < 0.6 * ref[60]  # in shadow
    lo, hi = row.min(), ref.max()
    frac = (row - lo) / (hi - lo)
    edge = np.nonzero((frac > 0.1) & (frac < 0.9))[0]
    left = edge[edge < 60]
    width_px = left.max() - left.min() + 1 if left.size else 0
    # 1 m below: penumbra ~ 1.0 * 0.0093 = 9 mm ~ 1.7 px at f = 180 px/m-ish; allow 4 px (AA + resampling)
    assert 0 < width_px <= 4


def test_bad_params():
    with pytest.raises(ValueError, match="height_above_board_m"):
        SceneParams(height_above_board_m=-1)
    with pytest.raises(ValueError, match="sun_elevation_deg"):
        SceneParams(sun_elevation_deg=-5)
    with pytest.raises(ValueError, match="ground"):
        SceneParams(ground="lava")
    with pytest.raises(ValueError, match="unknown scene parameters"):
        SceneParams.from_dict({"altitude": 3})


def test_json_round_trip():
    p = SceneParams(distractors=("ring",), exposure=1.5)
    assert SceneParams.from_json(p.to_json()) == p


@pytest.mark.render
def test_pinhole_camera(draw):
    cam = fisheye.Pinhole(np.array([[400.0, 0, 320], [0, 400, 240], [0, 0, 1]]), [-0.1, 0.01, 0, 0], (640, 480))
    img, lab = draw(SceneParams(height_above_board_m=4.0), cam)
    assert img.shape == (480, 640)
    assert lab["center_px"] == pytest.approx([320, 240], abs=1e-6)


@pytest.mark.render
def test_motion_blur_follows_image_motion(draw):
    """Blur from the exposure: length = the board centre's image displacement during the shutter (closed form)."""
    from render.renderer import motion_blur

    cam = fisheye.default_camera()
    p = SceneParams(height_above_board_m=5.0, exposure_time_s=0.01, drone_velocity_mps=(4.0, 0.0, 0.0))
    length, angle = motion_blur(p, cam)
    # nadir: the board (5 m below, moving -4 m/s relative) shifts 0.04 m -> f * theta_d(atan(0.04 / 5)) px
    assert length == pytest.approx(cam.fx * cam._distort_radius(np.arctan(0.04 / 5.0)), rel=1e-3)
    assert abs(abs(angle) - 180.0) < 1e-6 or abs(angle) < 1e-6  # along the image x axis
    sharp, _ = draw(p.replace(exposure_time_s=0.0, noise=0.0, photons=0.0))
    blurred, lab = draw(p.replace(exposure_time_s=0.05, noise=0.0, photons=0.0))
    assert lab["blur_px"] > 3
    gx = lambda im: np.abs(np.diff(im.astype(float), axis=1)).mean()
    gy = lambda im: np.abs(np.diff(im.astype(float), axis=0)).mean()
    assert gx(blurred) / gx(sharp) < 0.8 * gy(blurred) / gy(sharp)  # edges smeared along x, not y


@pytest.mark.render
def test_jpeg_and_color_output(draw):
    """JPEG leaves its 8x8 block signature; BGR output has 3 channels and the same scene."""
    import cv2

    p = SceneParams(height_above_board_m=3.0, noise=0.0, photons=0.0)
    gray, lab = draw(p)
    jpg, _ = draw(p.replace(jpeg_quality=30))
    assert jpg.shape == gray.shape and jpg.dtype == np.uint8
    assert 0 < np.abs(jpg.astype(int) - gray.astype(int)).mean() < 8
    ok, buf = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_QUALITY, 30])
    np.testing.assert_array_equal(jpg, cv2.imdecode(buf, cv2.IMREAD_UNCHANGED))
    bgr, lab2 = draw(p.replace(color=True))
    assert bgr.shape == gray.shape + (3,)
    assert np.abs(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(int) - gray.astype(int)).mean() < 6
    assert lab2["center_px"] == lab["center_px"]


@pytest.mark.render
def test_fixed_exposure_saturates(draw):
    dim, _ = draw(SceneParams(exposure=0.5, noise=0.0, photons=0.0))
    bright, _ = draw(SceneParams(exposure=8.0, noise=0.0, photons=0.0))
    assert (bright == 255).mean() > 0.4 and (dim == 255).mean() < 0.01  # ~20% of the frame is outside the lens circle


def test_shading_kernel_matches_numpy_references():
    """The compiled shading kernel's drone and car shadows agree with the numpy geometry they are built from."""
    from render.geometry import CarBox, DroneShadow, sun_direction
    from render.shade import shade_points

    rng = np.random.default_rng(3)
    p = SceneParams(height_above_board_m=2.0, offset_x_m=1.0, sun_elevation_deg=35.0, sun_azimuth_deg=250.0, ambient=0.2,
                    car_heading_deg=30.0)
    s = sun_direction(p)
    ground = np.column_stack([rng.uniform(-6, 6, 4000), rng.uniform(-6, 6, 4000), np.zeros(4000)])
    L = shade_points(p, ground, np.zeros(4000, np.int8))
    car = CarBox(p).blocks(ground, s)
    drone = DroneShadow(p).fraction(ground, s)
    expected = np.where(car, 0.0, s[2] * (1 - drone)) + p.ambient
    assert car.mean() > 0.05  # the test really covers the car's shadow
    np.testing.assert_allclose(L, expected, atol=1e-9)
    # on the board, under the drone: the drone shadow only
    board = np.column_stack([rng.uniform(-0.7, 0.7, 2000) + 1.0 + 2.0 * s[0] / s[2] * -1,
                             rng.uniform(-0.7, 0.7, 2000), np.full(2000, p.board_height_m)])
    Lb = shade_points(p, board, np.ones(2000, np.int8))
    np.testing.assert_allclose(Lb, s[2] * (1 - DroneShadow(p).fraction(board, s)) + p.ambient, atol=1e-9)


def test_clutter_casts_its_shadow_where_the_sun_puts_it():
    """A pole (a thin box 4 m high): ground points on the pole's shadow line, closer to its foot than
    4 m / tan(elevation), get no direct sun; points past its tip or 0.3 m beside the line do; the board's centre
    in a tall thing's shadow is shaded too. Closed form: the shadow runs from the foot away from the sun."""
    from render.geometry import sun_direction
    from render.scene import shadow_box
    from render.shade import shade_points

    p = SceneParams(height_above_board_m=3.0, sun_elevation_deg=30.0, sun_azimuth_deg=120.0, ambient=0.2,
                    drone_shadow=False)
    s = sun_direction(p)
    away = -s[:2] / np.hypot(*s[:2])  # along the ground, away from the sun
    side = np.array([-away[1], away[0]])
    foot = np.array([30.0, -20.0])  # far from the car and its shadow
    reach = 4.0 / np.tan(np.radians(30.0))  # 6.93 m
    pole = shadow_box(foot[0], foot[1], 0.3, 0.05, 0.05, 4.0)
    d = np.linspace(0.2, reach - 0.2, 40)
    on = np.column_stack([foot + np.outer(d, away), np.zeros(40)])
    past = np.column_stack([foot + np.outer(reach + np.linspace(0.3, 3.0, 20), away), np.zeros(20)])
    beside = np.column_stack([foot + np.outer(d, away) + 0.3 * side, np.zeros(40)])
    L = shade_points(p, np.vstack([on, past, beside]), np.zeros(100, np.int8), boxes=[pole])
    np.testing.assert_allclose(L[:40], p.ambient, atol=1e-12)
    np.testing.assert_allclose(L[40:], s[2] + p.ambient, atol=1e-12)
    assert np.array_equal(shade_points(p, on, np.zeros(40, np.int8)), np.full(40, s[2] + p.ambient))  # no box
    # a thing 5 m high 1.5 m from the board's centre towards the sun shades the board there
    tall = shadow_box(*(-1.5 * away), 0.0, 0.5, 0.5, 5.0)
    board = np.array([[0.0, 0.0, p.board_height_m]])
    assert shade_points(p, board, np.ones(1, np.int8), boxes=[tall])[0] == p.ambient
    assert shade_points(p, board, np.ones(1, np.int8))[0] == s[2] + p.ambient
    # the label: the share of the pattern's disc in a thing's shadow; all of it behind the tall thing, none with
    # the thing on the side away from the sun
    from render.labels import make_label

    cam = fisheye.default_camera()
    wide = shadow_box(*(-1.5 * away), 0.0, 1.0, 1.0, 5.0)
    behind = shadow_box(*(3.0 * away), 0.0, 1.0, 1.0, 5.0)
    assert make_label(p, cam, exposure=1.0, distractors=[], shadow_boxes=[wide])["clutter_shadow_on_pattern"] == 1.0
    assert make_label(p, cam, exposure=1.0, distractors=[], shadow_boxes=[behind])["clutter_shadow_on_pattern"] == 0.0




@pytest.mark.render
@pytest.mark.parametrize("index", [9, 17])
def test_the_same_scene_renders_the_same_bytes_whatever_was_allocated_before(index):
    """Twenty renders of one scene in one process, with other objects allocated in between (pyrender draws nodes
    in the order of a set hashed by memory address when their distances tie): one image. The scenes are frames 9
    and 17 of the default spec with ``--seed 7``, which gave two different images in 20 renders while the world
    was several mesh nodes and the car box's underside met the ground quad."""
    import hashlib

    from crossdet.dataset.spec import load_spec, sample_params

    p = sample_params(load_spec(ROOT / "datasets" / "specs" / "default.toml"), index,
                      seed=7)
    seen, junk = set(), []
    for k in range(20):
        img, _ = render.render(p)
        seen.add(hashlib.sha1(img.tobytes()).hexdigest())
        junk.append([object() for _ in range(500 + 97 * k)])
    assert len(seen) == 1


@pytest.mark.parametrize("spec, count", [pytest.param("default", 100, id="default")]
                         + [pytest.param(s, 100, id=s, marks=pytest.mark.slow) for s in spec_names() if s != "default"])
@pytest.mark.render
def test_one_and_two_workers_give_the_same_bytes_on_the_frames_of_every_spec(spec, count, tmp_path):
    """``crossdet dataset generate`` with one and with two workers: the same images and labels, byte for byte
    (while the world was several mesh nodes with a coplanar car underside, 3 of 100 default frames of ``--seed 3``
    differed). 100 frames of the default spec in ``make test``, 100 of every spec in ``make test-slow``. The
    one-worker run is a separate process, run while this one renders with two."""
    import os
    import subprocess
    import sys

    from crossdet.cli import main

    argv = ["dataset", "generate", spec, "--count", str(count), "--seed", "3"]
    one = subprocess.Popen([sys.executable, "-m", "crossdet.cli", *argv, "--out", str(tmp_path / "1"), "--workers", "1"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=os.environ | {"PYOPENGL_PLATFORM": "egl"})
    assert main([*argv, "--out", str(tmp_path / "2"), "--workers", "2"]) == 0
    _, err = one.communicate(timeout=600)
    assert one.returncode == 0, err.decode()[-500:]
    one, two = tmp_path / "1", tmp_path / "2"
    assert (one / "labels.jsonl").read_bytes() == (two / "labels.jsonl").read_bytes()
    names = sorted(q.name for q in (one / "images").iterdir())
    assert len(names) == count
    assert [q for q in names if (one / "images" / q).read_bytes() != (two / "images" / q).read_bytes()] == []

_HASH_FRAMES = """
import hashlib, json, sys
import render
from crossdet.dataset.generate import _camera
from crossdet.dataset.spec import load_spec, sample_params
out = {}
for name in sys.argv[2:]:
    spec = load_spec(name)
    cam = _camera(spec)
    out[name] = [hashlib.sha1(render.render(sample_params(spec, i, seed=3), cam)[0].tobytes()).hexdigest()
                 for i in range(int(sys.argv[1]))]
print(json.dumps(out))
"""


@pytest.mark.render
def test_every_spec_renders_the_same_bytes_in_another_process():
    """16 frames of every spec rendered here and in a second process (another memory layout, another order of
    allocations: what made the draw order vary): the same bytes, frame by frame. ``make test-slow`` runs every
    spec through ``--workers 1`` and ``--workers 2`` on 100 frames as well."""
    import hashlib
    import json
    import os
    import subprocess
    import sys

    from crossdet.dataset.generate import _camera
    from crossdet.dataset.spec import load_spec, sample_params

    names = [s for s in spec_names() if s != "default"]
    other = subprocess.Popen([sys.executable, "-c", _HASH_FRAMES, "16", *reversed(names)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, env=os.environ | {"PYOPENGL_PLATFORM": "egl"})
    here = {}
    for name in names:
        spec = load_spec(name)
        cam = _camera(spec)
        here[name] = [hashlib.sha1(render.render(sample_params(spec, i, seed=3), cam)[0].tobytes()).hexdigest()
                      for i in range(16)]
    out, err = other.communicate(timeout=900)
    assert other.returncode == 0, err.decode()[-800:]
    there = json.loads(out.decode().strip().splitlines()[-1])
    assert {n: [i for i, (a, b) in enumerate(zip(here[n], there[n])) if a != b] for n in names} == {n: [] for n in names}


def test_a_mix_of_two_surface_classes_is_never_read_as_a_third():
    """Every antialiased mix of two classes' codes (weights k/16, as multisampling averages them), beside pure
    pixels of both: each mixed pixel decodes to one of the two, never to a third class."""
    from render.scene import CLASS_CODES, decode_classes

    for a in range(4):
        for b in range(4):
            if a == b:
                continue
            row = np.zeros((1, 19, 2), np.uint8)
            row[0, :2] = CLASS_CODES[a]
            row[0, -2:] = CLASS_CODES[b]
            for k in range(1, 16):
                row[0, 1 + k] = np.rint(CLASS_CODES[a] * (16 - k) / 16 + CLASS_CODES[b] * k / 16)
            got = decode_classes(row)[0]
            assert set(got.tolist()) <= {a, b}, (a, b, got)
            assert got[0] == a and got[-1] == b


def test_far_ground_fades_into_the_horizon_s_haze_and_the_sky_darkens_towards_the_zenith():
    """Closed forms of the shading kernel: a ground point at distance d shades as
    ``L0 exp(-d / HAZE_M) + horizon (1 - exp(-d / HAZE_M))`` (``L0`` without haze), and a sky ray at elevation e as
    ``horizon (1 - SKY_GRADIENT sin e)``, ``horizon`` being the sky at the horizon."""
    from render.geometry import T_world_camera, sun_direction
    from render.shade import HAZE_M, SKY_GRADIENT, SKY_RADIANCE, shade_points, shade_rays

    p = SceneParams(height_above_board_m=5.0, drone_shadow=False, sun_elevation_deg=40.0)
    horizon = SKY_RADIANCE * (max(sun_direction(p)[2], 0.0) + p.ambient)
    T = T_world_camera(p)
    cam_xy = T[:2, 3]
    pts = np.array([[cam_xy[0] + d, cam_xy[1], 0.0] for d in (3.0, 300.0, 2500.0)])
    L0 = shade_points(p, pts, np.zeros(3, np.int8))
    L = shade_points(p, pts, np.zeros(3, np.int8), haze=True)
    d = np.linalg.norm(pts - T[:3, 3], axis=1)
    f = 1 - np.exp(-d / HAZE_M)
    np.testing.assert_allclose(L, L0 * (1 - f) + horizon * f, rtol=1e-9)
    assert L[2] == pytest.approx(horizon, rel=0.2) and L[0] == pytest.approx(L0[0], rel=1e-2)
    elev = np.radians([0.0, 20.0, 60.0, 90.0])
    rays_w = np.column_stack([np.cos(elev), np.zeros(4), np.sin(elev)])
    rays_c = rays_w @ T[:3, :3]  # world -> camera
    sky = shade_rays(p, np.ones(4), np.full(4, 3, np.int8), rays_c, np.zeros(4), np.ones(4))
    np.testing.assert_allclose(sky, horizon * (1 - SKY_GRADIENT * np.sin(elev)), rtol=1e-9)
