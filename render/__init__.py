"""render: labelled fisheye images of the MBZIRC landing pattern (pyrender + trimesh, headless EGL).

Optional extra: ``pip install 'crossdet[render]'``. ``import render`` works without
OpenGL; :func:`render` then raises :class:`RenderUnavailable` saying what to install.
"""

from fisheye.pattern import PatternSpec

from .contact import contact_sheet
from .params import DISTRACTORS, GROUND_TYPES, SceneParams
from .renderer import RenderUnavailable, Renderer, check_rendering, render

__all__ = ["DISTRACTORS", "GROUND_TYPES", "PatternSpec", "RenderUnavailable", "Renderer", "SceneParams", "check_rendering", "contact_sheet",
           "render"]
