"""Jello: every row corrected with the camera's path between its read instant and the anchor's (video).

The path is the one :mod:`rsfix.path` fits to the displacements of bands of rows (the same core
that measures the readout): for frame k, the bands of the pairs within :data:`REACH` frames of it
give the path around it, with the known row time; output row y then comes from the source row y'
whose read instant saw the content ``p(t_k + y' tau) - p(t_a)`` away (:func:`rsfix.rs.model.row_source_map`).
Frames whose surroundings give too few bands (no texture, a cut on both sides) are left as they
are.  Across a flash the bands are measured from the frame before it to the frame after (the path fits them
as any pair's: each band has its two read instants).

``trajectory="auto"`` (the default) runs the per-frame tracker alongside and corrects a frame along
the path only where :func:`path_explains` says the path is worth it (the motion changes within
the frame, and the path agrees with the tracker's consensus); the other frames get the constant
model, as ``trajectory="constant"`` would.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Callable

import numpy as np

from ..errors import InputError
from ..image.pyramid import Pyramid
from ..options import CorrectedBy
from ..path.bands import BANDS, measure_bands, reduce_for_bands
from ..path.fit import PathFit, fit_turning
from ..rs.model import row_map
from ..rs.rotation import MIN_ROLL_EFFECT_PX, TurningRows
from .cuts import FLASH_FRAMES, ShotDetector, bridged_between
from .temporal import FrameMotion, focal_close as _close

__all__ = ["REACH", "MIN_PAIRS", "JELLO_SPREAD_PX", "JELLO_RATIO", "path_agrees", "path_explains", "PathFrame",
           "PathTracker", "Fallback", "PathRun", "measure_path"]

#: Pairs on each side of a frame whose bands fit its path.
REACH = 5
#: Pairs with bands a frame's window needs.
MIN_PAIRS = 3
#: ``auto``: the path corrects a frame when its window's bands disagree with one motion per pair by at
#: least this (RMS, px) ...
JELLO_SPREAD_PX = 0.25
#: ... and by this many times the residual of the fitted path (measured: shaky clips 0.6-1.2 px
#: against 0.05-0.11 px, a steady pan 0.044 against 0.032: ``docs/log/design-notes.md`` 6.6).
JELLO_RATIO = 3.0


def path_agrees(tracked: FrameMotion, pair_range) -> bool:
    """The tracker's consensus displacement over the frame lies within what the path gives over the rows the
    windows cover (``pair_range``: lowest and highest (dx, dy)), with 1 px + 10 % to spare."""
    if tracked.displacement_px is None:
        return True
    d = np.asarray(tracked.displacement_px)
    tol = 1.0 + 0.1 * np.hypot(*d)
    return bool(np.all(d >= np.asarray(pair_range[0]) - tol) and np.all(d <= np.asarray(pair_range[1]) + tol))


def path_explains(path: FrameMotion, tracked: FrameMotion | None, pair_range) -> bool:
    """Whether ``auto`` corrects a frame along its path (``path``, from the bands) rather than with the
    tracker's constant motion (``tracked``): the bands disagree with one motion per pair, the path
    explains them, and :func:`path_agrees` (which keeps a moving object that took over the bands out; not beside a
    flash, ``pair_range`` None: the tracker's motion across it is the bridge's mean, which a shaking camera's path
    need not hold: a fresh case lost 18 dB there)."""
    if path.band_spread_px is None or path.path_residual_px is None:
        return False
    if tracked is None or not tracked.valid:
        return True  # the path is the only motion there is
    if path.band_spread_px < max(JELLO_SPREAD_PX, JELLO_RATIO * path.path_residual_px):
        return False
    return pair_range is None or path_agrees(tracked, pair_range)


@dataclass(frozen=True)
class PathFrame:
    """The path around one frame: ``moved(y)`` (the content's shift between the anchor's instant and row y's),
    the range of its displacement over one frame where the windows are (0.2-0.8 of the height and, where the path
    turns, of the width; ``low``, ``high``), the frame's
    :class:`FrameMotion` along it, and ``step_px``: the path's displacement from this frame's anchor
    instant to the next frame's (stabilisation); ``turned(y)`` where the path's roll matters (shift and
    angle, :class:`rsfix.rs.rotation.TurningRows`), else None."""

    moved: Callable
    low: np.ndarray
    high: np.ndarray
    motion: FrameMotion
    step_px: tuple[float, float]
    turned: Callable | None = None


def _bands(prev_luma, t_prev: float, t_curr: float, reduced, guess=None) -> np.ndarray | None:
    """``(row, start, end, dx, dy, roll, lever_y)`` of a pair's valid bands (None: no match; roll: the halves',
    lever_y: the row below the centre, :func:`rsfix.path.fit.fit_bands`); ``guess``: the pair's displacement,
    if known."""
    bm = measure_bands(prev_luma, None, reduced=reduced, guess_px=guess)
    if bm is None or bm.valid.sum() < 4:
        return None
    k = bm.valid
    lever = bm.rows[k] - (prev_luma.shape[0] - 1) / 2.0
    return np.column_stack([bm.rows[k], np.full(k.sum(), t_prev), np.full(k.sum(), t_curr), bm.displacements[k],
                            bm.roll[k], lever])


def _per_pair(w: np.ndarray, focal_px: float | None = None) -> np.ndarray:
    """Squared distances of a pair's bands from one motion for the pair: its median displacement and, where its
    halves saw one, its median roll (a steady roll turns the bands' dx with their row; the per-frame rotation
    field corrects that), and with a pinhole's ``focal_px`` its growth (a band's dy is the centre's times
    ``1 + lever^2 / f^2``: at 110 degrees the top and bottom bands move 1.4 times the centre's, which no motion
    that changes in time should be taken for)."""
    d = w[:, 3:5].copy()
    if w.shape[1] >= 7 and np.isfinite(w[:, 5]).sum() >= 3:
        d[:, 0] -= np.nanmedian(w[:, 5]) * w[:, 6]
    if focal_px is not None and w.shape[1] >= 7:
        grow = 1.0 + (w[:, 6] / focal_px) ** 2
        d[:, 1] -= np.median(d[:, 1] / grow) * grow
        return (d[:, 0] - np.median(d[:, 0])) ** 2 + d[:, 1] ** 2
    return ((d - np.median(d, axis=0)) ** 2).sum(axis=1)


#: A pair a flash's bridge covers (:meth:`PathTracker._bridge`): in its shot, with no bands of its own.
_COVERED = np.empty((0, 7))


@dataclass(frozen=True)
class _Window:
    """A frame's window: the bands of the pairs within :data:`REACH` of it in its own shot, how many pairs they
    are, how far they lie from one motion per pair (RMS, px; :func:`_per_pair`), and whether the frame starts
    its shot."""

    bands: np.ndarray
    pairs: int
    spread_px: float
    shot_start: bool


@dataclass(frozen=True)
class _LocalPath:
    """A fitted path (:func:`rsfix.path.fit.fit_turning`) seen from a frame read from ``t0_s``: the content's
    position and roll at any instant, and their change from the anchor row's instant (``anchor_s``) to row y's."""

    fit: PathFit
    t0_s: float
    row_time_s: float
    rows: int
    anchor_s: float

    def position(self, t: np.ndarray) -> np.ndarray:
        """The content's position (px, shape (2, N)) at the instants ``t`` (N,)."""
        return np.stack([np.interp(t, self.fit.times_s, self.fit.positions_px[:, c]) for c in (0, 1)])

    def roll(self, t):
        """The roll angle (rad) at ``t`` (0 where the path does not turn)."""
        return np.zeros(np.shape(t)) if self.fit.roll_rad is None else np.interp(t, self.fit.times_s, self.fit.roll_rad)

    @cached_property
    def at_anchor(self) -> tuple[np.ndarray, object]:
        """The position (2,) and the roll at the anchor's instant."""
        return self.position(np.array([self.anchor_s]))[:, 0], self.roll(self.anchor_s)

    def _grow(self, y) -> np.ndarray:
        """How many times a row's vertical motion the centre's is (a pinhole's ``1 + lever^2 / f^2``; 1 without)."""
        g = 0.0 if self.fit.focal_px is None else 1.0 / self.fit.focal_px ** 2
        return 1.0 + g * (np.asarray(y, np.float64) - (self.rows - 1) / 2.0) ** 2

    def moved(self, y):
        """The content's shift ``(dx, dy)`` between the anchor's instant and the read instants of rows ``y``."""
        q, pa = self.position(self.t0_s + np.asarray(y) * self.row_time_s), self.at_anchor[0]
        return q[0] - pa[0], (q[1] - pa[1]) * self._grow(y)

    def turned(self, y):
        """:meth:`moved` and the turn since the anchor's instant, for :class:`rsfix.rs.rotation.TurningRows`."""
        (pa, ra), t = self.at_anchor, self.t0_s + np.asarray(y) * self.row_time_s
        q = self.position(t)
        return q[0] - pa[0], (q[1] - pa[1]) * self._grow(y), self.roll(t) - ra


