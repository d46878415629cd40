"""Correcting video files and image sequences end to end, streaming.

Per frame (decoding and encoding each in a thread of their own, :mod:`rsfix.video.stages`):
decode -> turn to the scan direction -> motion (the global model: each pair's
displacement through :class:`~rsfix.video.temporal.MotionTracker`; the dense model: the flows to
both neighbours) -> model plus an optional fixed zoom -> warp (all planes) -> turn back ->
encode.  Shot boundaries (:mod:`rsfix.video.cuts`) split the clip: no motion, flow or view is
used across a cut.  Frames wait only until their neighbours' motion is known (a few frames), so memory
does not grow with the clip.  ``zoom="auto"`` first runs the motion pass alone over the whole
clip (decoding it twice) to find the smallest fixed zoom that hides every undefined border.
"""

from __future__ import annotations

import time
from collections import deque
from itertools import islice
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ..dense.correct import MIN_SIZE_PX
from ..dense.flow import dense_flow_both
from ..dense.maps import dense_maps
from ..dense.rigid import focal_from_fov
from ..dense.settings import DenseSettings, dense_settings
from ..dense.velocity import NeighbourFlow
from ..dense.working import working_level, working_luma, working_settings
from ..dense.views import combine_views
from ..errors import InputError
from ..image.io import check_output
from ..options import CorrectionSettings, EncodeOptions, SCANS, VideoInput, WarpOptions, ZOOMS
from ..rs.correct import plan_correction
from ..path.smooth import StabilisedPath, stabilise
from ..rs.framing import ZOOM_SMOOTH_S, Framing, auto_zoom, crop_room, dynamic_zoom, from_scan, to_scan, zoom_maps
from ..rs.rotation import RotationMotion
from ..rs.model import accelerating_row_map, anchor_row
from ..timing import SensorTiming, TimingSpec
from .io import (IMAGE_EXTS, VIDEO_EXTS, SequenceWriter, VideoSource, VideoWriter, is_sequence, is_video_name,
                 open_source)
from .cuts import ShotDetector
from .jello import Fallback, measure_path, run_path
from .stages import BackgroundWriter, prefetch
from .temporal import FrameMotion, MotionTracker, Replay

__all__ = ["VideoReport", "Progress", "correct_video"]

#: ``progress(stage, frames_done, frames_total_or_None)``; stages ``"measuring motion"`` (the first pass
#: of ``zoom="auto"``) and ``"correcting"``.
Progress = Callable[[str, int, "int | None"], None]


def _no_progress(stage: str, done: int, total: int | None) -> None:
    pass


@dataclass(frozen=True)
class VideoReport:
    """What :func:`correct_video` did: frames, seconds, zoom, frames left uncorrected, whether the output
    was padded to an even size, streams not copied, every frame's motion (``motions``) and the readout
    time used."""

    frames: int
    seconds: float
    zoom: float
    uncorrected: int
    padded: bool
    skipped_streams: tuple[str, ...]
    motions: tuple[FrameMotion, ...] = ()
    readout_ms: float | None = None
    expected_frames: int | None = None
    bit_depth: int = 8
    pix_fmt: str = ""
    codec: str = ""
    codec_note: str = ""
    input_pix_fmt: str = ""

    @property
    def truncated(self) -> bool:
        """Fewer frames decoded than the file says it holds (a truncated or corrupt file)."""
        return self.expected_frames is not None and self.frames < self.expected_frames - 1

    @property
    def models(self) -> dict[str, int]:
        """How many frames each model corrected (``FrameMotion.model``: ``path``, ``constant``, ...)."""
        out: dict[str, int] = {}
        for m in self.motions:
            out[m.model or "unknown"] = out.get(m.model or "unknown", 0) + 1
        return out

    @property
    def cuts(self) -> tuple[int, ...]:
        """The frames that start a new shot."""
        return tuple(m.index for m in self.motions if m.shot_start)


@dataclass(frozen=True)
class _Plan:
    """What is known before the frames are corrected."""

    timing: SensorTiming      # of the scan-oriented frames
    fps: float                # nominal
    zoom: float
    anchor_row: float
    precomputed: list | None  # every frame's motion, from the first pass (zoom "auto", stabilisation)
    total: int | None
    framing: Framing          # each frame's zoom and stabilising shift
    stabilised: StabilisedPath | None
    bands: list | None        # every pair's bands, from the first pass


