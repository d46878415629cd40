"""Streaming correction: frames in, corrected frames out, holding only the frames each model needs.

:class:`Corrector` is the video path's core (:func:`rsfix.video.pipeline.correct_video` feeds it the
decoded frames and encodes what it returns) and a Python API of its own::

    corrector = rsfix.Corrector(rsfix.TimingSpec(readout_ms=25), fps=30)
    for image in frames:                 # arrays (H, W) or (H, W, C), or the pipeline's frames
        for out in corrector.push(image):
            show(out.image)              # out.motion: its FrameMotion
    for out in corrector.finish(): ...

A frame comes out once the frames it is corrected from are known.  ``latency`` (frames pushed after a
frame before it comes out; ``CorrectionSettings.latency``):

========================  =====================================================================
global, ``full``          4: the robust check looks at the 3 pairs after the frame's own
                          (:class:`~rsfix.video.temporal.MotionTracker`); the sub-frame path
                          (``trajectory`` ``auto`` or ``path``) 5 (:data:`rsfix.video.jello.REACH`)
global, ``low``           1: its next neighbour (the check looks back only; ``auto`` is ``constant``)
dense, ``full``           2: the next pair's flow is measured in a thread while a frame is corrected
                          (3 beside a change of light that may be a flash: :mod:`rsfix.video.flash`)
dense, ``low``            1
========================  =====================================================================

``zoom="auto"``, ``"dynamic"`` and stabilisation look at the whole clip before the first frame: they are for
:func:`~rsfix.video.pipeline.correct_video` (which measures it first), not for a stream.
"""

from __future__ import annotations

import math
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from .._blas import one_blas_thread
from ..dense.correct import MIN_SIZE_PX, correct_frame
from ..dense.flow import dense_flow_both, matching_error
from ..dense.settings import DenseSettings, dense_settings
from ..dense.velocity import MISMATCH_WINDOW, NeighbourFlow
from ..dense.working import working_level, working_luma, working_settings
from ..errors import InputError
from ..image.check import check_image
from ..image.frame import Frame, RgbFrame
from ..options import ZOOMS, CorrectedBy, CorrectionSettings, Model, Trajectory, WarpOptions
from ..rs.correct import frame_correction
from ..rs.model import accelerating_row_map
from ..rs.scan import from_scan, to_scan
from ..stabilize.framing import Framing
from ..timing import SensorTiming, TimingSpec
from .cuts import ShotDetector
from .flash import lit_flows, only_where_unseen, within
from .fused import DEROTATE_SMOOTH_S, FusedRun, TurnedFraming
from .gyro_run import GyroRun, gyro_plan
from .jello import Fallback, PathRun
from .plan import (
    Plan,
    corrections_for,
    fixed_plan,
    focal_px,
    known_motion,
    split_motion,
    tracker_for,
)
from .temporal import FrameMotion, Replay

__all__ = ["Corrected", "Corrector"]


def _uses_path(settings: CorrectionSettings, plan: Plan, velocity) -> bool:
    """The global model fits the sub-frame path: ``path``, or ``auto`` with the motion measured from the frames
    (not with ``latency="low"``: the path waits for :data:`~rsfix.video.jello.REACH` frames)."""
    if settings.lens is not None:
        return False  # the path does not model the lens yet: the per-frame rotation field does
    return settings.trajectory == "path" or (settings.trajectory == "auto" and velocity is None
                                              and settings.latency != "low" and plan.timing.fps is not None)


