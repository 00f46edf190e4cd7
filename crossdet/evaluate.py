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
from .detector.candidates import ellipse_points
from .detector import DetectorParams

__all__ = ["evaluate", "format_table", "compare_table", "ALT_BANDS", "RING_BANDS", "RING_WASHED_OUT_GRAY", "board_clipped",
           "ring_depth", "write_report"]

ALT_BANDS = ((0.0, 1.5), (1.5, 4.0), (4.0, 8.0), (8.0, 15.5))
SUN_BANDS = ((0.0, 30.0), (30.0, 60.0), (60.0, 90.0))
RING_BANDS = ((0.0, 8.0), (8.0, 12.0), (12.0, 16.0), (16.0, 20.0), (20.0, 30.0), (30.0, 1e9))


def board_clipped(gray: np.ndarray, outer_ellipse: dict, *, level: int = 255) -> float:
    """Share of saturated pixels on the board just outside the ring (1.1-1.4 ring radii).

    Auto exposure over dark ground (fresh asphalt) clips the white board; light from the
    clipped board then bleeds over a 1-2 px ring in the optics, which is where small
    rings become invisible. Reported so recall can be read with and without such frames.
    """
    vals = []
    for k in (1.1, 1.25, 1.4):
        x, y = _on_ellipse(outer_ellipse, k, 48)
        x = np.clip(np.rint(x), 0, gray.shape[1] - 1).astype(int)
        y = np.clip(np.rint(y), 0, gray.shape[0] - 1).astype(int)
        vals.append(gray[y, x])
    return float(np.mean(np.concatenate(vals) >= level))


