"""Dataset generation (determinism across workers, resume after a real kill) and the CLI."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from crossdet.cli import main
from tests.helpers import ROOT

SPEC = ROOT / "datasets" / "specs" / "default.toml"


def _gen(out, *extra):
    return main(["dataset", "generate", str(SPEC), "--out", str(out), "--count", "8", *extra])


def _snapshot(d):
    return {p.name: p.read_bytes() for p in sorted((d / "images").iterdir())} | {"labels": (d / "labels.jsonl").read_bytes()}


@pytest.mark.render
def test_workers_and_shards_give_same_bytes(tmp_path):
    assert _gen(tmp_path / "a") == 0
    assert _gen(tmp_path / "b", "--workers", "2") == 0
    assert _snapshot(tmp_path / "a") == _snapshot(tmp_path / "b")
    assert _gen(tmp_path / "s1", "--shard", "1/2") == 0
    assert _gen(tmp_path / "s2", "--shard", "2/2") == 0
    a = _snapshot(tmp_path / "a")
    for s in ("s1", "s2"):
        for name, data in _snapshot(tmp_path / s).items():
            if name != "labels":
                assert a[name] == data
    m = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert m["images"] == 8 and m["complete"]


def g_read(out):
    from crossdet.dataset.generate import read_labels

    return read_labels(out)


@pytest.mark.render
def test_kill_and_resume_is_byte_identical(tmp_path):
    ref = tmp_path / "ref"
    assert _gen(ref) == 0
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "crossdet.cli", "dataset", "generate", str(SPEC), "--out", str(out), "--count", "8"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=os.environ | {"PYOPENGL_PLATFORM": "egl"})
    deadline = time.time() + 120
    while time.time() < deadline:
        if (out / "images").exists() and len(list((out / "images").glob("*.png"))) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # the manifest is written first and says the set is not complete until every image is
    assert json.loads((out / "manifest.json").read_text())["complete"] is (len(list((out / "images").glob("*.png"))) == 8
                                                                       and (out / "labels.jsonl").exists()
                                                                       and len(g_read(out)) == 8)
    assert _gen(out, "--resume") == 0
    assert _snapshot(out) == _snapshot(ref)
    assert not list((out / "images").glob(".*tmp"))


def test_cli_errors_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('count = 5\n[params]\naltitude = 3\n')
    assert main(["dataset", "generate", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "params.altitude" in err and err.count("\n") == 1
    bad.write_text('count = 5\n[params]\nheight_above_board_m = { uniform = [5.0, 1.0] }\n')
    assert main(["dataset", "generate", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "params.height_above_board_m.uniform" in capsys.readouterr().err
    assert main(["detect", str(tmp_path / "missing.png")]) == 2
    (tmp_path / "junk.png").write_bytes(b"not an image")
    assert main(["detect", str(tmp_path / "junk.png")]) == 2
    assert main(["detect", "x.png", "--camera", str(tmp_path / "nocam.yaml")]) == 2


@pytest.mark.render
def test_cli_detect_prints_json(tmp_path, capsys):
    import cv2

    import render

    img, lab = render.render(render.SceneParams(height_above_board_m=3.0))
    cv2.imwrite(str(tmp_path / "f.png"), img)
    import fisheye

    fisheye.save_camera(fisheye.default_camera(), tmp_path / "cam.yaml")
    assert main(["detect", str(tmp_path / "f.png"), "--camera", str(tmp_path / "cam.yaml"), "--draw", str(tmp_path / "d")]) == 0
    rec = json.loads(capsys.readouterr().out.strip())
    c = rec["detections"][0]["center"]
    assert abs(c[0] - lab["center_px"][0]) < 0.5 and abs(c[1] - lab["center_px"][1]) < 0.5
    assert (tmp_path / "d" / "f.png").exists()


@pytest.mark.render
def test_cli_detect_track_follows_a_sequence(tmp_path, capsys, monkeypatch):
    """``crossdet detect --track``: three frames of a car moving 0.4 m per frame; each frame after the first is
    searched first around the previous detection (the detector gets it as ``roi``), and each centre is its label's."""
    import cv2

    import render
    import crossdet.detector.detector as D

    labels = []
    for k in range(3):
        img, lab = render.render(render.SceneParams(height_above_board_m=5.0, offset_x_m=0.6 + 0.4 * k, seed=k))
        cv2.imwrite(str(tmp_path / f"f{k}.png"), img)
        labels.append(lab)
    import fisheye

    fisheye.save_camera(fisheye.default_camera(), tmp_path / "cam.yaml")
    rois = []
    orig = D.Detector.detect
    monkeypatch.setattr(D.Detector, "detect", lambda self, img, altitude_m=None, **kw: rois.append(kw.get("roi"))
                        or orig(self, img, altitude_m, **kw))
    assert main(["detect", *[str(tmp_path / f"f{k}.png") for k in range(3)], "--camera", str(tmp_path / "cam.yaml"),
                 "--track"]) == 0
    recs = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert len(recs) == 3
    for rec, lab in zip(recs, labels):
        c = rec["detections"][0]["center"]
        assert abs(c[0] - lab["center_px"][0]) < 0.5 and abs(c[1] - lab["center_px"][1]) < 0.5
    flight = rois[-3:]  # after the warm-up's own frames
    assert flight[0] is None and all(r is not None for r in flight[1:])


