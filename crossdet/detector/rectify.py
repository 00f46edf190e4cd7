"""Canonical patches: the ring mapped to a unit circle, straight bars even under fisheye.

With a camera, contour pixels are undistorted (LUT) onto a virtual pinhole
view looking along the candidate's ray: there the pattern is a perspective
image of a plane, so the cross bars are straight lines. An affine map then
sends the ring's ellipse to the unit circle. Without a camera, the affine map
acts on the image directly (real photos from perspective cameras).
"""

from __future__ import annotations

import math
from functools import lru_cache

import cv2
import numpy as np

import fisheye
from fisheye.kernels import lut_point, remap_linear, warp_linear

from ._rectify_kernels import conic_of, patch_map_kb, patch_map_kb_coarse, project_patch_points, radial_edges, radial_edges_mapped, two_circle_back, two_circle_line, vanishing_line, virtual_from_lut

__all__ = ["ViewGeometry", "Patch", "ring_edge", "conic", "concentric_rectification", "ellipse_affine"]


def _rotation_to(ray) -> np.ndarray:
    """Rotation R (virtual -> camera) whose third column is ``ray`` (three floats)."""
    r0, r1, r2 = (float(v) for v in ray)
    norm = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    z0, z1, z2 = r0 / norm, r1 / norm, r2 / norm
    a = (1.0, 0.0, 0.0) if abs(z0) < 0.9 else (0.0, 1.0, 0.0)
    d = a[0] * z0 + a[1] * z1
    x0, x1, x2 = a[0] - z0 * d, a[1] - z1 * d, -z2 * d
    nx = float(np.sqrt(x0 * x0 + x1 * x1 + x2 * x2))
    x0, x1, x2 = x0 / nx, x1 / nx, x2 / nx
    y0, y1, y2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0  # z x x
    return np.array([[x0, y0, z0], [x1, y1, z1], [x2, y2, z2]])


class ViewGeometry:
    """Maps between image pixels and a virtual perspective view (identity without a camera)."""

    def __init__(self, camera: fisheye.CameraModel | None, lut: fisheye.LutUndistorter | None) -> None:
        self.camera = camera
        self.lut = lut

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Camera-frame rays (not normalised) for pixels; NaN rows where invalid."""
        if self.lut is not None:
            und = self.lut(pixels)
            rays = np.column_stack([und, np.ones(len(und))])
            bad = ~np.isfinite(und).all(axis=1)
            if bad.any():
                rays[bad] = self.camera.unproject(pixels[bad])
            return rays
        return self.camera.unproject(pixels)

    def virtual(self, center_px) -> "VirtualView":
        """The virtual pinhole view looking along the ray of ``center_px``."""
        return VirtualView(self, np.asarray(center_px, dtype=np.float64))


class VirtualView:
    """A pinhole view (focal = camera fx) looking along the ray of ``center_px``."""

    def __init__(self, geo: ViewGeometry, center_px: np.ndarray) -> None:
        self.geo = geo
        cam = geo.camera
        if cam is None:
            self.R = None
            self.f = 1.0
        else:
            ok = False
            if geo.lut is not None:  # one pixel through the compiled table, no array checks
                x, y, ok = lut_point(float(center_px[0]), float(center_px[1]), *geo.lut.kernel_args)
                ray = (x, y, 1.0)
            if not ok:
                ray = tuple(float(v) for v in geo.rays(center_px[None, :])[0])
            if not all(math.isfinite(v) for v in ray):
                raise ValueError("candidate centre outside the camera's valid range")
            self.R = _rotation_to(ray)
            self.f = cam.fx

    def from_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Image pixels -> virtual view coordinates (pixels at focal ``f``); NaN where invalid."""
        if self.R is None:
            return np.asarray(pixels, dtype=np.float64)
        lut = self.geo.lut
        if lut is not None:  # compiled; the exact inverse only for pixels beyond the table
            pts = np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 2)
            out = np.empty_like(pts)
            miss = np.empty(len(pts), np.bool_)
            if virtual_from_lut(pts, self.R, float(self.f), out, miss, *lut.kernel_args):
                out[miss] = self._from_rays(self.geo.camera.unproject(pts[miss]))
            return out
        return self._from_rays(self.geo.rays(pixels))

    def _from_rays(self, rays: np.ndarray) -> np.ndarray:
        rays = rays @ self.R  # camera -> virtual: R^T r, as rows
        with np.errstate(invalid="ignore", divide="ignore"):
            out = self.f * rays[:, :2] / rays[:, 2:3]
        out[~(rays[:, 2] > 1e-6)] = np.nan
        return out

    def to_pixels(self, pts: np.ndarray) -> np.ndarray:
        """Virtual view coordinates -> image pixels."""
        if self.R is None:
            return np.asarray(pts, dtype=np.float64)
        rays = np.column_stack([pts / self.f, np.ones(len(pts))]) @ self.R.T
        return self.geo.camera.project(rays)

    def ray(self, pt: np.ndarray) -> np.ndarray | None:
        """Unit camera-frame ray of a virtual-view point; None without a camera."""
        if self.R is None:
            return None
        r = self.R @ np.array([pt[0] / self.f, pt[1] / self.f, 1.0])
        return r / float(np.sqrt(r @ r))


