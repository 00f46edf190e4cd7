"""Other detectors in the benchmark: predictions read from a JSONL file, or a Python callable run frame by frame.

A predictions file has one JSON object per line::

    {"image": "images/000012.png", "detections": [{"center": [u, v], "score": 0.9}], "ms": 3.1}

``image`` is the frame's path as the dataset names it (relative to the dataset folder), an absolute path, or the
file name alone when that is unique in the dataset; ``detections`` may be empty; ``score`` and ``ms`` are optional.
The output of ``crossdet detect`` is such a file. A callable is called as ``f(image, camera, altitude_m)`` (the
gray frame, the dataset's camera or None, the true height above the board or None) and returns detections as dicts
with ``center``, objects with a ``center`` attribute, or ``(u, v)`` pairs.
"""

from __future__ import annotations

import importlib
import json
import math
import os
from pathlib import Path
from typing import Callable

__all__ = ["Predictions", "load_callable", "centers_of"]


def centers_of(found, *, where: str = "detections") -> list[tuple[float, float]]:
    """Pixel centres ``(u, v)`` of a detector's output (dicts with ``center``, objects with ``.center``, pairs)."""
    if found is None:
        return []
    if isinstance(found, (str, bytes, dict)) or not hasattr(found, "__iter__"):
        raise TypeError(f"{where}: expected a list of detections, got {type(found).__name__}")
    out = []
    for k, d in enumerate(found):
        c = d.get("center") if isinstance(d, dict) else getattr(d, "center", d)
        try:
            u, v = (float(x) for x in c)
        except (TypeError, ValueError):
            raise ValueError(f"{where}[{k}]: a detection needs a center (u, v), got {d!r}") from None
        if not (math.isfinite(u) and math.isfinite(v)):
            raise ValueError(f"{where}[{k}]: the center must be finite, got {(u, v)}")
        out.append((u, v))
    return out


class Predictions:
    """The detections of one detector on a dataset, read from a JSONL file (see the module docstring).

    Parameters
    ----------
    path : path
        The predictions file.
    dataset : path
        The dataset folder its ``image`` entries are relative to.

    Raises
    ------
    ValueError
        A line that is not a JSON object with ``image`` and ``detections``, or a frame listed twice; the message
        names the file and the line.
    """

    def __init__(self, path: str | os.PathLike, dataset: str | os.PathLike) -> None:
        self.path = Path(path)
        self.dataset = Path(dataset).resolve()
        if not self.path.is_file():
            raise FileNotFoundError(f"predictions file not found: {self.path}")
        self._by_path: dict[str, tuple[list[dict], float | None]] = {}
        self._by_name: dict[str, list[str]] = {}
        for n, line in enumerate(self.path.read_text(encoding="utf-8").splitlines(), 1):
            where = f"{self.path}, line {n}"
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{where}: torn or malformed JSON ({exc.msg})") from None
            if not isinstance(rec, dict) or "image" not in rec or "detections" not in rec:
                raise ValueError(f"{where}: expected an object with 'image' and 'detections'")
            centers = centers_of(rec["detections"], where=f"{where}: detections")
            dets = []
            for (u, v), d in zip(centers, rec["detections"]):
                sc = d.get("score") if isinstance(d, dict) else None
                if sc is not None and (isinstance(sc, bool) or not isinstance(sc, (int, float)) or not math.isfinite(sc)):
                    raise ValueError(f"{where}: a detection's score must be a number, got {sc!r}")
                dets.append({"center": [u, v]} if sc is None else {"center": [u, v], "score": float(sc)})
            ms = rec.get("ms")
            if ms is not None and (isinstance(ms, bool) or not isinstance(ms, (int, float)) or not ms >= 0):
                raise ValueError(f"{where}: ms must be a number >= 0, got {ms!r}")
            key = self._key(str(rec["image"]))
            if key in self._by_path:
                raise ValueError(f"{where}: a second line for {rec['image']}")
            self._by_path[key] = (dets, None if ms is None else float(ms))
            self._by_name.setdefault(Path(key).name, []).append(key)

    def _key(self, image: str) -> str:
        p = Path(image)
        if not p.is_absolute():
            inside = self.dataset / p
            p = inside if inside.exists() or not p.exists() else p
        return str(p.resolve())

    def __len__(self) -> int:
        return len(self._by_path)

    def get(self, image: str | os.PathLike) -> tuple[list[dict], float | None]:
        """``(detections, ms)`` for a frame of the dataset (``{"center": [u, v]}``, with ``score`` where given);
        ValueError naming the file if it has no line for it."""
        key = str(Path(image).resolve())
        if key in self._by_path:
            return self._by_path[key]
        same = self._by_name.get(Path(key).name, [])
        if len(same) == 1:
            return self._by_path[same[0]]
        raise ValueError(f"{self.path}: no predictions for {image}")


def load_callable(spec: str) -> Callable:
    """``"module:function"`` (or ``"module:object.method"``) -> the callable; ValueError naming what is missing."""
    if not isinstance(spec, str) or spec.count(":") != 1:
        raise ValueError(f"--detector must look like module:callable, got {spec!r}")
    mod_name, attr = spec.split(":")
    try:
        obj = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ValueError(f"--detector {spec}: cannot import {mod_name!r} ({exc})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"--detector {spec}: {mod_name!r} has no {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"--detector {spec}: {attr!r} is not callable")
    return obj
