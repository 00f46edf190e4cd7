"""Rendering throughput per spec, frames per second with N workers, and each spec's time against the default
spec's in the same run::

    python benchmarks/render_throughput.py --count 60 --workers 2
    python benchmarks/render_throughput.py --count 120 --against /path/to/other/checkout --rounds 3

Prints a Markdown table; the sets are rendered into a temporary folder and removed.

The machine's speed can drift by tens of percent within an hour, so a frame rate alone says little about a
change. ``--against`` renders the default spec with another checkout of the project (an older commit, say
``git worktree add /tmp/old <commit>``), in a subprocess each, alternating with this checkout ``--rounds`` times,
and prints both rates and their ratio per round.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPECS = ("default", "descent", "oblique", "perspective", "clutter", "thin-pattern", "negatives", "far", "partial")
ROOT = Path(__file__).resolve().parents[1]


def _timed_generate(checkout: Path, out: Path, count: int, workers: int) -> float:
    """Frames per second of ``crossdet dataset generate`` of the default spec by the project in ``checkout``
    (a fresh interpreter, process start-up included)."""
    spec = checkout / "datasets" / "specs" / "default.toml"
    env = {**os.environ, "PYTHONPATH": str(checkout), "PYOPENGL_PLATFORM": os.environ.get("PYOPENGL_PLATFORM", "egl")}
    cmd = [sys.executable, "-m", "crossdet.cli", "dataset", "generate", str(spec), "--out", str(out),
           "--count", str(count), "--workers", str(workers)]
    t = time.perf_counter()
    r = subprocess.run(cmd, cwd=checkout, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"{checkout}: dataset generate failed: {(r.stderr or r.stdout).strip().splitlines()[-1:]}")
    return count / dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=60)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--specs", default=",".join(SPECS))
    ap.add_argument("--against", type=Path, help="another checkout of the project to compare the default spec with")
    ap.add_argument("--rounds", type=int, default=3, help="alternating runs with --against")
    a = ap.parse_args(argv)
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if a.against is not None:
        if not (a.against / "datasets" / "specs" / "default.toml").is_file():
            raise SystemExit(f"--against {a.against}: not a checkout of the project (no datasets/specs/default.toml)")
        print(f"| round | {a.against} (frames/s) | this checkout (frames/s) | this / other |")
        print("|---|---|---|---|")
        with tempfile.TemporaryDirectory(prefix="crossdet-throughput-") as tmp:
            for k in range(a.rounds):
                other = _timed_generate(a.against.resolve(), Path(tmp) / f"other{k}", a.count, a.workers)
                this = _timed_generate(ROOT, Path(tmp) / f"this{k}", a.count, a.workers)
                print(f"| {k + 1} | {other:.2f} | {this:.2f} | {this / other:.3f} |")
        return 0
    from crossdet.dataset.generate import generate
    from crossdet.dataset.spec import load_spec

    rows = []
    with tempfile.TemporaryDirectory(prefix="crossdet-throughput-") as tmp:
        for name in a.specs.split(","):
            t = time.perf_counter()
            generate(load_spec(name), Path(tmp) / name, count=a.count, workers=a.workers, progress=False)
            rows.append((name, a.count / (time.perf_counter() - t)))
    ref = dict(rows).get("default", rows[0][1])
    print(f"| spec | frames/s ({a.workers} workers, {a.count} frames) | time per frame / default's |")
    print("|---|---|---|")
    for name, fps in rows:
        print(f"| {name} | {fps:.2f} | {ref / fps:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
