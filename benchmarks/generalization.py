"""Recall per rendered spec on its tuning seed and its frozen held-out seed, by target band, and false positives.

Renders ``--count`` frames of each spec for both splits into ``--sets`` (kept and resumed between runs), runs the
detector (told the pattern each set's labels show; "ring visible": the positives whose ring is at least
``crossdet.evaluate.RING_WASHED_OUT_GRAY`` gray levels darker than the board beside it) and writes ``benchmarks/results/generalization.json`` and a
Markdown table to stdout::

    python benchmarks/generalization.py --count 100 --sets /tmp/gen-sets --workers 2

A change is kept only when it helps the held-out seeds as well as the tuning ones.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECS = ("default", "descent", "oblique", "perspective", "clutter", "thin-pattern", "negatives")
BANDS = ("whole ring >= 12 px", "ring cut by the border", "whole ring 8-12 px", "ring visible")


def _generate(spec: str, split: str, out: Path, count: int, workers: int) -> None:
    from crossdet.dataset.generate import generate
    from crossdet.dataset.spec import load_spec

    s = load_spec(spec)
    seed = s.split_seed(split)
    resume = (out / "manifest.json").exists()
    generate(s, out, count=count, seed=seed, workers=workers, resume=resume, progress=False)


def _score(path: Path) -> dict:
    from crossdet.evaluate import evaluate

    recs = evaluate(path, progress=False)
    bands: dict = defaultdict(lambda: [0, 0])
    pos = hits = neg = fp = 0
    for r in recs:
        fp += r["false_positives"]
        if not r["positive"]:
            neg += 1
            continue
        pos += 1
        hits += bool(r["hit"])
        b = r["groups"].get("target", "other")
        bands[b][0] += bool(r["hit"])
        bands[b][1] += 1
        if r["groups"].get("ink") == "ring visible":  # at least ``RING_WASHED_OUT_GRAY`` deep in the image
            bands["ring visible"][0] += bool(r["hit"])
            bands["ring visible"][1] += 1
    ms = sorted(r["ms"] for r in recs)
    return {"positives": pos, "hits": hits, "negatives": neg, "false_positives": fp,
            "median_ms": ms[len(ms) // 2] if ms else None, "bands": {k: list(v) for k, v in bands.items()}}


def _cell(hit_n) -> str:
    if not hit_n or not hit_n[1]:
        return "-"
    h, n = hit_n
    return f"{100 * h / n:.1f}% ({h}/{n})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--sets", default=str(ROOT / "datasets" / "generated" / "generalization"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--specs", default=",".join(SPECS))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "generalization.json"))
    a = ap.parse_args(argv)
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    rows = {}
    for spec in a.specs.split(","):
        for split in ("tuning", "held-out"):
            path = Path(a.sets) / f"{spec}-{split}"
            _generate(spec, split, path, a.count, a.workers)
            rows[f"{spec} {split}"] = _score(path)
            print(f"{spec} {split}: {json.dumps(rows[f'{spec} {split}'])}", flush=True)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"commit": commit, "count": a.count, "rows": rows}, indent=1) + "\n")
    print(f"\n| spec, seeds | all positives | {' | '.join(BANDS)} | false positives |")
    print("|---|---|" + "---|" * len(BANDS) + "---|")
    for name, r in rows.items():
        cells = [_cell(r["bands"].get(b)) for b in BANDS]
        print(f"| {name} | {_cell((r['hits'], r['positives']))} | {' | '.join(cells)} | "
              f"{r['false_positives']} in {r['negatives'] + r['positives']} frames |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
