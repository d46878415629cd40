"""Jello: every row corrected with the camera's path between its read instant and the anchor's (video).

The path is the one :mod:`rsfix.path` fits to the displacements of bands of rows (the same core
that measures the readout): for frame k, the bands of the pairs within :data:`REACH` frames of it
give the path around it, with the known row time; output row y then comes from the source row y'
whose read instant saw the content ``p(t_k + y' tau) - p(t_a)`` away (:func:`rsfix.rs.model.row_source_map`).
Frames whose surroundings give too few bands (no texture, a cut on both sides) are left as they
are.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..path.bands import measure_bands, reduce_for_bands
from ..path.fit import fit_bands
from ..rs.framing import zoom_maps
from ..rs.model import row_source_map
from .cuts import ShotDetector
from .temporal import FrameMotion

__all__ = ["REACH", "MIN_PAIRS", "run_path"]

#: Pairs on each side of a frame whose bands fit its path.
REACH = 5
#: Pairs with bands a frame's window needs.
MIN_PAIRS = 3


def _bands(prev, curr, reduced) -> np.ndarray | None:
    """``(row, start, end, dx, dy)`` of a pair's valid bands (None: no match)."""
    bm = measure_bands(prev.luma, curr.luma, reduced=reduced)
    if bm is None or bm.valid.sum() < 4:
        return None
    k = bm.valid
    return np.column_stack([bm.rows[k], np.full(k.sum(), prev.time_s), np.full(k.sum(), curr.time_s),
                            bm.displacements[k]])


def _frame_motion(index: int, frame, pairs: dict, shots: dict, tau: float, fps: float, anchor: float):
    """The path around frame ``index`` from its window's bands (its own shot's only): (D(y), FrameMotion) or None."""
    window = [pairs[j] for j in range(index - REACH, index + REACH)
              if pairs.get(j) is not None and shots.get(j) == shots[index]]
    if len(window) < MIN_PAIRS:
        return None
    fit = fit_bands(np.vstack(window), tau, fps)
    # one motion per pair explains the bands this well (the per-frame models' best)
    spread = float(np.sqrt(np.mean(np.concatenate([((w[:, 3:5] - np.median(w[:, 3:5], axis=0)) ** 2).sum(axis=1)
                                                   for w in window]))))
    ta = frame.time_s + anchor * tau

    def p(t):
        return np.stack([np.interp(t, fit.times_s, fit.positions_px[:, c]) for c in (0, 1)])

    pa = p(np.array([ta]))[:, 0]

    def moved(y):
        q = p(frame.time_s + np.asarray(y) * tau)
        return q[0] - pa[0], q[1] - pa[1]

    v = (p(np.array([ta + 0.5 / fps])) - p(np.array([ta - 0.5 / fps])))[:, 0] * fps
    return moved, FrameMotion(index, frame.time_s, None, (float(v[0]), float(v[1])), True, len(window),
                              shot_start=index > 0 and shots.get(index - 1) != shots[index],
                              band_spread_px=spread, path_residual_px=fit.residual_px * np.sqrt(2))


def run_path(frames, write, *, timing, anchor_row: float, zgrid, warp) -> None:
    """Correct each frame of ``frames`` (scan-oriented, in order) with its path and ``write(frame, motion)``."""
    tau, fps = timing.row_time_s, timing.fps
    pairs: dict[int, np.ndarray | None] = {}   # pair j: frames j and j + 1 (None across a cut)
    shots: dict[int, int] = {}                 # frame (and the pair it starts) -> its shot's number
    detector = ShotDetector()
    waiting: deque = deque()  # (index, frame)
    prev = None

    def emit(index, frame) -> None:
        got = _frame_motion(index, frame, pairs, shots, tau, fps, anchor_row)
        if got is None:
            start = index > 0 and shots.get(index - 1) != shots[index]
            write(frame, FrameMotion(index, frame.time_s, None, (0.0, 0.0), False, 0, shot_start=start))
        else:
            maps = row_source_map(got[0], timing.rows, timing.cols)
            (mx, my), = zoom_maps([maps], zgrid)
            write(frame.warp_map(mx, my, interp=warp.interp, border=warp.border), got[1])
        for j in [j for j in pairs if j < index - REACH]:
            del pairs[j], shots[j]

    for i, f in enumerate(frames):
        small = reduce_for_bands(f.luma)
        cut = detector.push(f.luma)
        shots[i] = shots.get(i - 1, 0) + cut
        if prev is not None:
            pairs[i - 1] = None if cut else _bands(prev[0], f, (prev[1], small))
        prev = (f, small)
        waiting.append((i, f))
        while waiting and waiting[0][0] + REACH <= i:
            emit(*waiting.popleft())
    while waiting:
        emit(*waiting.popleft())