def _on_ellipse(ellipse: dict, k: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points, evenly spaced in angle, on a label's ellipse scaled by ``k`` about its centre: (x, y)."""
    (cx, cy), (w, h), ang = ellipse["center"], ellipse["axes"], ellipse["angle_deg"]
    return ellipse_points(((cx, cy), (k * w, k * h), ang), n).T


#: a labelled ring less than this many gray levels darker than the board beside it is washed out of the image
RING_WASHED_OUT_GRAY = 3.0


def ring_depth(gray: np.ndarray, outer_ellipse: dict) -> float:
    """How much darker the labelled ring is than the board just outside it, in gray levels (median over 90
    directions); NaN when no direction is in the image.

    In each direction the ring is the darkest bilinear sample from 0.9 to 1.04 of the outer ellipse (the ink of
    any ring width, and a label a few hundredths off), the board the median of samples at 1.12-1.24 (the white
    margin every pattern has between ring and board edge). A thin ring on a clipped board can be under a gray level
    deep: no detector can find it there (``RING_WASHED_OUT_GRAY``).
    """
    img = np.asarray(gray, np.float32)
    scales = [*np.linspace(0.9, 1.04, 8), 1.12, 1.18, 1.24]
    xy = [_on_ellipse(outer_ellipse, k, 90) for k in scales]  # one bilinear pass over every ring of samples
    x = np.array([p[0] for p in xy], np.float32)
    y = np.array([p[1] for p in xy], np.float32)
    s = cv2.remap(img, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    ring = s[:8].min(axis=0)  # NaN where any sample is off the image
    board = np.median(s[8:], axis=0)
    depth = board - ring
    depth = depth[np.isfinite(depth)]
    return float(np.median(depth)) if len(depth) else float("nan")


LABEL_KEYS = ("image", "has_pattern", "height_above_board_m", "sun_elevation_deg")  #: what evaluation reads


def read_label_lines(path: Path) -> list[dict]:
    """The records of a ``labels.jsonl``, checked before any is used: every line one JSON object with
    :data:`LABEL_KEYS`, its image inside the dataset folder; a ValueError names the file and the line otherwise."""
    root = path.parent.resolve()
    out = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        where = f"{path}, line {n}"
        if not line.strip():
            raise ValueError(f"{where}: blank line")
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where}: torn or malformed JSON ({exc.msg})") from None
        if not isinstance(rec, dict):
            raise ValueError(f"{where}: expected a JSON object, got {type(rec).__name__}")
        missing = [k for k in LABEL_KEYS if k not in rec]
        if missing:
            raise ValueError(f"{where}: missing key {missing[0]!r}")
        if not isinstance(rec["image"], str) or not (root / rec["image"]).resolve().is_relative_to(root):
            raise ValueError(f"{where}: image {rec['image']!r} is outside the dataset folder {root}")
        out.append(rec)
    return out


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
    camera = None
    for rec in read_label_lines(labels):
        c = rec.get("center_px")
        pos = bool(rec.get("has_pattern")) and c is not None and rec.get("in_view") != "none"
        beside = None
        if rec.get("has_pattern") and c is None and rec.get("in_view") == "partial" and "T_world_camera" in rec:
            # part of the pattern in view, its centre just off the frame: not a frame without the pattern
            if camera is None:
                camera = fisheye.load_camera(dataset / "camera.yaml")
            p_cam = np.linalg.solve(np.asarray(rec["T_world_camera"], float), [*rec["board_center_world"], 1.0])[:3]
            beside = camera.project(p_cam[None])[0]
        d = rec.get("ring_diameter_px") or 0.0
        h = rec["height_above_board_m"]
        band = next((f"{lo:g}-{hi:g} m" for lo, hi in ALT_BANDS if lo <= h < hi), ">15 m")
        el = rec["sun_elevation_deg"]
        sun = next(f"sun {lo:g}-{hi:g}" for lo, hi in SUN_BANDS if lo <= el <= hi)
        ring = next((f"ring {lo:g}-{hi:g} px" if hi < 1e9 else f"ring >= {lo:g} px" for lo, hi in RING_BANDS if lo <= d < hi), None)
        groups = {"altitude": band, "sun": sun, "shadow": "shadow on pattern" if rec.get("shadow_on_pattern", 0) > 0.01 else "no shadow",
                  "ground": rec.get("ground", "?"), "view": rec.get("in_view")}
        if pos and ring is not None:
            groups["ring"] = ring
        if pos:  # the target bands
            view = rec.get("in_view")
            target = ("ring cut by the border" if view == "partial" else "whole ring >= 12 px" if d >= 12
                      else "whole ring 8-12 px" if d >= 8 else None)
            if target is not None:
                groups["target"] = target
        yield dataset / rec["image"], {"center": c if pos else None, "tol": max(3.0, 0.15 * d) if pos else None,
                                        "positive": pos, "groups": groups, "diameter": d, "height": h,
                                        "outer_ellipse": rec.get("ring_outer_ellipse") if pos else None,
                                        "pattern": rec.get("pattern_spec"),
                                        "beside": None if beside is None or not np.isfinite(beside).all() else
                                        (beside, max(3.0, 0.15 * d))}


def dataset_pattern(items) -> fisheye.PatternSpec | None:
    """The pattern a labelled set shows (its labels' ``pattern_spec``), None when its labels do not say (then
    MBZIRC's). A set that mixes patterns needs one named (``evaluate(pattern=...)``, ``--pattern``)."""
    seen = {json.dumps(t["pattern"], sort_keys=True) for _, t in items if t.get("pattern")}
    if len(seen) > 1:
        raise ValueError(f"the labels show {len(seen)} different patterns; name the one to look for (--pattern)")
    return fisheye.PatternSpec.from_dict(json.loads(seen.pop())) if seen else None


def _match(found_centers, truth) -> tuple[bool, float | None, int]:
    """One-to-one: the first centre within tolerance is the hit, every other one a false positive.

    A pattern in view whose centre lies just off the frame (``truth["beside"]``: its projected centre and
    tolerance) is neither: one detection within tolerance of that centre is not counted."""
    hit, err, fp = False, None, 0
    beside = truth.get("beside")
    for c in found_centers:
        if truth["positive"] and not hit:
            e = float(np.hypot(c[0] - truth["center"][0], c[1] - truth["center"][1]))
            if e <= truth["tol"]:
                hit, err = True, e
                continue
        if beside is not None and np.hypot(c[0] - beside[0][0], c[1] - beside[0][1]) <= beside[1]:
            beside = None
            continue
        fp += 1
    return hit, err, fp


class _Baselines:
    """Ellipse-only detector (our stages 1-2 plus the ring contrast check, no cross) and ArUco AprilTag 36h11."""

    def __init__(self, det: Detector) -> None:
        self.det = det
        self.aruco = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11),
                                             cv2.aruco.DetectorParameters())

    def ellipse_only(self, gray: np.ndarray) -> list:
        from .detector.candidates import ring_candidates
        from .detector.threshold import pyramid, threshold

        pyr = pyramid(gray, self.det.params.pyramid_levels)
        cands = []
        for L, g in enumerate(pyr):
            cands += ring_candidates(threshold(g, self.det.params, prefilter=L == 0), L, self.det.params)
        cands.sort(key=lambda c: -c.major_px)
        out = []
        for c in cands:
            x, y = c.ellipse[0]
            if all(np.hypot(x - o[0], y - o[1]) > 0.5 * c.major_px for o in out):
                out.append((x, y))
        return out

    def run(self, gray: np.ndarray, truth: dict) -> dict:
        t0 = time.perf_counter()
        centers = self.ellipse_only(gray)
        t1 = time.perf_counter()
        self.aruco.detectMarkers(gray)
        t2 = time.perf_counter()
        hit, err, fp = _match(centers, truth)
        return {"hit": hit, "error_px": err, "false_positives": fp, "ms": (t1 - t0) * 1000, "aruco_ms": (t2 - t1) * 1000}


