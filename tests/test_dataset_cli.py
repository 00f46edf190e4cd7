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

pytest.importorskip("render")
ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "datasets" / "specs" / "default.toml"


def _gen(out, *extra):
    return main(["dataset", "generate", str(SPEC), "--out", str(out), "--count", "8", *extra])


def _snapshot(d):
    return {p.name: p.read_bytes() for p in sorted((d / "images").iterdir())} | {"labels": (d / "labels.jsonl").read_bytes()}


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
    assert not (out / "manifest.json").exists() or len(list((out / "images").glob("*.png"))) == 8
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


def test_eval_cli_on_generated(tmp_path, capsys):
    assert _gen(tmp_path / "a") == 0
    assert main(["eval", str(tmp_path / "a"), "--report", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "recall" in out and (tmp_path / "rep" / "plots.png").exists()
