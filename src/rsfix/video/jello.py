"""Jello: every row corrected with the camera's path between its read instant and the anchor's (video).

The path is the one :mod:`rsfix.path` fits to the displacements of bands of rows (the same core
that measures the readout): for frame k, the bands of the pairs within :data:`REACH` frames of it
give the path around it, with the known row time; output row y then comes from the source row y'
whose read instant saw the content ``p(t_k + y' tau) - p(t_a)`` away (:func:`rsfix.rs.model.row_source_map`).
Frames whose surroundings give too few bands (no texture, a cut on both sides) are left as they
are.

``trajectory="auto"`` (the default) runs the per-frame tracker alongside and corrects a frame along
the path only where :func:`path_explains` says the path is worth it (the motion changes within
the frame, and the path agrees with the tracker's consensus); the other frames get the constant
model, as ``trajectory="constant"`` would.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import replace
from typing import Callable

import numpy as np

from ..path.bands import BANDS, measure_bands, reduce_for_bands
from ..path.fit import fit_bands
from ..rs.framing import zoom_maps
from ..rs.model import row_source_map
from .cuts import ShotDetector
from .temporal import FrameMotion, MotionTracker

__all__ = ["REACH", "MIN_PAIRS", "JELLO_SPREAD_PX", "JELLO_RATIO", "path_explains", "run_path"]

#: Pairs on each side of a frame whose bands fit its path.
REACH = 5
#: Pairs with bands a frame's window needs.
MIN_PAIRS = 3
#: ``auto``: the path corrects a frame when its window's bands disagree with one motion per pair by at
#: least this (RMS, px) ...
JELLO_SPREAD_PX = 0.25
#: ... and by this many times the residual of the fitted path (measured: shaky clips 0.6-1.2 px
#: against 0.05-0.11 px, a steady pan 0.044 against 0.032: ``docs/design-notes.md`` 6.6).
JELLO_RATIO = 3.0


def path_explains(path: FrameMotion, tracked: FrameMotion | None, pair_range=None) -> bool:
    """Whether ``auto`` corrects a frame along its path (``path``, from the bands) rather than with the
    tracker's constant motion (``tracked``): the bands disagree with one motion per pair, the path
    explains them, and the tracker's consensus displacement over the frame lies within what the path
    gives over the rows the windows cover (``pair_range``: lowest and highest (dx, dy), else the path's
    own displacement; this keeps a moving object that took over the bands out)."""
    if path.band_spread_px is None or path.path_residual_px is None:
        return False
    if tracked is None or not tracked.valid:
        return True  # the path is the only motion there is
    if path.band_spread_px < max(JELLO_SPREAD_PX, JELLO_RATIO * path.path_residual_px):
        return False
    if tracked.displacement_px is None or path.displacement_px is None:
        return True
    lo, hi = (path.displacement_px, path.displacement_px) if pair_range is None else pair_range
    d = np.asarray(tracked.displacement_px)
    tol = 1.0 + 0.1 * np.hypot(*d)
    return bool(np.all(d >= np.asarray(lo) - tol) and np.all(d <= np.asarray(hi) + tol))


def _bands(prev, curr, reduced, guess=None) -> np.ndarray | None:
    """``(row, start, end, dx, dy)`` of a pair's valid bands (None: no match); ``guess``: the pair's
    displacement, if known."""
    bm = measure_bands(prev.luma, curr.luma, reduced=reduced, guess_px=guess)
    if bm is None or bm.valid.sum() < 4:
        return None
    k = bm.valid
    return np.column_stack([bm.rows[k], np.full(k.sum(), prev.time_s), np.full(k.sum(), curr.time_s),
                            bm.displacements[k]])


def _frame_motion(index: int, frame, pairs: dict, shots: dict, tau: float, fps: float, anchor: float, rows: int):
    """The path around frame ``index`` from its window's bands (its own shot's only): (D(y), the range of its
    displacement over one frame at the central rows, FrameMotion), or None."""
    window = [pairs[j] for j in range(index - REACH, index + REACH)
              if pairs.get(j) is not None and shots.get(j) == shots[index]]
    own = [j for j in (index - 1, index) if pairs.get(j) is not None and shots.get(j) == shots[index]]
    if len(window) < MIN_PAIRS or not own:  # a path only where the frame's own rows were seen moving
        return None
    fit = fit_bands(np.vstack(window), tau, fps)
    # one motion per pair explains the bands this well (the per-frame models' best)
    spread = float(np.sqrt(np.mean(np.concatenate([((w[:, 3:5] - np.median(w[:, 3:5], axis=0)) ** 2).sum(axis=1)
                                                   for w in window]))))

    def p(t):
        return np.stack([np.interp(t, fit.times_s, fit.positions_px[:, c]) for c in (0, 1)])

    t0, ta = frame.time_s, frame.time_s + anchor * tau
    pa = p(np.array([ta]))[:, 0]

    def moved(y):
        q = p(t0 + np.asarray(y) * tau)
        return q[0] - pa[0], q[1] - pa[1]

    v = (p(np.array([ta + 0.5 / fps])) - p(np.array([ta - 0.5 / fps])))[:, 0] * fps
    # over one frame, at the rows the tracker's windows cover (the centre row first)
    read = t0 + np.array([0.5, *np.linspace(0.2, 0.8, 7)]) * (rows - 1) * tau
    over = p(read + 1.0 / fps) - p(read)
    d = over[:, 0]
    bands = np.column_stack(moved((np.arange(BANDS) + 0.5) * rows / BANDS - 0.5))
    return moved, (over.min(axis=1), over.max(axis=1)), FrameMotion(index, t0, (float(d[0]), float(d[1])), (float(v[0]), float(v[1])), True, len(window),
                              shot_start=index > 0 and shots.get(index - 1) != shots[index],
                              band_spread_px=spread, path_residual_px=float(fit.residual_px * np.sqrt(2)),
                              band_shift_px=tuple((float(a), float(b)) for a, b in bands), model="path")


class _Fallback:
    """``auto``: the per-frame tracker fed the same frames, and the constant model's warp."""

    def __init__(self, tracker: MotionTracker, warp: Callable) -> None:
        self.tracker, self.warp, self.motions = tracker, warp, {}

    def push(self, time_s: float, luma, cut: bool) -> tuple[float, float] | None:
        """Feed the frame; the displacement the tracker measured from the previous frame (None: not known)."""
        self.motions.update((m.index, m) for m in self.tracker.push(time_s, luma, cut=cut))
        return self.tracker.pair_d[-1] if self.tracker.pair_d else None

    def finish(self) -> None:
        self.motions.update((m.index, m) for m in self.tracker.finish())