@pytest.mark.render
def test_eval_cli_on_generated(tmp_path, capsys):
    assert _gen(tmp_path / "a") == 0
    assert main(["eval", str(tmp_path / "a"), "--report", str(tmp_path / "rep"), "--baselines"]) == 0
    out = capsys.readouterr().out
    assert "recall" in out and "baseline: ellipse only" in out and "ArUco" in out
    assert all((tmp_path / "rep" / n).exists() for n in ("recall.png", "fp_rate.png", "latency.png", "report.md"))
    res = [json.loads(l) for l in (tmp_path / "rep" / "results.jsonl").read_text().splitlines()]
    assert len(res) == 8 and all("baseline" in r and "stages_ms" in r for r in res)


@pytest.mark.render
def test_cross_check_rejects_what_ellipse_only_accepts(tmp_path):
    """A lone ring distractor: the ellipse-only baseline fires, the detector with cross verification does not."""
    import cv2

    import render

    from crossdet.evaluate import evaluate

    d = tmp_path / "neg"
    (d / "images").mkdir(parents=True)
    lines = []
    for i in range(3):
        img, lab = render.render(render.SceneParams(height_above_board_m=4.0, pattern="none", distractors=("ring",), seed=i,
                                                    offset_x_m=3.0))
        cv2.imwrite(str(d / "images" / f"{i:06d}.png"), img)
        lines.append(json.dumps({"index": i, "image": f"images/{i:06d}.png", **lab}))
    (d / "labels.jsonl").write_text("\n".join(lines) + "\n")
    res = evaluate(d, baselines=True, progress=False)
    assert sum(r["false_positives"] for r in res) == 0
    assert sum(r["baseline"]["false_positives"] for r in res) >= 2


@pytest.mark.render
def test_merge_equals_single_run(tmp_path):
    assert _gen(tmp_path / "a") == 0
    assert _gen(tmp_path / "s1", "--shard", "1/2") == 0
    assert _gen(tmp_path / "s2", "--shard", "2/2") == 0
    assert main(["dataset", "merge", str(tmp_path / "s2"), str(tmp_path / "s1"), "--out", str(tmp_path / "m")]) == 0
    assert _snapshot(tmp_path / "m") == _snapshot(tmp_path / "a")
    ma = json.loads((tmp_path / "a" / "manifest.json").read_text())
    mm = json.loads((tmp_path / "m" / "manifest.json").read_text())
    assert ma == mm
    assert main(["dataset", "merge", str(tmp_path / "s1"), "--out", str(tmp_path / "bad")]) == 2


