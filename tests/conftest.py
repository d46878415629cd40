"""Shared fixtures: seeded textured scenes and the shipped photo.

The tests mirror the package (``tests/motion/`` tests ``rsfix.motion``, ...); every folder is a package
(``__init__.py``), so files may share a name.  Shared helpers live in one module, ``helpers.py``, which
this file puts on ``sys.path`` for every folder: ``from helpers import ...``; test files never import
each other.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))  # ``helpers`` for every test folder

from helpers import textured  # noqa: E402

from rsfix.sim.demo import sample_image  # noqa: E402


@pytest.fixture(scope="session")
def texture() -> np.ndarray:
    return textured()


@pytest.fixture(scope="session")
def photo() -> np.ndarray:
    """The shipped sample photograph, upscaled so 320 x 240 windows have room to move."""
    img = sample_image()
    return cv2.resize(img, (640, 640), interpolation=cv2.INTER_CUBIC)