def evaluate(dataset: str | os.PathLike, *, fmt: str = "labels", variants=None, camera: fisheye.CameraModel | None = None,
             progress: bool = True, limit: int | None = None, baselines: bool = False,
             use_altitude: bool = False, predictions: str | os.PathLike | None = None,
             detector=None, pattern: fisheye.PatternSpec | str | None = None) -> list[dict]:
    """Run the detector (ours, or another) on every frame of a dataset; one result record per frame.

    Parameters
    ----------
    dataset : path
        A generated dataset folder (``labels.jsonl``) or a CMU folder (``fmt="cmu"``).
    fmt : {"labels", "cmu"}
    variants : list of str, optional
        Allowed verification variants; one name forces that variant at every size.
    camera : fisheye.CameraModel, optional
        Default: the dataset's ``camera.yaml`` (labels) or none (cmu).
    baselines : bool
        Also run the ellipse-only baseline and ArUco's AprilTag detector on each frame.
    use_altitude : bool
        Pass the label's height above the board as ``altitude_m`` (as flight code with a
        rangefinder would), so only the matching threshold scales are searched.
    predictions : path, optional
        Score another detector's detections from a JSONL file instead (:class:`crossdet.external.Predictions`);
        its ``ms`` are reported as given.
    detector : callable, optional
        Score another detector called as ``detector(image, camera, altitude_m)``, timed as ours is (one
        OpenCV thread, after a first call on the first frame, the same frames).
    pattern : fisheye.PatternSpec or str, optional
        The pattern our detector looks for; default: the one the labels show (``pattern_spec``), else MBZIRC's.

    Returns
    -------
    list of dict
        ``hit``, ``error_px``, ``false_positives``, ``ms``, ``stages_ms``, ``variant``, ``groups``, ``detections``
        (and ``baseline`` with ``baselines=True``).
    """
    cv2.setNumThreads(1)
    dataset = Path(dataset)
    if predictions is not None and detector is not None:
        raise ValueError("give predictions or detector, not both")
    if detector is not None and not callable(detector):
        raise TypeError(f"detector must be callable, got {type(detector).__name__}")
    if fmt == "labels" and camera is None and (dataset / "camera.yaml").exists():
        camera = fisheye.load_camera(dataset / "camera.yaml")
    items = list(_load(dataset, fmt))[:limit]
    preds = None
    if predictions is not None:
        from .external import Predictions

        preds = Predictions(predictions, dataset)
        missing = [str(p) for p, _ in items if _no_prediction(preds, p)]
        if missing:
            raise ValueError(f"{predictions}: no predictions for {len(missing)} of {len(items)} frames "
                             f"(first: {missing[0]})")
    ours = preds is None and detector is None
    params = DetectorParams() if not variants else DetectorParams(variants=tuple(variants))
    det = Detector(camera, params, pattern=dataset_pattern(items) if pattern is None else pattern)
    base = _Baselines(det) if baselines else None
    if items and preds is None:  # compiled kernels load on first use: warm up so the first frames' latency is not an outlier
        first = cv2.imread(str(items[0][0]), cv2.IMREAD_GRAYSCALE)
        if ours:
            det.warmup()
            if first is not None:
                det.detect(first)
        elif first is not None:
            detector(first, camera, items[0][1].get("height") if use_altitude else None)
    from tqdm import tqdm

    from .external import centers_of

    out = []
    for path, truth in tqdm(items, desc=f"eval {dataset.name}", unit="img", disable=not progress):
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ValueError(f"cannot read image {path}")
        tm: dict = {}
        alt = truth.get("height") if use_altitude else None
        found, stage, variant = [], None, None
        if preds is not None:
            dets, ms = preds.get(path)
            ms = float("nan") if ms is None else ms
            centers = [d["center"] for d in dets]
        elif detector is not None:
            t0 = time.perf_counter()
            got = detector(img, camera, alt)
            ms = (time.perf_counter() - t0) * 1000
            centers = centers_of(got, where=f"detector on {path}")
            scores = [d.get("score") if isinstance(d, dict) else getattr(d, "score", None) for d in got]
            dets = [{"center": [u, v]} if s is None else {"center": [u, v], "score": float(s)}
                    for (u, v), s in zip(centers, scores)]
        else:
            t0 = time.perf_counter()
            found = det.detect(img, altitude_m=alt, timings=tm)
            ms = (time.perf_counter() - t0) * 1000
            centers = [d.center for d in found]
            dets = [d.to_dict() for d in found]
            stage, variant = (found[0].stage, found[0].variant) if found else (None, None)
        hit, err, fp = _match(centers, truth)
        groups = dict(truth["groups"])
        if truth.get("outer_ellipse"):
            groups["board"] = "board clipped" if board_clipped(img, truth["outer_ellipse"]) >= 0.5 else "board not clipped"
            depth = ring_depth(img, truth["outer_ellipse"])
            if np.isfinite(depth):
                groups["ink"] = "ring washed out" if depth < RING_WASHED_OUT_GRAY else "ring visible"
        rec = {"image": str(path), "positive": truth["positive"], "hit": hit, "error_px": err, "false_positives": fp,
               "ms": ms, "stages_ms": {k: v * 1000 for k, v in tm.items() if k not in ("candidates_n", "budget")},
               "work": tm["budget"]["work"] if ours else None, "stage": stage,
               "variant": variant, "groups": groups, "truth": truth["center"],
               "diameter_px": truth.get("diameter"), "height_m": truth.get("height"),
               "off_axis_deg": _off_axis(camera, truth["center"]), "detections": dets,
               "_truth": _plain_truth(truth)}
        if base is not None:
            rec["baseline"] = base.run(img, truth)
        out.append(rec)
    return out


