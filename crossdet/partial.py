"""Partial views (ring not whole, typically below 1.5 m): placeholder until implemented."""

from __future__ import annotations

__all__ = ["detect_partial"]


def detect_partial(gray, pyr, geometry, params, *, exclude=()):
    return []
