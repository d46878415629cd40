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

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["KNOTS_PER_FRAME", "READOUT_KNOTS_PER_FRAME", "SMOOTHNESS", "READOUT_SMOOTHNESS", "ROLL_ARM", "ROLL_GAIN",
           "PathFit", "fit_path", "fit_bands", "fit_turning"]

#: Knots of the path per frame period.
KNOTS_PER_FRAME = 4
#: ... and for the readout's search (:mod:`rsfix.readout.estimate`), with :data:`READOUT_SMOOTHNESS`: 4 knots a
#: frame and the jello path's penalty biased the readout upward where the shake is fast for the frame rate
#: (24-25 fps, 6-10 Hz: +0.04 to +0.08 of the frame period; ``docs/path-and-readout.md``).
READOUT_KNOTS_PER_FRAME = 8


@dataclass(frozen=True)
class PathFit:
    """The fitted path: knot times (s) and positions (px), and the RMS residual of the bands (px); with roll, the
    camera's roll angle at the knots (rad, ``docs/conventions.md``)."""

    times_s: np.ndarray
    positions_px: np.ndarray
    residual_px: float
    roll_rad: np.ndarray | None = None
    focal_px: float | None = None  # the pinhole's growth it was fitted with (None: none)


def _interp_rows(t: np.ndarray, t0: float, step: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices and weights of linear interpolation at times ``t`` on knots ``t0 + i step``."""
    u = np.clip((t - t0) / step, 0, n - 1 - 1e-9)
    i = np.floor(u).astype(int)
    w = u - i
    return i, 1 - w, w


#: The bands' halves' roll counts in a turning path's fit as a displacement at this fraction of the width
#: from the centre (half their lever: on simulated roll vibration and hand-held shake on three axes, W/8
#: beat W/4 and W/16; ``docs/log/design-notes.md`` 2.7) ...
ROLL_ARM = 0.125
#: ... and the path turns only where turning leaves at most this share of the residual of the path without
#: (on translation the roll's freedom cost simulated vibration up to 6 % of the exact gain, and 0.8 still 1 %).
ROLL_GAIN = 0.6

#: Weight of the second-difference penalty (chosen on simulated shake and vibration, 2-10 Hz:
#: ``benchmarks/bench_readout.py``).
SMOOTHNESS = 0.3
#: The readout search's: half the jello path's penalty on the path's acceleration (its weight's square).
READOUT_SMOOTHNESS = SMOOTHNESS / np.sqrt(2.0)


def fit_path(starts_s: np.ndarray, ends_s: np.ndarray, increments_px: np.ndarray, fps: float, *,
             smoothness: float = SMOOTHNESS, roll=None, growth=None, knots_per_frame: int = KNOTS_PER_FRAME) -> PathFit:
    """The smooth path whose increments from ``starts_s`` to ``ends_s`` best match ``increments_px`` (N, 2).

    ``roll = (lever_y, roll_rad, arm_px)``: the path also turns about the frame's centre by an angle
    ``theta(t)``; increment i's dx then holds ``dtheta lever_y[i]`` (its row's distance below the centre),
    and ``roll_rad[i]`` (NaN: not measured) measures ``dtheta`` directly, weighted as a displacement at
    ``arm_px`` from the centre (the bands' halves, :class:`rsfix.path.bands.BandMotion`).
    ``growth = (lever_y, g)``: the path is the content's at the centre of a camera turning through a pinhole
    of focal length ``f = g ** -0.5`` (px): at ``lever_y`` below the centre the content moves vertically by
    ``1 + g lever_y^2`` times the centre's, and the halves' roll holds ``-g lever_y`` times the centre's
    horizontal increment (the tilt's and the pan's growth, :func:`rsfix.rs.rotation.rotation_flow`).
    ``knots_per_frame``: the path's knots per frame period (:data:`KNOTS_PER_FRAME`; the readout's search uses
    :data:`READOUT_KNOTS_PER_FRAME`).
    """
    step = 1.0 / (knots_per_frame * fps)
    t0 = float(min(starts_s.min(), ends_s.min())) - step
    n = int(np.ceil((max(starts_s.max(), ends_s.max()) - t0) / step)) + 2
    # each increment is p(end) - p(start): four knots' weights per row (the rows' matrix is sparse)
    (i, a0, a1), (j, b0, b1) = _interp_rows(ends_s, t0, step, n), _interp_rows(starts_s, t0, step, n)
    rows = (np.column_stack([i, i + 1, j, j + 1]), np.column_stack([a0, a1, -b0, -b1]))
    knots = np.arange(n - 2)[:, None] + np.arange(3)  # the second differences' rows, [1, -2, 1] each
    # the same penalty on the path's acceleration whatever the knots: a second difference scales with the knots'
    # spacing squared, their number with 1 / spacing (at KNOTS_PER_FRAME: smoothness * KNOTS_PER_FRAME, as chosen)
    c = smoothness * knots_per_frame * np.sqrt(knots_per_frame / KNOTS_PER_FRAME)
    pen = _gram((knots, np.tile(np.array([c, -2 * c, c]), (n - 2, 1))), np.ones(n - 2), n)
    pen[0, 0] += 1.0  # p is defined up to a constant: p(t0) = 0
    times = t0 + step * np.arange(n)
    lever = None if roll is None and growth is None else np.asarray((growth if roll is None else roll)[0], float)
    g = 0.0 if growth is None else float(growth[1])
    grow = np.ones(len(i)) if growth is None else 1.0 + g * lever ** 2
    dx, dy = increments_px[:, 0], increments_px[:, 1]
    # p_y is on its own (the roll moves the bands' centres sideways only)
    py = np.linalg.solve(_gram(rows, grow ** 2, n) + pen, _atb(rows, grow * dy, n))
    res_y = grow * _apply(rows, py) - dy
    if roll is None:
        px = np.linalg.solve(_gram(rows, np.ones(len(i)), n) + pen, _atb(rows, dx, n))
        res = np.concatenate([_apply(rows, px) - dx, res_y])
        return PathFit(times, np.column_stack([px, py]), float(np.sqrt(np.mean(res ** 2))))
    angle, arm = np.asarray(roll[1], float), float(roll[2])
    seen = np.isfinite(angle)
    # p_x and the roll (scaled by arm) together: a band's dx is p_x's increment + the turn's (lever / arm), its
    # halves' roll (times arm) the turn's increment - the pan's growth's (g arm lever) times p_x's
    lv, cross, mes = lever / arm, np.where(seen, -g * arm * lever, 0.0), np.where(seen, arm * angle, 0.0)
    on = seen.astype(float)
    joint = np.block([[_gram(rows, 1.0 + cross ** 2, n), _gram(rows, lv + cross * on, n)],
                      [_gram(rows, lv + cross * on, n), _gram(rows, lv ** 2 + on, n)]])
    joint += np.kron(np.eye(2), pen)
    sol = np.linalg.solve(joint, np.concatenate([_atb(rows, dx + cross * mes, n), _atb(rows, lv * dx + mes, n)]))
    px, turn = sol[:n], sol[n:]
    res = np.concatenate([_apply(rows, px) + lv * _apply(rows, turn) - dx, res_y])
    return PathFit(times, np.column_stack([px, py]), float(np.sqrt(np.mean(res ** 2))), turn / arm)


def _gram(rows, weight: np.ndarray, n: int) -> np.ndarray:
    """``A^T diag(weight) A`` of the sparse rows ``(knots, weights)`` (each row four knots)."""
    k, v = rows
    cells = (k[:, :, None] * n + k[:, None, :]).ravel()  # bincount: the same sums as np.add.at, many times faster
    return np.bincount(cells, (weight[:, None, None] * v[:, :, None] * v[:, None, :]).ravel(), n * n).reshape(n, n)


def _atb(rows, b: np.ndarray, n: int) -> np.ndarray:
    """``A^T b`` of the sparse rows."""
    return np.bincount(rows[0].ravel(), (rows[1] * b[:, None]).ravel(), n)


def _apply(rows, p: np.ndarray) -> np.ndarray:
    """``A p`` of the sparse rows."""
    return (rows[1] * p[rows[0]]).sum(axis=1)


def fit_bands(bands: np.ndarray, row_time_s: float, fps: float, *, arm_px: float | None = None,
              focal_px: float | None = None, knots_per_frame: int = KNOTS_PER_FRAME,
              smoothness: float = SMOOTHNESS) -> PathFit:
    """:func:`fit_path` through band rows ``(row, start_s, end_s, dx, dy)`` (:func:`rsfix.readout.estimate.band_data`):
    the band at row r moved by d from its frame's start to the next's, so its increment spans
    ``start + r tau`` to ``end + (r + d_y) tau``.  With ``arm_px`` and two more columns ``(roll_rad, lever_y)``
    (the halves' roll and the row's distance below the centre), the path turns too (``roll`` of
    :func:`fit_path`); with ``focal_px`` (and those columns) it grows off-centre as a pinhole's
    (``growth``)."""
    rows, t1, t2, inc = bands[:, 0], bands[:, 1], bands[:, 2], bands[:, 3:5]
    tau = float(row_time_s)
    turns = bands.shape[1] >= 7
    roll = None if arm_px is None or not turns else (bands[:, 6], bands[:, 5], arm_px)
    growth = None if focal_px is None or not turns else (bands[:, 6], 1.0 / float(focal_px) ** 2)
    return fit_path(t1 + rows * tau, t2 + (rows + inc[:, 1]) * tau, inc, fps, roll=roll, growth=growth,
                    knots_per_frame=knots_per_frame, smoothness=smoothness)


def fit_turning(bands: np.ndarray, row_time_s: float, fps: float, width: int,
                focal_px: float | None = None) -> PathFit:
    """:func:`fit_bands` with the roll where it explains enough (:data:`ROLL_GAIN`), else without; ``bands`` with
    the roll columns, of frames ``width`` wide; with ``focal_px`` (a lens known) the path grows off-centre as a
    pinhole's."""
    plain = fit_bands(bands, row_time_s, fps)
    if focal_px is not None and bands.shape[1] >= 7:  # the growth where it explains the bands better: a turning
        grown = fit_bands(bands, row_time_s, fps, focal_px=focal_px)  # camera's, not a translating one's
        if grown.residual_px < plain.residual_px:
            plain = replace(grown, focal_px=float(focal_px))
    if bands.shape[1] < 7 or not np.isfinite(bands[:, 5]).any():
        return plain
    turning = fit_bands(bands, row_time_s, fps, arm_px=ROLL_ARM * width, focal_px=plain.focal_px)
    turning = replace(turning, focal_px=plain.focal_px)
    return turning if turning.residual_px < ROLL_GAIN * plain.residual_px else plain