@lru_cache(maxsize=32)
def _radius(n: int, R: int) -> np.ndarray:
    c = (n - 1) / 2.0
    yy, xx = np.mgrid[0:n, 0:n]
    out = np.hypot(xx - c, yy - c) / R
    out.setflags(write=False)
    return out


_MAP_STEP = 4  #: the fisheye map of a patch is computed every 4 patch pixels and interpolated


def _kb_map(M: np.ndarray, view, cam, n: int, W: int, H: int, *, tol: float = 0.02, tol_patch: float = 0.05):
    """Source-pixel maps of an n x n patch for a Kannala-Brandt camera, and the count of valid pixels.

    The map is smooth over most of a patch: it is evaluated exactly on a grid every
    ``_MAP_STEP`` pixels and interpolated bilinearly in each grid cell whose error bound (from the
    nodes' second differences) is within ``tol`` image pixels or ``tol_patch`` patch pixels, whichever
    is larger; cells where the map bends more, or where the lens' or the frame's edge runs through,
    are evaluated pixel by pixel (``patch_map_kb_coarse``).
    """
    args = (view.R, float(view.f), cam.K, cam.D, float(cam.theta_max), W, H)
    mx = np.empty((n, n), np.float32)
    my = np.empty((n, n), np.float32)
    if n <= 3 * _MAP_STEP:
        return mx, my, patch_map_kb(M, *args, mx, my)
    return mx, my, patch_map_kb_coarse(M, _MAP_STEP, tol, tol_patch, *args, mx, my)


@lru_cache(maxsize=32)
def _ones(n: int) -> np.ndarray:
    out = np.ones((n, n), bool)
    out.setflags(write=False)
    return out


def ellipse_affine(ellipse) -> np.ndarray:
    """3x3 map from the unit circle to ``ellipse`` (cv2 convention: full axes, degrees)."""
    (ecx, ecy), (w, h), ang = ellipse
    t = np.radians(ang)
    c, s = np.cos(t), np.sin(t)
    return np.array([[c * w / 2, -s * h / 2, ecx], [s * w / 2, c * h / 2, ecy], [0.0, 0.0, 1.0]])


def conic(ellipse) -> np.ndarray:
    """Symmetric 3x3 conic matrix ``C`` with ``x^T C x = 0`` on the ellipse (``|A^-1 x|^2 - 1`` for
    ``A = ellipse_affine(ellipse)``), in closed form."""
    (cx, cy), (w, h), ang = ellipse
    t = np.radians(ang)
    c, s = float(np.cos(t)), float(np.sin(t))
    ia, ib = 4.0 / (w * w), 4.0 / (h * h)  # 1 / semi-axis^2
    a = c * c * ia + s * s * ib
    b = c * s * (ia - ib)  # half the xy coefficient
    d = s * s * ia + c * c * ib
    e = -(a * cx + b * cy)
    f = -(b * cx + d * cy)
    g = a * cx * cx + 2 * b * cx * cy + d * cy * cy - 1.0
    return np.array([[a, b, e], [b, d, f], [e, f, g]])


def concentric_rectification(outer, inner) -> np.ndarray | None:
    """Homography H that sends the image of the common centre's polar (the plane's vanishing line) to infinity.

    For the images of two concentric circles, the centre's image ``c`` is the
    generalised eigenvector of ``(C_outer, C_inner)`` with the distinct eigenvalue and
    the vanishing line is ``C_outer c``. After ``H`` the two conics are concentric
    ellipses related by an affinity, so an affine normalisation rectifies the
    plane up to a similarity: straight bars, unbiased centre. None when the conics have no such
    centre (two complex eigenvalues). Compiled, in closed form (``_kernels.vanishing_line``).
    """
    C1, C2, line = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for e, C in ((outer, C1), (inner, C2)):
        (cx, cy), (w, h), ang = e
        conic_of(float(cx), float(cy), float(w), float(h), float(ang), C)
    if not vanishing_line(C1, C2, line):
        return None
    H = np.eye(3)
    H[2] = line
    return H


