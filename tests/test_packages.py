"""Package boundaries: crossdet never loads OpenGL, render says what it needs."""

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
