"""Detector against rendered ground truth, several cameras, and bad input."""

import numpy as np
import pytest

import crossdet
import fisheye

render = pytest.importorskip("render")
from render import SceneParams  # noqa: E402

CAMS = {
    "default": fisheye.default_camera(),
    "long-kb": fisheye.KannalaBrandt(np.array([[260.0, 0, 400], [0, 260.0, 300], [0, 0, 1]]),
                                     [0.02, -0.01, 0.003, -0.0005], (800, 600)),
    "pinhole": fisheye.Pinhole(np.array([[420.0, 0, 320], [0, 420, 240], [0, 0, 1]]), [-0.12, 0.02, 0, 0], (640, 480)),
}


@pytest.mark.render
@pytest.mark.parametrize("cam_name", list(CAMS))
@pytest.mark.parametrize("h, off", [(2.0, 0.3), (4.0, 1.0), (6.0, 0.0)])
def test_detects_rendered_pattern(cam_name, h, off):
    cam = CAMS[cam_name]
    img, lab = render.render(SceneParams(height_above_board_m=h, offset_x_m=off, seed=3, roll_deg=4.0), cam)
    found = crossdet.Detector(cam).detect(img)
    assert found, "pattern not found"
    err = np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1])
    assert err < 0.5
    assert found[0].distance_m == pytest.approx(np.linalg.norm([off, 0, h]), rel=0.1)
    # the ray is the unit ray through the detected centre pixel
    want = cam.unproject(np.array([found[0].center]))[0]
    np.testing.assert_allclose(found[0].ray, want / np.linalg.norm(want), atol=1e-6)


@pytest.mark.render
def test_rejects_distractors_only():
    det = crossdet.Detector(fisheye.default_camera())
    for seed, dist in enumerate([("ring",), ("cross",), ("tyre_marks",), ("board",)]):
        img, _ = render.render(SceneParams(height_above_board_m=3.0, pattern="none", distractors=dist, seed=seed))
        assert det.detect(img) == [], dist


@pytest.mark.render
def test_a_car_roof_around_a_blank_board_is_not_a_ring_with_a_cross():
    """A rendered negative (blank board on the car, low sun, a ring on the ground nearby) whose car roof around the
    board can be taken for a ring with two skeleton lines crossing at its centre: nothing is found with the
    thinning's white-quadrant test alone, with the whole-cross test's dark quadrants alone, or with both. (Without
    both, the thinning variant accepted this scene as rendered before the renderer's class fix; on the current
    renders neither this scene nor any of 600 negatives frames, seeds 0 and 1, needs both off to stay clean.)"""
    img, lab = render.render(SceneParams(pattern="none", distractors=("ring",), ground="sand", height_above_board_m=10.2975,
                                         sun_elevation_deg=26.9168, seed=726008745))
    assert lab["center_px"] is None
    cam = fisheye.default_camera()
    assert crossdet.Detector(cam).detect(img) == []
    no_white = crossdet.DetectorParams(min_white_quadrants=0.0)
    assert crossdet.Detector(cam, no_white).detect(img) == []  # the whole-cross test's dark quadrants reject it too
    assert crossdet.Detector(cam, crossdet.DetectorParams(max_dark_quadrants=4)).detect(img) == []  # and the white test


@pytest.mark.render
@pytest.mark.parametrize("variant", ["closing", "thinning", "lines"])
def test_forced_variant_is_used(variant):
    """A ring of about 60 px (the thinning band): each variant forced alone verifies it, names itself, and puts
    the centre on the label."""
    img, lab = render.render(SceneParams(height_above_board_m=3.0))
    assert 30 <= lab["ring_diameter_px"] < 150
    found = crossdet.Detector(fisheye.default_camera(), crossdet.DetectorParams(variants=(variant,))).detect(img)
    assert len(found) == 1 and found[0].variant == variant
    assert np.hypot(*(np.array(found[0].center) - lab["center_px"])) < 1.0


@pytest.mark.parametrize("bad, exc", [
    (np.zeros((480, 752), np.float32), TypeError),
    (np.zeros((0, 0), np.uint8), ValueError),
    (np.zeros((480, 752, 2), np.uint8), ValueError),
    (np.zeros((100, 100), np.uint8), ValueError),  # wrong size for the camera
    (np.full((480, 752), np.nan), TypeError),
    ([[1, 2], [3, 4]], TypeError),
])
def test_bad_input(bad, exc):
    with pytest.raises(exc):
        crossdet.Detector(fisheye.default_camera()).detect(bad)


@pytest.mark.parametrize("value", [0, 255])
def test_featureless_frames(value):
    det = crossdet.Detector(fisheye.default_camera())
    assert det.detect(np.full((480, 752), value, np.uint8)) == []
    assert det.detect(np.random.default_rng(0).integers(0, 256, (480, 752, 3), dtype=np.uint8)) == []


def _impulse_noise(seed: int, density: float) -> np.ndarray:
    """A frame of one gray level with ``density`` of its pixels black or white at random (salt and pepper)."""
    rng = np.random.default_rng(seed)
    g = np.full((480, 752), int(rng.integers(60, 200)), np.uint8)
    m = rng.random(g.shape)
    g[m < density / 2] = 0
    g[m > 1 - density / 2] = 255
    return g


def test_step_fraction_counts_the_large_steps_between_neighbours():
    """Against a direct count in integers, every fourth row, on noise and on a frame with a few edges."""
    from crossdet.detector.frame import NOISE_STEP, step_fraction

    rng = np.random.default_rng(3)
    smooth = np.full((480, 752), 100, np.uint8)
    smooth[:, 300:] = 180  # one edge per row
    frames = [rng.integers(0, 256, (480, 752), dtype=np.uint8), _impulse_noise(1, 0.3), smooth,
              rng.integers(0, 256, (37, 5), dtype=np.uint8)]
    for g in frames:
        rows = g[::4].astype(int)
        want = np.mean(np.abs(np.diff(rows, axis=1)) > NOISE_STEP)
        assert step_fraction(g) == pytest.approx(want, abs=1e-12)
    assert step_fraction(smooth) == pytest.approx(1 / 751)
    assert step_fraction(np.zeros((20, 1), np.uint8)) == 0.0
    assert step_fraction(np.zeros((0, 9), np.uint8)) == 0.0
    for bad in (np.zeros((20, 20), np.float32), np.zeros((20, 20, 3), np.uint8), [[0, 255]]):
        with pytest.raises(TypeError, match="HxW uint8"):
            step_fraction(bad)


