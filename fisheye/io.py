"""Camera file loaders and writers.

Formats read by :func:`load_camera` (detected from the content):

* ROS ``camera_info`` YAML (``distortion_model: equidistant`` -> KannalaBrandt,
  ``plumb_bob`` / ``rational_polynomial``-free radtan -> Pinhole);
* Kalibr camchain YAML (``cam0: {camera_model: pinhole, distortion_model:
  equidistant | radtan, intrinsics, distortion_coeffs, resolution}``);
* OpenCV ``cv::FileStorage`` YAML or JSON (``camera_matrix``,
  ``distortion_coefficients``, ``image_width``, ``image_height`` and a model
  key: ``distortion_model``, ``camera_model`` or ``model``, or ``fisheye: 1``);
* the project's own JSON (``{"format": "crossdet-camera", ...}``).
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import yaml

from ._base import CameraModel
from .kannala_brandt import KannalaBrandt
from .pinhole import Pinhole

__all__ = ["load_camera", "save_camera", "camera_from_dict", "FORMATS"]

FORMATS = ("crossdet", "ros", "kalibr", "opencv-yaml", "opencv-json")

_FISHEYE = {"equidistant", "fisheye", "kannala_brandt", "kannala-brandt", "kb", "kb4"}
_PINHOLE = {"plumb_bob", "radtan", "pinhole", "radial-tangential", "brown"}


class _Ctx:
    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, field: str, msg: str) -> ValueError:
        return ValueError(f"{self.path}: field '{field}': {msg}")

    def get(self, d: dict, key: str, field: str | None = None):
        if not isinstance(d, dict) or key not in d:
            raise self.fail(field or key, "missing")
        return d[key]

    def numbers(self, value, field: str, count: int | tuple[int, ...]) -> np.ndarray:
        if isinstance(value, dict):  # {rows, cols, data} (ROS and OpenCV)
            value = self.get(value, "data", f"{field}.data")
        try:
            arr = np.asarray(value, dtype=np.float64).ravel()
        except (TypeError, ValueError):
            raise self.fail(field, f"expected numbers, got {value!r}") from None
        counts = (count,) if isinstance(count, int) else count
        if arr.size not in counts:
            want = " or ".join(str(c) for c in counts)
            raise self.fail(field, f"expected {want} values, got {arr.size}")
        if not np.all(np.isfinite(arr)):
            raise self.fail(field, f"contains NaN or infinite values: {arr.tolist()}")
        return arr

    def matrix3(self, value, field: str) -> np.ndarray:
        if isinstance(value, dict):
            rows, cols = value.get("rows", 3), value.get("cols", 3)
            if (rows, cols) != (3, 3):
                raise self.fail(field, f"expected a 3x3 matrix, got {rows}x{cols}")
        K = self.numbers(value, field, 9).reshape(3, 3)
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise self.fail(field, f"focal lengths must be positive, got fx={K[0, 0]}, fy={K[1, 1]}")
        return K

    def size(self, w, h, field: str) -> tuple[int, int]:
        try:
            wi, hi = int(w), int(h)
        except (TypeError, ValueError):
            raise self.fail(field, f"image size must be integers, got {w!r} x {h!r}") from None
        if wi <= 0 or hi <= 0 or wi != w or hi != h:
            raise self.fail(field, f"image size must be positive integers, got {w!r} x {h!r}")
        return wi, hi

    def build(self, model: str, K: np.ndarray, D: np.ndarray, size, field: str) -> CameraModel:
        m = str(model).strip().lower()
        try:
            if m in _FISHEYE:
                if D.size != 4:
                    raise self.fail(field, f"equidistant/fisheye needs 4 coefficients, got {D.size}")
                return KannalaBrandt(K, D, size)
            if m in _PINHOLE:
                if D.size not in (4, 5):
                    raise self.fail(field, f"plumb_bob/radtan needs 4 or 5 coefficients, got {D.size}")
                return Pinhole(K, D, size)
        except ValueError as exc:
            if str(exc).startswith(str(self.path)):
                raise
            raise self.fail(field, str(exc)) from None
        raise self.fail("distortion_model", f"unknown model {model!r}; use one of "
                        f"{sorted(_FISHEYE | _PINHOLE)}")


def _read_text(path: Path) -> str:
    if not path.exists():
        raise FileNotFoundError(f"camera file not found: {path}")
    if path.is_dir():
        raise ValueError(f"{path}: is a directory, expected a camera file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text camera file (YAML or JSON)") from None


def _parse(path: Path, text: str) -> dict:
    if text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: malformed JSON: {exc}") from None
    else:
        # OpenCV FileStorage YAML: "%YAML:1.0" directive and "!!opencv-matrix" tags.
        clean = re.sub(r"^%YAML[: ]?1\.\d+\s*$", "", text, flags=re.M)
        clean = re.sub(r"!!opencv-[\w-]+", "", clean)
        try:
            data = yaml.safe_load(clean)
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: malformed YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of camera fields at the top level")
    return data


def camera_from_dict(data: dict, *, source: str | os.PathLike = "<dict>") -> CameraModel:
    """Build a camera from a parsed camera file (any format :func:`load_camera` reads)."""
    c = _Ctx(Path(source))
    if data.get("format") == "crossdet-camera":
        K = c.matrix3(c.get(data, "K"), "K")
        D = c.numbers(c.get(data, "D"), "D", (4, 5))
        size = c.size(c.get(data, "width"), c.get(data, "height"), "width/height")
        return c.build(c.get(data, "model"), K, D, size, "D")
    cams = [k for k, v in data.items() if re.fullmatch(r"cam\d+", str(k)) and isinstance(v, dict)]
    if cams:  # Kalibr camchain
        key = sorted(cams)[0]
        cam = data[key]
        proj = c.get(cam, "camera_model", f"{key}.camera_model")
        if str(proj).lower() != "pinhole":
            raise c.fail(f"{key}.camera_model", f"only 'pinhole' projection is supported, got {proj!r}")
        fu, fv, pu, pv = c.numbers(c.get(cam, "intrinsics", f"{key}.intrinsics"), f"{key}.intrinsics", 4)
        if fu <= 0 or fv <= 0:
            raise c.fail(f"{key}.intrinsics", f"focal lengths must be positive, got {fu}, {fv}")
        K = np.array([[fu, 0, pu], [0, fv, pv], [0, 0, 1.0]])
        D = c.numbers(c.get(cam, "distortion_coeffs", f"{key}.distortion_coeffs"), f"{key}.distortion_coeffs", (4, 5))
        res = c.numbers(c.get(cam, "resolution", f"{key}.resolution"), f"{key}.resolution", 2)
        size = c.size(res[0], res[1], f"{key}.resolution")
        return c.build(c.get(cam, "distortion_model", f"{key}.distortion_model"), K, D, size,
                       f"{key}.distortion_coeffs")
    if "camera_matrix" in data or "distortion_coefficients" in data:  # ROS camera_info / OpenCV
        K = c.matrix3(c.get(data, "camera_matrix"), "camera_matrix")
        D = c.numbers(c.get(data, "distortion_coefficients"), "distortion_coefficients", (4, 5, 8, 12, 14))
        size = c.size(c.get(data, "image_width"), c.get(data, "image_height"), "image_width/image_height")
        model = None
        for key in ("distortion_model", "camera_model", "model"):
            if key in data:
                model = data[key]
                break
        if model is None and "fisheye" in data:
            model = "equidistant" if int(data["fisheye"]) else "plumb_bob"
        if model is None:
            raise c.fail("distortion_model", "missing (equidistant | plumb_bob), or 'fisheye: 0|1'")
        if str(model).lower() in _PINHOLE and D.size > 5:
            if np.any(D[5:] != 0):
                raise c.fail("distortion_coefficients", "rational/thin-prism terms beyond k3 are not supported")
            D = D[:5]
        return c.build(model, K, D, size, "distortion_coefficients")
    raise ValueError(f"{Path(source)}: not a known camera format (missing 'camera_matrix', 'cam0' or "
                     f"'format: crossdet-camera')")


def load_camera(path: str | os.PathLike) -> CameraModel:
    """Read a camera file (ROS camera_info, Kalibr camchain, OpenCV FileStorage, project JSON).

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    KannalaBrandt or Pinhole

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        The file is malformed; the message names the file and the field.
    """
    p = Path(path)
    return camera_from_dict(_parse(p, _read_text(p)), source=p)


def _model_names(camera: CameraModel) -> tuple[str, str]:
    if isinstance(camera, KannalaBrandt):
        return "equidistant", "equidistant"
    if isinstance(camera, Pinhole):
        return "plumb_bob", "radtan"
    raise TypeError(f"camera must be a fisheye camera model, got {type(camera).__name__}")


def _fmt(x: float) -> str:
    return repr(float(x))


def _opencv_yaml(camera: CameraModel, model: str) -> str:
    K = ", ".join(_fmt(v) for v in camera.K.ravel())
    D = ", ".join(_fmt(v) for v in camera.D)
    return (
        "%YAML:1.0\n---\n"
        f"image_width: {camera.width}\nimage_height: {camera.height}\n"
        f"distortion_model: {model}\n"
        f"camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {K} ]\n"
        f"distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: {camera.D.size}\n   dt: d\n"
        f"   data: [ {D} ]\n"
    )


def save_camera(camera: CameraModel, path: str | os.PathLike, *, format: str | None = None) -> Path:
    """Write ``camera`` to ``path``.

    Parameters
    ----------
    camera : KannalaBrandt or Pinhole
    path : str or path-like
    format : {"crossdet", "ros", "kalibr", "opencv-yaml", "opencv-json"}, optional
        Default: ``"crossdet"`` for ``.json`` files, ``"ros"`` for anything else.

    Returns
    -------
    Path
        The written file (written atomically: temp file + rename).
    """
    p = Path(path)
    fmt = format or ("crossdet" if p.suffix.lower() == ".json" else "ros")
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    ros_model, kalibr_model = _model_names(camera)
    if fmt == "crossdet":
        text = json.dumps(camera.to_dict(), indent=2) + "\n"
    elif fmt == "ros":
        P = np.zeros((3, 4))
        P[:, :3] = camera.K
        info = {
            "image_width": camera.width,
            "image_height": camera.height,
            "camera_name": "camera",
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in camera.K.ravel()]},
            "distortion_model": ros_model,
            "distortion_coefficients": {"rows": 1, "cols": int(camera.D.size), "data": [float(v) for v in camera.D]},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
            "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in P.ravel()]},
        }
        text = yaml.safe_dump(info, sort_keys=False)
    elif fmt == "kalibr":
        if camera.K[0, 1] != 0:
            raise ValueError("the Kalibr format cannot store a skewed K (K[0, 1] != 0)")
        D = camera.D if ros_model == "equidistant" or camera.D[4] != 0 else camera.D[:4]
        info = {"cam0": {
            "camera_model": "pinhole",
            "intrinsics": [camera.fx, camera.fy, camera.cx, camera.cy],
            "distortion_model": kalibr_model,
            "distortion_coeffs": [float(v) for v in D],
            "resolution": [camera.width, camera.height],
        }}
        text = yaml.safe_dump(info, sort_keys=False)
    elif fmt == "opencv-yaml":
        text = _opencv_yaml(camera, ros_model)
    else:
        def mat(a, rows, cols):
            return {"type_id": "opencv-matrix", "rows": rows, "cols": cols, "dt": "d",
                    "data": [float(v) for v in np.ravel(a)]}
        text = json.dumps({
            "image_width": camera.width, "image_height": camera.height, "distortion_model": ros_model,
            "camera_matrix": mat(camera.K, 3, 3), "distortion_coefficients": mat(camera.D, 1, camera.D.size),
        }, indent=2) + "\n"
    tmp = p.with_name(f".{p.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, p)
    return p