def _rotations(settings: CorrectionSettings, t: SensorTiming, anchor: float):
    """The function giving a frame's :class:`~rsfix.rs.rotation.RotationMotion` from its :class:`FrameMotion`
    (no motion where it has none), and whether that field corrects it (rather than the affine)."""
    focal, centre, lens = _focal_px(settings, t), ((t.cols - 1) / 2.0, (t.rows - 1) / 2.0), _lens(settings, t)
    if lens is not None:
        focal, centre = lens.fx, (lens.cx, lens.cy)

    def rotation(m: FrameMotion):
        turn = RotationMotion(m.velocity_px_s if m.valid else (0.0, 0.0), m.roll_rad_s if m.valid else 0.0,
                              focal if m.focal_px is None or lens is not None else m.focal_px, t.row_time_s, anchor,
                              centre, lens, settings.undistort)
        return turn, (m.valid or settings.undistort) and turn.matters(t.cols, t.rows)

    return rotation


def _frame_map(m: FrameMotion, t: SensorTiming, settings: CorrectionSettings, rotation):
    """A frame's correction for zoom auto: the model's affine, or, where the rotation field corrects the frame,
    its :meth:`~rsfix.rs.rotation.RotationMotion.source_points` (a roll turns the corners)."""
    turn, used = rotation(m)
    return turn.source_points if used else plan_correction(m.velocity_px_s, t, anchor=settings.anchor).affine


def _framed(correction, motion: np.ndarray):
    """``correction`` (an affine or a function of points) after the stabilising ``motion`` (3 x 3)."""
    if not callable(correction):
        return correction @ motion
    return lambda x, y: correction(motion[0, 0] * x + motion[0, 1] * y + motion[0, 2],
                                   motion[1, 0] * x + motion[1, 1] * y + motion[1, 2])


def _check(settings: CorrectionSettings, velocity) -> None:
    if settings.affine != "exact" or settings.scaler != "exact":
        raise InputError("affine and scaler 'paper' are for still images; video uses the exact model")
    if settings.trajectory == "path" and velocity is not None:
        raise InputError("trajectory 'path' measures the motion within frames: a given velocity works with the other "
                         "trajectories")
    if settings.model == "dense" and velocity is not None:
        raise InputError("the dense model measures motion per pixel: a given velocity works with the global model")


def _known(velocity, i: int, time_s: float) -> FrameMotion:
    return FrameMotion(i, time_s, None, tuple(velocity), True, 0)


def _measure_all(frames, settings: CorrectionSettings, velocity, t: SensorTiming, anchor: float,
                 progress: Progress, total: int | None) -> tuple[list[FrameMotion], list | None, list | None]:
    """Every frame's motion, from a first decode of the clip (zoom "auto", stabilisation; ``frames``), each
    frame's displacement to the next at the anchor instants along the sub-frame path, and every pair's
    bands (None, None: a given velocity)."""
    turn = to_scan(settings.scan)

    def lumas():
        for n, f in enumerate(prefetch(frames), 1):
            yield f.time_s, turn(f.luma)
            progress("measuring motion", n, total)

    if velocity is not None:
        return [_known(velocity, i, time_s) for i, (time_s, _) in enumerate(lumas())], None, None
    return measure_path(lumas(), t, anchor, _tracker(settings, t))