def test_noise_frames_give_no_detection():
    """Salt-and-pepper frames (30% and 50% of the pixels) in which the search "verifies" a tiny pattern by chance
    (each seed here does with the noise check off, no work budget and the fallbacks ``narrow_boards`` and
    ``board_holes`` on; the default budget stops two of them first): nothing with the default ``max_step_fraction``."""
    det = crossdet.Detector(fisheye.default_camera())
    off = crossdet.Detector(fisheye.default_camera(), crossdet.DetectorParams(
        max_step_fraction=1.0, max_work=10**9, max_stage_work=10**9, stage_work={}).including("narrow_boards",
                                                                                               "board_holes"))
    for seed, density in ((2, 0.3), (7, 0.3), (3, 0.5), (15, 0.5)):
        g = _impulse_noise(seed, density)
        assert off.detect(g) != []
        tm = {}
        assert det.detect(g, timings=tm) == []
        assert tm["candidates_n"] == 0 and set(crossdet.STAGES) <= set(tm)


@pytest.mark.render
def test_noisy_rendered_frames_are_searched():
    """Rendered frames are far below the noise check (the noisiest frame of the rendered sets, a far low-light one,
    measures 0.12): a rendered pattern in heavy sensor noise (sigma 12) is under half of it and is found."""
    from crossdet.detector.frame import step_fraction

    rng = np.random.default_rng(0)
    img, lab = render.render(SceneParams(height_above_board_m=6.0))
    noisy = np.clip(img.astype(np.float64) + rng.normal(0, 12, img.shape), 0, 255).astype(np.uint8)
    assert step_fraction(noisy) < crossdet.DetectorParams().max_step_fraction / 2
    found = crossdet.Detector(fisheye.default_camera()).detect(noisy)
    assert found and np.hypot(*(np.array(found[0].center) - lab["center_px"])) < 1.5


#: each field and values it must refuse (the message names the field)
BAD_PARAMS = [
    ("frame_ratio", (-0.1, 1.0)),
    ("fallback_board_block_size", (2, 14, -1)),
    ("max_step_fraction", (0, -0.1, 1.5, "0.3")),
    ("snap_shift", (-0.1, 1.5, "0.3")),
    ("blob_margin", (-1.0, "12")),
    ("partial_max_center_offset", (0, -0.1, 1.5, float("nan"), "0.4", True)),
    ("partial_max_level", (-1, 2.0, True, "2")),
    ("roof_blob_max_px", (-1.0, float("nan"), "400")),
    ("clipped_min_contrast", (-1.0, float("nan"), "4")),
    ("board_ring_ratio", (0, 1, -0.5, "x")),
    ("wide_min_px", (-1.0, "60")),
    ("hole_board_block_size", (2, 8, -1, 7.0)),
    ("model_max_px", (-1.0, "16")),
    ("model_z", (0, -2.0, "6")),
    ("cut_cross_arcs", (1, "yes", None)),
]


@pytest.mark.parametrize("field, bad", [(f, v) for f, vs in BAD_PARAMS for v in vs])
def test_bad_params_name_the_field(field, bad):
    with pytest.raises(ValueError, match=field):
        crossdet.DetectorParams(**{field: bad})


def test_bad_altitude_variants_and_camera():
    det = crossdet.Detector(None)
    with pytest.raises(ValueError, match="altitude_m"):
        det.detect(np.zeros((100, 100), np.uint8), altitude_m=-1)
    with pytest.raises(ValueError, match="variants"):
        crossdet.DetectorParams(variants=("hough",))
    with pytest.raises(TypeError):
        crossdet.Detector("camera.yaml")


class TestGuoHall:
    def test_equals_skimage_thin_on_random_shapes(self):
        import cv2
        from skimage.morphology import thin

        from crossdet.detector.verify.guo_hall import guo_hall

        rng = np.random.default_rng(0)
        for k in range(150):
            m = np.zeros((50, 64), np.uint8)
            for _ in range(int(rng.integers(1, 5))):
                cv2.line(m, tuple(int(v) for v in rng.integers(0, 64, 2)), tuple(int(v) for v in rng.integers(0, 50, 2)),
                         1, int(rng.integers(1, 8)))
            if k % 3 == 0:
                m |= (rng.random(m.shape) < 0.3).astype(np.uint8)
            np.testing.assert_array_equal(guo_hall(m.astype(bool)), thin(m.astype(bool)))

    def test_table_generation(self):
        """Entries checked by hand against the paper's conditions."""
        from crossdet.detector.verify.guo_hall import guo_hall_tables

        t1, t2 = guo_hall_tables()
        E, NE, N, NW, W, SW, S, SE = (1 << i for i in range(8))
        assert t1[0] == 0 and t2[0] == 0            # isolated pixel: N1 = N2 = 0 < 2, kept
        assert t1[E] == 0 and t1[W] == 0            # end points (one neighbour): kept
        assert t1[E | W] == 0 and t2[E | W] == 0    # inside a 1-px line: C(p) = 2, kept
        # north edge pixel of a thick bar (neighbours W, SW, S, SE, E): x1 = 1, x2 = x3 = 0, x8 = 1, so
        # (x2 or x3 or not x8) and x1 = 0 and the first sub-iteration deletes it; G3' keeps it
        assert t1[W | SW | S | SE | E] == 1 and t2[W | SW | S | SE | E] == 0
        # south edge pixel (neighbours W, NW, N, NE, E): kept by G3, deleted by the second sub-iteration
        assert t1[W | NW | N | NE | E] == 0 and t2[W | NW | N | NE | E] == 1
        # G1 and G2 are symmetric under a half turn and G3' is G3 turned by 180 deg: t2(code) = t1(rot180(code))
        rot = [((c << 4) | (c >> 4)) & 0xFF for c in range(256)]
        np.testing.assert_array_equal(t2, t1[rot])

    def test_input_not_modified_and_bad_dim(self):
        from crossdet.detector.verify.guo_hall import guo_hall

        m = np.ones((9, 9), bool)
        keep = m.copy()
        guo_hall(m)
        np.testing.assert_array_equal(m, keep)
        with pytest.raises(ValueError):
            guo_hall(np.ones((3, 3, 3), bool))


