"""``benchmarks/adversarial_detections.py``: what it reports on a frame with and without a false pattern, its
errors on bad input."""

import pytest

from crossdet.detector import bars
from tests.benchmarks import load_benchmark


def _module():
    return load_benchmark("adversarial_detections")


def test_a_clean_run_reports_none_and_exits_0(capsys):
    """Tiled one-bar rings, seed 45: the ground between the boards at the frame's corner gave a false cross by its
    bars until each quadrant was tested; the table shows 0 for both cameras."""
    assert _module().main(["--seeds", "45:46", "--families", "one_bar_rings"]) == 0
    out = capsys.readouterr().out
    assert "| one_bar_rings | 0 | 0 |" in out and "0 detections on 2 frame runs" in out


def test_each_detection_is_listed_and_the_exit_code_is_1(capsys, monkeypatch):
    """With the per-quadrant test off, the same frame's false cross is listed, with its stage, for each camera."""
    monkeypatch.setattr(bars, "quadrant_levels", lambda *a: [])
    assert _module().main(["--seeds", "45:46", "--families", "one_bar_rings"]) == 1
    out = capsys.readouterr().out
    assert "| one_bar_rings | 1 | 1 |" in out
    listed = [line for line in out.splitlines() if line.startswith("  one_bar_rings seed 45")]
    assert len(listed) == 2 and all("stage bars, variant bars" in line for line in listed)


@pytest.mark.parametrize("args,needle", [(["--seeds", "x"], "--seeds"), (["--seeds", "5:3"], "FIRST < END"),
                                         (["--families", "zebra"], "--families: unknown ['zebra']"),
                                         (["--cameras", "pinhole"], "--cameras: unknown ['pinhole']")])
def test_bad_input_is_one_line_and_exit_code_2(args, needle, capsys):
    assert _module().main(args) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
