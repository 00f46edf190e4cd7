"""Detection rate and latency: match detections to ground truth, tabulate by altitude/sun/shadow/ground/variant."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import cv2
import numpy as np

import fisheye

from .detector import Detector
from .params import DetectorParams

__all__ = ["evaluate", "format_table", "ALT_BANDS", "write_report"]

ALT_BANDS = ((0.0, 1.5), (1.5, 4.0), (4.0, 8.0), (8.0, 15.5))
SUN_BANDS = ((0.0, 30.0), (30.0, 60.0), (60.0, 90.0))


def _load(dataset: Path, fmt: str):
    """Yield (image path, truth dict) where truth has center, tol, positive, and grouping keys."""
    if fmt == "cmu":
        from .cmu import read_cmu

        for s in read_cmu(dataset):
            tol = max(5.0, 0.2 * min(s.size)) if s.has_target else None
            yield s.image, {"center": s.center, "tol": tol, "positive": s.has_target, "groups": {"set": s.image.parent.name}}
        return
    labels = dataset / "labels.jsonl"
    if not labels.exists():
        raise FileNotFoundError(f"{labels} not found (generate the dataset first, or use --format cmu)")
    for line in labels.read_text().splitlines():
        rec = json.loads(line)
        c = rec.get("center_px")
        pos = bool(rec.get("has_pattern")) and c is not None and rec.get("in_view") != "none"
        d = rec.get("ring_diameter_px") or 0.0
        h = rec["height_above_board_m"]
        band = next((f"{lo:g}-{hi:g} m" for lo, hi in ALT_BANDS if lo <= h < hi), ">15 m")
        el = rec["sun_elevation_deg"]
        sun = next(f"sun {lo:g}-{hi:g}" for lo, hi in SUN_BANDS if lo <= el <= hi)
        groups = {"altitude": band, "sun": sun, "shadow": "shadow on pattern" if rec.get("shadow_on_pattern", 0) > 0.01 else "no shadow",
                  "ground": rec.get("ground", "?"), "view": rec.get("in_view")}
        yield dataset / rec["image"], {"center": c if pos else None, "tol": max(3.0, 0.15 * d) if pos else None,
                                        "positive": pos, "groups": groups, "diameter": d, "height": h}


def evaluate(dataset: str | os.PathLike, *, fmt: str = "labels", variants=None, camera: fisheye.CameraModel | None = None,
             progress: bool = True, limit: int | None = None) -> list[dict]:
    """Run the detector on every frame of a dataset; one result record per frame."""
    cv2.setNumThreads(1)
    dataset = Path(dataset)
    if fmt == "labels" and camera is None and (dataset / "camera.yaml").exists():
        camera = fisheye.load_camera(dataset / "camera.yaml")
    params = DetectorParams() if not variants else DetectorParams(variants=tuple(variants))
    det = Detector(camera, params)
    items = list(_load(dataset, fmt))[:limit]
    from tqdm import tqdm

    out = []
    for path, truth in tqdm(items, desc=f"eval {dataset.name}", unit="img", disable=not progress):
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ValueError(f"cannot read image {path}")
        tm: dict = {}
        t0 = time.perf_counter()
        found = det.detect(img, timings=tm)
        ms = (time.perf_counter() - t0) * 1000
        hit, err, fp = False, None, 0
        for d in found:
            if truth["positive"] and not hit:
                e = float(np.hypot(d.center[0] - truth["center"][0], d.center[1] - truth["center"][1]))
                if e <= truth["tol"]:
                    hit, err = True, e
                    continue
            fp += 1
        out.append({"image": str(path), "positive": truth["positive"], "hit": hit, "error_px": err, "false_positives": fp,
                    "ms": ms, "stages_ms": {k: v * 1000 for k, v in tm.items() if k != "candidates_n"},
                    "variant": found[0].variant if found else None, "groups": truth["groups"],
                    "diameter_px": truth.get("diameter"), "detections": [d.to_dict() for d in found]})
    return out


def _row(name: str, rs: list[dict]) -> str:
    pos = [r for r in rs if r["positive"]]
    neg = [r for r in rs if not r["positive"]]
    hits = sum(r["hit"] for r in pos)
    fps = sum(r["false_positives"] for r in rs)
    recall = f"{100 * hits / len(pos):5.1f}%" if pos else "   - "
    prec = f"{100 * hits / (hits + fps):5.1f}%" if hits + fps else "   - "
    fp_neg = f"{1000 * sum(r['false_positives'] > 0 for r in neg) / len(neg):6.1f}" if neg else "    - "
    errs = [r["error_px"] for r in pos if r["hit"]]
    e = f"{np.median(errs):5.2f} / {np.percentile(errs, 95):5.2f}" if errs else "     -       "
    ms = [r["ms"] for r in rs]
    return (f"| {name:<22} | {len(pos):4d} | {len(neg):4d} | {recall} | {prec} | {fp_neg} | {e} | "
            f"{np.median(ms):5.2f} / {np.percentile(ms, 95):5.2f} |")


def format_table(results: list[dict], *, title: str = "") -> str:
    """Markdown table: overall, then each grouping key."""
    head = ("| group                  |  pos |  neg | recall | prec.  | FP/1000 neg | err px med / p95 | ms med / p95 |\n"
            "|------------------------|------|------|--------|--------|-------------|------------------|--------------|")
    lines = [f"### {title}" if title else "", head, _row("all", results)]
    keys = sorted({k for r in results for k in r["groups"]})
    for k in keys:
        for v in sorted({r["groups"].get(k) for r in results if k in r["groups"]}, key=str):
            lines.append(_row(f"{k}: {v}", [r for r in results if r["groups"].get(k) == v]))
    for v in ("closing", "thinning", "lines"):
        sel = [r for r in results if r["variant"] == v]
        if sel:
            lines.append(_row(f"variant: {v}", sel))
    return "\n".join(x for x in lines if x is not None)


def write_report(results: list[dict], report: str | os.PathLike, *, title: str) -> Path:
    """report.md, results.jsonl and PNG plots (recall vs altitude/size, latency histogram)."""
    report = Path(report)
    report.mkdir(parents=True, exist_ok=True)
    with open(report / "results.jsonl", "w") as f:
        for r in results:
            f.write(json.dumps(r) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    pos = [r for r in results if r["positive"] and r.get("diameter_px")]
    if pos:
        d = np.array([r["diameter_px"] for r in pos])
        h = np.array([r["hit"] for r in pos], float)
        bins = np.array([0, 8, 12, 16, 20, 30, 50, 100, 150, 300, 2000])
        idx = np.digitize(d, bins) - 1
        xs, ys = [], []
        for b in range(len(bins) - 1):
            if np.any(idx == b):
                xs.append(f"{bins[b]}-{bins[b + 1]}")
                ys.append(100 * h[idx == b].mean())
        ax[0].bar(xs, ys)
        ax[0].set_ylabel("recall %")
        ax[0].set_xlabel("ring diameter px")
        ax[0].tick_params(axis="x", rotation=45)
        e = [(r["diameter_px"], r["error_px"]) for r in pos if r["hit"]]
        if e:
            ax[2].scatter(*zip(*e), s=6)
            ax[2].set_xscale("log")
            ax[2].set_xlabel("ring diameter px")
            ax[2].set_ylabel("centre error px")
    ax[1].hist([r["ms"] for r in results], bins=40)
    ax[1].set_xlabel("latency ms (one thread)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(report / "plots.png", dpi=90)
    plt.close(fig)
    (report / "report.md").write_text(f"# {title}\n\n{format_table(results)}\n\n![plots](plots.png)\n")
    return report / "report.md"