def _global_warp(plan: Plan, settings: CorrectionSettings, write):
    """The function that corrects one frame with its :class:`FrameMotion` (global model) and writes it."""
    t, framing = plan.timing, plan.framing
    accelerating = settings.trajectory == "accelerating"
    correction = corrections_for(settings, t, plan.anchor_row)

    def warp(frame: Frame, m: FrameMotion) -> None:
        # without acceleration the per-row map is the affine model exactly, and the affine warp is faster
        if accelerating and m.acceleration_px_s2 != (0.0, 0.0):
            rows = accelerating_row_map(m.velocity_px_s, m.acceleration_px_s2, t, plan.anchor_row,
                                        velocity_row=m.velocity_offset_s / t.row_time_s)
            fix, corrected_by = frame_correction(None, t, rows=rows), CorrectedBy.ACCELERATING
        else:
            fix, corrected_by = correction(m)
        write(fix.apply(frame, framing.matrix(m.index), settings.warp), replace(m, corrected_by=corrected_by))

    return warp


class _GlobalRun:
    """One velocity per frame: a given velocity, or the tracker's (a :class:`MotionTracker`, with lookahead, or
    a :class:`Replay` of the first pass); ``warp(frame, motion)`` corrects and writes."""

    def __init__(self, warp, tracker, velocity) -> None:
        self.warp, self.tracker, self.velocity = warp, tracker, velocity
        self.pending: deque = deque()
        self.done = 0

    def _emit(self, motions) -> None:
        for m in motions:
            self.warp(self.pending.popleft(), m)
            self.done += 1

    def push(self, f) -> None:
        self.pending.append(f)
        if self.velocity is not None:
            self._emit([known_motion(self.velocity, self.done + len(self.pending) - 1, f.time_s)])
        else:
            self._emit(self.tracker.push(f.time_s, None if isinstance(self.tracker, Replay) else f.luma))

    def finish(self) -> None:
        if self.velocity is None:
            self._emit(self.tracker.finish())


@dataclass(frozen=True)
class _DenseJob:
    """The dense model's per-frame settings in video."""

    timing: SensorTiming
    anchor_row: float
    settings: DenseSettings
    trajectory: Trajectory
    framing: Framing
    warp: WarpOptions
    focal_px: float | None


def _dense_frame(job: _DenseJob, cur, neighbours, flows, index: int, write, shot_start: bool, luma) -> None:
    """Correct one frame from its neighbours' flows and write it (a frame alone in its shot: as it is); ``luma``:
    its working-grid luma."""
    if not flows:
        write(cur, FrameMotion(index, cur.time_s, None, (0.0, 0.0), False, 0, shot_start=shot_start,
                               corrected_by=CorrectedBy.UNCORRECTED))
        return
    fix = correct_frame(flows, job.timing.row_time_s, job.anchor_row, job.settings, job.trajectory, luma=luma,
                        focal_px=job.focal_px)
    dm = fix.maps
    med = dm.grid.full_velocity(np.median(dm.field.velocity.reshape(-1, 2), axis=0))
    by = CorrectedBy(dm.trajectory.value) if dm.one_motion else CorrectedBy.dense(dm.trajectory)
    m = FrameMotion(index, cur.time_s, None, (float(med[0]), float(med[1])), bool(dm.unreliable_share < 0.5),
                    len(neighbours), shot_start=shot_start, corrected_by=by, flow_unreliable=dm.unreliable_share)
    # every map sampled at the output's grid (zoom, stabilising shift)
    write(fix.apply(cur, neighbours, job.framing.grid(index), job.warp), m)


