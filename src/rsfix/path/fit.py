"""A smooth path through band increments, for a given row time.

The content's displacement ``p(t)`` (px, ``docs/conventions.md``) is piecewise linear with knots
every ``1 / (KNOTS_PER_FRAME F)`` s.  A band at row r of frame k moved by ``d`` to frame k+1 says
``p(t_{k+1} + (r + d_y) tau) - p(t_k + r tau) = d``; with a second-difference penalty (a camera's
shake is smooth at this time scale: the penalty suppresses the frame-periodic wiggles that any
row time could otherwise explain), the least-squares path and its residual follow.  The residual
is smallest at the true row time when the motion changes within frames (jello); with steady
motion every row time explains the bands equally.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["KNOTS_PER_FRAME", "SMOOTHNESS", "PathFit", "fit_path", "fit_bands"]

#: Knots of the path per frame period.
KNOTS_PER_FRAME = 4


@dataclass(frozen=True)
class PathFit:
    """The fitted path: knot times (s) and positions (px), and the RMS residual of the bands (px)."""

    times_s: np.ndarray
    positions_px: np.ndarray
    residual_px: float


def _interp_rows(t: np.ndarray, t0: float, step: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices and weights of linear interpolation at times ``t`` on knots ``t0 + i step``."""
    u = np.clip((t - t0) / step, 0, n - 1 - 1e-9)
    i = np.floor(u).astype(int)
    w = u - i
    return i, 1 - w, w


#: Weight of the second-difference penalty (chosen on simulated shake and vibration, 2-10 Hz:
#: ``benchmarks/bench_readout.py``).
SMOOTHNESS = 0.3


def fit_path(starts_s: np.ndarray, ends_s: np.ndarray, increments_px: np.ndarray, fps: float, *,
             smoothness: float = SMOOTHNESS) -> PathFit:
    """The smooth path whose increments from ``starts_s`` to ``ends_s`` best match ``increments_px`` (N, 2)."""
    step = 1.0 / (KNOTS_PER_FRAME * fps)
    t0 = float(min(starts_s.min(), ends_s.min())) - step
    n = int(np.ceil((max(starts_s.max(), ends_s.max()) - t0) / step)) + 2
    a = np.zeros((len(starts_s), n))
    rows = np.arange(len(starts_s))
    for t, sign in ((ends_s, 1.0), (starts_s, -1.0)):
        i, w0, w1 = _interp_rows(t, t0, step, n)
        np.add.at(a, (rows, i), sign * w0)
        np.add.at(a, (rows, i + 1), sign * w1)
    d2 = np.diff(np.eye(n), 2, axis=0) * smoothness * KNOTS_PER_FRAME
    normal = a.T @ a + d2.T @ d2
    normal[0, 0] += 1.0  # p is defined up to a constant: p(t0) = 0
    p = np.linalg.solve(normal, a.T @ increments_px)
    res = a @ p - increments_px
    return PathFit(t0 + step * np.arange(n), p, float(np.sqrt(np.mean(res ** 2))))


def fit_bands(bands: np.ndarray, row_time_s: float, fps: float) -> PathFit:
    """:func:`fit_path` through band rows ``(row, start_s, end_s, dx, dy)`` (:func:`rsfix.path.readout.band_data`):
    the band at row r moved by d from its frame's start to the next's, so its increment spans
    ``start + r tau`` to ``end + (r + d_y) tau``."""
    rows, t1, t2, inc = bands[:, 0], bands[:, 1], bands[:, 2], bands[:, 3:5]
    tau = float(row_time_s)
    return fit_path(t1 + rows * tau, t2 + (rows + inc[:, 1]) * tau, inc, fps)