def _plan(src, source, timing: TimingSpec, settings: CorrectionSettings, velocity, progress: Progress,
          max_frames: int | None) -> _Plan:
    info = src.info
    total = info.frames if max_frames is None or info.frames is None else min(info.frames, max_frames)
    fps = info.fps or timing.fps
    if not fps:
        raise InputError(f"{source}: the frame rate is unknown: give fps")
    rows, cols = (info.height, info.width) if settings.scan in SCANS[:2] else (info.width, info.height)
    t = timing.resolve(rows, cols, fps)
    a = anchor_row(t, settings.anchor)
    if settings.zoom not in ZOOMS and settings.stabilize is None:
        zoom = float(settings.zoom)
        return _Plan(t, fps, zoom, a, None, total, Framing(zoom, cols, rows), None, None)
    with open_source(source, fps=timing.fps) as first_pass:  # the frames the correction will see, no more
        pre, steps, bands = _measure_all(islice(first_pass.frames(), max_frames), settings, velocity, t, a, progress,
                                         total)
    rotation = _rotations(settings, t, a)
    fixes = [_frame_map(m, t, settings, rotation) for m in pre]
    room = crop_room(fixes, cols, rows, settings.crop_zoom) if settings.stabilize_path == "l1" else None
    stab = None if settings.stabilize is None else stabilise(pre, fps, settings.stabilize, steps,
                                                             method=settings.stabilize_path, room=room)
    moves = Framing(1.0, cols, rows, None if stab is None else stab.shift_px, None if stab is None else stab.turn_rad)
    framed = [_framed(f, moves.motion_matrix(k)) for k, f in enumerate(fixes)]
    zooms = None if settings.zoom != "dynamic" else dynamic_zoom(
        framed, cols, rows, ZOOM_SMOOTH_S * fps, [m.index for m in pre if m.shot_start])
    zoom = float(settings.zoom) if settings.zoom not in ZOOMS else auto_zoom(framed, cols, rows)
    framing = Framing(zoom, cols, rows, moves.shifts, moves.turns, zooms)
    return _Plan(t, fps, zoom, a, pre, total, framing, stab, bands)


def _run_global(frames, warp, tracker, velocity) -> None:
    """One velocity per frame: a given velocity, or the tracker's (a :class:`MotionTracker`, with lookahead, or
    a :class:`Replay` of the first pass)."""
    pending: deque = deque()
    done = 0

    def emit(ms) -> None:
        nonlocal done
        for m in ms:
            warp(pending.popleft(), m)
            done += 1

    for f in frames:
        pending.append(f)
        i = done + len(pending) - 1
        if velocity is not None:
            emit([_known(velocity, i, f.time_s)])
        else:
            emit(tracker.push(f.time_s, None if isinstance(tracker, Replay) else f.luma))
    if velocity is None:
        emit(tracker.finish())


def _focal_px(settings: CorrectionSettings, t: SensorTiming) -> float | None:
    """The lens's focal length in pixels, from the field of view over the stored frame's width."""
    width = t.cols if settings.scan in SCANS[:2] else t.rows
    return None if settings.hfov_deg is None else focal_from_fov(width, settings.hfov_deg)


def _lens(settings: CorrectionSettings, t: SensorTiming):
    return None if settings.lens is None else settings.lens.scaled(t.cols, t.rows)


def _tracker(settings: CorrectionSettings, t: SensorTiming) -> MotionTracker:
    return MotionTracker(t.row_time_s, smooth=settings.smooth, motion=settings.motion, focal_px=_focal_px(settings, t),
                         lens=_lens(settings, t))


def _global_warp(plan: _Plan, settings: CorrectionSettings, write):
    """The function that corrects one frame with its :class:`FrameMotion` (global model) and writes it."""
    t, w, framing = plan.timing, settings.warp, plan.framing
    accelerating = settings.trajectory == "accelerating"
    rotation = _rotations(settings, t, plan.anchor_row)

    def warp(frame, m: FrameMotion) -> None:
        # without acceleration the per-row map is the affine model exactly, and the affine warp is faster
        if accelerating and m.acceleration_px_s2 != (0.0, 0.0):
            rows = accelerating_row_map(m.velocity_px_s, m.acceleration_px_s2, t, plan.anchor_row,
                                        velocity_row=m.velocity_offset_s / t.row_time_s)
            write(frame.warp_rows(rows, framing.matrix(m.index), interp=w.interp, border=w.border),
                  replace(m, model="accelerating"))
            return
        turn, used = rotation(m)
        if used:
            write(frame.warp_rows(turn, framing.matrix(m.index), interp=w.interp, border=w.border),
                  replace(m, model="rotation"))
        else:
            affine = plan_correction(m.velocity_px_s, t, anchor=settings.anchor).affine
            write(frame.warp(affine @ framing.matrix(m.index), interp=w.interp, border=w.border),
                  replace(m, model="constant" if m.valid else "none"))

    return warp


