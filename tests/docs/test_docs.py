"""The documentation runs as written: every Python block of README.md and docs/*.md, and the generated
parameters page matches the code."""

import os
import re
import subprocess
import sys

import pytest

from crossdet.detector.params_doc import markdown
from tests.helpers import ROOT, rendering_problem

BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
PAGES = [p for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))] if BLOCK.search(p.read_text())]
#: a block that renders (``generate``, ``render.render``) needs working OpenGL
RENDERS = re.compile(r"\bgenerate\(|render\.render\(|import render\b")


def _blocks(page) -> list[str]:
    return BLOCK.findall(page.read_text())


def test_the_readme_has_python_blocks():
    assert ROOT / "README.md" in PAGES and len(_blocks(ROOT / "README.md")) >= 3


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_python_block_runs(page, tmp_path):
    """A page's blocks run in order in one fresh interpreter from the project's root (later blocks may use what
    earlier ones made), as a reader would paste them."""
    code = "\n\n".join(_blocks(page))
    if RENDERS.search(code):
        problem = rendering_problem()
        if problem is not None:
            pytest.skip(f"{page.name} renders: {problem}")
    env = {**os.environ, "PYOPENGL_PLATFORM": os.environ.get("PYOPENGL_PLATFORM", "egl"), "MPLBACKEND": "Agg"}
    script = tmp_path / "blocks.py"
    script.write_text(code)
    res = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, f"{page.name}:\n{res.stderr[-3000:]}"


def test_the_parameters_page_is_generated_from_the_code():
    assert (ROOT / "docs" / "parameters.md").read_text().rstrip("\n") == markdown().rstrip("\n"), \
        "docs/parameters.md is out of date: python -m crossdet.detector.params_doc > docs/parameters.md"
