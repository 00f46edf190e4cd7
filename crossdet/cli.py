"""``crossdet`` command line: detect, dataset generate/show, eval. Bad input -> one line on stderr, exit 2.

Every error ends in one line naming the file, line or field and exit code 2, whatever its exception class;
``CROSSDET_DEBUG=1`` in the environment gives the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import time
from pathlib import Path

__all__ = ["main"]

EPILOG = """examples:
  crossdet detect frame.png --camera camera.yaml --altitude-m 4
  crossdet detect flight.bag --topic /camera/image_raw --camera-topic /camera/camera_info --out-bag detections
  crossdet dataset generate default --out datasets/generated/default --workers 2
  crossdet dataset show datasets/generated/default
  crossdet eval datasets/generated/default --report reports/default
  crossdet eval datasets/generated/default datasets/generated/default-s1   # pooled
  crossdet eval ../shared/data/cmu-mbzirc-dev --format cmu
  crossdet eval datasets/generated/default --predictions mine.jsonl --name mine   # another detector's output
  crossdet eval datasets/generated/default --detector mypkg.node:detect            # or its Python entry point
  crossdet fly --seed 3 --detector render --out fly3 --json
  crossdet calibrate flight_log.json
"""


class MissingExtra(RuntimeError):
    """A command needs an optional extra that is not installed (checked before any work is done)."""


def require_extra(extra: str, *modules: str) -> None:
    """Raise :class:`MissingExtra` naming ``pip install 'crossdet[extra]'`` if one of ``modules`` is missing."""
    for m in modules:
        if importlib.util.find_spec(m) is None:
            raise MissingExtra(f"this command needs the '{extra}' extra (module '{m}' is missing): "
                               f"pip install 'crossdet[{extra}]'")


def _read_image(path: str):
    """An 8-bit image from ``path``; ValueError naming the file otherwise."""
    import cv2

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"image not found: {path}")
    if not p.is_file():
        raise ValueError(f"{path}: not a regular file")
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{path}: not an image OpenCV can decode")
    if img.dtype != "uint8":
        raise ValueError(f"{path}: expected an 8-bit image, got {img.dtype}")
    return img


def _detect(a) -> int:
    import cv2

    import fisheye

    from .detector import Detector

    cam = fisheye.load_camera(a.camera, camera=a.camera_name) if a.camera else None
    if a.camera_name and not a.camera:
        raise ValueError("--camera-name needs --camera FILE")
    from .recordings import is_recording

    if len(a.images) == 1 and is_recording(a.images[0]):
        return _detect_recording(a, cam)
    if a.topic or a.camera_topic or a.out_bag or a.pose_topic:
        raise ValueError("--topic, --camera-topic, --pose-topic and --out-bag are for one recording (a ROS bag or "
                         "a video), not image files")
    det = Detector(cam)
    if a.draw:
        out = Path(a.draw)
        if out.exists() and not out.is_dir():
            raise ValueError(f"--draw {a.draw}: exists and is not a folder")
        out.mkdir(parents=True, exist_ok=True)
    det.warmup()  # so that each image's "ms" is the detector's, not the compiled kernels' loading
    last, bad = None, 0
    for path in a.images:
        try:
            img = _read_image(path)
            t = time.perf_counter()
            found = det.detect(img, altitude_m=a.altitude_m, roi=last if a.track else None)
            ms = (time.perf_counter() - t) * 1000
        except (OSError, ValueError, TypeError) as exc:  # one bad file: say so and go on with the others
            print(f"crossdet: error: {_message(exc)}", file=sys.stderr)
            bad += 1
            continue
        last = found[0] if found else None
        print(json.dumps({"image": path, "detections": [d.to_dict() for d in found], "ms": round(ms, 3)}))
        if a.draw:
            from .draw import draw_detections

            target = Path(a.draw) / Path(path).name
            if not cv2.imwrite(str(target), draw_detections(img, found)):
                raise OSError(f"{target}: could not be written")
    if bad:
        print(f"crossdet: {bad} of {len(a.images)} images could not be processed", file=sys.stderr)
        return 2
    return 0


def _detect_recording(a, cam) -> int:
    """``crossdet detect`` on a ROS bag or a video: one JSON line per frame, and optionally a new bag."""
    from .detector import Detector
    from .recordings import read_frames, read_poses, write_detections_bag

    path = a.images[0]
    if path.lower().endswith(".bag") or not any(path.lower().endswith(s) for s in (".mp4", ".avi", ".mkv", ".mov",
                                                                                     ".webm", ".m4v")):
        require_extra("ros", "rosbags")
    if a.out_bag and Path(a.out_bag).exists():
        raise ValueError(f"--out-bag {a.out_bag}: exists; detections are written into a new bag")
    poses = read_poses(path, a.pose_topic) if a.pose_topic else None
    detectors: dict = {}
    last, results = None, []
    for fr in read_frames(path, topic=a.topic, camera_topic=a.camera_topic):
        camera = fr.camera if fr.camera is not None else cam
        key = None if camera is None else hash(camera)
        if key not in detectors:
            detectors[key] = Detector(camera)
            detectors[key].warmup()
        t = time.perf_counter()
        found = detectors[key].detect(fr.image, altitude_m=a.altitude_m, roi=last if a.track else None)
        ms = (time.perf_counter() - t) * 1000
        last = found[0] if found else None
        rec = {"image": path, "index": fr.index, "stamp_ns": fr.stamp_ns, "detections": [d.to_dict() for d in found],
               "ms": round(ms, 3)}
        print(json.dumps(rec))
        results.append(rec)
    if a.out_bag:
        print(f"detections bag: {write_detections_bag(a.out_bag, results, poses=poses)}", file=sys.stderr)
    return 0


def _shard(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard must look like K/N (e.g. 2/4), got {text!r}") from None
    return k, n


def _generate(a) -> int:
    from .dataset.generate import generate
    from .dataset.spec import load_spec

    spec = load_spec(a.spec)
    require_extra("render", "pyrender", "trimesh", "OpenGL")
    from render import check_rendering

    check_rendering()  # OpenGL works here: checked before any folder is made
    t = time.perf_counter()
    seed = a.seed if a.seed is not None else spec.split_seed(a.split)
    m = generate(spec, a.out, count=a.count, seed=seed, workers=a.workers, shard=a.shard, resume=a.resume,
                 executor=a.executor, scheduler=a.scheduler)
    dt = time.perf_counter() - t
    print(f"{m['images']} images ({m['positives']} with the pattern) in {a.out} in {dt:.1f} s")
    return 0


def _show(a) -> int:
    import cv2

    require_extra("render", "pyrender")
    from render.contact import contact_sheet

    from .dataset.generate import read_labels

    out = Path(a.dir)
    labels = read_labels(out)
    if not labels:
        raise FileNotFoundError(f"no labels.jsonl in {out}")
    from collections import Counter

    c = Counter()
    for rec in labels.values():
        h = rec["height_above_board_m"]
        band = "0-1.5" if h < 1.5 else "1.5-4" if h < 4 else "4-8" if h < 8 else "8-15+"
        c[(band, rec["in_view"], "pattern" if rec["has_pattern"] else "negative")] += 1
    for k in sorted(c):
        print(f"{k[0]:>6} m  {k[1]:<8} {k[2]:<9} {c[k]:5d}")
    recs = [labels[i] for i in sorted(labels)][:16]
    imgs = [cv2.imread(str(out / r["image"]), cv2.IMREAD_GRAYSCALE) for r in recs]
    caps = [f"{r['height_above_board_m']:.1f} m {r['in_view']}" for r in recs]
    contact_sheet(imgs, recs, out / "contact_sheet.png", captions=caps)
    print(f"contact sheet: {out / 'contact_sheet.png'}")
    if a.compare:
        from .compare import compare_sheet

        print(f"rendered beside real: {compare_sheet(out, a.compare, out / 'compare_real.png')}")
    return 0


def _calibrate(a) -> int:
    require_extra("calibrate", "scipy")
    from .calibrate import calibrate, load_flight_log

    cal = calibrate(load_flight_log(a.log))
    print(json.dumps(cal.to_dict(), indent=2))
    return 0


def _fly(a) -> int:
    require_extra("fly", "filterpy", "osqp", "scipy")
    if a.detector == "render":
        require_extra("render", "pyrender", "trimesh", "OpenGL")
    if a.out:
        require_extra("eval", "matplotlib")
    from .fly import FlyConfig, fly

    res = fly(FlyConfig(seed=a.seed, detector=a.detector), out=a.out)
    if a.json:
        print(json.dumps(res.to_dict()))
    else:
        err = "-" if res.error_m is None else f"{res.error_m:.3f} m"
        print(f"seed {res.seed}: {res.outcome} after {res.time_s:.1f} s, landing error {err} "
              f"({res.detections} detections in {res.frames} frames)" + (f"; log and plot in {a.out}" if a.out else ""))
    return 0


def _merge(a) -> int:
    from .dataset.export import merge

    m = merge(a.parts, a.out)
    print(f"merged {len(a.parts)} shards into {a.out}: {m['images']} images")
    return 0


def _export(a) -> int:
    from .dataset.export import export_coco, export_yolo

    if a.format == "rosbag":
        require_extra("ros", "rosbags")
        from .recordings import export_rosbag

        path = export_rosbag(a.dir, a.output)
    elif a.format == "coco":
        path = export_coco(a.dir, a.output)
    else:
        path = export_yolo(a.dir, a.output, val_fraction=a.val_fraction, pose=a.pose)
    print(f"{a.format}: {path}")
    return 0


def _eval(a) -> int:
    from .evaluate import compare_table, evaluate, format_table, write_report

    variants = a.variants.split(",") if a.variants else None
    if a.report:
        require_extra("eval", "matplotlib")
        if Path(a.report).exists() and not Path(a.report).is_dir():
            raise ValueError(f"--report {a.report}: exists and is not a folder")
    missing = [d for d in a.dataset if not Path(d).is_dir()]
    if missing:
        raise FileNotFoundError(f"dataset folder not found: {missing[0]}")
    names = _set_names(a.dataset)
    others = _other_detectors(a)

    def run(**kw) -> list[dict]:
        # several datasets (e.g. one spec, several seeds) are pooled; each frame keeps its set's name
        out = []
        for d, name in zip(a.dataset, names):
            for r in evaluate(d, fmt=a.format, **kw):
                if len(names) > 1:
                    r["groups"]["set"] = name
                out.append(r)
        return out

    res = run(variants=variants, baselines=a.baselines, use_altitude=a.altitude)
    title = f"{' + '.join(names)} ({a.format}{', variants ' + a.variants if a.variants else ''})"
    print(format_table(res, title=title))
    compared = {"crossdet": res}
    for name, kw in others:
        compared[name] = run(use_altitude=a.altitude, **kw)
        print(format_table(compared[name], title=f"{name} on {' + '.join(names)}"))
    if others:
        print(compare_table(compared, title=f"detectors compared on the same frames ({' + '.join(names)})"))
    per_variant = None
    if a.each_variant:
        per_variant = {v: run(variants=[v]) for v in ("closing", "thinning", "lines")}
        for v, r in per_variant.items():
            print(format_table(r, title=f"forced variant: {v}", groups=("altitude",) if a.format == "labels" else ()))
    if a.report:
        print(f"report: {write_report(res, a.report, title=title, per_variant=per_variant, compare=compared)}")
    return 0


def _other_detectors(a) -> list[tuple[str, dict]]:
    """``(name, evaluate keywords)`` for each ``--predictions`` file and ``--detector`` callable, named by ``--name``
    in the order given (predictions first), else by the file or the callable."""
    from .external import load_callable

    sources = [("predictions", p) for p in a.predictions or []] + [("detector", d) for d in a.detector or []]
    if a.name and len(a.name) != len(sources):
        raise ValueError(f"--name: {len(a.name)} names for {len(sources)} detectors (--predictions, then --detector)")
    out = []
    for k, (kind, value) in enumerate(sources):
        name = a.name[k] if a.name else (Path(value).stem if kind == "predictions" else value)
        if kind == "predictions":
            if not Path(value).is_file():
                raise FileNotFoundError(f"predictions file not found: {value}")
            out.append((name, {"predictions": value}))
        else:
            out.append((name, {"detector": load_callable(value)}))
    if len({n for n, _ in out} | {"crossdet"}) != len(out) + 1:
        raise ValueError("--name: each detector needs its own name (and not 'crossdet')")
    return out


def _set_names(paths: list[str]) -> list[str]:
    """Short names of dataset folders: the folder name, with its parent's where two would clash."""
    names = [Path(p).resolve().name for p in paths]
    if len(set(names)) < len(names):
        names = [f"{Path(p).resolve().parent.name}/{Path(p).resolve().name}" for p in paths]
    return names


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="crossdet", description="MBZIRC landing-pattern detector and tools",
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    from . import __version__

    p.add_argument("--version", action="version", version=f"crossdet {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("detect", help="detect the pattern in images or a recording (ROS bag, video), one JSON line each")
    d.add_argument("images", nargs="+", help="image files, or one ROS 1/ROS 2 bag or video file")
    d.add_argument("--camera", help="camera file (ROS/Kalibr/OpenCV/crossdet); default: uncalibrated")
    d.add_argument("--camera-name", help="which camera of a multi-camera file (a Kalibr camchain's cam1)")
    d.add_argument("--topic", help="recordings: the image topic of a ROS bag (sensor_msgs/Image or CompressedImage)")
    d.add_argument("--camera-topic", help="recordings: a sensor_msgs/CameraInfo topic, used as the camera")
    d.add_argument("--pose-topic", help="recordings: the camera's geometry_msgs/PoseStamped in the world, for the "
                                        "board's position in --out-bag")
    d.add_argument("--out-bag", help="recordings: write the detections into this new ROS 2 bag")
    d.add_argument("--altitude-m", type=float, default=None, help="camera height above the board")
    d.add_argument("--draw", metavar="OUT_DIR", help="write images with detections drawn")
    d.add_argument("--track", action="store_true",
                   help="the images are a sequence: look first where the previous image's pattern was")
    d.set_defaults(fn=_detect)
    ds = sub.add_parser("dataset", help="generate / inspect labelled rendered datasets").add_subparsers(dest="dcmd", required=True)
    g = ds.add_parser("generate", help="render a spec into a dataset folder")
    g.add_argument("spec", help="a spec file, or a built-in spec's name (default, far, negatives, partial, ...)")
    g.add_argument("--out", required=True)
    g.add_argument("--count", type=int)
    g.add_argument("--seed", type=int, help="the scenes' seed (default: the spec's seed of --split)")
    g.add_argument("--split", choices=("tuning", "held-out"), default="tuning",
                   help="the spec's tuning seed (seed) or its frozen held-out seed (held_out_seed)")
    g.add_argument("--workers", type=int, default=1)
    g.add_argument("--shard", type=_shard, default=(1, 1), metavar="K/N")
    g.add_argument("--resume", action="store_true")
    g.add_argument("--executor", choices=("local", "dask"), default="local")
    g.add_argument("--scheduler", help="Dask scheduler address for --executor dask")
    g.set_defaults(fn=_generate)
    s = ds.add_parser("show", help="counts per altitude band and a contact sheet")
    s.add_argument("dir")
    s.add_argument("--compare", metavar="REAL_DIR",
                   help="also a sheet of rendered frames beside real photos (CMU layout) at the same scale")
    s.set_defaults(fn=_show)
    mg = ds.add_parser("merge", help="join shard folders (--shard K/N runs) into one dataset")
    mg.add_argument("parts", nargs="+")
    mg.add_argument("--out", required=True)
    mg.set_defaults(fn=_merge)
    ex = ds.add_parser("export", help="write COCO keypoints JSON, the Ultralytics YOLO layout or a ROS 2 bag")
    ex.add_argument("dir")
    ex.add_argument("--format", choices=("coco", "yolo", "rosbag"), required=True)
    ex.add_argument("--output", help="file (coco) or folder (yolo); default inside DIR")
    ex.add_argument("--val-fraction", type=float, default=0.2, help="yolo: share of the frames in the val split")
    ex.add_argument("--pose", action="store_true", help="yolo: the centre as a keypoint too (YOLO pose models)")
    ex.set_defaults(fn=_export)
    f = sub.add_parser("fly", help="closed-loop landing on the moving car in simulation")
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--detector", choices=("truth", "render"), default="truth",
                   help="truth: labels + noise (fast); render: rendered fisheye frames + the detector")
    f.add_argument("--out", help="folder for log.jsonl, summary.json and tracks.png")
    f.add_argument("--json", action="store_true", help="print one summary JSON object")
    f.set_defaults(fn=_fly)
    c = sub.add_parser("calibrate", help="camera mount angles and time offset from a flight log over a static pattern")
    c.add_argument("log", help="JSON flight log (crossdet.calibrate.save_flight_log format)")
    c.set_defaults(fn=_calibrate)
    e = sub.add_parser("eval", help="detection rate and latency on a dataset (several: pooled, e.g. seeds of one spec)")
    e.add_argument("dataset", nargs="+")
    e.add_argument("--format", choices=("labels", "cmu"), default="labels")
    e.add_argument("--variants", help="comma list, e.g. thinning (forces that variant at every size)")
    e.add_argument("--report", metavar="DIR")
    e.add_argument("--baselines", action="store_true",
                   help="also run an ellipse-only baseline (no cross check) and OpenCV's ArUco AprilTag detector")
    e.add_argument("--altitude", action="store_true",
                   help="pass each frame's true height above the board as altitude_m (rangefinder available)")
    e.add_argument("--predictions", action="append", metavar="FILE.jsonl",
                   help="score another detector's detections (one JSON object per image; repeat for several)")
    e.add_argument("--detector", action="append", metavar="MODULE:CALLABLE",
                   help="score another detector, called per frame as f(image, camera, altitude_m)")
    e.add_argument("--name", action="append", help="a name for each --predictions, then each --detector")
    e.add_argument("--each-variant", action="store_true",
                   help="also evaluate each variant forced alone at every size (its working range)")
    e.set_defaults(fn=_eval)
    return p


def _message(exc: BaseException) -> str:
    """One line for any exception: OS errors name their file, a missing key is named as a field."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}"
    elif isinstance(exc, KeyError):
        text = f"missing field {exc.args[0]!r}" if exc.args else "missing field"
    else:
        text = str(exc) or type(exc).__name__
        if not isinstance(exc, (ValueError, TypeError, OSError, MissingExtra)):
            text = f"{type(exc).__name__}: {text}"
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    """Run the ``crossdet`` command line; returns the exit code (2 on bad input, any error)."""
    args = build_parser().parse_args(argv)
    try:
        return args.fn(args)
    except KeyboardInterrupt:
        print("crossdet: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # one line and exit 2 whatever the class (CROSSDET_DEBUG=1: the traceback)
        if os.environ.get("CROSSDET_DEBUG"):
            raise
        print(f"crossdet: error: {_message(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
