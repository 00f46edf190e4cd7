"""Camera file loaders and writers.

Formats read by :func:`load_camera` (detected from the content):

* ROS ``camera_info`` YAML (``distortion_model: equidistant`` -> KannalaBrandt,
  ``plumb_bob`` / ``rational_polynomial``-free radtan -> Pinhole; without a
  ``distortion_model`` ROS reads plumb_bob, and so does this);
* a ``sensor_msgs/CameraInfo`` message as ``rostopic echo`` (``K``, ``D``, ``P``)
  or ``ros2 topic echo --once`` (``k``, ``d``, ``p``) print it;
* Kalibr camchain YAML (``cam0: {camera_model: pinhole | omni | ds, distortion_model:
  equidistant | radtan | none, intrinsics, distortion_coeffs, resolution}``; any
  ``camN`` by ``camera="camN"``);
* OpenCV ``cv::FileStorage`` YAML, XML or JSON: ``camera_matrix`` and
  ``distortion_coefficients`` (or ``K`` and ``D``), the image size as
  ``image_width``/``image_height``, ``width``/``height``, ``image_size`` or ``DIM``, and a
  model key: ``distortion_model``, ``camera_model``, ``model``, ``fisheye`` or
  ``fisheye_model`` (OpenCV's calibration sample). Without one a ``D`` stored as a
  4 x 1 matrix (what ``cv2.fisheye.calibrate`` returns) is read as equidistant, any
  other as plumb_bob;
* the project's own JSON (``{"format": "crossdet-camera", ...}``).

Files are read only when they are regular files of at most ``MAX_FILE_BYTES``.
"""

from __future__ import annotations

import json
import os
import re
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yaml

from ._base import CameraModel
from .double_sphere import DoubleSphere
from .kannala_brandt import KannalaBrandt
from .pinhole import Pinhole
from .unified import Unified

__all__ = ["load_camera", "save_camera", "camera_from_dict", "FORMATS", "MAX_FILE_BYTES"]

MAX_FILE_BYTES = 1 << 20  #: largest camera file read (1 MiB)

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
        if isinstance(w, bool) or isinstance(h, bool):
            raise self.fail(field, f"image size must be integers, got {w!r} x {h!r}")
        try:
            wi, hi = int(w), int(h)
        except (TypeError, ValueError):
            raise self.fail(field, f"image size must be integers, got {w!r} x {h!r}") from None
        if wi <= 0 or hi <= 0 or wi != w or hi != h:
            raise self.fail(field, f"image size must be positive integers, got {w!r} x {h!r}")
        return wi, hi

    def flag(self, value, field: str) -> bool:
        """A 0/1 (or true/false) switch such as ``fisheye: 1``."""
        if isinstance(value, bool):
            return value
        if isinstance(value, (int, float)) and value in (0, 1):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in ("0", "1", "true", "false"):
            return value.strip().lower() in ("1", "true")
        raise self.fail(field, f"expected 0 or 1, got {value!r}")

    def build(self, model: str, K: np.ndarray, D: np.ndarray, size, field: str) -> CameraModel:
        m = str(model).strip().lower()
        try:
            if m in ("unified", "omni", "mei"):
                if D.size != 5:
                    raise self.fail(field, f"unified needs xi and 4 coefficients, got {D.size} values")
                return Unified(K, D[0], D[1:], size)
            if m in ("double_sphere", "ds"):
                if D.size != 2:
                    raise self.fail(field, f"double_sphere needs xi and alpha, got {D.size} values")
                return DoubleSphere(K, D[0], D[1], size)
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
                        f"{sorted(_FISHEYE | _PINHOLE | {'unified', 'double_sphere'})}")