def test_never_raises_on_odd_valid_frames():
    """Noise, stripes, checkerboards, random ellipses, rings with one bar (cut by the border too), blocky and
    blurred noise: a list, empty (none of them holds a pattern), with and without a camera and an altitude."""
    import cv2

    from tests.detector.drawn import rings_with_strokes

    rng = np.random.default_rng(0)
    dets = [crossdet.Detector(fisheye.default_camera()), crossdet.Detector(None)]
    for k in range(24):
        kind = k % 6
        if kind == 0:
            img = rng.integers(0, 256, (480, 752), dtype=np.uint8)
        elif kind == 1:
            img = ((np.indices((480, 752)).sum(0) // int(rng.integers(1, 40))) % 2 * 255).astype(np.uint8)
        elif kind == 2:
            img = np.full((480, 752), 200, np.uint8)
            for _ in range(30):
                cv2.ellipse(img, (int(rng.integers(0, 752)), int(rng.integers(0, 480))),
                            (int(rng.integers(1, 200)), int(rng.integers(1, 200))), float(rng.uniform(0, 180)), 0, 360,
                            int(rng.integers(0, 256)), int(rng.integers(-1, 20)))
        elif kind == 3:
            img = rings_with_strokes(rng)
        elif kind == 4:
            img = cv2.resize(rng.integers(0, 256, (12, 19), dtype=np.uint8), (752, 480), interpolation=cv2.INTER_NEAREST)
        else:
            img = cv2.GaussianBlur(rng.integers(0, 256, (480, 752), dtype=np.uint8), (0, 0), float(rng.uniform(0.5, 20)))
        for d in dets:
            for alt in (None, 0.3, 12.0):
                assert d.detect(img, altitude_m=alt) == [], (k, kind, alt)


@pytest.mark.render
@pytest.mark.parametrize("case", ["close, cut at the top", "grazing, at the top border", "cut at the bottom, arc fit off"])
def test_ring_cut_by_the_border_is_found_inside_its_undistorted_patch(case):
    """Rendered close-range views with the ring cut by the frame border (from the low-altitude and
    partial sets): the outline found there is the board's or the car's; the ring is searched for
    inside its undistorted patch, and its crossing matches the label."""
    kw = {"close, cut at the top": dict(height_above_board_m=0.35, offset_x_m=0.41, offset_y_m=-0.03, yaw_deg=48.2,
                                        pitch_deg=14.0, roll_deg=-11.2, car_heading_deg=177.9, seed=1447230689),
          "grazing, at the top border": dict(height_above_board_m=1.07, offset_y_m=3.02, yaw_deg=180.0, roll_deg=-3.44,
                                             car_heading_deg=143.4, seed=121190256),
          # from the partial set, where the visible arc's ellipse sat ~0.3 radii off (patch recentred on the crossing)
          # (of four noise seeds of this scene the pattern is found in two: a limit of cut-ring detection)
          "cut at the bottom, arc fit off": dict(height_above_board_m=0.69, offset_x_m=-0.366, offset_y_m=-2.074,
                                                 yaw_deg=180.0, pitch_deg=6.26, roll_deg=5.21, car_heading_deg=326.0,
                                                 ground="concrete", sun_elevation_deg=62.1, sun_azimuth_deg=46.0,
                                                 drone_shadow=True, seed=7)}[case]
    img, lab = render.render(SceneParams(**kw))
    assert lab["in_view"] == "partial"
    found = crossdet.Detector(fisheye.default_camera()).detect(img)
    assert found
    err = np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1])
    assert err < max(3.0, 0.05 * lab["ring_diameter_px"])