@pytest.mark.render
def test_export_coco_yolo(tmp_path):
    from crossdet.dataset.export import ellipse_bbox

    assert _gen(tmp_path / "a") == 0
    assert main(["dataset", "export", str(tmp_path / "a"), "--format", "coco"]) == 0
    coco = json.loads((tmp_path / "a" / "coco.json").read_text())
    labels = [json.loads(l) for l in (tmp_path / "a" / "labels.jsonl").read_text().splitlines()]
    pos = [r for r in labels if r["has_pattern"]]
    assert len(coco["annotations"]) == len(pos) and len(coco["images"]) == len(labels)
    ann = coco["annotations"][0]
    rec = next(r for r in labels if r["index"] == ann["image_id"])
    assert ann["keypoints"][:2] == rec["center_px"]
    x, y, w, h = ann["bbox"]
    # the box contains every point of the projected ring ellipse
    e = rec["ring_outer_ellipse"]
    import cv2
    pts = cv2.ellipse2Poly((int(e["center"][0]), int(e["center"][1])), (int(e["axes"][0] / 2), int(e["axes"][1] / 2)),
                           int(e["angle_deg"]), 0, 360, 5)
    assert (pts[:, 0] >= x - 1.5).all() and (pts[:, 0] <= x + w + 1.5).all()
    assert (pts[:, 1] >= y - 1.5).all() and (pts[:, 1] <= y + h + 1.5).all()
    assert ellipse_bbox({"center": [10, 20], "axes": [4, 2], "angle_deg": 90}) == pytest.approx((9, 18, 2, 4))
    assert main(["dataset", "export", str(tmp_path / "a"), "--format", "yolo"]) == 0
    from crossdet.dataset.export import split_of

    split = split_of(ann["image_id"], 0.2)
    txt = (tmp_path / "a" / "yolo" / "labels" / split / f"{ann['image_id']:06d}.txt").read_text().split()
    assert txt[0] == "0" and 0 < float(txt[1]) < 1


def test_grid_spec(tmp_path):
    from crossdet.dataset.spec import load_spec, sample_params

    spec = load_spec(ROOT / "datasets" / "specs" / "altitude-sweep.toml")
    cells = {(sample_params(spec, i).height_above_board_m, sample_params(spec, i).sun_elevation_deg) for i in range(60)}
    assert len(cells) == 60  # every grid cell once in the first 60 samples