def _read_text(path: Path) -> str:
    try:
        st = path.stat()
    except FileNotFoundError:
        raise FileNotFoundError(f"camera file not found: {path}") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the camera file ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ValueError(f"{path}: is a directory, expected a camera file")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path}: not a regular file (a pipe, socket or device); camera files are read from files")
    if st.st_size > MAX_FILE_BYTES:
        raise ValueError(f"{path}: {st.st_size} bytes is too large for a camera file (at most {MAX_FILE_BYTES})")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the camera file ({exc.strerror or exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ValueError(f"{path}: too large for a camera file (at most {MAX_FILE_BYTES} bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text camera file (YAML, XML or JSON)") from None


def _xml_value(node: ET.Element):
    """An OpenCV FileStorage XML node as the YAML reader gives it: matrices as {rows, cols, data}."""
    if node.get("type_id") == "opencv-matrix":
        kids = {c.tag: (c.text or "").strip() for c in node}
        try:
            return {"rows": int(kids.get("rows", "0")), "cols": int(kids.get("cols", "0")),
                    "data": [float(v) for v in kids.get("data", "").split()]}
        except ValueError:
            raise ValueError(f"matrix '{node.tag}' has non-numeric rows, cols or data") from None
    if len(node):
        return {c.tag: _xml_value(c) for c in node}
    text = (node.text or "").strip()
    parts = text.split()
    try:
        nums = [float(v) for v in parts]
    except ValueError:
        return text.strip('"')
    nums = [int(v) if v.is_integer() and "." not in p and "e" not in p.lower() else v for v, p in zip(nums, parts)]
    return nums[0] if len(nums) == 1 else nums


def _parse(path: Path, text: str) -> dict:
    head = text.lstrip()
    if head.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: malformed JSON: {exc}") from None
    elif head.startswith("<"):
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise ValueError(f"{path}: malformed XML: {exc}") from None
        if root.tag != "opencv_storage":
            raise ValueError(f"{path}: XML root is <{root.tag}>, expected OpenCV's <opencv_storage>")
        try:
            data = {c.tag: _xml_value(c) for c in root}
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    else:
        # OpenCV FileStorage YAML: "%YAML:1.0" directive and "!!opencv-matrix" tags; `ros2 topic echo` ends with '---'
        clean = re.sub(r"^%YAML[: ]?1\.\d+\s*$", "", text, flags=re.M)
        clean = re.sub(r"!!opencv-[\w-]+", "", clean)
        try:
            docs = [d for d in yaml.safe_load_all(clean) if d is not None]
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: malformed YAML: {exc}") from None
        data = docs[0] if docs else None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of camera fields at the top level")
    return data


def _kalibr(c: _Ctx, data: dict, cams: list[str], camera: str | None) -> CameraModel:
    key = camera or sorted(cams, key=lambda k: int(k[3:]))[0]
    if key not in cams:
        raise c.fail("camera", f"no camera {key!r} in this camchain; it has {sorted(cams)}")
    cam = data[key]
    proj = str(c.get(cam, "camera_model", f"{key}.camera_model")).strip().lower()
    counts = {"pinhole": 4, "omni": 5, "ds": 6}
    if proj not in counts:
        raise c.fail(f"{key}.camera_model", f"supported: pinhole, omni (unified), ds (double sphere); got {proj!r}")
    intr = c.numbers(c.get(cam, "intrinsics", f"{key}.intrinsics"), f"{key}.intrinsics", counts[proj])
    fu, fv, pu, pv = intr[-4:]
    if fu <= 0 or fv <= 0:
        raise c.fail(f"{key}.intrinsics", f"focal lengths must be positive, got {fu}, {fv}")
    K = np.array([[fu, 0, pu], [0, fv, pv], [0, 0, 1.0]])
    res = c.numbers(c.get(cam, "resolution", f"{key}.resolution"), f"{key}.resolution", 2)
    size = c.size(res[0], res[1], f"{key}.resolution")
    dist = str(cam.get("distortion_model", "none")).strip().lower()
    field = f"{key}.distortion_coeffs"
    coeffs = cam.get("distortion_coeffs", [])
    if proj == "ds":
        if dist != "none" or len(coeffs or []):
            raise c.fail(f"{key}.distortion_model", f"the ds model takes no distortion, got {dist!r}")
        return c.build("double_sphere", K, intr[:2], size, f"{key}.intrinsics")
    if proj == "omni":
        if dist == "none":
            D = np.zeros(4)
        elif dist == "radtan":
            D = c.numbers(coeffs, field, 4)
        else:
            raise c.fail(f"{key}.distortion_model", f"omni takes radtan or none, got {dist!r}")
        return c.build("unified", K, np.concatenate([intr[:1], D]), size, field)
    if dist == "none":
        return c.build("plumb_bob", K, np.zeros(5), size, field)
    D = c.numbers(c.get(cam, "distortion_coeffs", field), field, (4, 5))
    return c.build(c.get(cam, "distortion_model", f"{key}.distortion_model"), K, D, size, field)


def _image_size(c: _Ctx, data: dict) -> tuple[int, int]:
    for w_key, h_key in (("image_width", "image_height"), ("width", "height")):
        if w_key in data or h_key in data:
            return c.size(c.get(data, w_key), c.get(data, h_key), f"{w_key}/{h_key}")
    for key in ("image_size", "DIM", "imageSize", "resolution"):
        if key in data:
            wh = c.numbers(data[key], key, 2)
            return c.size(wh[0], wh[1], key)
    raise c.fail("image_width/image_height", "missing (or image_size / DIM: [width, height])")


def _model_key(c: _Ctx, data: dict):
    for key in ("distortion_model", "camera_model", "model"):
        if key in data:
            return data[key]
    for key in ("fisheye", "fisheye_model"):
        if key in data:
            return "equidistant" if c.flag(data[key], key) else "plumb_bob"
    return None


def _matrix_layout(c: _Ctx, data: dict, camera: str | None) -> CameraModel:
    """ROS camera_info, OpenCV FileStorage (camera_matrix/distortion_coefficients or K/D), CameraInfo echoes."""
    if camera is not None:
        raise c.fail("camera", f"this file holds one camera; camera={camera!r} is for multi-camera files")
    if "camera_matrix" in data or "distortion_coefficients" in data:
        k_key, d_key = "camera_matrix", "distortion_coefficients"
    else:
        k_key = next(k for k in ("K", "k") if k in data)
        d_key = {"K": "D", "k": "d"}[k_key]
    K = c.matrix3(c.get(data, k_key), k_key)
    D_raw = data.get(d_key, [])
    D = c.numbers(D_raw, d_key, (0, 4, 5, 8, 12, 14)) if D_raw is not None else np.zeros(0)
    size = _image_size(c, data)
    model = _model_key(c, data)
    if model is None:
        column4 = isinstance(D_raw, dict) and (D_raw.get("rows"), D_raw.get("cols")) == (4, 1)
        model = "equidistant" if column4 else "plumb_bob"  # ROS and OpenCV read a missing model as plumb_bob
    if not isinstance(model, str):
        raise c.fail("distortion_model", f"expected a model name, got {model!r}")
    if D.size == 0:
        if model.strip().lower() not in _PINHOLE:
            raise c.fail(d_key, f"missing distortion coefficients for the {model!r} model")
        D = np.zeros(5)
    if model.strip().lower() in _PINHOLE and D.size > 5:
        if np.any(D[5:] != 0):
            raise c.fail(d_key, "rational/thin-prism terms beyond k3 are not supported")
        D = D[:5]
    return c.build(model, K, D, size, d_key)


def camera_from_dict(data: dict, *, source: str | os.PathLike = "<dict>", camera: str | None = None) -> CameraModel:
    """Build a camera from a parsed camera file (any format :func:`load_camera` reads).

    Parameters
    ----------
    data : dict
        The parsed file.
    source : str or path-like, optional
        Named in error messages.
    camera : str, optional
        Which camera of a multi-camera file (Kalibr ``"cam1"``); default the first.
    """
    c = _Ctx(Path(source))
    if not isinstance(data, dict):
        raise TypeError(f"{source}: camera data must be a mapping, got {type(data).__name__}")
    if camera is not None and not isinstance(camera, str):
        raise TypeError(f"camera must be a camera name such as 'cam1', got {type(camera).__name__}")
    if data.get("format") == "crossdet-camera":
        K = c.matrix3(c.get(data, "K"), "K")
        D = c.numbers(c.get(data, "D"), "D", (2, 4, 5))
        size = c.size(c.get(data, "width"), c.get(data, "height"), "width/height")
        return c.build(c.get(data, "model"), K, D, size, "D")
    cams = [k for k, v in data.items() if re.fullmatch(r"cam\d+", str(k)) and isinstance(v, dict)]
    if cams:  # Kalibr camchain
        return _kalibr(c, data, cams, camera)
    if any(k in data for k in ("camera_matrix", "distortion_coefficients", "K", "k")):
        return _matrix_layout(c, data, camera)
    raise ValueError(f"{Path(source)}: not a known camera format (missing 'camera_matrix', 'K', 'cam0' or "
                     f"'format: crossdet-camera')")


def load_camera(path: str | os.PathLike, *, camera: str | None = None) -> CameraModel:
    """Read a camera file (ROS camera_info, Kalibr camchain, OpenCV FileStorage, project JSON).

    Parameters
    ----------
    path : str or path-like
        The file.
    camera : str, optional
        Which camera of a multi-camera file (a Kalibr camchain's ``"cam1"``); default the first.

    Returns
    -------
    KannalaBrandt, Pinhole, Unified or DoubleSphere

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        The file is malformed; the message names the file and the field.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or path-like, got {type(path).__name__}")
    p = Path(path)
    return camera_from_dict(_parse(p, _read_text(p)), source=p, camera=camera)


def _model_names(camera: CameraModel) -> tuple[str, str]:
    if isinstance(camera, KannalaBrandt):
        return "equidistant", "equidistant"
    if isinstance(camera, Pinhole):
        return "plumb_bob", "radtan"
    if isinstance(camera, (Unified, DoubleSphere)):
        return camera.model, camera.model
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
    if isinstance(camera, (Unified, DoubleSphere)) and fmt not in ("crossdet", "kalibr"):
        raise ValueError(f"a {camera.model} camera can be written as 'crossdet' or 'kalibr', not {fmt!r}")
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
        fu = [camera.fx, camera.fy, camera.cx, camera.cy]
        if isinstance(camera, Unified):
            proj, intr, dist, D = "omni", [camera.xi, *fu], "radtan", camera.dist
        elif isinstance(camera, DoubleSphere):
            proj, intr, dist, D = "ds", [camera.xi, camera.alpha, *fu], "none", []
        else:
            proj, intr, dist = "pinhole", fu, kalibr_model
            D = camera.D if ros_model == "equidistant" or camera.D[4] != 0 else camera.D[:4]
        info = {"cam0": {
            "camera_model": proj,
            "intrinsics": [float(v) for v in intr],
            "distortion_model": dist,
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
