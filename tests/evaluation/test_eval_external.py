"""Another detector in the benchmark: from a predictions file or a callable, scored as ours is."""

import json
import sys
from pathlib import Path

import pytest

from crossdet.cli import main
from tests.helpers import CMU_DATA

CMU = CMU_DATA


def _rows(text: str) -> dict[str, list[str]]:
    """Table rows by their first cell, the cells without the latency column."""
    out = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 8 and cells[0] not in ("group", "detector") and not cells[0].startswith("-"):
            out.setdefault(cells[0], cells[1:7])
    return out


@pytest.mark.skipif(not CMU.is_dir(), reason=f"the shared real photos are not at {CMU}")
def test_our_own_predictions_from_a_file_score_as_the_built_in_run(tmp_path, capsys):
    """``crossdet detect`` over the real photos writes predictions; ``crossdet eval --predictions`` of that file gives
    the built-in run's figures (recall, precision, false positives, centre errors), row for row."""
    from crossdet.cmu import read_cmu

    images = [str(s.image) for s in read_cmu(CMU)]
    assert main(["detect", *images]) == 0
    pred = tmp_path / "ours.jsonl"
    pred.write_text(capsys.readouterr().out)
    assert main(["eval", str(CMU), "--format", "cmu", "--predictions", str(pred), "--name", "from-file"]) == 0
    out = capsys.readouterr().out
    compared = out[out.index("### detectors compared"):]
    rows = _rows(compared)
    assert set(rows) == {"crossdet", "from-file"}
    assert rows["from-file"] == rows["crossdet"]
    assert float(rows["crossdet"][2].rstrip("%")) > 95.0
    # and each set's row of the two full tables agrees too
    tables = out.split("### ")
    ours, theirs = _rows(tables[1]), _rows(tables[2])
    ours = {k: v for k, v in ours.items() if not k.startswith("variant:")}  # a predictions file names no variant
    assert ours == theirs and len(ours) > 3


def test_a_callable_detector_is_scored_and_timed_on_the_same_frames(tmp_path, capsys, monkeypatch):
    """``--detector module:callable`` on a rendered-style dataset: a detector that returns the true centre scores
    100% with no false positive; one that always answers the frame's centre scores its false positives; both are
    called once before timing (warm) and then once per frame, with the dataset's camera."""
    import cv2
    import numpy as np

    import fisheye

    ds = tmp_path / "ds"
    (ds / "images").mkdir(parents=True)
    fisheye.save_camera(fisheye.default_camera(), ds / "camera.yaml")
    lines = []
    for i in range(6):
        name = f"images/{i:06d}.png"
        cv2.imwrite(str(ds / name), np.full((480, 752), 90 + i, np.uint8))
        pos = i % 2 == 0
        lines.append(json.dumps({"index": i, "image": name, "has_pattern": pos, "height_above_board_m": 5.0,
                                 "sun_elevation_deg": 40.0, "in_view": "full" if pos else "none",
                                 "center_px": [100.0 + 10 * i, 200.0] if pos else None, "ring_diameter_px": 30.0}))
    (ds / "labels.jsonl").write_text("\n".join(lines) + "\n")
    (tmp_path / "fake_detectors.py").write_text(
        "import json\n"
        "calls = []\n"
        f"TRUTH = {{int(json.loads(l)['index']): json.loads(l)['center_px'] for l in {lines!r}}}\n"
        "def oracle(image, camera, altitude_m):\n"
        "    calls.append((int(image[0, 0]) - 90, type(camera).__name__, altitude_m))\n"
        "    c = TRUTH[int(image[0, 0]) - 90]\n"
        "    return [] if c is None else [{'center': c, 'score': 1.0}]\n"
        "def middle(image, camera, altitude_m):\n"
        "    return [(376.0, 240.0)]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["eval", str(ds), "--detector", "fake_detectors:oracle", "--detector", "fake_detectors:middle",
                 "--name", "oracle", "--name", "middle", "--altitude"]) == 0
    rows = _rows(capsys.readouterr().out.split("### detectors compared")[1])
    assert rows["oracle"][:5] == ["3", "3", "100.0%", "100.0%", "0.0"]
    assert rows["middle"][2] == "0.0%" and rows["middle"][4] == "1000.0"
    calls = sys.modules["fake_detectors"].calls
    assert [c[0] for c in calls] == [0, 0, 1, 2, 3, 4, 5]  # a warm-up call on the first frame, then each frame
    assert all(c[1] == "KannalaBrandt" and c[2] == 5.0 for c in calls)


@pytest.mark.parametrize("argv, words", [
    (["--detector", "no_such_module_xyz:f"], ["no_such_module_xyz"]),
    (["--detector", "json"], ["module:callable"]),
    (["--detector", "json:no_such_fn"], ["no_such_fn"]),
    (["--predictions", "missing.jsonl"], ["missing.jsonl"]),
    (["--detector", "json:dumps", "--name", "a", "--name", "b"], ["--name"]),
])
def test_bad_detector_arguments_are_one_line(tmp_path, capsys, argv, words):
    ds = tmp_path / "ds"
    ds.mkdir()
    code = main(["eval", str(ds), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and all(w in err[0] for w in words), err