@pytest.mark.render
def test_unwritable_out(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    assert main(["dataset", "generate", str(SPEC), "--out", str(blocker / "x"), "--count", "2"]) == 2
    assert "cannot write" in capsys.readouterr().err
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user that ignores permissions (root)")
        assert main(["dataset", "generate", str(SPEC), "--out", str(ro / "x"), "--count", "2"]) == 2
        assert "cannot write" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


@pytest.mark.render
def test_write_failure_keeps_written_images(tmp_path, monkeypatch):
    """A write error midway (e.g. disk full) is a clear error; finished images and labels stay valid; resume completes."""
    from crossdet.dataset import generate as g
    from crossdet.dataset.spec import load_spec

    real = g._atomic_write
    calls = {"n": 0}

    def failing(path, data):
        calls["n"] += 1
        if calls["n"] == 5:  # the manifest (first), three images, then the disk is full
            raise OSError(28, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(g, "_atomic_write", failing)
    spec = load_spec(SPEC)
    with pytest.raises(ValueError, match="No space left"):
        g.generate(spec, tmp_path / "d", count=6, progress=False)
    monkeypatch.setattr(g, "_atomic_write", real)
    kept = g.read_labels(tmp_path / "d")
    assert len(kept) == 3 and all((tmp_path / "d" / r["image"]).exists() for r in kept.values())
    g.generate(spec, tmp_path / "d", count=6, resume=True, progress=False)
    g.generate(spec, tmp_path / "ref", count=6, progress=False)
    assert _snapshot(tmp_path / "d") == _snapshot(tmp_path / "ref")


@pytest.mark.render
def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    from crossdet.dataset.generate import generate
    from crossdet.dataset.spec import load_spec

    spec = load_spec(SPEC)
    generate(spec, tmp_path / "local", count=4, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        generate(spec, tmp_path / "dask", count=4, progress=False, executor="dask", scheduler=cluster.scheduler_address)
    assert _snapshot(tmp_path / "dask") == _snapshot(tmp_path / "local")


@pytest.mark.render
def test_show_counts_and_sheet(tmp_path, capsys):
    assert _gen(tmp_path / "a") == 0
    capsys.readouterr()
    assert main(["dataset", "show", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    labels = [json.loads(l) for l in (tmp_path / "a" / "labels.jsonl").read_text().splitlines()]
    counted = sum(int(line.split()[-1]) for line in out.splitlines() if line.strip() and line.split()[-1].isdigit())
    assert counted == len(labels)
    assert (tmp_path / "a" / "contact_sheet.png").exists()
    assert main(["dataset", "show", str(tmp_path / "nothing")]) == 2


@pytest.mark.parametrize("text, path", [
    ('count = "ten"\n', "count"),
    ('[params]\nheight_above_board_m = "high"\n', "height_above_board_m"),
    ('[params]\nground = { choice = [] }\n', "params.ground.choice"),
    ('[params]\nsun_elevation_deg = { beta = [1, 2] }\n', "params.sun_elevation_deg"),
    ('[negatives_params]\nbogus = 1\n', "negatives_params.bogus"),
    ('colour = 1\n', "colour"),
])
def test_spec_validation_names_the_key(tmp_path, text, path):
    from crossdet.dataset.spec import load_spec

    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(ValueError, match=path.replace(".", r"\.")):
        load_spec(f)


@pytest.mark.render
def test_eval_cli_pools_several_datasets(tmp_path, capsys):
    """Two seeds of one spec, evaluated together: one table over all their frames, a row per set whose counts
    match each set evaluated alone, and the target bands (whole ring >= 12 px, ...) as rows."""
    assert _gen(tmp_path / "a") == 0
    assert _gen(tmp_path / "b", "--seed", "5") == 0
    assert main(["eval", str(tmp_path / "a"), str(tmp_path / "b"), "--report", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "a + b" in out and "| set: a " in out and "| set: b " in out and "target: whole ring" in out
    res = [json.loads(l) for l in (tmp_path / "rep" / "results.jsonl").read_text().splitlines()]
    assert len(res) == 16 and {r["groups"]["set"] for r in res} == {"a", "b"}
    for name in ("a", "b"):
        alone = [json.loads(l) for l in (tmp_path / name / "labels.jsonl").read_text().splitlines()]
        assert sum(r["groups"]["set"] == name for r in res) == len(alone)
    assert main(["eval", str(tmp_path / "a"), str(tmp_path / "missing")]) == 2


def test_cli_version_prints_the_package_version(capsys):
    import crossdet

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"crossdet {crossdet.__version__}"



def test_resume_refuses_another_generator_version(tmp_path):
    """A folder begun by another generator version (another renderer) is not continued: its frames would differ."""
    from crossdet.dataset import generate as g
    from crossdet.dataset.spec import load_spec

    spec = load_spec(SPEC)
    out = tmp_path / "d"
    (out / "images").mkdir(parents=True)
    begun = {"generator": "crossdet-dataset/1", "spec": spec.to_dict(), "seed": spec.seed, "count": 4,
             "shard": "1/1", "complete": False}
    (out / "manifest.json").write_text(json.dumps(begun))
    with pytest.raises(ValueError, match="different generator") as err:
        g.generate(spec, out, count=4, resume=True, progress=False)
    assert "crossdet-dataset/1" in str(err.value) and g.GENERATOR_VERSION in str(err.value)
    assert not (out / "labels.jsonl").exists()
    assert main(["dataset", "generate", str(SPEC), "--out", str(out), "--count", "4", "--resume"]) == 2
