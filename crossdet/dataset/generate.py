"""Generate a dataset from a spec: worker processes, shards, atomic writes, resume, byte-identical output."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
from pathlib import Path

import cv2

import fisheye

from .spec import Spec, sample_params

__all__ = ["generate", "read_labels", "GENERATOR_VERSION"]

#: the generator's output version: a dataset resumes only with the version that began it. 2: the renderer's cube
#: faces sized from the camera (``render.rig.face_sizes``), where 1 rendered them at 512 and 320 px
GENERATOR_VERSION = "crossdet-dataset/2"


def _camera(spec: Spec):
    """The spec's camera: ``"default"``, a preset name (``fisheye.CAMERA_PRESETS``) or a camera file (relative to
    the spec's folder)."""
    if spec.camera == "default" or spec.camera in fisheye.CAMERA_PRESETS:
        return fisheye.camera_preset(spec.camera)
    path = Path(spec.camera)
    if not path.is_absolute():
        path = Path(spec.source).parent / path
    return fisheye.load_camera(path)


_WORKER = {}


def _init(spec_dict: dict, source: str, seed: int) -> None:
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    spec = Spec(**spec_dict, source=source)
    _WORKER.update(spec=spec, seed=seed, camera=_camera(spec))


def _dask_task(index: int, spec_dict: dict, source: str, seed: int):
    """A task for a Dask worker process (one renderer per worker process; run workers with --nthreads 1)."""
    key = (json.dumps(spec_dict, sort_keys=True), source, seed)
    if _WORKER.get("key") != key:
        _init(spec_dict, source, seed)
        _WORKER["key"] = key
    return _task(index)


def _task(index: int):
    from render import render

    spec, seed = _WORKER["spec"], _WORKER["seed"]
    params = sample_params(spec, index, seed=seed)
    image, label = render(params, _WORKER["camera"])
    ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:
        raise RuntimeError(f"could not encode image {index}")
    return index, buf.tobytes(), label


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_labels(out: Path) -> dict[int, dict]:
    """Complete label lines by index (a torn last line from a kill is ignored)."""
    path = Path(out) / "labels.jsonl"
    done: dict[int, dict] = {}
    if not path.exists():
        return done
    for line in path.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        done[int(rec["index"])] = rec
    return done


def _image_ok(path: Path) -> bool:
    """A finished image: the file exists and decodes (a truncated PNG under its final name is rendered again)."""
    import numpy as np

    try:
        data = path.read_bytes()
    except OSError:
        return False
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) is not None


def _check_resume(manifest_path: Path, spec: Spec, seed: int, count: int, shard: tuple[int, int]) -> None:
    """``--resume`` continues only the same generator version, spec, seed, count and shard."""
    try:
        m = json.loads(manifest_path.read_text())
    except (OSError, ValueError):
        raise ValueError(f"{manifest_path}: unreadable manifest; cannot check what --resume would continue") from None
    want = {"generator": GENERATOR_VERSION, "spec": spec.to_dict(), "seed": seed, "count": count, "shard": f"{shard[0]}/{shard[1]}"}
    for key, value in want.items():
        if m.get(key) != value:
            raise ValueError(f"{manifest_path}: --resume of a different {key} (the folder has {m.get(key)!r}, this "
                             f"run asks for {value!r}); choose another --out")


def _check_out(out: Path) -> None:
    try:
        (out / "images").mkdir(parents=True, exist_ok=True)
        probe = out / ".write-probe"
        probe.write_bytes(b"x")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"cannot write to --out {out}: {exc.strerror or exc}") from None