def _over_one_frame(path: _LocalPath, fps: float, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path's displacement over one frame at the rows the tracker's windows cover (0.2-0.8 of the height; the
    centre row first, (2, 8)), and its lowest and highest there with the roll's (dx by the row's lever, dy by the
    columns', 0.2-0.8 of the width: a 2-degree roll between frames moved the windows' vote 1.3 px from the
    centre's)."""
    rows = path.rows
    at = np.array([0.5, *np.linspace(0.2, 0.8, 7)]) * (rows - 1)
    read = path.t0_s + at * path.row_time_s
    over = path.position(read + 1.0 / fps) - path.position(read)
    turn = path.roll(read + 1.0 / fps) - path.roll(read)
    ends = over + np.stack([turn * (at - (rows - 1) / 2.0), np.zeros_like(turn)])
    reach = np.stack([np.zeros_like(turn), 0.3 * cols * np.abs(turn)])
    return over, (ends - reach).min(axis=1), (ends + reach).max(axis=1)


def _frame_path(index: int, times_s: tuple[float, float], window: _Window, timing, anchor: float,
                focal_px: float | None = None) -> PathFrame:
    """The path around frame ``index`` (read from ``times_s[0]``; the next frame from ``times_s[1]``) fitted to its
    window's bands (:meth:`PathTracker._window`)."""
    (t0, t_next), tau, fps, rows = times_s, timing.row_time_s, timing.fps, timing.rows
    fit = fit_turning(window.bands, tau, fps, timing.cols, focal_px)
    path = _LocalPath(fit, t0, tau, rows, t0 + anchor * tau)
    ta = path.anchor_s
    v = (path.position(np.array([ta + 0.5 / fps])) - path.position(np.array([ta - 0.5 / fps])))[:, 0] * fps
    over, low, high = _over_one_frame(path, fps, timing.cols)
    step = path.position(np.array([t_next + anchor * tau]))[:, 0] - path.at_anchor[0]
    bands = np.column_stack(path.moved((np.arange(BANDS) + 0.5) * rows / BANDS - 0.5))
    m = FrameMotion(index, t0, (float(over[0, 0]), float(over[1, 0])), (float(v[0]), float(v[1])), True,
                    window.pairs, shot_start=window.shot_start, band_spread_px=window.spread_px,
                    path_residual_px=float(fit.residual_px * np.sqrt(2)),
                    band_shift_px=tuple((float(a), float(b)) for a, b in bands), corrected_by=CorrectedBy.PATH)
    # the roll matters where it moves a corner by MIN_ROLL_EFFECT_PX between the anchor's instant and the ends'
    corner_px = np.ptp(path.roll(t0 + np.array([0.0, anchor, rows - 1.0]) * tau)) * np.hypot(timing.cols, rows) / 2
    return PathFrame(path.moved, low, high, m, (float(step[0]), float(step[1])),
                     path.turned if corner_px >= MIN_ROLL_EFFECT_PX else None)


class PathTracker:
    """Feed frames (scan-oriented luma) in order; get each frame's :class:`PathFrame` once the pairs within
    :data:`REACH` after it are measured.  With ``tracker`` (a :class:`~rsfix.video.temporal.MotionTracker` or
    :class:`~rsfix.video.temporal.Replay`) fed alongside: its motions (``tracked``) and its displacement
    as the bands' starting guess.  Shots are found once, here, for both.  ``known``: every pair's bands
    from a first pass (:attr:`measured`), which are then not measured again."""

    def __init__(self, timing, anchor_row: float, tracker=None, known: list | None = None,
                 focal_px: float | None = None) -> None:
        self.timing, self.anchor, self.tracker, self.known = timing, float(anchor_row), tracker, known
        self.focal_px = focal_px  # the lens's, if known: the path grows off-centre as a pinhole's
        self.measured: list = []  # every pair's bands, in order
        self.pairs: dict[int, np.ndarray | None] = {}  # pair j: frames j and j + 1 (None across a cut)
        self.spreads: dict[int, tuple] = {}            # pair j's (focal length, bands' distances from one motion)
        self.bridged: set[int] = set()                 # the pairs a flash's bridge stands for
        self.shots: dict[int, int] = {}                # frame (and the pair it starts) -> its shot's number
        self.times: dict[int, float] = {}
        self.tracked: dict[int, FrameMotion] = {}
        self.detector = ShotDetector()
        self.count = 0
        self._prev = None
        self._recent: dict[int, tuple] = {}  # the last frames' (luma, bands' reduced copy): a flash is bridged

    def push(self, time_s: float, luma) -> None:
        luma = luma if isinstance(luma, Pyramid) else Pyramid(luma)  # one set of reduced copies per frame
        i = self.count
        small = reduce_for_bands(luma) if self.known is None else None
        edge = self.detector.step(luma)
        cut = edge.cut or edge.bridge > 0  # a flash's last pair: bridged below, not measured
        self.shots[i] = self.shots.get(i - 1, 0) + edge.cut
        guess = None
        if self.tracker is not None:
            self.tracked.update((m.index, m) for m in self.tracker.push(time_s, luma, cut=edge))
            guess = self.tracker.pair_d[-1] if self.tracker.pair_d else None
        if self._prev is not None and self.known is not None:
            if i - 1 >= len(self.known):
                raise InputError("the clip changed while being read (more frames on the second pass)")
            self.pairs[i - 1] = None if cut else self.known[i - 1]
        elif self._prev is not None:
            self.pairs[i - 1] = None if cut else _bands(self._prev[0], self.times[i - 1], time_s,
                                                        (self._prev[1], small), guess)
            self.measured.append(self.pairs[i - 1])
        if edge.bridge:
            self._bridge(i, edge.bridge, time_s, luma, small)
        self.times[i] = float(time_s)
        self._recent = {j: p for j, p in self._recent.items() if j >= i - FLASH_FRAMES}
        self._recent[i] = (luma, small)
        self._prev = (luma, small)
        self.count += 1

    def _bridge(self, i: int, frames: int, time_s: float, luma, small) -> None:
        """Frame ``i`` ends a flash: the bands from the frame ``frames`` before it to it stand for the pair that
        frame starts, the pairs after it up to frame ``i`` are covered by them (no bands of their own); one
        shot.  Their guess: the tracker's displacement over the pair, times the pairs."""
        start = i - frames
        for j in range(start + 1, i + 1):
            self.shots[j] = self.shots[start]
        if self.known is not None:
            got = [self.known[j] for j in range(start, i)]
        else:
            d = self.tracker.pair_d[start] if self.tracker is not None else None
            guess = None if d is None else (d[0] * frames, d[1] * frames)
            before = self._recent.get(start)
            bands = None if before is None else _bands(before[0], self.times[start], time_s, (before[1], small), guess)
            got = [bands] + [None if bands is None else _COVERED] * (frames - 1)
            self.measured[start:i] = got
        for j, bands in zip(range(start, i), got):
            self.pairs[j] = bands
        self.bridged.update(range(start, i))

    def beside_flash(self, index: int) -> bool:
        """Whether a pair of frame ``index`` is a flash's bridge (the tracker's motion there is the bridge's mean)."""
        return index - 1 in self.bridged or index in self.bridged

    def finish(self) -> None:
        if self.tracker is not None:
            self.tracked.update((m.index, m) for m in self.tracker.finish())

    def ready(self, index: int) -> bool:
        """Frame ``index``'s window is complete (before :meth:`finish`)."""
        return index + REACH < self.count

    def frame(self, index: int) -> PathFrame | None:
        """Frame ``index``'s path; forgets the pairs no later frame needs."""
        t0 = self.times[index]
        t_next = self.times.get(index + 1, t0 + 1.0 / self.timing.fps)
        focal_px = self.focal_px or self._estimated_focal()
        window = self._window(index)
        got = None if window is None else _frame_path(index, (t0, t_next), window, self.timing, self.anchor, focal_px)
        for j in [j for j in self.pairs if j < index - REACH]:
            del self.pairs[j], self.shots[j], self.times[j]
            self.spreads.pop(j, None)
        return got

    def take_tracked(self, index: int) -> FrameMotion:
        """The tracker's motion of frame ``index``, refined with what the pairs since told of the lens
        (:meth:`rsfix.video.temporal.MotionTracker.refined`), and forgotten here."""
        m = self.tracked.pop(index)
        refined = getattr(self.tracker, "refined", None)
        return m if refined is None else refined(m)

    def shot_start(self, index: int) -> bool:
        return index > 0 and self.shots.get(index - 1) != self.shots[index]

    def _window(self, index: int) -> _Window | None:
        """Frame ``index``'s window; None where it has fewer than :data:`MIN_PAIRS` pairs with bands, or neither of
        the frame's own (a path only where the frame's own rows were seen moving).  Each pair's distances from one
        motion (:func:`_per_pair`) are kept for the frames after."""
        used = [j for j in range(index - REACH, index + REACH)
                if self.pairs.get(j) is not None and self.shots.get(j) == self.shots[index]
                and not self._across_flash(index, j)]
        if len(used) < MIN_PAIRS or not any(j in used for j in (index - 1, index)):
            return None
        banded = [j for j in used if len(self.pairs[j])]  # a flash's bridge covers the pairs after its own
        focal_px = self.focal_px or self._estimated_focal()
        for j in banded:
            if j not in self.spreads or not _close(self.spreads[j][0], focal_px):
                self.spreads[j] = (focal_px, _per_pair(self.pairs[j], focal_px))
        # one motion per pair explains the bands this well (the per-frame models' best)
        spread = float(np.sqrt(np.mean(np.concatenate([self.spreads[j][1] for j in banded]))))
        return _Window(np.vstack([self.pairs[j] for j in banded]), len(banded), spread, self.shot_start(index))

    def _across_flash(self, index: int, j: int) -> bool:
        """Pair ``j`` is a flash's bridge or lies beyond one from frame ``index``: the path through a lit frame is not
        seen (a shaking camera's bridged bands span two frame periods and a gap), so each side is fitted alone."""
        return bridged_between(self.bridged, j, index - 1 if j < index else index)

    def _estimated_focal(self) -> float | None:
        """The tracker's focal length from the pans so far (:class:`rsfix.rs.rotation.FocalEstimate`), if any."""
        est = getattr(self.tracker, "focal", None)
        return None if est is None else est.focal_px


@dataclass(frozen=True)
class Fallback:
    """The per-frame model beside the path (:class:`PathRun`): its tracker (a
    :class:`~rsfix.video.temporal.MotionTracker` or :class:`~rsfix.video.temporal.Replay`), the function
    that corrects a frame with a motion and writes it, and whether the path is used wherever it exists
    (``trajectory="path"``) rather than where :func:`path_explains` says (``auto``)."""

    tracker: object
    warp: Callable
    always_path: bool = False


class PathRun:
    """Frames in (scan-oriented, in order: :meth:`push`), each corrected with its path and written with
    ``write(frame, motion)`` once the pairs within :data:`REACH` after it are measured (:meth:`finish`: the
    rest); ``framing``: a :class:`rsfix.stabilize.framing.Framing` (zoom, stabilising shifts).

    ``fallback`` (:class:`Fallback`): a frame the path does not explain better (:func:`path_explains`; with
    ``always_path``, a frame without a path) goes to ``fallback.warp(frame, motion)`` with the tracker's
    motion (which then carries the path's criterion and bands for the log).  ``known``: the bands of a
    first pass (:func:`measure_path`).
    """

    def __init__(self, write, *, timing, anchor_row: float, framing, warp, fallback: Fallback | None = None,
                 known: list | None = None, focal_px: float | None = None) -> None:
        self.write, self.timing, self.framing, self.warp, self.fallback = write, timing, framing, warp, fallback
        self.pt = PathTracker(timing, anchor_row, None if fallback is None else fallback.tracker, known, focal_px)
        self.waiting: deque = deque()  # (index, frame)

    def push(self, frame) -> None:
        self.pt.push(frame.time_s, frame.luma)
        self.waiting.append((self.pt.count - 1, frame))
        while self.waiting and self.pt.ready(self.waiting[0][0]):
            self._emit(*self.waiting.popleft())

    def finish(self) -> None:
        self.pt.finish()
        while self.waiting:
            self._emit(*self.waiting.popleft())

    def _emit(self, index: int, frame) -> None:
        pt, fallback, timing, warp = self.pt, self.fallback, self.timing, self.warp
        always = fallback is not None and fallback.always_path
        got = pt.frame(index)
        tracked = None if fallback is None else pt.take_tracked(index)
        pair_range = None if got is None or pt.beside_flash(index) else (got.low, got.high)
        if tracked is not None and (got is None or not (always or path_explains(got.motion, tracked, pair_range))):
            fallback.warp(frame, tracked if got is None else replace(
                tracked, band_spread_px=got.motion.band_spread_px, path_residual_px=got.motion.path_residual_px,
                band_shift_px=got.motion.band_shift_px))
        elif got is None:
            self.write(frame, FrameMotion(index, frame.time_s, None, (0.0, 0.0), False, 0,
                                          shot_start=pt.shot_start(index), corrected_by=CorrectedBy.UNCORRECTED))
        else:
            rows = row_map(got.moved, timing.rows) if got.turned is None else \
                TurningRows(got.turned, ((timing.cols - 1) / 2.0, (timing.rows - 1) / 2.0))
            self.write(frame.warp_rows(rows, self.framing.matrix(index), interp=warp.interp, border=warp.border),
                       got.motion)


def measure_path(lumas, timing, anchor_row: float, tracker) -> tuple[list[FrameMotion], list, list]:
    """A first pass over ``lumas`` (``(time_s, luma)`` in order): the tracker's motion of every frame, each
    frame's displacement to the next at the anchor instants (the path's where it exists and
    :func:`path_agrees` with the tracker, else the tracker's; None where neither is known: the camera
    path stabilisation smooths) with the roll angle between them (rad, the pair's), and every pair's bands
    (for :class:`PathRun`'s ``known``)."""
    pt = PathTracker(timing, anchor_row, tracker)
    steps: list = []
    motions: list[FrameMotion] = []

    def take(index: int) -> None:
        got, m = pt.frame(index), pt.take_tracked(index)
        motions.append(m)
        use_path = got is not None and (not m.valid or path_agrees(m, (got.low, got.high)))
        step = got.step_px if use_path else m.displacement_px
        # and the roll from this frame to the next: the pair's own where its windows showed one
        own = tracker.roll(index) if hasattr(tracker, "roll") else float("nan")
        rate = own if np.isfinite(own) else m.roll_rad_s
        dt = pt.times[index + 1] - pt.times[index] if index + 1 in pt.times else 0.0
        steps.append(None if step is None else (*step, rate * dt))

    for time_s, luma in lumas:
        pt.push(time_s, luma)
        while len(steps) < pt.count and pt.ready(len(steps)):
            take(len(steps))
    pt.finish()
    while len(steps) < pt.count:
        take(len(steps))
    return motions, steps, pt.measured
