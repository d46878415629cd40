"""Validation of images given to the public API: one place, messages that name the parameter and the form."""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError

__all__ = ["DTYPES", "check_image", "check_same"]

#: Pixel types the library takes (``docs/conventions.md``: uint8 0..255, uint16 0..65535, floats 0..1).
DTYPES = (np.uint8, np.uint16, np.float32, np.float64)


def check_image(image, name: str = "image", *, min_size: int = 1) -> np.ndarray:
    """``image`` as an array if it is an (H, W) or (H, W, C) image with C in 1, 3, 4; else an InputError.

    Floats must be finite and on the 0..1 scale (a float image reaching 255 was meant as uint8).
    """
    form = "an array of shape (H, W) or (H, W, C) with C = 1, 3 or 4, of uint8, uint16 or float in 0..1"
    if isinstance(image, (str, os.PathLike)):
        raise InputError(f"{name} is a path ({image}): give the image itself, e.g. rsfix.image.io.read_image(path)")
    a = np.asarray(image)
    if a.dtype.type not in DTYPES:
        raise InputError(f"{name} has dtype {a.dtype}: give {form}")
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 3, 4)):
        raise InputError(f"{name} has shape {a.shape}: give {form}")
    if min(a.shape[:2]) < min_size:
        raise InputError(f"{name} is {a.shape[1]}x{a.shape[0]}: at least {min_size}x{min_size} pixels are needed")
    if a.dtype.kind == "f" and a.size:
        if not np.isfinite(a).all():
            raise InputError(f"{name} holds NaN or infinite values")
        top = float(a.max())
        if top > 1.5:
            raise InputError(f"{name} is float with values up to {top:g}: float images are on the 0..1 scale "
                             "(divide by 255, or pass uint8)")
    return a


def check_same(a: np.ndarray, b: np.ndarray, names: tuple[str, str]) -> None:
    """Refuse two images of different shapes or types."""
    if a.shape != b.shape or a.dtype != b.dtype:
        raise InputError(f"{names[0]} ({a.shape}, {a.dtype}) and {names[1]} ({b.shape}, {b.dtype}) differ: both must "
                         "be the same size and type")
