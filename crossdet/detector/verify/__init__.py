"""Stage 3 of the detector: is there a cross inside the ring's rectified patch?

One module per test, in the paper's size bands: ``closing`` (rings under 30 px), ``thinning`` (30-150 px) and
``lines`` (larger or cut rings), the small-ring tests ``faint`` and ``model``, and ``whole``, the tests every
variant's cross must also pass (white quadrants between the bars, bars that stop at the ring). ``levels`` reads
a patch's ring and board levels for all of them.
"""

from .closing import verify_closing
from .faint import verify_faint
from .levels import PATCH_RADIUS, CrossEvidence, PatchLevels, faint_floor, patch_levels
from .lines import verify_lines
from .model import verify_model
from .thinning import verify_thinning
from .whole import continued_arms, dark_quadrants

__all__ = ["CrossEvidence", "PATCH_RADIUS", "PatchLevels", "continued_arms", "dark_quadrants", "faint_floor",
           "patch_levels", "verify_closing", "verify_faint", "verify_lines", "verify_model", "verify_thinning"]
