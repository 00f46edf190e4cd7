"""``make demo``: generate the default set (cached), evaluate it and the real photos, print the tables."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "cmu-mbzirc-dev"))
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--out", default=str(ROOT / "datasets" / "generated" / "default"))
    ap.add_argument("--report", default=str(ROOT / "reports"))
    a = ap.parse_args(argv)
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    from .dataset.generate import generate
    from .dataset.spec import load_spec
    from .evaluate import evaluate, format_table, write_report

    out = Path(a.out)
    manifest = out / "manifest.json"
    if manifest.exists() and json.loads(manifest.read_text()).get("complete"):
        print(f"using cached dataset {out}")
    else:
        generate(load_spec(ROOT / "datasets" / "specs" / "default.toml"), out, workers=a.workers,
                 resume=out.exists())
    res = evaluate(out, baselines=True)
    print(format_table(res, title="rendered default set (default fisheye camera)"))
    print(f"report: {write_report(res, Path(a.report) / 'default', title='rendered default set')}")
    if Path(a.data).exists():
        res = evaluate(a.data, fmt="cmu", baselines=True)
        print(format_table(res, title="real photos: cmu-mbzirc-dev (uncalibrated, Detector(None))"))
        print(f"report: {write_report(res, Path(a.report) / 'cmu', title='cmu-mbzirc-dev')}")
    else:
        print(f"(real photos not found at {a.data}; skipped)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
