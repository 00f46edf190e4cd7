"""Dataset specs and generation (needs the ``render`` extra; imported lazily by the CLI)."""

from .spec import Spec, load_spec, sample_params

__all__ = ["Spec", "load_spec", "sample_params"]