def generate(spec: Spec, out: str | os.PathLike, *, count: int | None = None, seed: int | None = None,
             workers: int = 1, shard: tuple[int, int] = (1, 1), resume: bool = False, progress: bool = True,
             executor: str = "local", scheduler: str | None = None) -> dict:
    """Render the spec's samples into ``out``; returns the manifest.

    Sample ``i`` depends only on (spec, seed, i), so any number of workers or
    shards give the same bytes. Shard ``K/N`` renders indices ``i`` with
    ``i % N == K - 1``. Each image is written to a temp file and renamed;
    its label line is appended only after. ``resume`` keeps what is complete.
    At the end labels are rewritten in index order (atomically).
    ``executor="dask"`` sends the same tasks to a Dask distributed scheduler at
    ``scheduler`` (``tcp://host:8786``); results are written here as they arrive.
    """
    out = Path(out)
    for name, v in (("count", count), ("seed", seed)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
            raise TypeError(f"{name} must be an integer, got {type(v).__name__}")
    n_total = spec.count if count is None else count
    seed = spec.seed if seed is None else seed
    if n_total < 1:
        raise ValueError(f"count must be at least 1, got {n_total}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    k, n = shard
    if not (1 <= k <= n):
        raise ValueError(f"shard must be K/N with 1 <= K <= N, got {k}/{n}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if executor not in ("local", "dask"):
        raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")
    if executor == "dask" and not scheduler:
        raise ValueError("--executor dask needs --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
    manifest_path = out / "manifest.json"
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    ours = manifest_path.exists() or (out / "labels.jsonl").exists()
    if out.exists() and any(out.iterdir()):
        if not ours:
            raise ValueError(f"--out {out}: the folder is not empty and holds no crossdet dataset; nothing of it is "
                             f"overwritten: choose an empty or new folder")
        if not resume:
            raise ValueError(f"{out} already holds a dataset; pass --resume to finish it or choose another --out")
    if resume and manifest_path.exists():
        _check_resume(manifest_path, spec, seed, n_total, (k, n))
    _check_out(out)
    camera = _camera(spec)
    fisheye.save_camera(camera, out / "camera.yaml", format="ros")
    if not manifest_path.exists():  # first, so that an interrupted run says what it was making
        started = {"generator": GENERATOR_VERSION, "spec": spec.to_dict(), "seed": seed, "count": n_total,
                   "shard": f"{k}/{n}", "camera": "camera.yaml", "complete": False}
        _atomic_write(manifest_path, (json.dumps(started, indent=2, sort_keys=True) + "\n").encode())
    indices = [i for i in range(n_total) if i % n == k - 1]
    done = read_labels(out) if resume else {}
    if not resume and (out / "labels.jsonl").exists():
        (out / "labels.jsonl").unlink()
    todo = [i for i in indices if i not in done or not _image_ok(out / "images" / f"{i:06d}.png")]
    labels_f = open(out / "labels.jsonl", "a", encoding="utf-8")
    try:
        from tqdm import tqdm

        bar = tqdm(total=len(indices), initial=len(indices) - len(todo), unit="img", disable=not progress,
                   desc=f"render {spec.name}")
        args = (spec.to_dict(), spec.source, seed)
        client = None
        if executor == "dask":
            try:
                from dask.distributed import Client, as_completed
            except ImportError:
                raise ValueError("the dask executor needs the extra: pip install 'crossdet[dask]'") from None
            try:
                client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise ValueError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            futures = client.map(_dask_task, todo, spec_dict=args[0], source=args[1], seed=args[2], pure=False)
            results = (f.result() for f in as_completed(futures))
            pool = None
        elif workers == 1:
            _init(*args)
            results = map(_task, todo)
            pool = None
        else:
            pool = mp.get_context("spawn").Pool(workers, initializer=_init, initargs=args)
            results = pool.imap_unordered(_task, todo, chunksize=2)
        try:
            for index, png, label in results:
                name = f"images/{index:06d}.png"
                _atomic_write(out / name, png)
                rec = {"index": index, "image": name, **label}
                labels_f.write(json.dumps(rec, sort_keys=True) + "\n")
                labels_f.flush()
                os.fsync(labels_f.fileno())
                done[index] = rec
                bar.update(1)
        finally:
            if pool is not None:
                pool.terminate()
            if client is not None:
                client.close()
            bar.close()
    except OSError as exc:
        raise ValueError(f"writing the dataset to {out} failed: {exc.strerror or exc}; what was already written "
                         f"is intact, rerun with --resume") from None
    finally:
        labels_f.close()
    # canonical order, so the bytes do not depend on workers or timing
    lines = "".join(json.dumps(done[i], sort_keys=True) + "\n" for i in sorted(done) if i in set(indices))
    _atomic_write(out / "labels.jsonl", lines.encode())
    n_pos = sum(1 for i in indices if done[i]["has_pattern"])
    manifest = {"generator": GENERATOR_VERSION, "spec": spec.to_dict(), "seed": seed, "count": n_total,
                "shard": f"{k}/{n}", "images": len(indices), "positives": n_pos, "negatives": len(indices) - n_pos,
                "camera": "camera.yaml", "complete": True}
    _atomic_write(manifest_path, (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode())
    return manifest