class Patch:
    """Gray patch in canonical coordinates: the ring's outer edge is the circle of radius ``R`` px.

    Canonical pixel ``(i, j)`` has unit coordinates ``u = ((j - c) / R, (i - c) / R)`` with
    ``c = (n - 1) / 2``; ``G`` (3x3) maps homogeneous unit coordinates to the virtual view
    (an affinity from the ring's ellipse, or a homography after two-circle rectification).
    """

    def __init__(self, gray: np.ndarray, view: VirtualView, G, R: int, *, extent: float = 1.3) -> None:
        G = ellipse_affine(G) if not isinstance(G, np.ndarray) else np.asarray(G, dtype=np.float64)
        self.G = G
        self.R = int(R)
        self.n = 2 * int(np.ceil(extent * R)) + 1
        self.c = (self.n - 1) / 2.0
        self.view = view
        n = self.n
        # canonical pixel -> unit
        S = np.array([[1.0 / self.R, 0, -self.c / self.R], [0, 1.0 / self.R, -self.c / self.R], [0, 0, 1.0]])
        M = G @ S
        self.M = M  #: canonical patch pixel (homogeneous) -> virtual view
        H, W = gray.shape
        # bilinear samples through ``fisheye.kernels`` (OpenCV 5's arithmetic on any OpenCV: a patch has the same
        # bytes whichever is installed)
        self.img = np.empty((n, n), np.uint8)
        if view.R is None:
            valid = np.empty((n, n), np.uint8)
            count = warp_linear(gray, M, self.img, valid)
            # the patch runs off the frame (partial view) where some pixel does not fall on it
            self.valid = _ones(n) if count == n * n else valid.view(np.bool_)  # the kernel writes 0 and 1
        elif isinstance(view.geo.camera, fisheye.KannalaBrandt):
            cam = view.geo.camera
            mx, my, count = _kb_map(M, view, cam, n, W, H)
            remap_linear(gray, mx, my, self.img, True)
            self.valid = _ones(n) if count == n * n else (mx > -9.0)
        else:
            jj, ii = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
            q = np.column_stack([jj.ravel(), ii.ravel(), np.ones(n * n)]) @ M.T
            with np.errstate(divide="ignore", invalid="ignore"):
                virt = q[:, :2] / q[:, 2:3]
            px = view.to_pixels(virt)
            ok = np.isfinite(px).all(axis=1) & (q[:, 2] > 0)
            ok &= (px[:, 0] >= -0.5) & (px[:, 1] >= -0.5) & (px[:, 0] <= W - 0.5) & (px[:, 1] <= H - 0.5)
            px[~ok] = -10
            mx = px[:, 0].reshape(n, n).astype(np.float32)
            my = px[:, 1].reshape(n, n).astype(np.float32)
            remap_linear(gray, mx, my, self.img, True)
            self.valid = ok.reshape(n, n)
        # read-only like the cached all-valid mask: one array type for the compiled kernels (a writable
        # mask would compile, or load, a second specialisation of each mid-flight)
        self.valid.setflags(write=False)
        self.radius = _radius(n, self.R)  # in ring radii (cached, read-only)

    def unit_to_virtual(self, unit: np.ndarray) -> np.ndarray:
        q = np.column_stack([unit, np.ones(len(unit))]) @ self.G.T
        return q[:, :2] / q[:, 2:3]

    def edge(self, *, rising: bool = True, rays: int = 48, r_lo: float = 0.8, r_hi: float = 1.27) -> np.ndarray | None:
        """Sub-pixel points of a radial step, in virtual-view coordinates.

        Along ``rays`` spokes the strongest rising (dark -> white going outwards: the
        ring's outer edge) or falling (white -> dark: its inner edge) step between
        ``r_lo`` and ``r_hi`` ring radii is located (parabolic peak of the gradient).
        Spokes without a clear step are skipped; None if fewer than 12 remain.
        """
        ang, r_edge = radial_edges(self.img, self.valid, float(self.c), float(self.R), float(r_lo), float(r_hi),
                                   int(rays), 48, bool(rising))
        if len(ang) < 12:
            return None
        unit = np.column_stack([np.cos(ang) * r_edge, np.sin(ang) * r_edge])
        return self.unit_to_virtual(unit)

    def to_unit(self, pts: np.ndarray) -> np.ndarray:
        return (np.asarray(pts, dtype=np.float64) - self.c) / self.R

    def to_virtual(self, pts_patch: np.ndarray) -> np.ndarray:
        return self.unit_to_virtual(self.to_unit(np.atleast_2d(pts_patch)))

    def to_pixels(self, pts_patch: np.ndarray) -> np.ndarray:
        """Canonical patch pixel coordinates (x=j, y=i), (N, 2) -> image pixels (N, 2, C-contiguous); NaN where
        a point is behind the view or beyond the lens' field. One compiled pass for a Kannala-Brandt camera."""
        view = self.view
        cam = view.geo.camera if view.R is not None else None
        if isinstance(cam, fisheye.KannalaBrandt):
            pts = np.ascontiguousarray(np.atleast_2d(pts_patch), dtype=np.float64)
            out = np.empty((len(pts), 2))
            project_patch_points(self.M, pts, view.R, float(view.f), cam.K, cam.D, float(cam.theta_max), out)
            return out
        return np.ascontiguousarray(view.to_pixels(self.to_virtual(pts_patch)))

    def ray(self, pt_patch) -> tuple[float, float, float] | None:
        """Unit camera-frame ray of a patch point ``(x, y)``; None without a camera. In float math (one point)."""
        view = self.view
        if view.R is None:
            return None
        ux, uy = (float(pt_patch[0]) - self.c) / self.R, (float(pt_patch[1]) - self.c) / self.R
        (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = self.G.tolist()
        q = g20 * ux + g21 * uy + g22
        vx, vy = (g00 * ux + g01 * uy + g02) / q / view.f, (g10 * ux + g11 * uy + g12) / q / view.f
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = view.R.tolist()
        x, y, z = r00 * vx + r01 * vy + r02, r10 * vx + r11 * vy + r12, r20 * vx + r21 * vy + r22
        norm = math.sqrt(x * x + y * y + z * z)
        return x / norm, y / norm, z / norm


_NO_CAMERA = (np.eye(3), 1.0, np.eye(3), np.zeros(4), 0.0)  #: typed placeholders of the lens arguments


def ring_edge(gray: np.ndarray, view: VirtualView, G, R: int, *, rising: bool = True, rays: int = 48,
              r_lo: float = 0.8, r_hi: float = 1.27) -> np.ndarray | None:
    """``Patch(gray, view, G, R).edge(...)`` without building the patch: the spokes are sampled in the frame.

    Parameters
    ----------
    gray : ndarray
        The frame (uint8, C-contiguous).
    view : VirtualView
        The candidate's virtual view.
    G : ndarray or ellipse
        Unit circle -> virtual view (3x3), or the ring's ellipse in the virtual view.
    R : int
        Ring radius of the patch this stands for (px); sets the scale of the step search.
    rising, rays, r_lo, r_hi
        As in ``Patch.edge``.

    Returns
    -------
    ndarray or None
        Edge points in virtual-view coordinates; None if fewer than 12 spokes have a clear step.
    """
    G = ellipse_affine(G) if not isinstance(G, np.ndarray) else np.ascontiguousarray(G, dtype=np.float64)
    cam = view.geo.camera if view.R is not None else None
    if cam is None:
        lens = (False,) + _NO_CAMERA
    elif isinstance(cam, fisheye.KannalaBrandt):
        lens = (True, view.R, float(view.f), cam.K, cam.D, float(cam.theta_max))
    else:  # other lens models: through a patch
        return Patch(gray, view, G, R, extent=r_hi + 0.05).edge(rising=rising, rays=rays, r_lo=r_lo, r_hi=r_hi)
    pts = radial_edges_mapped(gray, G, *lens, float(R), float(r_lo), float(r_hi), int(rays), 48, bool(rising))
    return pts if len(pts) >= 12 else None


_CIRCLE = np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 16, endpoint=False)),
                           np.sin(np.linspace(0, 2 * np.pi, 16, endpoint=False)), np.ones(16)])


