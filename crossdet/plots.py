"""The evaluation report's figures (matplotlib, the ``eval`` extra): recall with counts and Wilson intervals against
ring size, altitude and off-axis angle, false positives per 1000 negatives, precision-recall over the score,
latency per stage, and one figure comparing detectors on the same frames."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["wilson", "binned_recall", "pr_curve", "write_figures", "SIZE_BINS", "ALTITUDE_BINS", "OFF_AXIS_BINS"]

SIZE_BINS = (0, 8, 12, 16, 24, 40, 80, 160, 400, 2000)   #: ring diameter, px
ALTITUDE_BINS = (0, 1, 2, 4, 6, 8, 11, 15, 25)            #: height above the board, m
OFF_AXIS_BINS = (0, 15, 30, 45, 60, 75, 90, 120)           #: the centre's angle off the optical axis, deg


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (95 % by default); (0, 1) for ``n = 0``.

    Examples
    --------
    >>> lo, hi = wilson(1, 1)          # one frame found of one: anything from 21 % to 100 %
    >>> round(lo, 3), round(hi, 3)
    (0.207, 1.0)
    """
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def binned_recall(results: list[dict], key: str, bins) -> list[dict]:
    """Per bin of ``key`` over the positive frames that have it: ``{"label", "n", "hits", "recall", "lo", "hi"}``."""
    out = []
    pos = [r for r in results if r["positive"] and r.get(key) is not None]
    for lo, hi in zip(bins[:-1], bins[1:]):
        sel = [r for r in pos if lo <= r[key] < hi]
        if not sel:
            continue
        k = sum(bool(r["hit"]) for r in sel)
        a, b = wilson(k, len(sel))
        out.append({"label": f"{lo:g}-{hi:g}", "n": len(sel), "hits": k, "recall": k / len(sel), "lo": a, "hi": b})
    return out


