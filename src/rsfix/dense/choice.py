"""One motion or many (``--model auto``): whether one velocity describes a frame's measured velocity field.

The dense model measures a velocity per pixel; where one velocity (the field's median) corrects every pixel
to within ``tolerance_px`` of the field's own correction, apart from at most ``share`` of the frame (the pixels that
the flows' median displacement keeps inside every neighbour: elsewhere the content left the view), the frame is corrected with that one
velocity, as the global model corrects it (an affine map, no blending of views:
sharper, and no flow noise to tear a region), else per pixel.  The correction's difference is judged to first
order: ``|v(p) - v_g| |y - a| tau`` px, ``a`` the anchor row.  A scene with depth (parallax) or an object moving
its own way shifts a region far from the one velocity's place, a camera's pure pan or shake does not.
Measurements: ``docs/dense.md``.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .velocity import VelocityField

__all__ = ["ONE_MOTION_TOLERANCE_PX", "ONE_MOTION_SHARE", "SEEN_MARGIN_PX", "MotionFit", "seen_by_all", "fit_one_motion",
           "uniform_field"]

#: A pixel departs from the one motion where its correction differs from the one velocity's by more than this
#: (full-grid pixels) ...
ONE_MOTION_TOLERANCE_PX = 0.5
#: ... and one motion fits the frame where at most this share of its pixels depart.
ONE_MOTION_SHARE = 0.02


@dataclass(frozen=True)
class MotionFit:
    """How well one velocity fits a frame's velocity field (:func:`fit_one_motion`).

    Attributes
    ----------
    velocity_px_s : (vx, vy)
        The field's median (working-grid px/s).
    departing_share : float
        The share of pixels whose correction differs from the one velocity's by more than the tolerance.
    one : bool
        One motion fits: ``departing_share`` at most the share allowed.
    """

    velocity_px_s: tuple[float, float]
    departing_share: float
    one: bool


#: Working pixels inside the frame's edges a point must land, by a flow's median, to be judged: DIS's patches
#: (8 px) straddle the edge of what left the view.
SEEN_MARGIN_PX = 8


def seen_by_all(flows, margin_px: float = SEEN_MARGIN_PX) -> np.ndarray:
    """The pixels that each flow's median displacement keeps inside its neighbour, ``margin_px`` in from the edges
    (bool (H, W), the flows' grid): elsewhere, under one motion, the content left the view and the flow there is
    no measurement (a flow's own value near that edge is often wrong, and may well point inside)."""
    h, w = flows[0].flow.shape[:2]
    xs, ys = np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32)
    seen = np.ones((h, w), bool)
    for n in flows:
        d = np.nanmedian(n.flow.reshape(-1, 2), axis=0)
        x, y = xs + d[0], ys + d[1]
        seen &= ((y >= margin_px) & (y <= h - 1 - margin_px))[:, None] & ((x >= margin_px) & (x <= w - 1 - margin_px))[None, :]
    return seen


def fit_one_motion(field: VelocityField, row_time_s: float, anchor_row: float, scale: float = 1.0, *,
                   seen: np.ndarray | None = None, tolerance_px: float = ONE_MOTION_TOLERANCE_PX,
                   share: float = ONE_MOTION_SHARE) -> MotionFit:
    """Whether one velocity corrects the frame as its field does (module doc).

    Parameters
    ----------
    field : VelocityField
        On a working grid, in its px/s.
    row_time_s, anchor_row : float
        The working grid's tau and anchor row.
    scale : float
        Full-grid pixels per working pixel (the tolerance is in full-grid pixels).
    seen : ndarray (H, W) bool, optional
        The pixels judged (:func:`seen_by_all`: where the flow measured something); default all.
    """
    v = field.velocity if seen is None or not seen.any() else field.velocity[seen]
    v = v.reshape(-1, 2)
    rows = np.nonzero(np.ones(field.velocity.shape[:2], bool) if seen is None or not seen.any() else seen)[0]
    g = np.median(v, axis=0).astype(np.float32)
    lever = np.abs(rows.astype(np.float32) - np.float32(anchor_row)) * np.float32(row_time_s * scale)
    off = np.hypot(v[:, 0] - g[0], v[:, 1] - g[1]) * lever
    departing = float(np.mean(off > tolerance_px))
    return MotionFit((float(g[0]), float(g[1])), departing, departing <= share)


def uniform_field(field: VelocityField, velocity=None) -> VelocityField:
    """``field`` with every per-pixel velocity replaced by its median (the fused field's and each flow's own),
    every pixel reliable: one motion for the frame, its change between the neighbours kept (the ``accelerating``
    trajectory).  ``velocity`` (vx, vy), if given, is the one motion instead (the global model's vote on a still:
    measured on template windows, it is nearer the truth than the flow's median)."""
    def flat(a):
        v = np.median(a.reshape(-1, 2), axis=0) if velocity is None else np.asarray(velocity)
        return np.broadcast_to(v.astype(np.float32), a.shape).copy()

    every = np.ones(field.velocity.shape[:2], bool)
    constants = tuple(flat(np.where(np.isfinite(c), c, field.velocity)) for c in field.constants)
    return replace(field, velocity=flat(field.velocity), reliable=every, usable=(every,) * len(constants),
                   constants=constants)