@pytest.mark.render
def test_flight_frames_need_no_compiler(tmp_path):
    """A fresh process detects a whole and a border-cut rendered pattern with the kernels built ahead of time:
    numba (which the render extra keeps) is never imported, and no kernel module is a Python source."""
    import subprocess
    import sys

    whole, _ = render.render(SceneParams(height_above_board_m=4.0, offset_x_m=1.0, seed=3))
    cut, lab = render.render(SceneParams(height_above_board_m=0.69, offset_x_m=-0.366, offset_y_m=-2.074, yaw_deg=180.0,
                                         pitch_deg=6.26, roll_deg=5.21, car_heading_deg=326.0, ground="concrete",
                                         seed=1920875364))
    assert lab["in_view"] == "partial"
    np.save(tmp_path / "whole.npy", whole)
    np.save(tmp_path / "cut.npy", cut)
    script = f"""
import sys
import numpy as np, crossdet, fisheye
det = crossdet.Detector(fisheye.default_camera())
found = [det.detect(np.load(r"{tmp_path}/" + f)) for f in ("whole.npy", "cut.npy")]
assert all(found), "test frames not detected"
kernels = [m for k, m in sys.modules.items() if k.split(".")[0] in ("crossdet", "fisheye") and "._" in k and "kernels" in k]
print("numba" in sys.modules, len(kernels), ",".join(sorted({{m.__file__.rsplit(".", 1)[1] for m in kernels}})))
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    numba_loaded, n_kernels, suffix = out.stdout.split()
    assert numba_loaded == "False"
    assert int(n_kernels) >= 10 and suffix == "so"


@pytest.mark.parametrize("scene", [  # frame 23 of the far tuning set (`far`, --seed 70)
    dict(blur_px=1.9184283648993294, car_heading_deg=346.90021643304254, drone_shadow=True, ground="asphalt",
         height_above_board_m=17.381568752477985, noise=0.00832485034063565, offset_x_m=-6.241470075934679,
         offset_y_m=8.599674261917508, pitch_deg=-12.70134549202449, roll_deg=4.43240874489576, seed=2075457124,
         sun_azimuth_deg=20.31791340229117, sun_elevation_deg=82.761378384743, yaw_deg=123.85844005815918),
], ids=["10px-asphalt-44deg-off-axis"])
@pytest.mark.render
def test_small_ring_inside_the_board_frame_outline_is_found(scene):
    """Far away the board's dark frame (a square about twice the ring) is often the only clean outline near a
    small ring; the ring inside it, tried at half its size, is the pattern (a frame of the far tuning set that is
    missed without that try and without the last resorts, of which the board hulls find it too)."""
    cam = fisheye.default_camera()
    img, lab = render.render(SceneParams(**scene), cam)
    assert lab["ring_diameter_px"] < 16
    c = lab["center_px"]
    without = crossdet.Detector(cam, crossdet.DetectorParams().without("board_frame", "board_blobs", "board_hulls")).detect(img)
    assert not any(np.hypot(d.center[0] - c[0], d.center[1] - c[1]) < 3 for d in without)
    for params in (crossdet.DetectorParams().without("board_blobs", "board_hulls"), crossdet.DetectorParams()):
        found = crossdet.Detector(cam, params).detect(img)
        assert found and np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0


@pytest.mark.render
@pytest.mark.parametrize("seed,index", [(0, 287), (2, 277)], ids=["10px-a", "10px-b"])  # frames of the default spec
def test_board_without_a_wide_block_region_is_found_by_the_board_hulls(seed, index):
    """A grey board on a dark car among bright ground is not brighter than the wide board block's mean: no
    board region holds it, and the 10 px ring is not found by the regions; the board-hull last resort finds it.
    The narrower block's regions (``narrow_boards``, made for these frames, off by default since) do not."""
    from tests.helpers import dataset_frame

    cam = fisheye.default_camera()
    img, lab = dataset_frame("default", seed, index)
    c = lab["center_px"]
    assert "narrow_boards" not in crossdet.DetectorParams().stages
    for params in (crossdet.DetectorParams().without("board_hulls"),
                   crossdet.DetectorParams().including("narrow_boards").without("board_hulls")):
        found = crossdet.Detector(cam, params).detect(img)
        assert not any(np.hypot(d.center[0] - c[0], d.center[1] - c[1]) < 3 for d in found)
    found = crossdet.Detector(cam).detect(img)
    assert found and found[0].stage == "board_hulls"
    assert np.hypot(found[0].center[0] - c[0], found[0].center[1] - c[1]) < 1.0


@pytest.mark.render
def test_drone_shadow_across_the_cross_does_not_move_the_centre():
    """Rendered at 0.65 m with the drone's shadow across the cross (the low-altitude spec, seed 2, frame 22):
    the dark-mass fit of the bars put the centre 3.5 px off; the bars' edges give it within 0.3 px."""
    img, lab = render.render(SceneParams(
        car_heading_deg=182.82, ground="fresh_asphalt", height_above_board_m=0.6545, noise=0.0145,
        offset_x_m=0.3333, offset_y_m=-0.1118, pitch_deg=12.73, roll_deg=-11.99, seed=884244276,
        sun_azimuth_deg=148.87, sun_elevation_deg=56.37, yaw_deg=238.59))
    assert lab["shadow_on_pattern"] > 0.05 and lab["ring_diameter_px"] > 150
    err = {}
    for e in (0.0, 40.0):
        found = crossdet.Detector(fisheye.default_camera(), (crossdet.DetectorParams() if e else crossdet.DetectorParams().without("edge_refine"))).detect(img)
        assert found and found[0].variant == "lines"
        err[e] = np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1])
    assert err[40.0] < 0.3
    assert err[0.0] > 1.5  # the shadow's pull that the edges remove


@pytest.mark.render
def test_a_small_ring_whose_outline_is_off_is_snapped_onto_it():
    """Rendered 10 px ring (the default spec, ``--seed 40``, frame 281): no outline found fits the ring, and without
    snapping (``without("snap")``) the frame is missed; moved and scaled onto the darkest ring nearby, an outline
    verifies, within 1 px of the labelled centre."""
    from tests.helpers import dataset_frame

    img, lab = dataset_frame("default", 40, 281)
    assert 9 < lab["ring_diameter_px"] < 11
    cam = fisheye.default_camera()
    # the board-blob last resort finds this frame too: off, so that the snap alone is tested
    assert crossdet.Detector(cam, crossdet.DetectorParams().without("snap", "board_blobs")).detect(img) == []
    for params in (crossdet.DetectorParams().without("board_blobs"), crossdet.DetectorParams()):
        found = crossdet.Detector(cam, params).detect(img)
        assert found
        assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0


@pytest.mark.render
def test_a_faint_small_ring_on_a_clipped_board_is_found_from_the_board_blob():
    """Rendered 9 px ring (the default spec, ``--seed 1``, frame 199) whose outline no threshold traces: the board
    is its region's brightest solid blob, whose moment ellipse, scaled to the ring, snaps and verifies within 1 px
    of the labelled centre; without it (``without("board_blobs")``) the frame is missed."""
    from tests.helpers import dataset_frame

    img, lab = dataset_frame("default", 1, 199)
    assert 9 < lab["ring_diameter_px"] < 12
    cam = fisheye.default_camera()
    assert crossdet.Detector(cam, crossdet.DetectorParams().without("board_blobs")).detect(img) == []
    found = crossdet.Detector(cam).detect(img)
    assert found
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0


