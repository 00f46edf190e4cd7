"""The hard-case specs (descent, oblique, perspective, thin-pattern) and the camera presets: labels checked against
the rendered pixels, and each spec's defining property measured on its labels."""

from pathlib import Path

import numpy as np
import pytest

import fisheye

render = pytest.importorskip("render")

from crossdet.dataset.generate import _camera  # noqa: E402
from crossdet.dataset.spec import load_spec, sample_params  # noqa: E402
from render.labels import make_label  # noqa: E402


def _labels(name: str, n: int):
    spec = load_spec(name)
    cam = _camera(spec)
    return spec, cam, [(i, p, make_label(p, cam, exposure=1.0, distractors=[]))
                       for i in range(n) for p in [sample_params(spec, i)]]


def _block(img, pts, reduce):
    """``reduce`` (np.min, np.max) of the 3 x 3 block at each point (points in the image only)."""
    out = []
    for u, v in pts:
        x, y = int(round(u)), int(round(v))
        if 1 <= x < img.shape[1] - 1 and 1 <= y < img.shape[0] - 1:
            out.append(reduce(img[y - 1:y + 2, x - 1:x + 2]))
    return np.array(out, float)


def _min3(img, pts):
    """Darkest pixel of the 3 x 3 block at each point."""
    return _block(img, pts, np.min)


def _max3(img, pts):
    """Brightest pixel of the 3 x 3 block at each point."""
    return _block(img, pts, np.max)


def _on_ellipse(e, scale, n=120):
    (cx, cy), (w, h), ang = e["center"], e["axes"], np.radians(e["angle_deg"])
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x, y = scale * w / 2 * np.cos(a), scale * h / 2 * np.sin(a)
    return np.column_stack([cx + x * np.cos(ang) - y * np.sin(ang), cy + x * np.sin(ang) + y * np.cos(ang)])


@pytest.mark.render
@pytest.mark.parametrize("name", ["descent", "oblique", "perspective", "thin-pattern", "clutter"])
def test_each_spec_s_ring_and_centre_are_where_its_labels_say(name):
    """Two frames of each spec with the ring whole and 30 px or more: ink on the label's ellipse at the stroke's
    middle radius and at the labelled centre (the crossing), white board just outside the ring."""
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    spec, cam, labs = _labels(name, 80)
    picked = [(p, lab) for _, p, lab in labs if lab["in_view"] == "full" and lab["has_pattern"]
              and lab["ring_diameter_px"] >= 30 and not lab["shadow_on_pattern"]
              and lab["glare_on_pattern"] < 0.02][:2]
    assert len(picked) == 2
    for p, lab in picked:
        img, got = render.render(p, cam)
        img = img if img.ndim == 2 else img.mean(axis=2)
        assert got["center_px"] == lab["center_px"]
        ps = p.pattern_spec
        mid = 1 - ps.ring_width_m / ps.ring_outer_m  # the stroke's middle, as a share of the outer radius
        ring = _min3(img, _on_ellipse(lab["ring_outer_ellipse"], mid))
        board = np.median(_max3(img, _on_ellipse(lab["ring_outer_ellipse"], 1.22)))
        centre = _min3(img, [lab["center_px"]])[0]
        assert board - np.median(ring) > 40, (name, board, np.median(ring))
        assert board - centre > 40, (name, board, centre)


def test_the_descent_spec_puts_the_drone_s_shadow_on_the_pattern_in_a_third_of_the_low_frames():
    """Below 4 m, at least a third of the frames have the drone's shadow on the pattern (from the labels: the
    shadow's share of the pattern disc); heights run 8 m down to 0.3 m and the sun stands 50-88 deg high."""
    _, _, labs = _labels("descent", 300)
    low = [lab for _, _, lab in labs if lab["height_above_board_m"] < 4]
    assert len(low) > 80
    assert np.mean([lab["shadow_on_pattern"] > 0.01 for lab in low]) >= 1 / 3
    h = [lab["height_above_board_m"] for _, _, lab in labs]
    assert 0.3 <= min(h) < 0.6 and 7.5 < max(h) <= 8.0
    assert all(50 <= lab["sun_elevation_deg"] <= 88 for _, _, lab in labs)


def test_the_oblique_spec_sees_the_board_30_to_75_deg_off_nadir_and_cuts_a_third_of_the_rings():
    _, _, labs = _labels("oblique", 300)
    ang = []
    for _, _, lab in labs:
        T = np.array(lab["T_world_camera"])
        d = np.array(lab["board_center_world"]) - T[:3, 3]
        ang.append(np.degrees(np.arccos(-d[2] / np.linalg.norm(d))))
    assert 29.5 <= min(ang) and max(ang) <= 75.5
    cut = np.mean([lab["in_view"] == "partial" for _, _, lab in labs])
    assert 0.2 <= cut <= 0.5, cut