@dataclass(frozen=True)
class _DenseJob:
    """The dense model's per-frame settings in video."""

    timing: SensorTiming
    anchor_row: float
    settings: DenseSettings
    trajectory: str
    framing: Framing
    warp: WarpOptions
    focal_px: float | None


def _dense_frame(job: _DenseJob, cur, neighbours, flows, index: int, write, shot_start: bool, luma) -> None:
    """Correct one frame from its neighbours' flows and write it (a frame alone in its shot: as it is); ``luma``:
    its working-grid luma."""
    if not flows:
        write(cur, FrameMotion(index, cur.time_s, None, (0.0, 0.0), False, 0, shot_start=shot_start, model="none"))
        return
    dm = dense_maps(flows, job.timing.row_time_s, job.anchor_row, quality=job.settings, trajectory=job.trajectory,
                    luma=luma if job.trajectory == "rigid" else None, focal_px=job.focal_px)
    # every map sampled at the output's grid (zoom, stabilising shift)
    (mx, my), *maps = zoom_maps([dm.own, *dm.neighbours], job.framing.grid(index))
    v, reliable = dm.field.velocity, dm.field.reliable
    med = dm.grid.full_velocity(np.median(v.reshape(-1, 2), axis=0))
    m = FrameMotion(index, cur.time_s, None, (float(med[0]), float(med[1])), bool(reliable.mean() > 0.5),
                    len(neighbours), shot_start=shot_start, model="dense")

    def sample(frame, x, y):
        return frame.warp_map(x, y, interp=job.warp.interp, border=job.warp.border)

    write(combine_views(sample(cur, mx, my), (mx, my), neighbours, maps, job.settings.agreement_levels, sample), m)


def _dense_pairs(frames, job: _DenseJob):
    """Each frame, whether it starts a shot, the flows from the frame before it and back (None: the first of a
    shot), on the working grid, and its working luma: run ahead in a thread of its own (:func:`prefetch`)."""
    shots = ShotDetector()
    level = working_level((job.timing.rows, job.timing.cols), job.settings.working_width)
    fs = working_settings(job.settings, level).flow
    warm_fs = replace(fs, prealign=False)
    prev, pair = None, None
    for f in frames:
        start = shots.push(f.luma) and prev is not None
        lw = working_luma(f.luma, level)
        warm = (pair.flow, pair.back) if pair is not None and fs.warm_start else None  # the previous pair's
        pair = None
        if prev is not None and not start:
            flows = dense_flow_both(prev[1], lw, fs) if warm is None else dense_flow_both(prev[1], lw, warm_fs,
                                                                                          init=warm)
            pair = NeighbourFlow(*flows, f.time_s - prev[0].time_s, f.luma.shape if level else None)
        yield f, start, pair, lw
        prev = (f, lw)


def _run_dense(frames, write, job: _DenseJob, source) -> None:
    """Per-pixel velocity from both neighbours (one at the ends of the clip and of each shot); the flows measured
    a few frames ahead in a thread (:func:`_dense_pairs`), three frames corrected from."""
    index = 0
    window: deque = deque()  # (frame, starts a shot, working luma)
    # pairs[i]: the flows window[i] -> window[i + 1] and back, measured once for both frames (one homography);
    # None across a cut
    pairs: deque = deque()

    def emit(k: int) -> None:
        nonlocal index
        (cur, start, luma), neighbours, flows = window[k], [], []
        if k > 0 and pairs[k - 1] is not None:
            neighbours.append(window[k - 1][0])
            flows.append(pairs[k - 1].reversed(window[k - 1][0].time_s - cur.time_s))
        if k + 1 < len(window) and pairs[k] is not None:
            neighbours.append(window[k + 1][0])
            flows.append(pairs[k])
        _dense_frame(job, cur, neighbours, flows, index, write, bool(start), luma)
        index += 1

    ahead = prefetch(_dense_pairs(frames, job))
    try:
        for f, start, pair, luma in ahead:
            window.append((f, start, luma))
            if len(window) >= 2:
                pairs.append(pair)
            if len(window) == 2 and index == 0:
                emit(0)
            elif len(window) == 3:
                emit(1)
                window.popleft()
                pairs.popleft()
    finally:
        ahead.close()  # its thread joined (it reads ``frames``, which the caller closes next)
    if len(window) == 2:
        emit(1)
    elif index == 0:
        raise InputError(f"{source}: a single frame: the dense model needs at least two frames")