@pytest.mark.render
def test_the_board_blob_last_resort_also_looks_at_board_regions_too_many_to_narrow_the_search():
    """Rendered 13 px ring (the far spec, ``--seed 5``, frame 118): the board regions cover more than
    ``max_roi_fraction`` of the frame, so the whole frame is searched instead, and no outline fits the ring.
    The board-blob last resort still looks at those regions: the board's blob gives the ring, within 1 px;
    without it (``without("board_blobs")``) and the fallbacks after it that find this ring too (the holes, the roof
    blobs) the frame is missed."""
    from crossdet.detector.threshold import pyramid

    from tests.helpers import dataset_frame

    img, lab = dataset_frame("far", 5, 118)
    cam = fisheye.default_camera()
    det = crossdet.Detector(cam)
    regions, _, _, boards, _ = det._fine_regions(img, pyramid(img, 5))
    assert regions == [None] and boards  # the whole frame is searched; the regions are still known
    assert crossdet.Detector(cam, crossdet.DetectorParams().without("board_blobs", "board_holes", "board_hulls",
                                                                    "roof_blobs")).detect(img) == []
    holes = crossdet.Detector(cam, crossdet.DetectorParams().without("board_blobs")).detect(img)
    assert holes and np.hypot(holes[0].center[0] - lab["center_px"][0], holes[0].center[1] - lab["center_px"][1]) < 1.5
    found = det.detect(img)
    assert found
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0


@pytest.mark.render
def test_a_cut_ring_close_by_whose_ellipse_centre_is_far_off_the_crossing_is_found():
    """Rendered 490 px ring 0.78 m below a perspective camera (the action-camera preset) pitched 37 degrees, 40 % of
    it in view (the perspective spec, seed 5000, frame 64): its image's ellipse, fitted to the arc in view, is
    centred 0.4 ring radii off the pattern's centre. The bars crossing that far off send the patch onto the
    crossing (``recentre``), where the ring's outer edge, found again, puts it back; the crossing found first is
    then judged as it is, within ``partial_max_center_offset``. Without ``recentre`` the ring is not verified; only
    the ``bars`` fallback finds the pattern then."""
    from crossdet.dataset.spec import load_spec, sample_params
    from tests.helpers import ROOT

    params = sample_params(load_spec(ROOT / "datasets" / "specs" / "perspective.toml"), 64, seed=5000)
    cam = fisheye.camera_preset("action-640x360")
    img, lab = render.render(params, cam)
    assert lab["in_view"] == "partial" and lab["ring_in_view_fraction"] < 0.5
    found = crossdet.Detector(cam).detect(img)
    assert found and found[0].variant == "lines"
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.5
    p = crossdet.DetectorParams()
    no_recentre = crossdet.DetectorParams(rescues=p.rescues - {"recentre"})
    assert crossdet.Detector(cam, no_recentre.without("bars")).detect(img) == []
    # the cross alone (the ``bars`` fallback) finds it then, a little less precisely
    by_bars = crossdet.Detector(cam, no_recentre).detect(img)
    assert [d.stage for d in by_bars] == ["bars"]
    assert np.hypot(by_bars[0].center[0] - lab["center_px"][0], by_bars[0].center[1] - lab["center_px"][1]) < 4


@pytest.mark.render
def test_a_thin_ring_squashed_far_off_axis_and_cut_by_the_border_is_found_from_its_outer_arc():
    """Rendered 172 px ring 0.54 m below the camera, 72 deg off-axis and cut by the frame's top edge (the partial
    spec, seed 2, frame 48): squashed 3:1, its two edges are too close in the first fit's frame to be split by
    radius, and the cross joined to it breaks up the inner arc. The outline's longest run off the border is the
    outer arc: searched on levels x1 to x1/4 (``pyramid_levels=3``) the pattern is found at x1/4 within 1 px,
    by the lines variant; without the runs (``_longest_off_border_runs``) it is missed there. The default search
    (cut rings down to x1/8: ``partial_max_level=3``) finds it within 1 px either way: at x1/8 the ring is a clean
    cut outline; with cut rings looked for down to x1/4 only (``partial_max_level=2``) it needs the runs. (The
    counterfactuals leave out the full-resolution cut-ring search in board regions, ``partial_in_regions``, and the
    hollow ring that touches the border, ``_border_hollow_ring``, which find it too.)"""
    import crossdet.detector.candidates as C

    img, lab = render.render(SceneParams(
        car_heading_deg=150.41560323663305, height_above_board_m=0.5394931351651504, offset_x_m=-0.21285167358356372,
        offset_y_m=-1.207141826669668, pitch_deg=4.20654379936461, roll_deg=-4.611001912741864, seed=469692351,
        sun_azimuth_deg=97.46624247049792, sun_elevation_deg=29.036010448140445))
    assert lab["in_view"] == "partial" and lab["off_axis_deg"] > 70
    det = crossdet.Detector(fisheye.default_camera(),
                            crossdet.DetectorParams(pyramid_levels=3, partial_in_regions=False))
    found = det.detect(img)
    assert found and found[0].variant == "lines"
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0
    saved, saved_hollow = C._longest_off_border_runs, C._border_hollow_ring
    try:
        C._longest_off_border_runs = lambda off: []
        assert any(np.hypot(d.center[0] - lab["center_px"][0], d.center[1] - lab["center_px"][1]) < 1.0
                   for d in det.detect(img))  # the hollow ring touching the border
        C._border_hollow_ring = lambda *a: None
        assert not any(np.hypot(d.center[0] - lab["center_px"][0], d.center[1] - lab["center_px"][1]) < 10
                       for d in det.detect(img))
        det4 = crossdet.Detector(fisheye.default_camera(),
                                 crossdet.DetectorParams(partial_max_level=2, partial_in_regions=False))
        assert not any(np.hypot(d.center[0] - lab["center_px"][0], d.center[1] - lab["center_px"][1]) < 10
                       for d in det4.detect(img))
        found = crossdet.Detector(fisheye.default_camera()).detect(img)
        assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0
    finally:
        C._longest_off_border_runs, C._border_hollow_ring = saved, saved_hollow
    found = det4.detect(img)
    assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0


