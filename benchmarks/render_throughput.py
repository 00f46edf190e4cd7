"""Rendering throughput per spec, frames per second with N workers, and each spec's time against the default
spec's in the same run::

    python benchmarks/render_throughput.py --count 60 --workers 2

Prints a Markdown table; the sets are rendered into a temporary folder and removed.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

SPECS = ("default", "descent", "oblique", "perspective", "clutter", "thin-pattern", "negatives", "far", "partial")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=60)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--specs", default=",".join(SPECS))
    a = ap.parse_args(argv)
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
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