def pr_curve(results: list[dict], match) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Precision and recall over the detections' score thresholds: ``(thresholds, precision, recall)``.

    ``match(centers, truth)`` is the evaluation's own rule (``crossdet.evaluate._match``); a detection without a
    score counts as score 1.
    """
    scores = sorted({float(d.get("score", 1.0)) for r in results for d in r["detections"]})
    pos = sum(bool(r["positive"]) for r in results)
    th, prec, rec = [], [], []
    for t in scores:
        hits = fps = 0
        for r in results:
            centers = [d["center"] for d in r["detections"] if float(d.get("score", 1.0)) >= t]
            h, _, fp = match(centers, r["_truth"])
            hits += h
            fps += fp
        th.append(t)
        prec.append(hits / (hits + fps) if hits + fps else 1.0)
        rec.append(hits / pos if pos else 0.0)
    return np.array(th), np.array(prec), np.array(rec)


def _recall_axes(ax, rows: list[dict], *, xlabel: str, label: str | None = None, offset: float = 0.0,
                 counts: bool = True) -> None:
    x = np.arange(len(rows)) + offset
    y = np.array([100 * r["recall"] for r in rows])
    err = np.maximum(0.0, [[100 * (r["recall"] - r["lo"]) for r in rows], [100 * (r["hi"] - r["recall"]) for r in rows]])
    ax.errorbar(x, y, yerr=err, fmt="o", capsize=3, label=label)
    if counts:
        for xi, r in zip(x, rows):
            ax.annotate(f"{r['hits']}/{r['n']}", (xi, 100 * r["lo"]), textcoords="offset points", xytext=(0, -11),
                        ha="center", fontsize=7)
    ax.set_xticks(np.arange(len(rows)), [r["label"] for r in rows], rotation=30, ha="right", fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("recall % (95 % Wilson interval)")
    lo = min([100 * r["lo"] for r in rows] + [90.0])
    ax.set_ylim(max(0.0, lo - 8), 101)
    ax.grid(axis="y", alpha=0.3)


def write_figures(results: list[dict], report: Path, *, title: str, match,
                  compare: dict[str, list[dict]] | None = None) -> list[tuple[str, str]]:
    """Write the report's PNG figures into ``report``; returns ``(file name, caption)`` pairs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    panels = [(k, b, x) for k, b, x in (("diameter_px", SIZE_BINS, "ring diameter (px)"),
                                        ("height_m", ALTITUDE_BINS, "height above the board (m)"),
                                        ("off_axis_deg", OFF_AXIS_BINS, "centre off the optical axis (deg)"))
              if binned_recall(results, k, b)]
    if panels:
        fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
        for ax, (k, b, x) in zip(axes[0], panels):
            _recall_axes(ax, binned_recall(results, k, b), xlabel=x)
        fig.suptitle(f"{title}: recall (hits / frames under each point)")
        fig.tight_layout()
        fig.savefig(report / "recall.png", dpi=90)
        plt.close(fig)
        written.append(("recall.png", "recall against ring size, altitude and off-axis angle"))

    neg = [r for r in results if not r["positive"]]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    groups = sorted({r["groups"].get("ground", "all") for r in neg}) if neg else []
    for i, g in enumerate(groups):
        sel = [r for r in neg if r["groups"].get("ground", "all") == g]
        k = sum(r["false_positives"] > 0 for r in sel)
        a, b = wilson(k, len(sel))
        ax[0].errorbar([i], [1000 * k / len(sel)], yerr=np.maximum(0.0, [[1000 * (k / len(sel) - a)],
                                                                      [1000 * (b - k / len(sel))]]),
                       fmt="o", capsize=3)
        ax[0].annotate(f"{k}/{len(sel)}", (i, 1000 * b), textcoords="offset points", xytext=(0, 4), ha="center",
                       fontsize=7)
    ax[0].set_xticks(range(len(groups)), groups, rotation=30, ha="right", fontsize=8)
    ax[0].set_ylabel("negative frames with a false positive, per 1000")
    ax[0].set_xlabel("ground" if groups else "no negative frames")
    ax[0].grid(axis="y", alpha=0.3)
    th, prec, rec = pr_curve(results, match)
    if len(th):
        ax[1].plot(100 * rec, 100 * prec, marker=".", drawstyle="steps-post")
        ax[1].set_xlabel("recall %")
        ax[1].set_ylabel("precision %")
        ax[1].set_title("precision-recall over the score threshold", fontsize=9)
        ax[1].set_ylim(min(90.0, 100 * prec.min() - 2), 100.5)
        ax[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(report / "fp_rate.png", dpi=90)
    plt.close(fig)
    written.append(("fp_rate.png", "false positives per 1000 negatives (by ground) and precision-recall"))

    stages: dict[str, list[float]] = {}
    for r in results:
        for k, v in r.get("stages_ms", {}).items():
            stages.setdefault(k, []).append(v)
    ms = [r["ms"] for r in results if r["ms"] is not None and np.isfinite(r["ms"])]
    if ms:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
        ax[0].hist(ms, bins=np.linspace(0, float(np.percentile(ms, 99.5)) * 1.05 + 1e-9, 40))
        ax[0].set_xlabel("latency per frame (ms, one thread)")
        ax[0].set_ylabel("frames")
        ax[0].set_title(f"median {np.median(ms):.2f} ms, p95 {np.percentile(ms, 95):.2f} ms", fontsize=9)
        if stages:
            names = list(stages)
            ax[1].boxplot([stages[n] for n in names], showfliers=False)
            ax[1].set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
            ax[1].set_ylabel("ms per frame")
            ax[1].set_title("per stage (boxes: quartiles, whiskers 1.5 IQR)", fontsize=9)
        fig.tight_layout()
        fig.savefig(report / "latency.png", dpi=90)
        plt.close(fig)
        written.append(("latency.png", "latency per frame and per stage"))

    if compare and len(compare) > 1:
        fig, ax = plt.subplots(1, 2, figsize=(12, 4.4))
        n = len(compare)
        for j, (name, rs) in enumerate(compare.items()):
            rows = binned_recall(rs, "diameter_px", SIZE_BINS)
            if rows:
                _recall_axes(ax[0], rows, xlabel="ring diameter (px)", label=name, offset=(j - (n - 1) / 2) * 0.15,
                             counts=False)
        ax[0].legend(fontsize=8)
        names = list(compare)
        lat = [[r["ms"] for r in compare[nm] if r["ms"] is not None and np.isfinite(r["ms"])] for nm in names]
        keep = [(nm, v) for nm, v in zip(names, lat) if v]
        if keep:
            ax[1].boxplot([v for _, v in keep], showfliers=False)
            ax[1].set_xticks(range(1, len(keep) + 1), [nm for nm, _ in keep], rotation=20, ha="right", fontsize=8)
            ax[1].set_ylabel("latency per frame (ms)")
        fig.suptitle(f"detectors on the same frames: {title}")
        fig.tight_layout()
        fig.savefig(report / "compare.png", dpi=90)
        plt.close(fig)
        written.append(("compare.png", "detectors compared: recall by ring size and latency"))
    return written
