"""Merge shards; export labels to COCO keypoints and the Ultralytics YOLO layout (the same clipped box)."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import numpy as np

from .generate import _atomic_write, read_labels

__all__ = ["merge", "export_coco", "export_yolo", "ellipse_bbox", "pattern_box", "split_of", "CENTER_SIGMA"]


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


#: COCO keypoint sigma of the pattern's centre, in OKS units (about 0.5 % of the box scale; a person's hip is
#: 0.107): ``COCOeval(..., "keypoints")`` with ``params.kpt_oks_sigmas = np.array(category["sigmas"])``
CENTER_SIGMA = 0.05


def pattern_box(rec: dict, width: int, height: int) -> tuple[float, float, float, float] | None:
    """The exported box of a label: the ring's outer ellipse bounds clipped to the image (x, y, w, h), the same
    box in COCO and YOLO; None when no part of the ring is in the image."""
    if not (rec.get("has_pattern") and rec.get("ring_outer_ellipse")):
        return None
    x, y, w, h = ellipse_bbox(rec["ring_outer_ellipse"])
    x0, y0, x1, y1 = max(0.0, x), max(0.0, y), min(float(width), x + w), min(float(height), y + h)
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1 - x0, y1 - y0


def _center_keypoint(rec: dict) -> tuple[float, float, int]:
    """(u, v, visibility): 2 where the centre is in the image, (0, 0, 0) for a ring whose centre is cut off."""
    c = rec.get("center_px")
    return (float(c[0]), float(c[1]), 2) if c is not None else (0.0, 0.0, 0)


def _camera_size(dataset: Path) -> tuple[int, int]:
    import fisheye

    cam = dataset / "camera.yaml"
    if not cam.exists():
        raise FileNotFoundError(f"{cam} not found: the export needs the image size")
    return fisheye.load_camera(cam).size


def export_coco(dataset: str | os.PathLike, path: str | os.PathLike | None = None) -> Path:
    """COCO keypoints JSON: one category ``landing_pattern`` with one keypoint ``center``.

    Every frame with any part of the ring in view has an annotation: its box is :func:`pattern_box` (clipped to the
    image, as in the YOLO export), its keypoint the centre with visibility 2, or (0, 0, 0) when the centre is cut
    off. The category carries ``sigmas`` for keypoint evaluation (:data:`CENTER_SIGMA`).
    """
    dataset = Path(dataset)
    labels = _labels(dataset)
    W, H = _camera_size(dataset)
    images, anns = [], []
    for i in sorted(labels):
        rec = labels[i]
        images.append({"id": i, "file_name": rec["image"], "width": W, "height": H})
        box = pattern_box(rec, W, H)
        if box is None:
            continue
        u, v, vis = _center_keypoint(rec)
        x, y, w, h = box
        anns.append({"id": len(anns) + 1, "image_id": i, "category_id": 1, "bbox": [x, y, w, h], "area": w * h,
                     "iscrowd": 0, "keypoints": [u, v, vis], "num_keypoints": int(vis > 0),
                     "attributes": {"in_view": rec["in_view"], "height_above_board_m": rec["height_above_board_m"]}})
    coco = {"info": {"description": f"crossdet rendered dataset {dataset.name}"},
            "categories": [{"id": 1, "name": "landing_pattern", "supercategory": "landing_pattern",
                            "keypoints": ["center"], "skeleton": [], "sigmas": [CENTER_SIGMA]}],
            "images": images, "annotations": anns}
    out = Path(path) if path else dataset / "coco.json"
    _atomic_write(out, json.dumps(coco).encode())
    return out


def split_of(index: int, val_fraction: float) -> str:
    """Frame ``index``'s split, spread evenly over the indices: ``val`` where ``floor((i + 1) f)`` steps up
    (f = 0.2: frames 4, 9, 14, ...)."""
    return "val" if math.floor((index + 1) * val_fraction) > math.floor(index * val_fraction) else "train"


def _place(src: Path, dst: Path) -> None:
    """The image in the export: a hard link (no copy) where the file system allows it, else a copy."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    if dst.exists():
        dst.unlink()
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


def export_yolo(dataset: str | os.PathLike, path: str | os.PathLike | None = None, *, val_fraction: float = 0.2,
                pose: bool = False) -> Path:
    """The Ultralytics layout: ``images/{train,val}``, ``labels/{train,val}`` and ``data.yaml``.

    Parameters
    ----------
    dataset : path
        A generated dataset folder.
    path : path, optional
        The export's folder (default ``DATASET/yolo``); it must not hold anything but an earlier export.
    val_fraction : float, optional
        Share of the frames in the ``val`` split (by index: the same frames whatever the worker count).
    pose : bool, optional
        Also write the centre as a keypoint (``kpt_shape: [1, 3]``, for YOLO pose models).

    Returns
    -------
    Path
        The ``data.yaml`` file. Each label line is ``0 cx cy w h`` (normalised :func:`pattern_box`), with
        ``u v visibility`` after it for ``pose``; frames without the ring have an empty label file.
    """
    import yaml

    dataset = Path(dataset)
    if isinstance(val_fraction, bool) or not isinstance(val_fraction, (int, float)) or not 0 <= val_fraction < 1:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction!r}")
    labels = _labels(dataset)
    W, H = _camera_size(dataset)
    out = Path(path) if path else dataset / "yolo"
    if out.exists() and any(out.iterdir()) and not (out / "data.yaml").exists():
        raise ValueError(f"--output {out}: the folder is not empty and holds no YOLO export; choose another")
    for i in sorted(labels):
        rec = labels[i]
        split = split_of(i, val_fraction)
        src = dataset / rec["image"]
        name = Path(rec["image"]).stem
        _place(src, out / "images" / split / src.name)
        box = pattern_box(rec, W, H)
        line = ""
        if box is not None:
            x, y, w, h = box
            line = f"0 {(x + w / 2) / W:.6f} {(y + h / 2) / H:.6f} {w / W:.6f} {h / H:.6f}"
            if pose:
                u, v, vis = _center_keypoint(rec)
                line += f" {u / W:.6f} {v / H:.6f} {vis}"
            line += "\n"
        (out / "labels" / split).mkdir(parents=True, exist_ok=True)
        (out / "labels" / split / f"{name}.txt").write_text(line)
    data = {"path": str(out.resolve()), "train": "images/train", "val": "images/val", "names": {0: "landing_pattern"}}
    if pose:
        data["kpt_shape"] = [1, 3]
        data["flip_idx"] = [0]
    _atomic_write(out / "data.yaml", yaml.safe_dump(data, sort_keys=False).encode())
    return out / "data.yaml"
