"""A camera moving through a scene at a constant 3D velocity: exact rolling-shutter frames of a plane at a depth.

The scene is a plane parallel to the sensor at depth ``depth`` (relative units: 1 is the depth at which the
lateral velocity is given in pixels), as the camera sees it at t = 0 (the output window placed in it by the
offset, the principal point at the window's centre c).  The camera moves sideways at ``lateral_px_s`` (the
image motion that causes at depth 1, x right and y down, ``docs/conventions.md``) and forward at
``approach_per_s`` (depth units a second), without turning.  At time t a point the t = 0 view showed at p0 is
at ``p = c + ((p0 - c) - lateral t / depth) / (1 - approach t / depth)``, so output pixel p, read at t, shows
source pixel ``p0 = c + (p - c) (1 - approach t / depth) + lateral t / depth``.  Near planes move faster
than far ones (parallax), and an approached plane expands from the focus of expansion ever faster: the
motion the dense model's ``rigid`` trajectory describes.  Several planes are composited with their masks
(:mod:`rsfix.evaluate.harness`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["ApproachingPlane"]


@dataclass(frozen=True)
class ApproachingPlane:
    """A plane at ``depth`` seen by a camera moving at ``lateral_px_s`` (px/s at depth 1) and
    ``approach_per_s`` (depth units/s forward); see the module docstring."""

    depth: float
    lateral_px_s: tuple[float, float] = (0.0, 0.0)
    approach_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.depth) and self.depth > 0):
            raise InputError(f"depth {self.depth!r} must be positive")
        lat = tuple(float(v) for v in self.lateral_px_s)
        if len(lat) != 2 or not np.isfinite(lat).all() or not np.isfinite(self.approach_per_s):
            raise InputError(f"motion {self.lateral_px_s!r}, {self.approach_per_s!r}: give finite values")
        object.__setattr__(self, "lateral_px_s", lat)

    def scale(self, t_s) -> np.ndarray:
        """``1 - approach t / depth``: how much smaller the t = 0 view's content is in the view at t (the plane
        must stay in front of the camera: positive)."""
        s = 1.0 - self.approach_per_s * np.asarray(t_s, np.float64) / self.depth
        if np.any(s <= 0):
            raise InputError("the camera reaches the plane: give a smaller approach or a greater depth")
        return s

    def source_maps(self, t_rows: np.ndarray, width: int, offset: tuple[float, float]):
        """Where output pixel (x, r) samples the source, row r seen at ``t_rows[r]`` (module docstring)."""
        t = np.asarray(t_rows, np.float64)[:, None]
        h = len(t_rows)
        cx, cy = (width - 1) / 2.0, (h - 1) / 2.0
        x, y = np.arange(width)[None, :] - cx, np.arange(h)[:, None] - cy
        s = self.scale(t)
        sx = cx + x * s + self.lateral_px_s[0] * t / self.depth + offset[0]
        sy = cy + y * s + self.lateral_px_s[1] * t / self.depth + offset[1]
        return sx.astype(np.float32), np.broadcast_to(sy, sx.shape).astype(np.float32)
