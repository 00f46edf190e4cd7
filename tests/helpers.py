"""Helpers shared by the tests."""

import crossdet.detector


def searched_stages(detector, img, **kw):
    """``(detections, stages)``: ``detector.detect(img, **kw)`` and the (pyramid level, crop offset) of every binary
    searched for ring candidates, in order (a spy on ``crossdet.detector.ring_candidates``)."""
    seen = []
    orig = crossdet.detector.ring_candidates

    def spy(binary, level, params, **kw):
        seen.append((level, kw.get("offset")))
        return orig(binary, level, params, **kw)

    try:
        crossdet.detector.ring_candidates = spy
        found = detector.detect(img, **kw)
    finally:
        crossdet.detector.ring_candidates = orig
    return found, seen
