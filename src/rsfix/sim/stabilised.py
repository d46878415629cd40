"""A camera with in-camera stabilisation: frames rendered along a virtual, smooth orientation while the gyro
records the shaking camera's, and the per-frame orientations the camera would record beside them (GoPro's
``CORI``/``IORI``: :mod:`rsfix.gyro.in_camera`).

The real camera is ``camera`` (a :class:`~rsfix.sim.rotating.RotatingCamera`, shaking: its gyro is
:func:`rsfix.sim.gyro.simulated_log` of it); the virtual one is ``virtual`` (the same lens, its smoothed path: the
slow turn without the shake).  ``S(t) = R_c(t)^T R_v(t)`` is the image's orientation relative to the camera's; frame
k records ``S(t_k)`` (``t_k`` when its first row is read).  How a frame's rows come out (:class:`Stabiliser`):

- ``GLOBAL``: every row of frame k is the virtual camera's view at ``t_k`` (HyperSmooth: the rolling shutter
  removed with the shake);
- ``PER_FRAME``: the sensor's rows, read at ``t_k + r tau`` along the real camera, turned by frame k's ``S(t_k)``
  (a warp per frame: the rolling shutter kept, relative to the camera's turn).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..gyro.in_camera import InCameraOrientation
from .rotating import RotatingCamera

__all__ = ["Stabiliser", "StabilisedCamera", "matrix_to_quat"]


class Stabiliser(str, Enum):
    """How the simulated camera's stabilisation treats a frame's rows (module docstring)."""

    GLOBAL = "global"
    PER_FRAME = "per-frame"


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4), (w, x, y, z), of rotation matrices (N, 3, 3) (the inverse of
    :func:`rsfix.path.orientation.quat_to_matrix`; the largest of the four components solved first)."""
    r = np.asarray(r, np.float64).reshape(-1, 3, 3)
    tr = np.trace(r, axis1=1, axis2=2)
    cand = np.stack([1 + tr, 1 + 2 * r[:, 0, 0] - tr, 1 + 2 * r[:, 1, 1] - tr, 1 + 2 * r[:, 2, 2] - tr], -1)
    k = np.argmax(cand, -1)
    q = np.empty((len(r), 4))
    for i, m in enumerate(r):
        s = 2.0 * np.sqrt(max(cand[i, k[i]], 1e-300))
        off = {0: (m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]),
               1: (m[2, 1] - m[1, 2], m[0, 1] + m[1, 0], m[0, 2] + m[2, 0]),
               2: (m[0, 2] - m[2, 0], m[0, 1] + m[1, 0], m[1, 2] + m[2, 1]),
               3: (m[1, 0] - m[0, 1], m[0, 2] + m[2, 0], m[1, 2] + m[2, 1])}[int(k[i])]
        big = s / 4
        rest = [v / s for v in off]
        q[i] = {0: (big, *rest), 1: (rest[0], big, rest[1], rest[2]), 2: (rest[0], rest[1], big, rest[2]),
                3: (rest[0], rest[1], rest[2], big)}[int(k[i])]
    return q * np.where(q[:, :1] < 0, -1.0, 1.0)


@dataclass(frozen=True)
class StabilisedCamera:
    """A shaking ``camera`` whose frames are stabilised to ``virtual``'s orientation (module docstring); pass it to
    :func:`rsfix.sim.simulate.render_clip` as the path, with the sensor's timing (``GLOBAL`` ignores its row time:
    every row at the frame's start)."""

    camera: RotatingCamera
    virtual: RotatingCamera
    stabiliser: Stabiliser = Stabiliser.GLOBAL

    def image_orientation(self, t_s) -> np.ndarray:
        """``S(t) = R_c(t)^T R_v(t)`` (N, 3, 3)."""
        return np.einsum("nji,njk->nik", self.camera._rotations(t_s), self.virtual._rotations(t_s))

    def recorded(self, frame_times_s) -> InCameraOrientation:
        """What the camera records for frames starting at ``frame_times_s``: ``S`` and its own orientation."""
        t = np.asarray(frame_times_s, np.float64)
        return InCameraOrientation(matrix_to_quat(self.image_orientation(t)),
                                   matrix_to_quat(self.camera._rotations(t)), "simulated CORI/IORI")

    def source_maps(self, t_rows: np.ndarray, width: int, offset: tuple[float, float]):
        """Where output pixel (x, r) samples the source (the t = 0 view of the scene), the frame starting at
        ``t_rows[0]``."""
        t = np.asarray(t_rows, np.float64)
        if self.stabiliser is Stabiliser.GLOBAL:
            return self.virtual.source_maps(np.full_like(t, t[0]), width, offset)
        h = len(t)
        c = ((width - 1) / 2.0, (h - 1) / 2.0)
        x, y = np.meshgrid(np.arange(width) - c[0], np.arange(h) - c[1])
        rot = self.camera._rotations(t) @ self.image_orientation([t[0]])[0]  # R_c(t_row) S_k, every row
        sx, sy = self.camera._turn(x, y, rot)
        return ((sx + c[0] + offset[0]).astype(np.float32), (sy + c[1] + offset[1]).astype(np.float32))
