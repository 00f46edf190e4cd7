"""How many patterns the search looks for."""

import numpy as np
import pytest

import crossdet
from crossdet.detector.params import DetectorParams
from tests.detector.drawn import draw_pattern_on


def test_max_detections_limits_the_search_but_zero_finds_every_pattern():
    import crossdet

    img = np.full((300, 500), 90, np.uint8)
    img = draw_pattern_on(img, (130, 150), 80)
    img = draw_pattern_on(img, (370, 150), 60)
    truth = [(130, 150), (370, 150)]
    one = crossdet.Detector(None).detect(img)
    every = crossdet.Detector(None, DetectorParams(max_detections=0)).detect(img)
    assert len(one) == 1 and len(every) == 2
    for d in every:
        assert min(np.hypot(d.center[0] - x, d.center[1] - y) for x, y in truth) < 1.0
    with pytest.raises(ValueError, match="max_detections"):
        DetectorParams(max_detections=-1)
