"""The verification chain: one ring hypothesis from its outline to a Detection, or None.

For each candidate the chain runs, in order: the cheap contrast precheck in image pixels (``precheck``), the
ellipse in the undistorted view, the rectified patch (``rectify``), the ring and board levels, the cross test
of the candidate's size band (``verify.closing``, ``verify.thinning`` or ``verify.lines``), the small-ring
tests when that fails (``verify.faint``, ``verify.model``), the whole-cross tests (``verify.whole``) and the
sub-pixel centre (``refine``). The rescues a failed hypothesis may get are named entries of
``DetectorParams.rescues``: ``board_frame`` (a small outline may be the board's dark frame: the ring inside),
``snap`` and ``snap_shape`` (a small outline moved, scaled and shaped onto the ring nearby), ``recentre`` (a cut
ring moved onto the bars' crossing and verified again), ``nested`` (a cut outline's patch searched for a ring
inside), ``shade`` (a patch lit unevenly, by a shadow's edge or glare, divided by the board's own white and tested
again: ``crossdet.detector.shade``), ``glare`` (the board's white clipped and the ink grey: the patch stretched
between its local ink and white levels, ``shade.stretched``), ``faint`` and ``model`` (the small-ring tests), ``edge_refine`` (a large ring's centre from the bars'
edges), ``squeezed`` (a ring in the closing band by its minor axis only: the thinning test too), ``ink_level``
(the thinning test again on the pixels near the ink's level: a grey shadow on the board is not ink) and
``shade_rules`` (a cross that passed its test and failed the whole-cross rules on a patch lit unevenly, judged
again divided by the board's white as ``shade`` divides it, with ``shade`` on: the drone's rotor disks darken the
quadrants), ``other_pairs`` (a thinning cross refused by the whole-cross rules: the test's other passing pairs
of skeleton lines judged by them in turn; a drone shadow's arm and a bar may be the first) and ``inner_edge`` (a
whole outline that fails, or is not an ellipse, may be a ring joined to dark shapes just outside it: the ring's
outer edge searched inside it). Every verification is charged to the frame's work budget.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import cv2
import numpy as np

from ._precheck_kernels import snap_ring
from ._stats import percentile
from .candidates import RingCandidate, ellipse_points, fit_residual, ring_candidates
from .detection import Detection
from .ellipse_fit import fit_ellipse
from .params import RESCUES, VARIANTS, DetectorParams
from .precheck import (_SNAP_COS, _SNAP_MAX_AXIS_RATIO, _SNAP_RATIOS, _SNAP_SIN, _scaled, _snap_shape, ring_precheck,
                       view_precheck)
from .rectify import Patch, ViewGeometry, _circle_through, _two_circle_frame, ellipse_affine, ring_edge
from .refine import refine_center, refine_center_edges
from .shade import SHADE_DISKS, is_glared, is_shaded, normalized, stretched

from .verify.closing import verify_closing
from .verify.faint import verify_faint
from .verify.levels import faint_floor, patch_levels, patch_radius
from .verify.lines import verify_lines
from .verify.model import verify_model
from .verify.thinning import thinning_crosses, verify_thinning
from .verify.whole import broken_arms, continued_arms, dark_margin, dark_quadrants, irregular_bars, ring_gaps

__all__ = ["RESCUES", "Verifier"]

#: the rescues a failed hypothesis may get, in the order the chain tries them (``DetectorParams.rescues``)
_VERIFY = {"closing": verify_closing, "thinning": verify_thinning, "lines": verify_lines}


def _retest(flat: Patch, variant: str, p: DetectorParams):
    """The variant's test on a patch lit again (``shade``, ``glare``): ``(evidence or None, its levels)``; no
    evidence when its levels show no ring on white."""
    lv = patch_levels(flat, p.proportions)
    if lv is None or lv.contrast < p.min_contrast or lv.ring_fill < p.min_ring_fill:
        return None, lv
    return _VERIFY[variant](flat, lv, p), lv


#: ``inner_edge``: whole outlines this large (major axis, px) that fail get their ring's outer edge searched inside
#: them (a drone's shadow's rotor disks just outside a 60-260 px ring join it to them) ...
INNER_EDGE_MIN_PX = 60.0
#: ... between these shares of their radius (the ring's ellipse 1.1-2 times smaller than the joined outline's)
INNER_EDGE_RANGE = (0.5, 0.9)
#: ... and so do those that fail the fit-residual test up to this residual (a drone's shadow joined to one side of
#: the ring bends its outline: 0.14 on a rendered one; drone-shadow benchmark: as many found at 0.3, fewer at 0.15)
INNER_EDGE_MAX_RESIDUAL = 0.2


class Verifier:
    """The verification chain of a detector's parameters and view geometry.

    Parameters
    ----------
    params : DetectorParams
    geometry : ViewGeometry
        The camera's undistortion (virtual pinhole views).
    camera : fisheye.CameraModel or None
    """

    def __init__(self, params: DetectorParams, geometry: ViewGeometry, camera) -> None:
        self.params = params
        self.geometry = geometry
        self.camera = camera
        #: ``model``'s size limit: strokes under a pixel or two, at larger sizes for strokes thinner than MBZIRC's
        shape = params.proportions
        self.model_max_px = (min(params.closing_max_px, params.model_max_px / shape.ring_scale) if shape.thin_ring
                             else params.model_max_px)

    def candidate_variant(self, minor_px: float, partial: bool) -> str:
        """A ring cut by the border goes to ``lines`` (when allowed), any other by its size."""
        return "lines" if partial and "lines" in self.params.variants else self.choose_variant(minor_px)

    def patch_step(self, variant: str, major_px: float) -> str:
        """The work-budget step (``budget.COST``) of one patch and its cross test: a small ring's (``closing``), a
        larger one's, or one rectified from its two edges or tested for lines (``rectify_min_px`` and up, or cut)."""
        if variant == "closing":
            return "patch"
        return "patch_large" if variant == "lines" or major_px >= self.params.rectify_min_px else "patch_ring"

    def choose_variant(self, minor_px: float) -> str:
        """The paper's size bands (axis < 30 px closing, 30-150 thinning, else lines), within ``params.variants``."""
        p = self.params
        band = "closing" if minor_px < p.closing_max_px else "thinning" if minor_px < p.thinning_max_px else "lines"
        if band in p.variants:
            return band
        order = {v: i for i, v in enumerate(VARIANTS)}
        return min(p.variants, key=lambda v: abs(order[v] - order[band]))

    def rectified_patch(self, gray: np.ndarray, view, ell_v, R: int, *, partial: bool = False) -> Patch:
        """Canonical patch of a ring: ellipse moved onto the ring's real outer edge, then (large rings)
        rectified projectively from the outer and inner edges (two concentric circles), twice.

        A ring cut by the frame border (``partial``) starts from an ellipse fitted to a short arc,
        often off by a good part of the radius: its outer edge is searched wider, up to three times.
        """
        if partial:
            for _ in range(3):
                edge = ring_edge(gray, view, ell_v, R, rising=True, r_lo=0.55, r_hi=1.5)
                if edge is None:
                    break
                e_new = fit_ellipse(edge)
                if not (min(e_new[1]) > 0 and 0.5 < max(e_new[1]) / max(ell_v[1]) < 2.0):
                    break
                moved = np.hypot(e_new[0][0] - ell_v[0][0], e_new[0][1] - ell_v[0][1]) / (max(ell_v[1]) / 2)
                ell_v = e_new
                if moved < 0.03:
                    break
        small = max(ell_v[1]) < self.params.closing_max_px
        # a small ring's hypothesis (convex hull of a broken ring) can be well inside the ring: search wider.
        # A larger whole ring's first look (contrast, outer edge) needs only half the patch resolution:
        # the edges are measured again, at full resolution, in the patches that follow.
        extent = 1.75 if small else 1.3
        half = not small and not partial
        patch = Patch(gray, view, ell_v, R // 2 if half else R, extent=extent)
        lv0 = patch_levels(patch, self.params.proportions)
        if (lv0 is None or lv0.contrast < 0.5 * self.params.min_contrast) and self.params.proportions.thin_ring:
            # a thin ring's stroke is a few hundredths of its radius wide: an outline a few hundredths off (a
            # coarse level's, a bar's shadow on it) samples the board beside it. Its outer edge, found first
            # within a fifth of the radius, puts the patch on it
            edge = patch.edge(rising=True, r_lo=0.8, r_hi=1.2)
            e_ring = fit_ellipse(edge) if edge is not None else None
            if e_ring is not None and min(e_ring[1]) > 0 and 0.8 < max(e_ring[1]) / max(ell_v[1]) < 1.25:
                ell_v = e_ring
                patch = Patch(gray, view, ell_v, R // 2 if half else R, extent=extent)
                lv0 = patch_levels(patch, self.params.proportions)
        if lv0 is None or lv0.contrast < 0.5 * self.params.min_contrast:
            return patch  # no ring-on-white here: rejected by the caller, skip the refits
        r_hi = 1.65 if small else 1.27
        if self.params.proportions.thin_ring:
            r_hi = 1.15  # a thin ring's outline runs along it; farther out, the board's frame has the stronger edge
        edge = patch.edge(rising=True, r_hi=r_hi)
        if edge is None:
            return Patch(gray, view, ell_v, R, extent=extent) if half else patch
        e_out = fit_ellipse(edge)
        if not (min(e_out[1]) > 0 and 0.7 < max(e_out[1]) / max(ell_v[1]) < (1.7 if small else 1.3)):
            return Patch(gray, view, ell_v, R, extent=extent) if half else patch
        G = best = ellipse_affine(e_out)  # unit circle -> virtual view
        if max(e_out[1]) >= self.params.rectify_min_px:
            # the inner edge is searched up to 0.15 ring radii beyond it, short of the outer edge
            shape = self.params.proportions
            inner_hi = min(shape.inner + 0.15, 0.5 * (1.0 + shape.inner) + 0.1)
            # the edges of each frame are sampled in the image (``ring_edge``): only the last frame's patch is built
            for _ in range(2):
                outer = ring_edge(gray, view, G, R, rising=True)
                inner = ring_edge(gray, view, G, R, rising=False, r_lo=0.4, r_hi=inner_hi)
                if outer is None or inner is None:
                    break
                G_new = _two_circle_frame(outer, inner)
                if G_new is None:
                    break
                if G[2, 0] or G[2, 1]:
                    # already rectified: stop when the new frame moves the ring by < 0.2 px
                    if np.max(np.abs(_circle_through(G_new) - _circle_through(G))) < 0.2:
                        break
                G = best = G_new
        patch = Patch(gray, view, best, R)
        patch.outer_ellipse = e_out
        return patch

    def verify(self, gray: np.ndarray, cand: RingCandidate, t: dict, *, snap: bool = False,
                work: "_Work | None" = None) -> Detection | None:
        """Verify one candidate; a small outline that fails may be the board's dark frame (real boards have one,
        a square about twice the ring's size): then the ring inside it is tried, ``params.frame_ratio`` its size.
        With ``snap`` (a small or holed board region), a small outline that still fails is moved and scaled onto
        the darkest ring on white nearby (``snap_ring``) and verified once more."""
        det = self.verify_one(gray, cand, t, work)
        p = self.params
        if det is not None or cand.partial or cand.major_px >= 2 * p.closing_max_px:
            return det
        frame = "board_frame" in p.rescues and cand.major_px * p.frame_ratio >= p.min_ring_px
        if frame:
            det = self.verify_one(gray, _scaled(cand, p.frame_ratio), t, work)
        (cx, cy), (w, h), ang = cand.ellipse
        if det is not None or not (snap and "snap" in p.rescues) or max(w, h) > _SNAP_MAX_AXIS_RATIO * min(w, h):
            return det
        # a small outline is often off the ring by a part of its radius (a hull of broken pieces, the frame's
        # rounded square): the ellipse of its shape, moved and scaled onto the darkest ring on white nearby, then
        # its shape fitted to the ring
        for base in (1.0, p.frame_ratio) if frame else (1.0,):
            if work is not None and not work.afford("snap"):
                return None
            t0 = time.perf_counter()
            sc, x, y, k = snap_ring(gray, float(cx), float(cy), float(w), float(h), float(ang), base * _SNAP_RATIOS,
                                    float(p.snap_shift), _SNAP_COS, _SNAP_SIN)
            t["verification"] += time.perf_counter() - t0
            if sc < p.snap_min_contrast or max(w, h) * k < p.min_ring_px:
                continue
            ell = ((x, y), (w * k, h * k), ang)
            if max(w, h) * k < p.model_max_px and "snap_shape" in p.rescues:
                ell = _snap_shape(gray, ell, turn_deg=p.snap_shape_turn_deg, squeeze=p.snap_shape_squeeze)  # a tiny ring's shape, fitted (a larger one's outline has it)
            det = self.verify_one(gray, RingCandidate(ellipse_points(ell), ell, cand.residual, cand.hole_fraction,
                                                       cand.level), t, work)
            if det is not None:
                return det
        return None

    def verify_one(self, gray: np.ndarray, cand: RingCandidate, t: dict, work: "_Work | None" = None) -> Detection | None:
        """One hypothesis verified, one unit of the frame's work budget (None, unverified, once it is spent)."""
        if work is not None and not work.budget.verify(work.stage):
            return None
        p = self.params
        clock = time.perf_counter
        t0 = clock()
        variant = self.candidate_variant(cand.minor_px, cand.partial)
        small = variant == "closing"
        bent = cand.residual > p.max_fit_residual  # not an ellipse in the image: the precheck's samples would miss it
        if not cand.partial and not bent and not ring_precheck(gray, cand, p, small=small):
            t["verification"] += clock() - t0
            return None
        in_view = bent and not cand.partial  # a whole ring bent by the lens: prechecked on its ellipse in the view
        if work is not None:
            work.charge("view_precheck" if in_view else self.patch_step(variant, cand.major_px))
        try:
            view = self.geometry.virtual(cand.ellipse[0])
        except ValueError:
            return None
        # a small ring's convex hull can have only a handful of points: then its image-space ellipse stands in,
        # and the pattern must score higher (such hulls come from noise too)
        short = len(cand.contour) < 8
        outline = ellipse_points(cand.ellipse) if short else cand.contour
        pts_v = view.from_pixels(outline)
        pts_v = pts_v[np.isfinite(pts_v).all(axis=1)]
        if len(pts_v) < 8:
            return None
        ell_v = fit_ellipse(pts_v)
        if min(ell_v[1]) <= 0:
            return None
        residual = fit_residual(pts_v, ell_v) if bent else cand.residual
        # a whole outline this large that fails may be a ring joined to a shadow just outside it
        inner = not cand.partial and not small and "inner_edge" in p.rescues and cand.major_px >= INNER_EDGE_MIN_PX
        if residual > (1.5 if bent else 1.0) * p.max_fit_residual:
            if inner and residual <= INNER_EDGE_MAX_RESIDUAL:  # not an ellipse: joined over part of its outline
                return self.inner_edge(gray, view, ell_v, t, work)
            return None
        if in_view:
            if not view_precheck(gray, view, ell_v, cand.major_px, p):
                t["verification"] += clock() - t0
                return None
            if work is not None:
                work.charge(self.patch_step(variant, cand.major_px))
        patch, det = self.verify_view(gray, view, ell_v, variant, residual, cand.ellipse, cand.major_px,
                                       partial=cand.partial, t=t, t0=t0, work=work)
        if det is None and small and not cand.partial and cand.major_px >= p.closing_max_px \
                and "squeezed" in p.rescues and "thinning" in p.variants:
            # a foreshortened ring, in the closing band by its minor axis and beyond it by its major: a dark mark
            # in one quadrant (a shadow's arm, a scratch) splits that white area, and the four-areas count fails;
            # the skeleton's four arms do not depend on the quadrants' areas
            if work is not None and not work.afford(self.patch_step("thinning", cand.major_px)):
                return None
            patch, det = self.verify_view(gray, view, ell_v, "thinning", residual, cand.ellipse, cand.major_px,
                                           partial=False, t=t, t0=clock(), work=work)
        if det is None and cand.partial and "nested" in p.rescues:
            det = self.nested(gray, view, patch, t, work)
        if det is None and inner:
            det = self.inner_edge(gray, view, ell_v, t, work)
        if det is not None and short and det.score < p.short_hull_min_score:
            return None
        return det

    def verify_view(self, gray, view, ell_v, variant: str, residual: float, ellipse_px, major_px: float, *,
                     partial: bool, t: dict, t0: float, recentre: bool = True, lit: Patch | None = None,
                     strict: bool = False, work: "_Work | None" = None):
        """Patch, levels, cross variant and centre of a ring hypothesis (ellipse in the virtual view).

        A border-cut ring's ellipse comes from a short arc and can sit a good part of the radius
        off: there the bars may cross up to twice as far from the patch centre, and the
        hypothesis is moved onto the crossing and verified once more from the start.
        ``lit``: the hypothesis' patch, made already, to be judged divided by its board's white only (``shade``;
        the second look at a shaded patch whose cross passed its variant and failed the whole-cross rules).
        ``strict``: a ring cut by the frame's edge inside a patch, judged by ``params.edge_cut_max_faults``
        (``_whole``).
        Returns ``(patch, detection or None)``.
        """
        p = self.params
        clock = time.perf_counter
        small = variant == "closing"
        if lit is None:
            patch = self.rectified_patch(gray, view, ell_v, patch_radius(variant, p.proportions), partial=partial)
        else:
            patch = lit
        lv = patch_levels(patch, p.proportions)
        ok = lv is not None and lv.contrast >= p.min_contrast and lv.ring_fill >= p.min_ring_fill
        ev = _VERIFY[variant](patch, lv, p) if ok and lit is None else None
        relit = False  # the patch judged is a lit-again copy (``shade``, ``glare``)
        if ev is None and ok and partial and recentre and lit is None and variant == "lines" \
                and "recentre" in p.rescues:
            far = _VERIFY[variant](patch, lv, replace(p, max_center_offset=p.recentre_max_offset))
            if far is not None:
                _, axes, ang = ell_v
                c_v = patch.to_virtual(np.array([far.center]))[0]
                t["verification"] += clock() - t0
                if work is not None:
                    work.charge(self.patch_step(variant, major_px))
                moved = self.verify_view(gray, view, ((float(c_v[0]), float(c_v[1])), axes, ang), variant, residual,
                                         ellipse_px, major_px, partial=True, t=t, t0=clock(), recentre=False,
                                         strict=strict, work=work)
                if moved[1] is not None:
                    return moved
                # the moved patch's outer edge, found again, can put it back where it was: a ring close by and
                # tilted has the centre of its image's ellipse that far off the pattern's. The crossing found here
                # is then judged as it is, within ``partial_max_center_offset`` (below)
                t0 = clock()
                ev = far
        if ev is None and ok and "shade" in p.rescues and is_shaded(patch):
            # a shadow's edge (or glare) across the pattern: the patch at one contrast on both sides of it
            for disk in SHADE_DISKS:  # the white under a broad shadow, then under one as narrow as a rotor's disk
                if work is not None:
                    work.charge(self.patch_step(variant, major_px))
                flat = normalized(patch, p.proportions, disk=disk)
                ev, lv_f = _retest(flat, variant, p)
                if ev is not None:
                    patch, lv, relit = flat, lv_f, True
                    break
        if lit is not None and ev is None:
            return patch, None
        if ev is None and lv is not None and lv.contrast >= p.min_contrast and "glare" in p.rescues \
                and is_glared(patch, lv):
            # glare on the board: the white clipped and the ink grey under it; between the local ink and white
            # levels the pattern is at one contrast again
            if work is not None:
                work.charge(self.patch_step(variant, major_px))
            flat = stretched(patch, p.proportions)
            ev, lv_f = _retest(flat, variant, p)
            if ev is not None:
                patch, lv, ok, relit = flat, lv_f, True, True
        if ev is None and ok and variant == "thinning" and "ink_level" in p.rescues:
            # the drone's shadow on the board, grey between the ink and the white: at the levels' midpoint it is
            # ink, and its arms and body add branches to the skeleton; the pixels near the ink's own level are the
            # ring and the bars alone
            if work is not None:
                work.charge(self.patch_step(variant, major_px))
            lv_ink = replace(lv, threshold=lv.dark + p.ink_level * lv.contrast)
            ev = _VERIFY[variant](patch, lv_ink, p)
            if ev is not None:
                lv = lv_ink
        # a small ring that fails its variant: the small-ring tests, when its patch shows a ring on white at all
        small_ok = ev is None and small and major_px < p.closing_max_px and lv is not None \
            and lv.contrast >= faint_floor(p, lv.white)
        if small_ok and "faint" in p.rescues:
            if work is not None:
                work.charge("faint")
            ev = verify_faint(patch, lv, p, scale=2 * patch.R / max(major_px, 1.0))  # faint or blurred small ring
            if ev is not None and major_px >= p.whole_cross_min_px and ev.bars == 2:
                # a small cross read from an angular profile alone (another ring's arc, the gap between two boards
                # read as arms): on a ring large enough, the pattern's image must fit the gray levels too
                if work is not None:
                    work.charge("model")
                if verify_model(gray, patch, p, major_px=major_px) is None:
                    ev = None
        # strokes under a pixel: the pattern's image fitted to the gray levels. Also for a ring cut by the border
        # whose minor axis is in the closing band (a small ring squeezed far off-axis at the top or bottom of a
        # fisheye frame: strokes a pixel or two across, too thin for the bars' lines), on the pixels in the frame
        whole_fit = small_ok and major_px < self.model_max_px
        cut_fit = not whole_fit and partial and min(ellipse_px[1]) < p.closing_max_px and lv is not None \
            and lv.contrast >= faint_floor(p, lv.white)
        by_model = False
        if ev is None and (whole_fit or cut_fit) and "model" in p.rescues:
            if work is not None:
                work.charge("model")
            ev = verify_model(gray, patch, p, major_px=major_px, cut=cut_fit)
            by_model = ev is not None
        t1 = clock()
        t["verification"] += t1 - t0
        if ev is None:
            return patch, None
        # a cut ring's patch is centred on its outer ellipse's centre (not rectified from two edges), which a
        # steep tilt close by moves off the pattern's centre: its refined crossing may be farther off
        reach = p.partial_max_center_offset if partial and variant == "lines" else p.max_center_offset
        c_patch = self._crossing(patch, lv, ev, reach)
        t["refinement"] += clock() - t1
        if c_patch is None:
            return patch, None
        if major_px >= p.whole_cross_min_px and not self._whole(patch, lv, c_patch, ev.angles, variant,
                                                                strict=strict):
            # the "bars" go on beyond the ring, or what lies between them is not board: no cross. Unless another
            # pair of the skeleton's lines is the cross (a drone's shadow: its arms, as dark as the ink under it, may
            # be the thinning test's first pair with a bar), or the board is lit unevenly (its rotor disks darken the
            # quadrants): then the cross is judged once more on the patch divided by the board's white
            other = None
            if variant == "thinning" and "other_pairs" in p.rescues:
                if work is not None:
                    work.charge(self.patch_step(variant, major_px))
                other = self._other_pair(patch, lv, ev, reach)
            if other is None:
                if relit or lit is not None or not {"shade", "shade_rules"} <= p.rescues or not is_shaded(patch):
                    return patch, None
                return self.verify_view(gray, view, ell_v, variant, residual, ellipse_px, major_px, partial=partial,
                                        t=t, t0=clock(), recentre=False, lit=patch, strict=strict, work=work)
            ev, c_patch = other
        if "edge_refine" in p.rescues and major_px >= p.edge_min_px and ev.bars == 2:
            # a large ring: the bars' edges at full resolution, which a shadow across the pattern does not move
            t2 = clock()
            sharp = refine_center_edges(gray, patch, c_patch, ev.angles, widths=p.proportions.bar_width(0.12, 0.32))
            if sharp is not None:
                c_patch = sharp
            t["refinement"] += clock() - t2
        cu, cv = (float(v) for v in patch.to_pixels(c_patch[None, :])[0])
        H, W = gray.shape
        if not (-0.5 <= cu <= W - 0.5 and -0.5 <= cv <= H - 0.5):  # (False for NaN too)
            return patch, None  # the crossing is off the frame: nothing to report in image pixels
        fit_q = max(0.0, 1.0 - residual / p.max_fit_residual)
        contrast_q = min(1.0, lv.contrast / 80.0)
        score = min(max(0.25 * fit_q + 0.25 * contrast_q + 0.5 * float(ev.evidence), 0.0), 1.0)
        if score < (p.model_min_score if by_model else p.min_score):
            return patch, None
        distance = None
        ray = patch.ray(c_patch)
        if self.camera is not None:
            # the major semi-axis in the virtual pinhole view is the least foreshortened
            outer = getattr(patch, "outer_ellipse", ell_v)
            distance = float(view.f * (p.ring_diameter_m / 2) / (max(outer[1]) / 2))
        (ex, ey), (ew, eh), ea = ellipse_px
        return patch, Detection(
            center=(cu, cv),
            variant=variant,
            score=score,
            ellipse=((float(ex), float(ey)), (float(ew), float(eh)), float(ea)),
            distance_m=distance,
            ray=None if ray is None else tuple(float(v) for v in ray),
        )

    def _whole(self, patch: Patch, lv, c_patch, angles, variant: str, *, strict: bool = False) -> bool:
        """The whole-cross rules (``verify.whole``): the bars stop at the ring, the quadrants between them are
        board, the board's margin beyond the ring is white (but for a small thin ring, whose blurred margin reads
        dark in places), and (but for the closing variant) each arm is ink from the crossing to the ring; the lines
        variant's ring (but for a thin ring, a pixel or so in the patch, which reads broken in places) is ink all
        round, and its bars straight and as wide all along (but on a board lit unevenly: a drone's shadow's arms
        beside the bars widen their dark runs). ``strict`` (a ring cut by the frame's edge inside a patch): at most
        ``edge_cut_max_faults`` dark quadrants and broken arms."""
        p = self.params
        most_dark, most_broken = p.max_dark_quadrants, p.max_broken_arms
        if strict:
            most_dark, most_broken = min(most_dark, p.edge_cut_max_faults), min(most_broken, p.edge_cut_max_faults)
        closing = variant == "closing"
        thin = p.proportions.thin_ring
        margin = None if closing and thin else p.max_dark_margin_closing if closing else p.max_dark_margin
        return not (continued_arms(patch, lv, angles, depth=p.continued_arm_depth) > p.max_continued_arms
                    or dark_quadrants(patch, lv, c_patch, angles, depth=p.dark_quadrant_depth) > most_dark
                    or (not closing and broken_arms(patch, lv, c_patch, angles, depth=p.broken_arm_depth,
                                                    shape=p.proportions) > most_broken)
                    or (margin is not None and dark_margin(patch, lv) > margin)
                    or (variant == "lines" and not thin and ring_gaps(patch, lv, p.proportions) > p.max_ring_gaps)
                    or (variant == "lines" and p.max_irregular_bars < 1 and not is_shaded(patch)
                        and irregular_bars(patch, lv, c_patch, angles) > p.max_irregular_bars))

    @staticmethod
    def _crossing(patch: Patch, lv, ev, reach: float):
        """The cross's refined centre in patch pixels (``refine_center``; a fitted evidence's own), or None when
        there is none, it is over ``reach`` patch radii from the centre, or the "bars" are not bar-like."""
        ref = (np.array(ev.center), (0.0, 0.0)) if ev.fitted else refine_center(patch, lv, ev)
        if ref is None and ev.bars == 1:
            # one bar clear and the other faded on a clipped board (``verify_faint``): the ring's centre, on a
            # small ring whose canonical frame was fitted to its outer edge
            ref = np.array([patch.c, patch.c]), (0.0, 0.0)
        if ref is None:
            return None
        c_patch, spreads = ref
        if math.hypot(c_patch[0] - patch.c, c_patch[1] - patch.c) > reach * patch.R or max(spreads) > 0.13:
            return None
        return c_patch

    def _other_pair(self, patch: Patch, lv, ev, reach: float):
        """``other_pairs``: the first of the thinning test's other passing line pairs (``thinning_crosses``) whose
        crossing (``_crossing``) passes the whole-cross rules, as ``(evidence, crossing)``; None if none does."""
        for alt in thinning_crosses(patch, lv, self.params):
            if np.allclose(alt.angles, ev.angles) and np.allclose(alt.center, ev.center):
                continue  # the pair already judged
            c_alt = self._crossing(patch, lv, alt, reach)
            if c_alt is not None and self._whole(patch, lv, c_alt, alt.angles, "thinning"):
                return alt, c_alt
        return None

    def inner_edge(self, gray: np.ndarray, view, ell_v, t: dict, work: "_Work | None" = None) -> Detection | None:
        """``inner_edge``: a whole outline that failed, or is not an ellipse (``INNER_EDGE_MAX_RESIDUAL``), may be a
        ring joined to dark shapes just outside it (the rotor disks or the body of a drone's shadow on the board's
        white margin): its outline, and the ellipse fitted to it, are then larger than the ring. The ring's outer
        edge is searched inside it (``INNER_EDGE_RANGE`` of its radius) and, when an ellipse, verified from the
        start: a verification of its own in the work budget."""
        if work is not None:  # a verification of its own, started within the caps
            if not work.budget.verify(work.stage):
                return None
            work.charge("view_precheck")
        lo, hi = INNER_EDGE_RANGE
        edge = ring_edge(gray, view, ell_v, 32, rising=True, r_lo=lo, r_hi=hi)
        if edge is None:
            return None
        e_in = fit_ellipse(edge)
        if min(e_in[1]) <= 0 or not lo <= max(e_in[1]) / max(ell_v[1]) <= hi:
            return None
        residual = fit_residual(edge, e_in)
        if residual > self.params.max_fit_residual:
            return None
        px = view.to_pixels(ellipse_points(e_in))
        px = px[np.isfinite(px).all(axis=1)]
        if len(px) < 8:
            return None
        ell_px = fit_ellipse(px)
        variant = self.candidate_variant(min(ell_px[1]), False)
        if work is not None:
            work.charge(self.patch_step(variant, max(ell_px[1])))
        _, det = self.verify_view(gray, view, e_in, variant, residual, ell_px, max(ell_px[1]), partial=False, t=t,
                                  t0=time.perf_counter(), work=work)
        return det

    def nested(self, gray: np.ndarray, view, patch: Patch, t: dict, work: "_Work | None" = None) -> Detection | None:
        """Search a failed border-cut hypothesis' undistorted patch for a smaller ring inside it.

        Near the frame border a fisheye bends and squeezes the pattern; the outline found there is
        often the board's or the car's, cut by the border, with the ring inside. In the patch (a
        perspective view) that ring is an ordinary ellipse: the patch is thresholded and searched
        like a frame (border-cut rings included), and each ring found is verified from the start.
        The frame's edge runs through the patch where part of it lies off the frame: a ring's outline that
        meets it there is tried as a cut ring too (``ring_candidates``' ``frame_edge``), as well as an
        outline like any other (a small ring 75 degrees off-axis at a fisheye's top or bottom edge, its centre
        a pixel or two inside the frame, is cut there and nowhere else).
        """
        p = self.params
        t0 = time.perf_counter()
        img = patch.img.copy()
        if not patch.valid.any():
            return None
        white = percentile(img[patch.valid], 90)
        img[~patch.valid] = int(white)  # off the frame: board-white, so it adds no dark edges
        block = max(11, 2 * (patch.n // 16) + 1)
        b = cv2.adaptiveThreshold(img, 255, cv2.ADAPTIVE_THRESH_MEAN_C, cv2.THRESH_BINARY_INV, block, p.offset)
        b[~patch.valid] = 0
        if work is not None:
            work.charge("nested")
        edge = None if patch.valid.all() else cv2.dilate((~patch.valid).astype(np.uint8), np.ones((3, 3), np.uint8))
        sub = ring_candidates(b, 0, p, partial=True, frame_edge=edge)
        t["verification"] += time.perf_counter() - t0
        for c in sorted(sub, key=lambda c: -c.major_px):
            if c.major_px > 0.85 * patch.n or c.major_px < 0.15 * patch.n:
                continue
            if work is not None and not work.afford("patch_large"):
                return None
            t0 = time.perf_counter()
            pts_v = patch.to_virtual(c.contour)
            ell_v = fit_ellipse(pts_v)
            if min(ell_v[1]) <= 0:
                continue
            px = view.to_pixels(pts_v)
            px = px[np.isfinite(px).all(axis=1)]
            if len(px) < 8:
                continue
            ell_px = fit_ellipse(px)
            variant = self.candidate_variant(min(ell_px[1]), c.partial)
            _, det = self.verify_view(gray, view, ell_v, variant, c.residual, ell_px, max(ell_px[1]),
                                       partial=c.partial, t=t, t0=t0, strict=c.edge_cut, work=work)
            if det is not None:
                return det
        return None