def run_path(frames, write, *, timing, anchor_row: float, zgrid, warp,
             fallback: tuple[MotionTracker, Callable] | None = None) -> None:
    """Correct each frame of ``frames`` (scan-oriented, in order) with its path and ``write(frame, motion)``.

    ``fallback``: ``(tracker, warp_frame)`` for ``trajectory="auto"``: a frame the path does not explain
    better (:func:`path_explains`) goes to ``warp_frame(frame, motion)`` with the tracker's motion
    (which then carries the path's criterion and bands for the log).
    """
    tau, fps = timing.row_time_s, timing.fps
    pairs: dict[int, np.ndarray | None] = {}   # pair j: frames j and j + 1 (None across a cut)
    shots: dict[int, int] = {}                 # frame (and the pair it starts) -> its shot's number
    detector = ShotDetector()
    other = None if fallback is None else _Fallback(*fallback)
    waiting: deque = deque()  # (index, frame)
    prev = None

    def emit(index, frame) -> None:
        got = _frame_motion(index, frame, pairs, shots, tau, fps, anchor_row, timing.rows)
        tracked = None if other is None else other.motions.pop(index)
        if tracked is not None and (got is None or not path_explains(got[2], tracked, got[1])):
            other.warp(frame, tracked if got is None else replace(
                tracked, band_spread_px=got[2].band_spread_px, path_residual_px=got[2].path_residual_px,
                band_shift_px=got[2].band_shift_px))
        elif got is None:
            start = index > 0 and shots.get(index - 1) != shots[index]
            write(frame, FrameMotion(index, frame.time_s, None, (0.0, 0.0), False, 0, shot_start=start, model="none"))
        else:
            (mx, my), = zoom_maps([row_source_map(got[0], timing.rows, timing.cols)], zgrid)
            write(frame.warp_map(mx, my, interp=warp.interp, border=warp.border), got[2])
        for j in [j for j in pairs if j < index - REACH]:
            del pairs[j], shots[j]

    for i, f in enumerate(frames):
        small = reduce_for_bands(f.luma)
        cut = detector.push(f.luma)
        shots[i] = shots.get(i - 1, 0) + cut
        guess = None if other is None else other.push(f.time_s, f.luma, cut)
        if prev is not None:
            pairs[i - 1] = None if cut else _bands(prev[0], f, (prev[1], small), guess)
        prev = (f, small)
        waiting.append((i, f))
        while waiting and waiting[0][0] + REACH <= i:
            emit(*waiting.popleft())
    if other is not None:
        other.finish()
    while waiting:
        emit(*waiting.popleft())
