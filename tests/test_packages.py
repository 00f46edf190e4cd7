"""Package boundaries: crossdet never loads OpenGL nor a run-time compiler, render says what it needs."""

import subprocess
import sys

import pytest



@pytest.mark.render
def test_import_render_without_opengl_gives_clear_error():
    code = ("import sys; sys.modules['pyrender'] = None\n"
            "import render\n"
            "try:\n    render.render()\nexcept render.RenderUnavailable as e:\n    print('ERR', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ERR" in out.stdout and "libegl1" in out.stdout and "libgl1-mesa-dri" in out.stdout


def test_crossdet_never_imports_opengl():
    code = "import sys, crossdet, crossdet.geometry, crossdet.calibrate; print(any(m.startswith(('OpenGL', 'pyrender', 'render')) for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "False", out.stderr


def test_the_detector_needs_no_run_time_compiler():
    """The kernels are built with the package: a detection on a drawn frame imports neither numba nor llvmlite,
    and every kernel module crossdet and fisheye load is an extension module."""
    code = ("import sys, cv2, numpy as np, crossdet, fisheye\n"
            "img = np.full((480, 752), 90, np.uint8); cv2.rectangle(img, (300, 170), (452, 310), 230, -1)\n"
            "cv2.circle(img, (376, 240), 40, 20, 8)\n"
            "[cv2.line(img, (355, 240 - 21 * s), (397, 240 + 21 * s), 20, 8) for s in (1, -1)]\n"
            "found = crossdet.Detector(fisheye.default_camera()).detect(img)\n"
            "mods = [m for k, m in sys.modules.items() if k.startswith(('crossdet.', 'fisheye.')) and '._' in k and 'kernels' in k]\n"
            "print(len(found), any(k.split('.')[0] in ('numba', 'llvmlite') for k in sys.modules), len(mods),\n"
            "      all(m.__file__.endswith('.so') or m.__file__.endswith('.pyd') for m in mods))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    found, jit, n, compiled = out.stdout.split()
    assert (found, jit, compiled) == ("1", "False", "True") and int(n) >= 10
