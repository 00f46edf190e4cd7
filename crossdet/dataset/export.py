"""Merge shards; export labels to COCO (keypoint = pattern centre) and YOLO (box = ring ellipse bounds)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

from .generate import _atomic_write, read_labels

__all__ = ["merge", "export_coco", "export_yolo", "ellipse_bbox"]


def ellipse_bbox(e: dict) -> tuple[float, float, float, float]:
    """Axis-aligned bounds (x, y, w, h) of a ``{"center", "axes", "angle_deg"}`` ellipse (full axes)."""
    (cx, cy), (w, h), a = e["center"], e["axes"], np.radians(e["angle_deg"])
    hx = np.hypot(w / 2 * np.cos(a), h / 2 * np.sin(a))
    hy = np.hypot(w / 2 * np.sin(a), h / 2 * np.cos(a))
    return float(cx - hx), float(cy - hy), float(2 * hx), float(2 * hy)


def merge(parts: list[str | os.PathLike], out: str | os.PathLike) -> dict:
    """Join shard folders into one dataset, identical to a single-machine run of the same spec and seed."""
    out = Path(out)
    parts = [Path(p) for p in parts]
    if not parts:
        raise ValueError("merge needs at least one shard folder")
    manifests = []
    for p in parts:
        m = p / "manifest.json"
        if not m.exists():
            raise FileNotFoundError(f"{m} not found: is {p} a finished shard?")
        manifests.append(json.loads(m.read_text()))
    base = manifests[0]
    for p, m in zip(parts, manifests):
        if m["spec"] != base["spec"] or m["seed"] != base["seed"] or m["count"] != base["count"]:
            raise ValueError(f"{p}: a shard of another spec, seed or count than {parts[0]}")
    shards = sorted(m["shard"] for m in manifests)
    n = int(base["shard"].split("/")[1])
    want = sorted(f"{k}/{n}" for k in range(1, n + 1))
    if shards != want:
        raise ValueError(f"shards {shards} do not make a whole set; expected {want}")
    (out / "images").mkdir(parents=True, exist_ok=True)
    done: dict[int, dict] = {}
    for p in parts:
        for i, rec in read_labels(p).items():
            shutil.copyfile(p / rec["image"], out / rec["image"])
            done[i] = rec
    shutil.copyfile(parts[0] / "camera.yaml", out / "camera.yaml")
    lines = "".join(json.dumps(done[i], sort_keys=True) + "\n" for i in sorted(done))
    _atomic_write(out / "labels.jsonl", lines.encode())
    n_pos = sum(1 for r in done.values() if r["has_pattern"])
    manifest = dict(base, shard="1/1", images=len(done), positives=n_pos, negatives=len(done) - n_pos)
    _atomic_write(out / "manifest.json", (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode())
    return manifest


def _labels(dataset: Path) -> dict[int, dict]:
    labels = read_labels(dataset)
    if not labels:
        raise FileNotFoundError(f"no labels.jsonl in {dataset}")
    return labels


def export_coco(dataset: str | os.PathLike, path: str | os.PathLike | None = None) -> Path:
    """COCO keypoints JSON: one category ``landing_pattern`` with one keypoint ``center``."""
    dataset = Path(dataset)
    labels = _labels(dataset)
    images, anns = [], []
    for i in sorted(labels):
        rec = labels[i]
        images.append({"id": i, "file_name": rec["image"], "width": 0, "height": 0})
        if rec.get("center_px") and rec.get("has_pattern") and rec.get("ring_outer_ellipse"):
            x, y, w, h = ellipse_bbox(rec["ring_outer_ellipse"])
            u, v = rec["center_px"]
            anns.append({"id": len(anns) + 1, "image_id": i, "category_id": 1, "bbox": [x, y, w, h], "area": w * h,
                         "iscrowd": 0, "keypoints": [u, v, 2], "num_keypoints": 1,
                         "attributes": {"in_view": rec["in_view"], "height_above_board_m": rec["height_above_board_m"]}})
    cam = (dataset / "camera.yaml")
    if cam.exists():
        import fisheye

        c = fisheye.load_camera(cam)
        for im in images:
            im["width"], im["height"] = c.width, c.height
    coco = {"info": {"description": f"crossdet rendered dataset {dataset.name}"},
            "categories": [{"id": 1, "name": "landing_pattern", "keypoints": ["center"], "skeleton": []}],
            "images": images, "annotations": anns}
    out = Path(path) if path else dataset / "coco.json"
    _atomic_write(out, json.dumps(coco).encode())
    return out


def export_yolo(dataset: str | os.PathLike, path: str | os.PathLike | None = None) -> Path:
    """YOLO txt per image (``class cx cy w h`` normalised, box = ring ellipse bounds clipped to the image)."""
    dataset = Path(dataset)
    labels = _labels(dataset)
    import fisheye

    cam = fisheye.load_camera(dataset / "camera.yaml")
    W, H = cam.size
    out = Path(path) if path else dataset / "yolo"
    (out / "labels").mkdir(parents=True, exist_ok=True)
    for i in sorted(labels):
        rec = labels[i]
        lines = ""
        if rec.get("has_pattern") and rec.get("ring_outer_ellipse"):
            x, y, w, h = ellipse_bbox(rec["ring_outer_ellipse"])
            x0, y0, x1, y1 = max(0.0, x), max(0.0, y), min(float(W), x + w), min(float(H), y + h)
            if x1 > x0 and y1 > y0:
                lines = f"0 {(x0 + x1) / 2 / W:.6f} {(y0 + y1) / 2 / H:.6f} {(x1 - x0) / W:.6f} {(y1 - y0) / H:.6f}\n"
        (out / "labels" / f"{i:06d}.txt").write_text(lines)
    (out / "classes.txt").write_text("landing_pattern\n")
    return out
