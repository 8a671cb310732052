"""The X-corner fit on analytic checker corners (independent rendering: area-sampled, blurred, noisy)."""
from __future__ import annotations

import math

import cv2
import numpy as np

from core.marks.corner import refine_corner


def _checker(corner_uv, angle_deg, shear, size=61, sub=8, noise=2.0, seed=0):
    """A 2x2 checker whose lines cross at `corner_uv`, rotated and sheared, averaged over sub x sub samples."""
    rng = np.random.default_rng(seed)
    offsets = (np.arange(sub) + 0.5) / sub - 0.5
    u, v = np.meshgrid(np.arange(size, dtype=float), np.arange(size, dtype=float))
    total = np.zeros_like(u)
    a, c = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    for du in offsets:
        for dv in offsets:
            x, y = u + du - corner_uv[0], v + dv - corner_uv[1]
            p, q = a * x + c * y, -c * x + a * y + shear * x
            total += np.where(p * q > 0, 30.0, 220.0)
    image = cv2.GaussianBlur((total / sub ** 2).astype(np.float32), (0, 0), 0.8)
    return image + rng.normal(0.0, noise, image.shape).astype(np.float32)


def test_corner_is_found_to_hundredths_of_a_pixel():
    rng = np.random.default_rng(4)
    errors, z = [], []
    for k in range(20):
        truth = np.array([30.0, 30.0]) + rng.uniform(-0.5, 0.5, 2)
        image = _checker(truth, rng.uniform(0, 90), rng.uniform(-0.4, 0.4), seed=k)
        fit = refine_corner(image, truth + rng.normal(0, 1.0, 2), radius=4)
        assert fit.ok, fit.reason
        errors.append(np.linalg.norm(fit.uv - truth))
        z.append((fit.uv - truth) / fit.sigma_px)
    assert np.percentile(errors, 90) < 0.05
    assert np.sqrt(np.mean(np.square(z))) < 1.0   # the stated sigma covers the error


def test_a_blob_is_not_a_corner():
    u, v = np.meshgrid(np.arange(41.0), np.arange(41.0))
    blob = (200.0 * np.exp(-((u - 20) ** 2 + (v - 20) ** 2) / 30.0)).astype(np.float32)
    fit = refine_corner(blob, (20.3, 19.6), radius=4)
    assert not fit.ok and "saddle" in fit.reason
