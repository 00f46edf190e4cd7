"""Helpers shared by the tests."""

import crossdet.detector.search


def searched_stages(detector, img, **kw):
    """``(detections, stages)``: ``detector.detect(img, **kw)`` and the (pyramid level, crop offset) of every binary
    searched for ring candidates, in order (a spy on ``crossdet.detector.search.ring_candidates``)."""
    seen = []
    orig = crossdet.detector.search.ring_candidates

    def spy(binary, level, params, **kw):
        seen.append((level, kw.get("offset")))
        return orig(binary, level, params, **kw)

    try:
        crossdet.detector.search.ring_candidates = spy
        found = detector.detect(img, **kw)
    finally:
        crossdet.detector.search.ring_candidates = orig
    return found, seen


def dataset_frame(spec: str, seed: int, index: int):
    """Frame ``index`` of a dataset spec and seed, rendered as ``crossdet dataset generate`` renders it:
    ``(image, label)``. Skips the test when the render extra is not installed."""
    import os
    from pathlib import Path

    import pytest

    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    render = pytest.importorskip("render")
    import fisheye
    from crossdet.dataset.spec import load_spec, sample_params

    root = Path(__file__).resolve().parents[1]
    params = sample_params(load_spec(root / "datasets" / "specs" / f"{spec}.toml"), index, seed=seed)
    return render.render(params, fisheye.default_camera())