def _open_writer(src, output, out_is_seq: bool, encode: EncodeOptions, fps: float, force: bool):
    if out_is_seq:
        return SequenceWriter(output, force=force)
    return VideoWriter(output, src if isinstance(src, VideoSource) else None, codec=encode.codec, crf=encode.crf,
                       preset=encode.preset, fps=fps, replace=force)


def _uses_path(settings: CorrectionSettings, plan: _Plan, velocity) -> bool:
    """The global model fits the sub-frame path: ``path``, or ``auto`` with the motion measured from the frames."""
    if settings.lens is not None:
        return False  # the path does not model the lens yet: the per-frame rotation field does
    return settings.trajectory == "path" or (settings.trajectory == "auto" and velocity is None
                                              and plan.timing.fps is not None)


def _stop_on_ctrl_c(src):
    """A live source: Ctrl-C ends the input (the frames so far are corrected and written); the restorer."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    previous = signal.signal(signal.SIGINT, lambda *_: src.stop.set())
    return lambda: signal.signal(signal.SIGINT, previous)


def _correct_frames(src, writer, plan: _Plan, settings: CorrectionSettings, velocity, source,
                    progress: Progress, max_frames: int | None = None) -> list[FrameMotion]:
    """Decode, correct and write every frame (at most ``max_frames``); their motions.  The decoder's thread is
    stopped before this returns or raises (the source is closed right after: a thread still decoding from it
    crashed the process when SIGTERM stopped the dense model)."""
    to = to_scan(settings.scan)
    decoded = islice(src.frames(on_packet=writer.copy_packet), max_frames)
    frames = prefetch(f.map_planes(to) for f in decoded)  # decoded in a thread
    try:
        return _correct_with(frames, writer, plan, settings, velocity, source, progress)
    finally:
        frames.close()


def _correct_with(frames, writer, plan: _Plan, settings: CorrectionSettings, velocity, source,
                  progress: Progress) -> list[FrameMotion]:
    """Correct and write every frame of ``frames`` (scan-oriented); their motions."""
    motions: list[FrameMotion] = []
    back = from_scan(settings.scan)

    def write(frame, m: FrameMotion) -> None:
        writer.write(frame.map_planes(back))
        if plan.stabilised is not None and m.index < len(plan.stabilised.camera_px):
            st = plan.stabilised
            m = replace(m, camera_px=tuple(map(float, st.camera_px[m.index])),
                        smoothed_px=tuple(map(float, st.smoothed_px[m.index])),
                        camera_roll_rad=None if st.camera_rad is None else float(st.camera_rad[m.index]),
                        smoothed_roll_rad=None if st.smoothed_rad is None else float(st.smoothed_rad[m.index]))
        if plan.framing.zooms is not None:
            m = replace(m, zoom=plan.framing.zoom_at(m.index))
        motions.append(m)
        progress("correcting", len(motions), plan.total)

    t = plan.timing
    if settings.model == "dense":
        if min(t.rows, t.cols) < MIN_SIZE_PX:
            raise InputError(f"{source}: {t.cols}x{t.rows} frames: the dense model needs at least "
                             f"{MIN_SIZE_PX}x{MIN_SIZE_PX} (use the global model)")
        width = t.cols if settings.scan in SCANS[:2] else t.rows  # the stored frame's
        focal = None if settings.hfov_deg is None else focal_from_fov(width, settings.hfov_deg)
        job = _DenseJob(t, plan.anchor_row, dense_settings(settings.quality), settings.trajectory, plan.framing,
                        settings.warp, focal)
        _run_dense(frames, write, job, source)
        return motions
    tracker = Replay(plan.precomputed, str(source)) if plan.precomputed is not None else _tracker(settings, t)
    if _uses_path(settings, plan, velocity):
        # the tracker alongside: auto's per-frame choice, and path's frames that have no path of their own
        fallback = Fallback(tracker, _global_warp(plan, settings, write), always_path=settings.trajectory == "path")
        run_path(frames, write, timing=t, anchor_row=plan.anchor_row, framing=plan.framing, warp=settings.warp,
                 fallback=fallback, known=plan.bands)
    else:
        _run_global(frames, _global_warp(plan, settings, write), tracker, velocity)
    return motions


def correct_video(source: str | Path, output: str | Path, timing: TimingSpec,
                  settings: CorrectionSettings = CorrectionSettings(), *, encode: EncodeOptions = EncodeOptions(),
                  velocity: tuple[float, float] | None = None, force: bool = False,
                  progress: Progress | None = None) -> VideoReport:
    """Correct a video file or image sequence; write a video file or image sequence.

    Parameters
    ----------
    source, output : path or pattern
        A video file (detected by content), a folder of images or a printf pattern such as
        ``frames/%05d.png``; ``source`` may be a :class:`rsfix.options.VideoInput` (a live source, a
        frame limit).
    timing : TimingSpec
        Resolved against the scan-oriented frame and the video's own frame rate (``timing.fps``
        overrides it; an image sequence needs it).
    settings : CorrectionSettings
        ``trajectory="accelerating"`` works with both models here.
    encode : EncodeOptions
    velocity : (vx, vy), optional
        Known constant velocity in px/s of the scan-oriented frame; skips motion detection.
    force : bool
        Replace an existing output.
    progress : callable, optional
        :data:`Progress`.
    """
    _check(settings, velocity)
    live = source if isinstance(source, VideoInput) else VideoInput(str(source))
    if live.input_format is not None and settings.stabilize is not None:
        raise InputError(f"stabilisation reads the input twice: not a live source (input format {live.input_format!r})")
    if live.input_format is not None and settings.zoom in ZOOMS:
        raise InputError(f"zoom {settings.zoom!r} reads the input twice: not a live source (input format "
                         f"{live.input_format!r}); give a fixed zoom")
    source = live.spec
    progress = progress or _no_progress
    if not is_sequence(output) and Path(str(output)).suffix.lower() in IMAGE_EXTS:
        raise InputError(f"{output}: one image for a whole video: give a video file (.mp4, .mkv, .mov), a folder "
                         "or a pattern such as out_%05d.png")
    out_path = Path(str(output))
    if not is_sequence(output) and out_path.suffix and not is_video_name(output) and not out_path.is_dir():
        raise InputError(f"{output}: {out_path.suffix!r} is not a video file extension "
                         f"({', '.join(sorted(VIDEO_EXTS))}); "
                         "for frames give a folder name without an extension or a pattern such as out_%05d.png")
    out_is_seq = is_sequence(output) or not is_video_name(output)  # a pattern or a folder of images
    if not out_is_seq:
        check_output(output, [source], force=force)
    t_start = time.perf_counter()
    src = open_source(source, fps=timing.fps, input_format=live.input_format)
    writer = None
    restore = _stop_on_ctrl_c(src) if live.input_format is not None else None
    try:
        plan = _plan(src, source, timing, settings, velocity, progress, live.max_frames)
        writer = BackgroundWriter(_open_writer(src, output, out_is_seq, encode, plan.fps, force))  # encodes in a thread
        motions = _correct_frames(src, writer, plan, settings, velocity, source, progress, live.max_frames)
        writer.close(ok=True)
    except BaseException:
        if writer is not None:
            writer.close(ok=False)
        raise
    finally:
        if restore is not None:
            restore()
        src.close()
    return VideoReport(len(motions), time.perf_counter() - t_start, plan.zoom, sum(not m.valid for m in motions),
                       writer.padded, tuple(writer.skipped), tuple(motions), plan.timing.readout_s * 1e3,
                       plan.total, getattr(src, "bit_depth", 8), getattr(writer, "pix_fmt", ""),
                       getattr(writer, "codec", ""), getattr(writer, "note", ""), getattr(src, "input_pix_fmt", ""))
