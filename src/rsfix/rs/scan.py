"""The sensor's scan direction: frames turned so that their readout lines are rows read top to bottom (docs/conventions.md), and turned back."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..options import SCANS, check_choice

__all__ = ["to_scan", "from_scan"]


def to_scan(scan: str) -> Callable[[np.ndarray], np.ndarray]:
    """The function that turns a stored frame so that its readout lines are rows read top to bottom."""
    check_choice(scan, SCANS, "scan direction")
    return {"top-to-bottom": lambda a: a,
            "bottom-to-top": lambda a: np.ascontiguousarray(a[::-1]),
            "left-to-right": lambda a: np.ascontiguousarray(np.swapaxes(a, 0, 1)),
            "right-to-left": lambda a: np.ascontiguousarray(np.swapaxes(a[:, ::-1], 0, 1))}[scan]


def from_scan(scan: str) -> Callable[[np.ndarray], np.ndarray]:
    """The inverse of :func:`to_scan`."""
    check_choice(scan, SCANS, "scan direction")
    return {"top-to-bottom": lambda a: a,
            "bottom-to-top": lambda a: np.ascontiguousarray(a[::-1]),
            "left-to-right": lambda a: np.ascontiguousarray(np.swapaxes(a, 0, 1)),
            "right-to-left": lambda a: np.ascontiguousarray(np.swapaxes(a, 0, 1)[:, ::-1])}[scan]
