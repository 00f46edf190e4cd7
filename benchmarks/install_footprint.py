"""What a flight computer gets from ``pip install .``: the size of site-packages, and the time from a fresh
``python`` to the first detection with site-packages read-only.

Makes a virtual environment in a temporary folder, installs the project there without extras (from a clone of
the checkout's HEAD, so that no build left in the checkout is reused), then measures
the size of each top-level entry of site-packages (the venv's own pip and setuptools reported apart) and runs
``import crossdet, fisheye`` through a first ``detect()`` on a drawn 752 x 480 frame: with site-packages
mounted read-only where ``unshare -m`` works (root on Linux), otherwise as is. Checks that nothing under
site-packages was written.

    python -m benchmarks.install_footprint [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: what ``python -m venv`` puts there itself
VENV_OWN = ("pip", "setuptools", "_distutils_hack", "pkg_resources", "distutils-precedence.pth")

FIRST = """
import time
t0 = time.perf_counter()
import numpy as np, cv2, crossdet, fisheye
img = np.full((480, 752), 90, np.uint8)
cv2.rectangle(img, (300, 170), (452, 310), 230, -1)
cv2.circle(img, (376, 240), 40, 20, 8)
for s in (1, -1):
    cv2.line(img, (355, 240 - 21 * s), (397, 240 + 21 * s), 20, 8)
found = crossdet.Detector(fisheye.default_camera()).detect(img)
print(round(time.perf_counter() - t0, 3), len(found))
"""


def _size(p: Path) -> int:
    if p.is_file():
        return p.stat().st_size
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file() and not f.is_symlink())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the measurements here")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        venv = Path(tmp) / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        py = venv / "bin" / "python"
        src = Path(tmp) / "src"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(src)], check=True)
        commit = subprocess.run(["git", "-C", str(src), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
        t = time.perf_counter()
        subprocess.run([str(py), "-m", "pip", "install", "-q", str(src)], check=True)
        install_s = time.perf_counter() - t
        site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                   capture_output=True, text=True, check=True).stdout.strip())
        sizes = {p.name: _size(p) for p in site.iterdir()}
        own = sum(v for k, v in sizes.items() if k.startswith(VENV_OWN))
        installed = sum(sizes.values()) - own
        before = {str(f): f.stat().st_mtime_ns for f in site.rglob("*")}
        first = [str(py), "-c", FIRST]
        ro = shutil.which("unshare") is not None and os.geteuid() == 0
        if ro:
            script = (f"mount --bind {site} {site} && mount -o remount,bind,ro {site} && "
                      + " ".join(f"'{c}'" for c in first))
            run = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True)
            ro = run.returncode == 0
        if not ro:
            run = subprocess.run(first, capture_output=True, text=True, check=True)
        first_s, found = run.stdout.split()
        after = {str(f): f.stat().st_mtime_ns for f in site.rglob("*")}
        written = sorted(set(after) - set(before)) + sorted(k for k in before if after.get(k) != before[k])
    top = sorted(((k, v) for k, v in sizes.items() if not k.startswith(VENV_OWN)), key=lambda kv: -kv[1])[:8]
    res = {"commit": commit, "install_s": round(install_s, 1), "site_packages_mb": round(installed / 1e6, 1),
           "venv_own_mb": round(own / 1e6, 1), "largest_mb": {k: round(v / 1e6, 1) for k, v in top},
           "first_detection_s": float(first_s), "found": int(found), "read_only": ro, "files_written": len(written)}
    print(json.dumps(res, indent=2))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
