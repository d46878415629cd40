"""Shared fixtures: seeded textured scenes and exact rolling-shutter renders."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rsfix.demo import sample_image


def textured(shape=(400, 520), seed=0, sigma=1.5, channels=3) -> np.ndarray:
    """Band-limited random texture (uint8), so sub-pixel sampling is well defined."""
    rng = np.random.default_rng(seed)
    img = rng.random(shape + ((channels,) if channels > 1 else ())).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), sigma)
    img = (img - img.min()) / (img.max() - img.min())
    return (img * 255 + 0.5).astype(np.uint8)


@pytest.fixture(scope="session")
def texture() -> np.ndarray:
    return textured()


@pytest.fixture(scope="session")
def photo() -> np.ndarray:
    """The shipped sample photograph, upscaled so 320 x 240 windows have room to move."""
    img = sample_image()
    return cv2.resize(img, (640, 640), interpolation=cv2.INTER_CUBIC)