@pytest.mark.render
def test_a_steeply_tilted_cut_ring_whose_crossing_is_off_its_ellipse_centre_is_found():
    """Rendered 97 px ring 0.78 m below the camera, 76 deg off-axis, its centre 3.7 px inside the frame's top edge
    (the partial spec, ``--seed 0``, frame 171). The cut ring's patch sits on its outer ellipse, whose centre the
    perspective of a ring this close and this tilted puts 0.25 patch radii off the pattern's: the bars' refined
    crossing can be that far off; allowed up to ``partial_max_center_offset`` (0.4) the pattern is found within 3 px
    of its label (0.03 of the ring) by the lines variant. (Rendered in the world with a horizon, the whole rings'
    0.2 finds it too, as it finds every frame of the partial spec's seeds 0 and 5 that 0.4 finds.)"""
    scene = SceneParams(
        car_heading_deg=184.52388576299992, ground="asphalt", height_above_board_m=0.7839646791129784,
        offset_x_m=-0.42187584457566873, offset_y_m=2.392576807477857, pitch_deg=4.804588155392219,
        roll_deg=-4.770032041700798, seed=352237216, sun_azimuth_deg=266.2999926775818,
        sun_elevation_deg=50.728119610287095, yaw_deg=180.0)
    img, lab = render.render(scene)
    assert lab["in_view"] == "partial" and lab["off_axis_deg"] > 75 and lab["center_px"][1] < 5
    found = crossdet.Detector(fisheye.default_camera()).detect(img)
    assert found and found[0].variant == "lines"
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 3.0


@pytest.mark.render
def test_a_thin_cut_ring_on_a_board_at_the_frame_s_edge_is_found_at_full_resolution():
    """Rendered 84 px ring 77 deg off-axis, its centre 1.7 px inside the frame's top edge (the partial spec,
    ``--seed 0``, frame 39): half the ring is off the frame and its stroke across the squeeze is a pixel or two
    wide, broken up on the coarse levels where cut rings are looked for. Its board region
    reaches the frame's edge, and there cut rings are looked for at full resolution too
    (``partial_in_regions``): found within 3 px by the lines variant. Without that, a coarse level's outline of
    it, whose run inside (the inner edge with the bars) is longer than its outer arc, still gives the hypothesis
    (``cut_cross_arcs``), within 3 px too; without both it is missed."""
    from tests.helpers import dataset_frame

    img, lab = dataset_frame("partial", 0, 39)
    assert lab["in_view"] == "partial" and lab["off_axis_deg"] > 75 and lab["center_px"][1] < 2
    found = crossdet.Detector(fisheye.default_camera()).detect(img)
    assert found and found[0].variant == "lines"
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 3.0
    coarse = crossdet.DetectorParams(partial_in_regions=False)
    (arc,) = crossdet.Detector(fisheye.default_camera(), coarse).detect(img)
    assert arc.stage == "levels" and np.hypot(arc.center[0] - lab["center_px"][0], arc.center[1] - lab["center_px"][1]) < 3.0
    neither = crossdet.DetectorParams(partial_in_regions=False, cut_cross_arcs=False)
    assert not any(np.hypot(d.center[0] - lab["center_px"][0], d.center[1] - lab["center_px"][1]) < 15
                   for d in crossdet.Detector(fisheye.default_camera(), neither).detect(img))


@pytest.mark.render
def test_a_cut_ring_whose_inner_arc_fits_small_is_found():
    """Rendered 162 px ring 0.46 m below the camera, 76 deg off-axis and cut by the frame's edge (the partial spec,
    seed 3, frame 173): the fit to its inner arc, cut shorter than the outer, is smaller against the outer ellipse
    than 0.8 of the pattern. The cut ring's inner arc may be 0.55-0.92 of the outer: the pattern is found within
    6 px (0.04 of the ring, at the frame's edge); with the whole ring's 0.65 it is missed."""
    img, lab = render.render(SceneParams(
        car_heading_deg=182.48524933490185, ground="concrete", height_above_board_m=0.4553476249882259,
        offset_x_m=-0.25426330108852074, offset_y_m=-1.4419988368593117, pitch_deg=7.2751576559288935,
        roll_deg=4.758949952623864, seed=948367753, sun_azimuth_deg=213.5603718942228,
        sun_elevation_deg=33.174898837000626, yaw_deg=180.0))
    assert lab["in_view"] == "partial" and lab["off_axis_deg"] > 70
    det = crossdet.Detector(fisheye.default_camera())
    found = det.detect(img)
    assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 6.0
    narrow = crossdet.Detector(fisheye.default_camera(), crossdet.DetectorParams(cut_inner_ratio=(0.65, 0.92)))
    assert not any(np.hypot(d.center[0] - lab["center_px"][0], d.center[1] - lab["center_px"][1]) < 19
                   for d in narrow.detect(img))


@pytest.mark.render
def test_a_half_faded_bar_on_a_clipped_board_still_counts_as_faded():
    """Rendered 13 px ring on a saturated board over fresh asphalt (the default spec, seed 2, frame 161): one bar
    is clear, the other faded. A faded bar may keep up to half of the clear one's depth (``faded_bar_max``), and the
    pattern is found. (No frame of default seeds 0-7 or far 5 and 7 as rendered now is lost with 0.3 instead.)"""
    from tests.helpers import dataset_frame

    img, lab = dataset_frame("default", 2, 161)
    assert crossdet.Detector(fisheye.default_camera()).detect(img)
    # the board-blob last resort (``blob_margin``) finds this frame too: off, so that the faded bar alone is tested
    det = crossdet.Detector(fisheye.default_camera(), crossdet.DetectorParams().without("board_blobs"))
    found = det.detect(img)
    assert found
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 2.0


