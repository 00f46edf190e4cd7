"""Camera effects in linear light, then the output curve: exposure, vignetting, blur, noise, JPEG."""

from __future__ import annotations

import cv2
import numpy as np

from .params import SceneParams

__all__ = ["apply_camera", "auto_exposure"]

GAMMA = 1 / 2.2


def auto_exposure(L: np.ndarray, valid: np.ndarray) -> float:
    """Mean-based auto exposure: the median of the valid image maps to 18% grey (linear)."""
    med = float(np.median(L[valid])) if valid.any() else 1.0
    return 0.18 / max(med, 1e-4)


def apply_camera(L: np.ndarray, valid: np.ndarray, theta: np.ndarray, p: SceneParams, rng: np.random.Generator,
                 *, blur: tuple[float, float] | None = None):
    """Linear radiance image -> 8-bit output; returns (image, exposure used).

    ``blur`` = (length px, angle deg) overrides ``p.blur_px`` / ``p.blur_angle_deg``.
    """
    blur_px, blur_angle = blur if blur is not None else (p.blur_px, p.blur_angle_deg)
    vign = 1.0 - p.vignetting * np.clip(theta / (np.pi / 2), 0, 1.2) ** 2
    img = L * vign
    gain = auto_exposure(img, valid) if p.exposure is None else float(p.exposure)
    img = img * gain
    if blur_px > 0.05:
        n = int(np.ceil(blur_px)) | 1
        k = np.zeros((n, n), np.float32)
        a = np.radians(blur_angle)
        c = (n - 1) / 2
        for t in np.linspace(-blur_px / 2, blur_px / 2, 4 * n):
            x, y = c + t * np.cos(a), c + t * np.sin(a)
            k[int(round(y)), int(round(x))] += 1
        img = cv2.filter2D(img.astype(np.float32), -1, k / k.sum(), borderType=cv2.BORDER_REPLICATE)
    img = np.clip(img, 0.0, 1.0)
    if p.photons > 0:
        img = rng.poisson(img * p.photons) / p.photons
    if p.noise > 0:
        img = img + rng.normal(0.0, p.noise, img.shape)
    img = np.clip(img, 0.0, 1.0)
    img[~valid] = 0.0
    out = (img ** GAMMA * 255 + 0.5).astype(np.uint8)
    if p.jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(p.jpeg_quality)])
        out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    return out, gain
