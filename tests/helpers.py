"""Shared test helpers: seeded textured scenes, settings shorthands, masks."""

from __future__ import annotations

import cv2
import numpy as np

from rsfix import CorrectionSettings, WarpOptions


def textured(shape=(400, 520), seed=0, sigma=1.5, channels=3) -> np.ndarray:
    """Band-limited random texture (uint8), so sub-pixel sampling is well defined."""
    rng = np.random.default_rng(seed)
    img = rng.random(shape + ((channels,) if channels > 1 else ())).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), sigma)
    img = (img - img.min()) / (img.max() - img.min())
    return (img * 255 + 0.5).astype(np.uint8)


def dense(quality="balanced", trajectory="constant", **kw) -> CorrectionSettings:
    """The dense model's settings with ``quality`` (a name or a DenseSettings) and ``trajectory``."""
    return CorrectionSettings(model="dense", quality=quality, trajectory=trajectory, **kw)


def warp(interp="linear", border="replicate") -> WarpOptions:
    return WarpOptions(interp, border)

