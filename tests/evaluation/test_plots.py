"""The report's statistics against closed forms and brute force, and the report's files."""

import json

import numpy as np
import pytest

from crossdet.evaluate import _match, write_report
from crossdet.plots import binned_recall, pr_curve, wilson


@pytest.mark.parametrize("k,n", [(0, 1), (1, 1), (3, 10), (99, 100), (50, 100), (0, 300)])
def test_wilson_is_the_set_of_proportions_the_score_test_accepts(k, n):
    """The Wilson interval is every p with |k/n - p| <= 1.96 sqrt(p (1 - p) / n): checked on a fine grid of p."""
    lo, hi = wilson(k, n)
    p = np.linspace(0, 1, 200001)
    ok = np.abs(k / n - p) <= 1.96 * np.sqrt(p * (1 - p) / n)
    assert lo == pytest.approx(p[ok].min(), abs=2e-5) and hi == pytest.approx(p[ok].max(), abs=2e-5)


def _rec(positive, hit, diameter=None, dets=(), center=None):
    truth = {"center": center, "tol": 3.0, "positive": positive, "beside": None}
    return {"positive": positive, "hit": hit, "diameter_px": diameter, "detections": list(dets), "_truth": truth,
            "false_positives": 0, "ms": 1.0, "groups": {}, "height_m": None, "off_axis_deg": None}


def test_binned_recall_counts_each_bin_and_its_interval():
    rs = [_rec(True, True, 10), _rec(True, False, 11), _rec(True, True, 30), _rec(False, False)]
    rows = binned_recall(rs, "diameter_px", (8, 12, 40))
    assert [(r["label"], r["hits"], r["n"]) for r in rows] == [("8-12", 1, 2), ("12-40", 1, 1)]
    assert (rows[1]["lo"], rows[1]["hi"]) == wilson(1, 1)


def test_precision_recall_over_the_score_is_the_matching_rule_at_each_threshold():
    """Two positives found at scores 0.9 and 0.3, a false detection at 0.5 on a negative: at thresholds 0.3, 0.5,
    0.9 precision is 2/3, 1/2, 1 and recall 1, 1/2, 1/2."""
    rs = [_rec(True, True, dets=[{"center": [10, 10], "score": 0.9}], center=[10, 10]),
          _rec(True, True, dets=[{"center": [50, 50], "score": 0.3}], center=[51, 50]),
          _rec(False, False, dets=[{"center": [80, 80], "score": 0.5}])]
    th, prec, rec = pr_curve(rs, _match)
    np.testing.assert_allclose(th, [0.3, 0.5, 0.9])
    np.testing.assert_allclose(prec, [2 / 3, 1 / 2, 1.0])
    np.testing.assert_allclose(rec, [1.0, 0.5, 0.5])


def test_the_report_writes_its_figures_and_galleries(tmp_path):
    """A report of a small labelled set with a miss and a false positive, and a second detector: every figure the
    report names exists, and results.jsonl holds one record per frame."""
    import cv2

    img = tmp_path / "f.png"
    cv2.imwrite(str(img), np.full((480, 752), 128, np.uint8))
    rs = []
    for i in range(12):
        r = _rec(i % 3 != 0, i % 4 != 0 and i % 3 != 0, 10 + 5 * i, center=[100.0, 100.0] if i % 3 else None)
        r.update(image=str(img), ms=1.0 + i, stages_ms={"threshold": 0.2, "verification": 0.5}, truth=r["_truth"]["center"],
                 height_m=1.0 + i, off_axis_deg=5.0 * i, groups={"ground": "sand"},
                 false_positives=1 if i == 3 else 0, variant="closing", error_px=0.5)
        rs.append(r)
    other = [dict(r, hit=False) for r in rs]
    md = write_report(rs, tmp_path / "rep", title="t", compare={"crossdet": rs, "other": other})
    text = md.read_text()
    names = [line[line.index("](") + 2:-1] for line in text.splitlines() if line.startswith("![")]
    assert {"recall.png", "fp_rate.png", "latency.png", "compare.png", "gallery_misses.png",
            "gallery_false_positives.png"} <= set(names)
    assert all((tmp_path / "rep" / n).stat().st_size > 1000 for n in names)
    assert len((tmp_path / "rep" / "results.jsonl").read_text().splitlines()) == 12
    assert json.loads((tmp_path / "rep" / "results.jsonl").read_text().splitlines()[0])["_truth"]["tol"] == 3.0


@pytest.mark.parametrize("k,n", [(0, 7), (7, 7), (0, 1), (1, 1), (3, 300), (299, 300), (254, 254)])
def test_the_report_s_intervals_are_never_negative_bars(k, n, tmp_path):
    """Bins that are all hits or all misses (where the interval's edge meets the proportion up to rounding) plot:
    the error bars are clipped at zero, and the figures are written."""
    from crossdet.plots import write_figures

    rs = [_rec(True, i < k, 10.0, center=[1.0, 1.0]) for i in range(n)]
    rs += [dict(_rec(False, False), false_positives=int(i < k), groups={"ground": "sand"}) for i in range(n)]
    for r in rs:
        r["_truth"]["positive"] = r["positive"]
    names = [name for name, _ in write_figures(rs, tmp_path, title="t", match=_match)]
    assert "recall.png" in names and "fp_rate.png" in names
    lo, hi = wilson(k, n)
    assert lo <= k / n + 1e-12 and hi >= k / n - 1e-12
