"""The detector's tests render their frames with the first generator version's cube faces (``V1_FACES``).

Each of them was designed on a rendered frame that needs one stage or rescue (a 9 px ring on a grey board, a ring
squeezed at the top edge): frames of the 512 and 320 px faces, which blur a far ring beyond the spec's own blur.
Those frames are kept as they were, so that each test still holds the case it was written for. The renderer's
faces sized from the camera (``render.rig.face_sizes``) are tested in ``tests/render/test_rig.py`` and measured in
``benchmarks/generalization.py``; a test marked ``camera_faces`` renders with them.
"""

import pytest

from tests.helpers import V1_FACES


@pytest.fixture(autouse=True)
def _v1_faces(request, monkeypatch):
    if request.node.get_closest_marker("camera_faces") is not None:
        return  # a test of a frame rendered with the camera's faces, as datasets are now made
    try:
        import render.renderer as renderer
    except Exception:  # no render extra: the rendering tests skip themselves
        return
    monkeypatch.setattr(renderer, "face_sizes", lambda camera, **kw: V1_FACES)