class _DenseRun:
    """Per-pixel velocity from both neighbours (one at the ends of the stream and of each shot): each pair's
    flows (on the working grid, warm-started from the pair before) measured once for both its frames, and
    with ``lag`` 1 in a thread of their own while the frame before is corrected."""

    def __init__(self, write, job: _DenseJob, source: str, lag: int) -> None:
        self.write, self.job, self.source, self.lag = write, job, source, int(lag)
        self.shots = ShotDetector()
        self.level = working_level((job.timing.rows, job.timing.cols), job.settings.working_width,
                                   job.settings.min_working_width)
        self.fs = working_settings(job.settings, self.level).flow
        self.warm_fs = replace(self.fs, prealign=False)
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="rsfix-flow") if self.lag else None
        self.frames: dict[int, tuple] = {}   # index -> (frame, starts a shot)
        self.measured: dict[int, Future] = {}  # index -> its (working luma, flows from the frame before or None)
        self.bridged: dict[int, int] = {}  # index -> the frame its flows are from, where not the one before (a flash)
        self.ahead: dict[int, int] = {}   # index -> the frame whose flows are from it, where not the next
        self.lit: dict[int, tuple[int, int]] = {}  # a flash's lit frame -> the frames before and after the flash
        self.count = 0
        self.index = 0  # the next frame to correct

    def _measure(self, luma, start: bool, time_s: float, before: Future | None, t_before: float, span: float = 1.0):
        """The frame's working luma and its flows from ``before``'s frame, warm-started from that frame's own flows
        times ``span`` (a flash's bridge spans more frames than one; 0: cold)."""
        lw = working_luma(luma, self.level, self.job.settings.working_filter)
        if before is None or start:
            return lw, None
        prev_lw, prev_pair = before.result()  # done: the one thread measures in order
        if prev_pair is not None and self.fs.warm_start and span:
            init = (prev_pair.flow, prev_pair.back) if span == 1.0 else (prev_pair.flow * np.float32(span),
                                                                         prev_pair.back * np.float32(span))
            flows = dense_flow_both(prev_lw, lw, self.warm_fs, init=init)
        else:
            flows = dense_flow_both(prev_lw, lw, self.fs)
        errors = (None, None) if self.job.settings.mismatch_ratio is None else (
            matching_error(prev_lw, lw, flows[0], MISMATCH_WINDOW),
            matching_error(lw, prev_lw, flows[1], MISMATCH_WINDOW))
        return lw, NeighbourFlow(*flows, time_s - t_before, luma.shape if self.level else None,
                                 self.job.settings.working_filter, *errors)

    def push(self, f) -> None:
        i, luma = self.count, f.luma
        edge = self.shots.step(luma)
        start = edge.cut and i > 0
        src = i - (edge.bridge or 1)  # a flash's end: its flows from the frame before the flash (the bridge)
        if edge.bridge and src in self.frames and src + 1 >= self.index:
            self._bridge(src, i)
        elif edge.bridge:  # the frames before the end are gone (latency low): a cut, as a new light is
            start, src = True, i - 1
        before = self.measured.get(src)
        t_before = self.frames[src][0].time_s if before is not None else 0.0
        # the bridge warm-starts from the pair before it, times its frames; the pair after a bridge starts cold
        span = 0.0 if src in self.bridged else float(i - src)
        args = (luma, start, f.time_s, before, t_before, span)
        if self.pool is None:
            done: Future = Future()
            done.set_result(self._measure(*args))
            self.measured[i] = done
        else:
            self.measured[i] = self.pool.submit(self._measure, *args)
        self.frames[i] = (f, start)
        self.count += 1
        while self.index + 2 + self.lag <= self.count and not self._held():
            self._emit()

    def _bridge(self, src: int, end: int) -> None:
        """Frame ``end`` ends a flash lit after frame ``src``: one shot; the flow between the two (measured with
        ``end``'s) gives the lit frames between theirs (:mod:`rsfix.video.flash`)."""
        self.bridged[end], self.ahead[src] = src, end
        for j in range(src + 1, end):
            self.lit[j] = (src, end)
            self.frames[j] = (self.frames[j][0], False)

    def _held(self) -> bool:
        """The next frame to correct waits: a flash may have begun after it (the light jumped, and may come back
        within :data:`~rsfix.video.cuts.FLASH_FRAMES`; not with ``lag`` 0, whose latency is 1)."""
        since = self.shots.lit_since
        return bool(self.lag and since and self.index >= self.count - 1 - since)

    def finish(self) -> None:
        if self.count == 1:
            raise InputError(f"{self.source}: a single frame: the dense model needs at least two frames")
        while self.index < self.count:
            self._emit()

    def _emit(self) -> None:
        k = self.index
        (cur, start), neighbours, flows = self.frames[k], [], []
        luma, back = self.measured[k].result()
        if k in self.lit:  # a lit frame: flows from its bridge, no view of the unlit frames
            src, end = self.lit[k]
            bridge, t0, t1 = self.measured[end].result()[1], self.frames[src][0].time_s, self.frames[end][0].time_s
            if bridge is not None:
                flows = lit_flows(bridge, (cur.time_s - t0) / (t1 - t0), t0 - cur.time_s, t1 - cur.time_s)
        else:
            # beside a flash, the bridge's flow is the other side's (its view is not blended: two frames or more
            # away) where the own side has no usable flow and the bridge stays in the frame and passes the
            # forward-backward check (rsfix.video.flash.within)
            src, nxt, across = self.bridged.get(k, k - 1), self.ahead.get(k, k + 1), []
            if back is not None:
                flow = back.reversed(self.frames[src][0].time_s - cur.time_s)
                if k in self.bridged:
                    across.append(within(flow, self.job.settings))
                else:
                    neighbours.append(self.frames[src][0])
                    flows.append(flow)
            if nxt < self.count and self.bridged.get(nxt, k) == k:
                ahead = self.measured[nxt].result()[1]
                if ahead is not None and nxt != k + 1:
                    across.append(within(ahead, self.job.settings))
                elif ahead is not None:
                    neighbours.append(self.frames[nxt][0])
                    flows.append(ahead)
            if flows:  # the bridge only where the own side saw nothing (rsfix.video.flash.only_where_unseen)
                across = [only_where_unseen(a, flows[0], self.job.settings) for a in across]
            flows += across  # no view: the views' maps follow the flows' order
        _dense_frame(self.job, cur, neighbours, flows, k, self.write, bool(start), luma)
        self.index += 1
        needed = {self.bridged.get(j, j - 1) for j in self.frames if j > k} | set(self.lit.get(k + 1, ()))
        for j in [j for j in self.frames if j <= k and j not in needed]:  # needed by no later frame
            del self.frames[j], self.measured[j]
            for d in (self.bridged, self.ahead, self.lit):
                d.pop(j, None)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)