def _off_axis(camera, center) -> float | None:
    if camera is None or center is None:
        return None
    a = float(camera.off_axis_deg(np.array([center], float))[0])
    return a if np.isfinite(a) else None


def _plain_truth(truth: dict) -> dict:
    """What :func:`_match` needs of a frame's truth, in plain JSON (the report re-matches at each score)."""
    b = truth.get("beside")
    return {"center": None if truth["center"] is None else [float(v) for v in truth["center"]],
            "tol": truth["tol"], "positive": bool(truth["positive"]),
            "beside": None if b is None else [[float(b[0][0]), float(b[0][1])], float(b[1])]}


def _no_prediction(preds, path) -> bool:
    try:
        preds.get(path)
    except ValueError:
        return True
    return False


def compare_table(named: dict[str, list[dict]], *, title: str = "") -> str:
    """One row per detector, on the same frames: the table ``crossdet eval`` prints when several are evaluated."""
    head = ("| detector               |  pos |  neg | recall | prec.  | FP/1000 neg | err px med / p95 | ms med / p95 |\n"
            "|------------------------|------|------|--------|--------|-------------|------------------|--------------|")
    rows = [_row(name, rs) for name, rs in named.items()]
    return "\n".join(([f"### {title}"] if title else []) + [head] + rows)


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
    ms = [r["ms"] for r in rs if r["ms"] is not None and np.isfinite(r["ms"])]
    t = f"{np.median(ms):5.2f} / {np.percentile(ms, 95):5.2f}" if ms else "      -      "
    return f"| {name:<22} | {len(pos):4d} | {len(neg):4d} | {recall} | {prec} | {fp_neg} | {e} | {t} |"