@pytest.mark.render
def test_a_ring_joined_to_the_board_frame_by_the_drone_shadow_is_found_at_full_resolution():
    """Rendered 59 px ring at 2.8 m whose drone shadow joins it to the board's dark frame (the default spec,
    seed 2, frame 199): at the ring's own pyramid level ring, shadow and frame are one dark component and no ring
    outline exists. With nothing found, ``wide`` searches holed board regions at full resolution with the coarse
    block (``wide_min_px``), where the ring is a clean outline. ``wide`` is off by default (it found nothing else
    on 3,743 frames of every spec and the CMU photos, and costs 5-6 % on frames without the pattern). The default
    detector finds it from the ring's white quadrants, holes of the joined outline (``quadrant_rings``); without
    them it misses this frame."""
    img, lab = render.render(SceneParams(
        blur_px=0.8693, car_heading_deg=337.6114, ground="concrete", height_above_board_m=2.8046, noise=0.0061,
        offset_x_m=0.6152, offset_y_m=-1.2163, pitch_deg=2.001, roll_deg=-2.0729, seed=109963928,
        sun_azimuth_deg=176.4408, sun_elevation_deg=70.2338, yaw_deg=194.5361))
    assert lab["shadow_on_pattern"] > 0.01 and 50 < lab["ring_diameter_px"] < 70
    cam = fisheye.default_camera()
    assert "wide" not in crossdet.DetectorParams().stages
    no_quadrants = crossdet.DetectorParams(quadrant_rings=False)
    assert crossdet.Detector(cam, no_quadrants).detect(img) == []
    found = crossdet.Detector(cam, no_quadrants.including("wide")).detect(img)
    assert found and found[0].stage == "wide"
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 0.5
    found = crossdet.Detector(cam).detect(img)
    assert len(found) == 1
    assert np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 0.5


@pytest.mark.render
def test_a_detection_of_a_pattern_whose_centre_is_just_off_the_frame_is_not_a_false_positive(tmp_path):
    """Evaluation truth for a frame with part of the pattern in view and its centre off the frame (no label
    centre): the centre projected from the label's pose (checked against the label centre of a frame where it
    is in view) lies off the frame; a detection near it is neither a hit nor a false positive, one elsewhere is
    a false positive."""
    import json

    import cv2

    from crossdet.evaluate import _load, _match

    cam = fisheye.default_camera()
    fisheye.save_camera(cam, tmp_path / "camera.yaml", format="ros")
    (tmp_path / "images").mkdir()
    lines = []
    for i, kw in enumerate((dict(height_above_board_m=0.3261, offset_y_m=0.8694, pitch_deg=-1.5911, roll_deg=7.3934,
                                 car_heading_deg=69.7331, seed=687699787),
                            dict(height_above_board_m=0.6, offset_y_m=0.3, seed=1))):
        img, lab = render.render(SceneParams(**kw))
        cv2.imwrite(str(tmp_path / "images" / f"{i:06d}.png"), img)
        lines.append(json.dumps({**lab, "image": f"images/{i:06d}.png"}))
    (tmp_path / "labels.jsonl").write_text("\n".join(lines) + "\n")
    (_, off), (_, on) = list(_load(tmp_path, "labels"))
    assert not off["positive"] and off["beside"] is not None
    (u, v), tol = off["beside"]
    W, H = cam.size
    assert not (0 <= u < W and 0 <= v < H) and tol >= 3.0
    assert on["positive"] and on.get("beside") is None
    assert _match([(u + 0.5 * tol, v)], off) == (False, None, 0)
    assert _match([(u + 0.5 * tol, v), (10.0, 10.0)], off) == (False, None, 1)
    # the projection is the label's own centre where that is in view
    rec = json.loads(lines[1])
    p_cam = np.linalg.solve(np.asarray(rec["T_world_camera"]), [*rec["board_center_world"], 1.0])[:3]
    assert np.allclose(cam.project(p_cam[None])[0], rec["center_px"], atol=1e-6)


@pytest.mark.render
def test_a_close_board_has_its_ring_searched_before_the_small_bright_blobs():
    """Rendered 210 px ring at 0.63 m (the default spec, seed 1, frame 110): without ``board_levels`` ten
    full-resolution stages over small bright blobs run before the coarse level that holds the ring; with it,
    the board's ring level is searched first, on the board's crop, and the ring is found in that one stage."""
    from tests.helpers import searched_stages

    img, lab = render.render(SceneParams(
        blur_px=0.6516, car_heading_deg=268.8314, drone_shadow=False, ground="fresh_asphalt",
        height_above_board_m=0.6302, noise=0.016, offset_x_m=-0.0867, offset_y_m=0.5031, pitch_deg=-2.9896,
        roll_deg=4.2576, seed=868833528, sun_azimuth_deg=155.6013, sun_elevation_deg=45.6914, yaw_deg=279.087))
    stages = {}
    for flag in (True, False):
        # the quick look at quarter resolution (``quick_boards``) finds this board too: off, to test the other alone
        params = (crossdet.DetectorParams() if flag else crossdet.DetectorParams().without("board_levels")).without("quick_boards")
        found, seen = searched_stages(crossdet.Detector(fisheye.default_camera(), params), img)
        assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 0.5
        stages[flag] = seen
    assert len(stages[True]) == 1 and stages[True][0][0] == 3 and stages[True][0][1] != (0, 0)  # x1/8: 2.6 px wide
    assert len(stages[False]) > 5 and stages[False][0][0] == 0