def _circle_through(G: np.ndarray) -> np.ndarray:
    """The unit circle mapped by ``G`` (16 points, virtual-view pixels)."""
    q = _CIRCLE @ G.T
    return q[:, :2] / q[:, 2:3]


def _two_circle_frame(outer: np.ndarray, inner: np.ndarray) -> np.ndarray | None:
    """Unit-circle -> virtual-view homography from edge points of the ring's outer and inner circles: the vanishing
    line of the two circles' images (``rectify.concentric_rectification``), the outer edge sent through it and
    fitted again (an affinity of a circle), mapped back."""
    e_out = cv2.fitEllipseDirect(outer.astype(np.float32))
    e_in = cv2.fitEllipseDirect(inner.astype(np.float32))
    if min(e_out[1]) <= 0 or min(e_in[1]) <= 0:
        return None
    if not 0.6 < max(e_in[1]) / max(e_out[1]) < 0.95:
        return None
    (ox, oy), (ow, oh), oa = e_out
    (ix, iy), (iw, ih), ia = e_in
    pts = np.empty((len(outer), 2), np.float32)
    ok, line, s = two_circle_line(np.array([ox, oy, ow, oh, oa]), np.array([ix, iy, iw, ih, ia]), outer, pts)
    if not ok:
        return None
    (rx, ry), (rw, rh), ra = cv2.fitEllipseDirect(pts)
    return two_circle_back(np.array([rx, ry, rw, rh, ra]), float(ox), float(oy), s, line)