@dataclass(frozen=True)
class Corrected:
    """One corrected frame: ``frame`` (as stored: the scan direction turned back; the kind pushed) and its
    :class:`~rsfix.video.temporal.FrameMotion` (``motion.corrected_by``: what corrected it)."""

    frame: Frame
    motion: FrameMotion

    @property
    def index(self) -> int:
        return self.motion.index

    @property
    def image(self) -> np.ndarray:
        """The picture as an array: an array pushed comes back in its own dtype and channels; a decoded video
        frame as 8-bit RGB."""
        f = self.frame
        return f.image if isinstance(f, RgbFrame) else f.to_rgb()


class Corrector:
    """Correct a stream of frames as they come: :meth:`push` each frame, take the frames it returns, and
    :meth:`finish` at the end (module docstring: what each model holds).

    Parameters
    ----------
    timing : TimingSpec
        Resolved at the first frame, against its scan-oriented size.
    settings : CorrectionSettings
        A fixed zoom (not ``"auto"``) and no stabilisation: those need the whole clip first.
    fps : float, optional
        The nominal frame rate (default ``timing.fps``); frames pushed without a time are ``1 / fps`` apart.
    velocity : (vx, vy) or CameraOrientation, optional
        The known motion, so that none is searched in the frames: a constant velocity in px/s of the scan-oriented
        frame, or the camera's orientation from a synchronised gyro (:mod:`rsfix.path.orientation`, on the
        frames' clock): each frame is then corrected along it (:mod:`rsfix.video.gyro_run`; the lens from
        ``settings``), and ``settings.stabilize`` smooths it (the log is known ahead of the frames).
    source : str
        Names the stream in errors.
    """

    def __init__(self, timing: TimingSpec, settings: CorrectionSettings = CorrectionSettings(), *,
                 fps: float | None = None, velocity=None, source: str = "the stream"):
        velocity, orientation = split_motion(velocity, settings)  # and checks the settings against it
        self._orientation = orientation
        if settings.stabilize is not None and orientation is None:
            raise InputError("stabilisation looks at the whole clip before its first frame: correct a file with "
                             "correct_video to stabilise it")
        if settings.zoom in ZOOMS:
            raise InputError(f"zoom {settings.zoom!r} looks at the whole clip before its first frame: give a fixed "
                             "zoom (a number >= 1), or correct a file with correct_video")
        self._init(timing, settings, velocity, source, None)
        self._fps = fps if fps is not None else timing.fps
        if self._fps is None:
            raise InputError(f"{source}: the frame rate is unknown: give {{fps}}", param="fps")
        if not isinstance(self._fps, (int, float)) or not math.isfinite(self._fps) or self._fps <= 0:
            raise InputError(f"fps {self._fps!r}: give the frame rate in frames per second, more than 0")

    def _init(self, timing, settings, velocity, source, plan: Plan | None) -> None:
        self.timing, self.settings, self.velocity, self.source = timing, settings, velocity, source
        # a caller's frames are checked; a file's decoded timestamps go to the trackers as they are (a pair with
        # no time between its frames is dropped there, as correct_video always did)
        self._check_times = plan is None
        self.plan: Plan | None = plan
        self._run = None if plan is None else self._runner(plan)
        self._to, self._back = to_scan(settings.scan), from_scan(settings.scan)
        self._out: list[Corrected] = []
        self._size: tuple[int, int] | None = None
        self.pushed = 0
        self._finished = False
        self._last_time: float | None = None
        #: The most frames pushed after a frame before it came out (the stream's latency in frames).
        self.latency_frames = 0

    @classmethod
    def _planned(cls, plan: Plan, settings: CorrectionSettings, velocity, source: str) -> "Corrector":
        """A corrector with what a first pass over the clip found (:func:`rsfix.video.pipeline.correct_video`)."""
        self = cls.__new__(cls)  # correct_video has checked the settings
        self._orientation = None  # in the plan (plan.gyro)
        self._init(None, settings, velocity, source, plan)
        self._fps = plan.fps
        return self


    def _runner(self, plan: Plan):
        settings, velocity, t = self.settings, self.velocity, plan.timing
        if settings.model.uses_flow:
            if min(t.rows, t.cols) < MIN_SIZE_PX:
                raise InputError(f"{self.source}: {t.cols}x{t.rows} frames: the dense model needs at least "
                                 f"{MIN_SIZE_PX}x{MIN_SIZE_PX} (use the global model)")
            lag = 0 if settings.latency == "low" else 1
            if plan.gyro is not None:  # the dense model on top of the gyro's rotation
                return self._fused(plan, lag)
            return self._dense_run(plan, self._write, plan.framing, focal_px(settings, t), lag)
        if plan.gyro is not None:
            return GyroRun(self._write, plan.gyro, t, plan.anchor_row, plan.framing, settings.warp)
        tracker = Replay(plan.precomputed, self.source) if plan.precomputed is not None else tracker_for(settings, t)
        warp = _global_warp(plan, settings, self._write)
        if _uses_path(settings, plan, velocity):
            # the tracker alongside: auto's per-frame choice, and path's frames that have no path of their own
            return PathRun(self._write, timing=t, anchor_row=plan.anchor_row, framing=plan.framing,
                           warp=settings.warp, fallback=Fallback(tracker, warp, settings.trajectory == "path"),
                           known=plan.bands, focal_px=focal_px(settings, t))
        return _GlobalRun(warp, tracker, velocity)

    def _dense_run(self, plan: Plan, write, framing, focal: float | None, lag: int) -> _DenseRun:
        s = self.settings
        job = _DenseJob(plan.timing, plan.anchor_row, dense_settings(s.quality, one_motion=s.model is Model.AUTO),
                        s.trajectory, framing, s.warp, focal)
        return _DenseRun(write, job, self.source, lag=lag)

    def _fused(self, plan: Plan, lag: int) -> FusedRun:
        gyro = plan.gyro
        framing = TurnedFraming(plan.framing, gyro, gyro.derotation(DEROTATE_SMOOTH_S), plan.timing, plan.anchor_row)
        run = FusedRun(self._write, framing, self.settings.warp)
        run.dense = self._dense_run(plan, run.written, framing, gyro.focal_px, lag)
        return run

    def _write(self, frame, m: FrameMotion) -> None:
        self._out.append(Corrected(frame.map_planes(self._back), m))

    def _taken(self) -> list[Corrected]:
        out, self._out = self._out, []
        if out:
            self.latency_frames = max(self.latency_frames, self.pushed - 1 - out[0].index)
        return out

    def push(self, frame, time_s: float | None = None) -> list[Corrected]:
        """Add the next frame (an array (H, W) or (H, W, C) of any dtype :mod:`rsfix.image` takes, or a
        decoded frame of :mod:`rsfix.image.frame`); the frames that became ready, in order.  ``time_s``:
        when it was read (default: its own, or ``index / fps``)."""
        if self._finished:
            raise InputError(f"{self.source}: finish() ended the stream: make a new Corrector for another one")
        if isinstance(frame, np.ndarray):
            check_image(frame, f"frame {self.pushed}", min_size=2)
            frame = RgbFrame(frame, self.pushed / self._fps if time_s is None else float(time_s))
        elif not (hasattr(frame, "luma") and hasattr(frame, "map_planes")):
            raise InputError(f"frame {self.pushed} is a {type(frame).__module__}.{type(frame).__name__}: push an array "
                             "(H, W) or (H, W, C) (a PyAV frame: frame.to_ndarray(format='rgb24')) or a frame of "
                             "rsfix.image.frame")
        elif time_s is not None:
            frame = replace(frame, time_s=float(time_s))
        if self._check_times:
            self._check_time(frame.time_s)
        frame = frame.map_planes(self._to)
        cols, rows = frame.size
        if self._size is None:
            self._size = (rows, cols)
            if self.plan is None:
                t = self.timing.resolve(rows, cols, self._fps)
                gyro = None if self._orientation is None else gyro_plan(self._orientation, self.settings, t)
                self.plan = fixed_plan(t, self._fps, self.settings, gyro=gyro)
                self._run = self._runner(self.plan)
        elif self._size != (rows, cols):
            raise InputError(f"{self.source}: frame {self.pushed} is {cols}x{rows}, the first was "
                             f"{self._size[1]}x{self._size[0]} (scan-oriented): one stream, one size")
        if self._check_times:  # a frame refused above leaves the stream as it was: the next may still come
            self._last_time = frame.time_s
        self.pushed += 1
        with one_blas_thread():
            self._run.push(frame)
        return self._taken()

    def _check_time(self, time_s: float) -> None:
        if not math.isfinite(time_s):
            raise InputError(f"frame {self.pushed}: time {time_s!r} s: give a finite time in seconds")
        if self._last_time is not None and time_s <= self._last_time:
            raise InputError(f"frame {self.pushed} at {time_s:g} s does not come after the frame before it "
                             f"({self._last_time:g} s): push the frames in order, with increasing times")

    def finish(self) -> list[Corrected]:
        """The frames still held, at the end of the stream."""
        if self._run is None or self._finished:
            return []
        self._finished = True
        try:
            with one_blas_thread():
                self._run.finish()
        finally:
            self.close()
        return self._taken()

    def close(self) -> None:
        """Stop any thread the corrector started (also after an error; :meth:`finish` does this)."""
        close = getattr(self._run, "close", None)  # the dense model's flow thread
        if close is not None:
            close()

    def __enter__(self) -> "Corrector":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
