"""``crossdet compile``: the kernels compiled once into a cache folder, then loaded, not compiled, by flight code."""

import os
import subprocess
import sys

from crossdet.cli import main
from tests.cli.test_cli_errors import _one_line_exit_2

_LOAD = """
import sys
import numba
import fisheye, crossdet
crossdet.Detector(fisheye.default_camera()).warmup()
crossdet.Detector(None).warmup()
hits = misses = 0
for name, mod in list(sys.modules.items()):
    if not name.startswith(("crossdet", "fisheye")):
        continue
    for obj in vars(mod).values():
        if isinstance(obj, numba.core.registry.CPUDispatcher):
            hits += sum(obj.stats.cache_hits.values())
            misses += sum(obj.stats.cache_misses.values())
print(hits, misses)
"""


def test_compiled_kernels_are_loaded_from_the_cache_folder(tmp_path, capsys):
    cache = tmp_path / "kernels"
    assert main(["compile", "--cache-dir", str(cache)]) == 0
    out = capsys.readouterr().out
    assert f"NUMBA_CACHE_DIR={cache}" in out
    assert len(list(cache.rglob("*.nbi"))) >= 30  # one index per compiled kernel
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    res = subprocess.run([sys.executable, "-c", _LOAD], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    hits, misses = map(int, res.stdout.split())
    assert hits >= 30 and misses == 0  # every kernel a warm-up calls came from the folder; none was compiled


def test_a_cache_dir_that_is_a_file_is_one_line(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    _one_line_exit_2(capsys, ["compile", "--cache-dir", str(f)], "--cache-dir", "not a folder")
