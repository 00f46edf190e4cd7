import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import fisheye  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CMU_DATA = Path(os.environ.get("CROSSDET_CMU_DATA", ROOT.parent / "shared" / "data" / "cmu-mbzirc-dev"))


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