def _natural(value) -> tuple:
    """Sort key that orders "ring 8-12 px" before "ring 12-16 px"."""
    import re

    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(value)))


def format_table(results: list[dict], *, title: str = "", groups=None) -> str:
    """Markdown table: overall, then each grouping key (``groups`` limits which), each variant, baselines."""
    head = ("| group                  |  pos |  neg | recall | prec.  | FP/1000 neg | err px med / p95 | ms med / p95 |\n"
            "|------------------------|------|------|--------|--------|-------------|------------------|--------------|")
    lines = [f"### {title}" if title else "", head, _row("all", results)]
    keys = sorted({k for r in results for k in r["groups"]} if groups is None else groups)
    for k in keys:
        for v in sorted({r["groups"].get(k) for r in results if k in r["groups"]}, key=_natural):
            lines.append(_row(f"{k}: {v}", [r for r in results if r["groups"].get(k) == v]))
    for v in ("closing", "thinning", "lines"):
        sel = [r for r in results if r["variant"] == v]
        if sel:
            lines.append(_row(f"variant: {v}", sel))
    if results and "baseline" in results[0]:
        b = [dict(r, **r["baseline"], stages_ms={}) for r in results]
        lines.append(_row("baseline: ellipse only", b))
        am = [r["baseline"]["aruco_ms"] for r in results]
        lines.append(f"| reference: ArUco AprilTag 36h11 latency (same frames) | | | | | | | "
                     f"{np.median(am):5.2f} / {np.percentile(am, 95):5.2f} |")
    stages = {}
    for r in results:
        for k, v in r["stages_ms"].items():
            stages.setdefault(k, []).append(v)
    if stages:
        lines.append("")
        lines.append("stage ms (median / p95): " + ", ".join(
            f"{k} {np.median(v):.2f} / {np.percentile(v, 95):.2f}" for k, v in stages.items()))
    return "\n".join(x for x in lines if x is not None)


def _sheets(results: list[dict], report: Path) -> list[str]:
    """Contact sheets: the worst misses (largest rings missed) and all false positives."""
    from .draw import draw_detections, tile

    written = []
    misses = sorted([r for r in results if r["positive"] and not r["hit"]], key=lambda r: -(r.get("diameter_px") or 0))[:16]
    fps = [r for r in results if r["false_positives"]][:32]
    for name, rs in (("gallery_misses.png", misses), ("gallery_false_positives.png", fps)):
        tiles = []
        for r in rs:
            img = cv2.imread(r["image"], cv2.IMREAD_GRAYSCALE)
            if img is None:
                continue
            cap = f"{Path(r['image']).name} d={r.get('diameter_px') or 0:.0f}px"
            tiles.append(draw_detections(img, r["detections"], truth=r.get("truth"), caption=cap))
        if tiles:
            tile(tiles, report / name)
            written.append(name)
    return written


def write_report(results: list[dict], report: str | os.PathLike, *, title: str, per_variant: dict | None = None,
                 compare: dict[str, list[dict]] | None = None) -> Path:
    """report.md, results.jsonl, the figures of :mod:`crossdet.plots` and galleries of the worst misses and all
    false positives (label in green, detections in red); ``compare`` adds a figure of several detectors."""
    from .plots import write_figures

    report = Path(report)
    report.mkdir(parents=True, exist_ok=True)
    with open(report / "results.jsonl", "w") as f:
        for r in results:
            f.write(json.dumps(r) + "\n")
    md = [f"# {title}", "", format_table(results), ""]
    if compare and len(compare) > 1:
        md += [compare_table(compare, title="detectors compared on the same frames"), ""]
    for name, caption in write_figures(results, report, title=title, match=_match, compare=compare):
        md += [f"![{caption}]({name})", ""]
    for name in _sheets(results, report):
        md += [f"![{name}]({name})", ""]
    if per_variant:
        for v, rs in per_variant.items():
            md += [format_table(rs, title=f"forced variant: {v}", groups=("altitude",)), ""]
    (report / "report.md").write_text("\n".join(md))
    return report / "report.md"
