import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import fisheye  # noqa: E402

from tests.helpers import CMU_DATA, ROOT, rendering_problem  # noqa: E402,F401  (CMU_DATA, ROOT: re-exported)


def kb_cameras():
    """Several Kannala-Brandt cameras: the default, a longer lens, other coefficients."""
    return {
        "default": fisheye.default_camera(),
        "long": fisheye.KannalaBrandt(np.array([[320.0, 0, 400], [0, 318.0, 300], [0, 0, 1]]),
                                      [0.02, -0.01, 0.003, -0.0005], (800, 600)),
        "wide": fisheye.KannalaBrandt(np.array([[220.0, 0, 330], [0, 221.0, 250], [0, 0, 1]]),
                                      [-0.01, 0.02, -0.01, 0.002], (640, 480)),
    }


@pytest.fixture(params=list(kb_cameras()))
def kb_camera(request):
    return kb_cameras()[request.param]


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def pytest_collection_modifyitems(config, items):
    """Tests marked ``render`` are skipped, with the reason, when rendering does not work here."""
    marked = [item for item in items if item.get_closest_marker("render") is not None]
    if not marked:
        return
    problem = rendering_problem()
    if problem is not None:
        skip = pytest.mark.skip(reason=problem)
        for item in marked:
            item.add_marker(skip)