def test_the_perspective_spec_uses_the_action_camera_preset_with_jpeg():
    spec, cam, labs = _labels("perspective", 40)
    assert cam == fisheye.camera_preset("action-640x360") and isinstance(cam, fisheye.Pinhole)
    assert all(p.jpeg_quality in (70, 85, 95) for _, p, _ in labs)
    assert np.mean([lab["in_view"] != "full" for _, _, lab in labs]) > 0.2  # many partial or out-of-view frames


def test_the_thin_pattern_spec_labels_carry_its_pattern():
    _, _, labs = _labels("thin-pattern", 5)
    for _, p, lab in labs:
        assert p.pattern_spec == fisheye.THIN and lab["pattern_spec"] == fisheye.THIN.to_dict()


@pytest.mark.render
@pytest.mark.parametrize("preset", sorted(fisheye.CAMERA_PRESETS))
def test_every_camera_preset_renders_a_labelled_frame(preset):
    """Each preset renders (any camera model through the renderer's cube faces) with the pattern at its label."""
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    cam = fisheye.camera_preset(preset)
    p = render.SceneParams(height_above_board_m=4.0, pattern="dot", noise=0.0, photons=0.0, vignetting=0.0,
                           lane_lines=False, drone_shadow=False, board_frame=False, seed=1)
    img, lab = render.render(p, cam)
    assert img.shape[:2] == (cam.height, cam.width)
    u, v = (int(round(x)) for x in lab["center_px"])
    win = img[v - 6:v + 7, u - 6:u + 7]
    assert win.min() < 0.5 * np.median(win)  # the 2 cm dot is where the label puts the centre


def test_the_clutter_spec_puts_things_in_the_arena_and_glare_on_some_boards():
    """From the labels: every frame has clutter, both car models appear, and some boards are in glare (the sun high
    behind the camera on glossy paint), which the label reports."""
    _, _, labs = _labels("clutter", 300)
    assert all(p.clutter for _, p, _ in labs)
    assert {p.car_model for _, p, _ in labs} == {"box", "frame"}
    glare = [lab["glare_on_pattern"] for _, _, lab in labs if lab["has_pattern"]]
    assert 0 < np.mean([g > 0.1 for g in glare]) < 0.5


@pytest.mark.render
def test_clutter_and_the_frame_car_render_where_the_labels_put_them():
    """A frame with all clutter kinds and the frame car: every placed thing is in the label, and the pattern is
    still where the label says (ink at its centre, white board around)."""
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    from render.params import CLUTTER

    p = render.SceneParams(height_above_board_m=6.0, clutter=CLUTTER, car_model="frame", seed=9)
    img, lab = render.render(p)
    assert sorted(lab["clutter"]) == sorted(CLUTTER)
    assert len([d for d in lab["distractors"] if d["kind"] in CLUTTER]) >= 2 * len(CLUTTER)
    c = lab["center_px"]
    board = np.median(_max3(img, _on_ellipse(lab["ring_outer_ellipse"], 1.22)))
    assert board - _min3(img, [c])[0] > 40


@pytest.mark.render
def test_a_bent_board_s_labels_follow_its_surface_and_dirt_darkens_its_white():
    """A board bent by 5 cm at its edges, seen from 0.9 m: the labelled ring (on the bent surface) is ink at the
    stroke's middle radius and the board is white just outside, while the flat board's label put on this image
    misses the stroke by more (the label moved with the surface). Dirt makes blotches of the board's white darker
    by up to the given share."""
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    from render.scene import _board_tex

    kw = dict(height_above_board_m=0.9, offset_x_m=0.35, noise=0.0, photons=0.0, drone_shadow=False, seed=3)
    img, lab = render.render(render.SceneParams(board_curvature_m=0.05, **kw))
    _, flat = render.render(render.SceneParams(**kw))
    mid = 1 - 0.1 / 1.0
    on = np.median(_min3(img, _on_ellipse(lab["ring_outer_ellipse"], mid)))
    board = np.median(_max3(img, _on_ellipse(lab["ring_outer_ellipse"], 1.22)))
    assert board - on > 60
    assert lab["ring_outer_ellipse"]["axes"] != flat["ring_outer_ellipse"]["axes"]
    clean = _board_tex("mbzirc", True, fisheye.MBZIRC)[..., 0].astype(float)
    dirty = _board_tex("mbzirc", True, fisheye.MBZIRC, 0.4, 7)[..., 0].astype(float)
    white = clean > 200
    ratio = (dirty[white] / clean[white]) ** 2.2  # the texture stores albedo^(1/2.2)
    assert ratio.min() < 0.75 and ratio.min() >= 0.6 - 1e-3 and np.median(ratio) > 0.9
