"""Helpers shared by the tests."""

import os
from pathlib import Path

import crossdet.detector.search

ROOT = Path(__file__).resolve().parents[1]  #: the project's root
#: the real photos (``../shared/data/cmu-mbzirc-dev`` beside the project, or ``$CROSSDET_CMU_DATA``)
CMU_DATA = Path(os.environ.get("CROSSDET_CMU_DATA", ROOT.parent / "shared" / "data" / "cmu-mbzirc-dev"))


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


_RENDERING: list = []  # [None] when rendering works here, else [the reason]


def rendering_problem() -> str | None:
    """Why rendering does not work in this process (None: it does), checked once by opening the renderer's
    OpenGL context as ``crossdet dataset generate`` does."""
    if not _RENDERING:
        try:
            import render

            render.check_rendering()
            _RENDERING.append(None)
        except Exception as exc:  # any failure to render is a reason to skip, named in the report
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            _RENDERING.append(f"rendering unavailable here ({type(exc).__name__}: {first})")
    return _RENDERING[0]


#: the cube faces (front, side px) of datasets made by generator version 1 (``crossdet-dataset/1``): coarser than
#: the default camera beyond about 60 degrees off-axis, so that a far ring there is blurred more than its spec asks
V1_FACES = (512, 320)


def dataset_frame(spec: str, seed: int, index: int, *, faces: tuple[int, int] | None = None):
    """Frame ``index`` of a dataset spec and seed, rendered as ``crossdet dataset generate`` renders it:
    ``(image, label)``. ``faces``: the cube faces' sizes instead of the camera's (``V1_FACES``: as the first
    generator version rendered it). Skips the test, with the reason, when rendering does not work here (mark such
    tests ``render`` too, so that the report counts them before they run)."""
    import pytest

    problem = rendering_problem()
    if problem is not None:
        pytest.skip(problem)
    import render
    import fisheye
    from crossdet.dataset.spec import load_spec, sample_params

    params = sample_params(load_spec(ROOT / "datasets" / "specs" / f"{spec}.toml"), index, seed=seed)
    if faces is not None:
        params = params.replace(face_px=faces[0], side_face_px=faces[1])
    return render.render(params, dataset_camera(spec))


def dataset_camera(spec: str):
    """The camera a dataset spec renders with (its ``camera`` key)."""
    from crossdet.dataset.generate import _camera
    from crossdet.dataset.spec import load_spec

    return _camera(load_spec(ROOT / "datasets" / "specs" / f"{spec}.toml"))
