"""The ``ink_level`` rescue: the thinning test again on the pixels near the ink's level, so that the drone's shadow
on the board (grey, between the ink and the white) is not taken for ink.

Its cost on frames without the pattern is measured in ``benchmarks/`` (+0.3-0.5 % work on the negatives sets); the
adversarial frames' test (``test_search_bounds``) runs with it on, as with every default rescue.
"""

import numpy as np
import pytest

import crossdet
import fisheye
from crossdet.detector.params import DetectorParams
from tests.helpers import dataset_frame


def test_ink_level_is_validated():
    for bad in (0, 0.5, -0.1, True, "0.3", None):
        with pytest.raises(ValueError, match="ink_level"):
            DetectorParams(ink_level=bad)
    assert DetectorParams(ink_level=0.2).ink_level == 0.2


@pytest.mark.render
@pytest.mark.camera_faces
def test_a_rendered_ring_with_the_drone_s_shadow_inside_is_found():
    """Descent seed 9100, frame 44: a ring 95 x 82 px with the hexacopter's shadow over its centre (13 % of the
    pattern). At the levels' midpoint the shadow is ink and the skeleton branches; nearer the ink it is not."""
    img, lab = dataset_frame("descent", 9100, 44)
    cam = fisheye.default_camera()
    found = crossdet.Detector(cam).detect(img)
    assert len(found) == 1 and np.hypot(*(np.array(found[0].center) - lab["center_px"])) < 1.5
    assert found[0].variant == "thinning"
    assert crossdet.Detector(cam, DetectorParams().without("ink_level")).detect(img) == []