@pytest.mark.render
def test_a_large_ring_is_found_from_the_quick_look_at_quarter_resolution():
    """Rendered 210 px ring at 0.63 m (the default spec, seed 1, frame 110): its board, a holed blob at quarter
    resolution, sends the ring's level (3: 2.6 px wide at x1/8) first, on the board's crop; the pattern is found within 0.5 px in that
    one stage and the half-resolution board regions are never traced (``board_rois`` runs once, at quarter
    resolution). Without ``quick_boards`` they are traced first (``board_rois`` at half resolution)."""
    import crossdet.detector.detector as D
    from tests.helpers import searched_stages

    img, lab = render.render(SceneParams(
        blur_px=0.6516, car_heading_deg=268.8314, drone_shadow=False, ground="fresh_asphalt",
        height_above_board_m=0.6302, noise=0.016, offset_x_m=-0.0867, offset_y_m=0.5031, pitch_deg=-2.9896,
        roll_deg=4.2576, seed=868833528, sun_azimuth_deg=155.6013, sun_elevation_deg=45.6914, yaw_deg=279.087))
    scales = []
    orig = D.board_rois

    def spy(*args, scale=2, **kw):
        scales.append(scale)
        return orig(*args, scale=scale, **kw)

    try:
        D.board_rois = spy
        for quick in (True, False):
            scales.clear()
            found, seen = searched_stages(crossdet.Detector(fisheye.default_camera(),
                                                            (crossdet.DetectorParams() if quick else crossdet.DetectorParams().without("quick_boards"))), img)
            assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 0.5
            if quick:
                assert scales == [4] and len(seen) == 1 and seen[0][0] == 3 and seen[0][1] != (0, 0)
            else:
                assert scales == [2]
    finally:
        D.board_rois = orig


@pytest.mark.render
@pytest.mark.parametrize("spec,seed,index", [("default", 0, 26), ("default", 2, 148)])
def test_a_faint_small_ring_passes_the_precheck_by_its_bilinear_mean(spec, seed, index):
    """Rendered 10-11 px rings (the default spec, ``--seed 0``, frame 26; ``--seed 2``, frame 148): the
    early ring-contrast test's nearest-pixel samples (about a pixel apart at this size) reject the ring's outline;
    the bilinear mean of the ring passes it, and the pattern is found within 1 px. With only the nearest-pixel test
    it is missed."""
    import crossdet.detector.precheck as P

    from tests.helpers import dataset_frame

    img, lab = dataset_frame(spec, seed, index)
    assert crossdet.Detector(fisheye.default_camera()).detect(img)
    # the board-blob last resort finds these frames too, and the model test's motion blurs from other outlines:
    # off, so that the precheck alone is tested
    det = crossdet.Detector(fisheye.default_camera(),
                            crossdet.DetectorParams(model_motion_px=()).without("board_blobs"))
    found = det.detect(img)
    assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 1.0
    saved = P._smooth_ring_contrast
    try:
        P._smooth_ring_contrast = lambda gray, ellipse: -np.inf
        assert det.detect(img) == []
    finally:
        P._smooth_ring_contrast = saved


@pytest.mark.render
def test_roi_from_the_previous_frame_is_searched_first_and_alone_when_the_pattern_is_there(monkeypatch):
    """Two rendered frames 0.1 s apart (the car 0.4 m further, 6 m below): with the first frame's detection as
    ``roi`` the second is found within 0.5 px of its label from the board's crop alone (its first stage is a crop,
    and no board region is ever traced), at the same centre as the full search; a box elsewhere, or off the frame,
    changes nothing but the order."""
    import crossdet.detector.detector as D
    from tests.helpers import searched_stages

    cam = fisheye.default_camera()
    det = crossdet.Detector(cam)
    first, _ = render.render(SceneParams(height_above_board_m=6.0, offset_x_m=1.0, seed=5), cam)
    second, lab = render.render(SceneParams(height_above_board_m=6.0, offset_x_m=1.4, seed=6), cam)
    prev = det.detect(first)
    assert prev
    full = det.detect(second)
    traced = []
    orig = D.board_rois
    monkeypatch.setattr(D, "board_rois", lambda *a, **k: traced.append(1) or orig(*a, **k))
    found, seen = searched_stages(det, second, roi=prev[0])
    assert found and np.hypot(found[0].center[0] - lab["center_px"][0], found[0].center[1] - lab["center_px"][1]) < 0.5
    assert np.hypot(found[0].center[0] - full[0].center[0], found[0].center[1] - full[0].center[1]) < 0.05
    assert seen[0][1] != (0, 0) and not traced
    for box in ((0, 0, 60, 60), (-500, -500, -100, -100)):
        other = det.detect(second, roi=box)
        assert other and np.hypot(other[0].center[0] - full[0].center[0], other[0].center[1] - full[0].center[1]) < 0.05


@pytest.mark.parametrize("roi, exc", [(("a", 1, 2, 3), TypeError), (5, TypeError), ((1, 2, 3), TypeError),
                                      ((10, 10, 5, 20), ValueError), ((0, 0, float("nan"), 9), ValueError),
                                      (crossdet.Detection((float("nan"), 3.0), "closing", 0.9), ValueError)])
def test_bad_roi_is_a_clear_error(roi, exc):
    det = crossdet.Detector(fisheye.default_camera())
    with pytest.raises(exc, match="roi"):
        det.detect(np.full((480, 752), 128, np.uint8), roi=roi)


def test_roi_around_a_detection_is_its_board_grown_by_the_margin_and_none_at_the_frame_edge():
    """``search_box``: a 40 px ring's board (1.5 ring diameters) grown by ``roi_margin`` diameters per side, the
    ring size passed on; a board reaching the frame's edge (its ring may be cut next) gives no box."""
    from crossdet.detector.detection import Detection
    from crossdet.detector.roi import search_box

    d = Detection((300.0, 200.0), "thinning", 0.9, ((300.0, 200.0), (36.0, 40.0), 10.0))
    box, ring = search_box(d, (480, 752), margin=1.0)
    assert ring == 40.0 and box == (230, 130, 370, 270)  # 300 -+ 40 * (0.75 + 1.0)
    edge = Detection((40.0, 200.0), "thinning", 0.9, ((40.0, 200.0), (36.0, 40.0), 10.0))
    assert search_box(edge, (480, 752), margin=1.0) is None
    assert search_box((700, 400, 900, 600), (480, 752), margin=1.0) == ((700, 400, 752, 480), None)
    with pytest.raises(ValueError, match="roi_margin"):
        crossdet.DetectorParams(roi_margin=-1.0)
