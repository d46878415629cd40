"""Correcting video files and image sequences end to end, streaming.

Per frame (decoding and encoding each in a thread of their own, :mod:`rsfix.video.stages`; the
correction in between is :class:`rsfix.video.corrector.Corrector`'s): decode -> turn to the scan
direction -> motion (the global model: each pair's displacement through
:class:`~rsfix.video.temporal.MotionTracker`; the dense model: the flows to both neighbours) -> model
plus an optional fixed zoom -> warp (all planes) -> turn back -> encode.  Shot boundaries
(:mod:`rsfix.video.cuts`) split the clip: no motion, flow or view is used across a cut.  Frames wait only
until their neighbours' motion is known (a few frames), so memory does not grow with the clip.
``zoom="auto"`` or ``"dynamic"`` and stabilisation first run the motion pass alone over the whole clip
(decoding it twice) to find the zoom that hides every undefined border and the path to smooth.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace
from itertools import islice
from pathlib import Path
from typing import Callable

import numpy as np

from .._blas import one_blas_thread
from ..errors import InputError
from ..image.outputs import check_output
from ..media.probe import IMAGE_EXTS, VIDEO_EXTS, is_sequence, is_video_name
from ..media.sequence import SequenceWriter, check_sequence_output
from ..media.source import VideoSource, open_source, packet_start_s
from ..media.streams import stream_label
from ..media.writer import VideoWriter
from ..options import ZOOMS, CorrectionSettings, EncodeOptions, VideoInput
from ..rs.model import anchor_row
from ..rs.scan import to_scan
from ..stabilize.framing import (
    ZOOM_SMOOTH_S,
    Framing,
    auto_zoom,
    crop_room,
    dynamic_zoom,
    strength_within,
)
from ..stabilize.smooth import shake_above, stabilise
from ..timing import SensorTiming, TimingSpec
from .corrector import Corrector
from .gyro_run import gyro_fixes, gyro_plan
from .jello import measure_path
from .plan import (
    Plan,
    corrections_for,
    fixed_plan,
    known_motion,
    split_motion,
    tracker_for,
)
from .sharpness import SharpnessSample
from .stages import BackgroundWriter, depth_for, prefetch
from .temporal import FrameMotion

__all__ = ["VideoReport", "Progress", "correct_video"]

#: ``progress(stage, frames_done, frames_total_or_None)``; stages ``"measuring motion"`` (the first pass
#: of ``zoom="auto"``) and ``"correcting"``.
Progress = Callable[[str, int, "int | None"], None]


def _no_progress(stage: str, done: int, total: int | None) -> None:
    pass


@dataclass(frozen=True)
class VideoReport:
    """What :func:`correct_video` did: frames, seconds, zoom, frames left uncorrected, whether the output
    was padded to an even size, streams not copied, every frame's motion (``motions``), the readout
    time used, the most frames read after a frame before it was written (``latency_frames``), whether Ctrl-C
    or SIGTERM ended a live source (``stopped``) and the stabilisation's strength used (``stabilize_s``)."""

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
    latency_frames: int = 0
    stopped: bool = False
    stabilize_s: float | None = None  # the Gaussian smoothing used (lowered from the asked where the crop needed it)
    shake_removed: float | None = None  # the share of the camera's motion above 2 Hz the stabilisation took out
    sharpness_kept: dict | None = None  # {mean, min, max, frames}: output detail / input's (rsfix.video.sharpness)

    @property
    def truncated(self) -> bool:
        """Fewer frames decoded than the file says it holds (a truncated or corrupt file)."""
        return self.expected_frames is not None and self.frames < self.expected_frames - 1

    @property
    def frames_corrected_by(self) -> dict[str, int]:
        """How many frames each :class:`~rsfix.options.CorrectedBy` corrected (``FrameMotion.corrected_by``:
        ``path``, ``constant``, ...; ``unknown`` where not known)."""
        out: dict[str, int] = {}
        for m in self.motions:
            out[m.corrected_by or "unknown"] = out.get(m.corrected_by or "unknown", 0) + 1
        return out

    @property
    def models(self) -> dict[str, int]:
        """Deprecated: the old name of :attr:`frames_corrected_by`."""
        warnings.warn("VideoReport.models is now VideoReport.frames_corrected_by", DeprecationWarning, stacklevel=2)
        return self.frames_corrected_by

    @property
    def cuts(self) -> tuple[int, ...]:
        """The frames that start a new shot."""
        return tuple(m.index for m in self.motions if m.shot_start)


def _framed(correction, motion: np.ndarray):
    """``correction`` (an affine or a function of points) after the stabilising ``motion`` (3 x 3)."""
    if not callable(correction):
        return correction @ motion
    return lambda x, y: correction(motion[0, 0] * x + motion[0, 1] * y + motion[0, 2],
                                   motion[1, 0] * x + motion[1, 1] * y + motion[1, 2])


def _measure_all(frames, settings: CorrectionSettings, velocity, t: SensorTiming, anchor: float,
                 progress: Progress, total: int | None) -> tuple[list[FrameMotion], list | None, list | None]:
    """Every frame's motion, from a first decode of the clip (zoom "auto", stabilisation; ``frames``), each
    frame's displacement to the next at the anchor instants along the sub-frame path, and every pair's
    bands (None, None: a given velocity)."""
    turn = to_scan(settings.scan)

    decoded = prefetch(frames)

    def lumas():
        for n, f in enumerate(decoded, 1):
            yield f.time_s, turn(f.luma)
            progress("measuring motion", n, total)

    try:
        if velocity is not None:
            return [known_motion(velocity, i, time_s) for i, (time_s, _) in enumerate(lumas())], None, None
        return measure_path(lumas(), t, anchor, tracker_for(settings, t))
    finally:
        decoded.close()  # its thread stopped now, also after Ctrl-C (it went on decoding the clip, 2 s)


def _gyro_plan(gyro, t: SensorTiming, fps: float, settings: CorrectionSettings, a: float, total: int) -> Plan:
    """The plan along the gyro with zoom ``auto`` or ``dynamic``: each frame's map at its nominal time ``k / fps``
    (the gyro's span, where the frame count is not known)."""
    start, end = gyro.orientation.span_s
    n = total or max(1, int((end - max(start, 0.0)) * fps))
    times = np.arange(n) / fps
    if gyro.strength_s is not None and settings.zoom == "auto":  # the smoothing that keeps the crop
        strength, _ = strength_within(gyro.strength_s, lambda s: auto_zoom(gyro_fixes(
            gyro_plan(gyro.orientation, settings, t, s), t, a, times), t.cols, t.rows), settings.crop_zoom)
        gyro = gyro_plan(gyro.orientation, settings, t, strength)
    fixes = gyro_fixes(gyro, t, a, times)
    zooms = None if settings.zoom != "dynamic" else dynamic_zoom(fixes, t.cols, t.rows, ZOOM_SMOOTH_S * fps)
    zoom = float(zooms.max()) if zooms is not None else float(settings.zoom) if settings.zoom not in ZOOMS \
        else auto_zoom(fixes, t.cols, t.rows)
    return Plan(t, fps, zoom, a, None, total or None, Framing(zoom, t.cols, t.rows, zooms=zooms), None, None, gyro)


def _plan(src, source, timing: TimingSpec, settings: CorrectionSettings, velocity, progress: Progress,
          max_frames: int | None, orientation=None) -> Plan:
    info = src.info
    total = info.frames if max_frames is None or info.frames is None else min(info.frames, max_frames)
    fps = info.fps or timing.fps
    if not fps:
        raise InputError(f"{source}: the frame rate is unknown: give {{fps}}", param="fps")
    rows, cols = (info.width, info.height) if settings.scan.is_transposed else (info.height, info.width)
    t = timing.resolve(rows, cols, fps)
    a = anchor_row(t, settings.anchor)
    if orientation is not None:
        gyro = gyro_plan(orientation, settings, t)
        if settings.zoom not in ZOOMS:
            return fixed_plan(t, fps, settings, total, gyro)
        return _gyro_plan(gyro, t, fps, settings, a, total if total is not None else 0)
    if settings.zoom not in ZOOMS and settings.stabilize is None:
        return fixed_plan(t, fps, settings, total)
    with open_source(source, fps=timing.fps) as first_pass, one_blas_thread():  # the frames it will correct
        pre, steps, bands = _measure_all(islice(first_pass.frames(), max_frames), settings, velocity, t, a, progress,
                                         total)
    correction = corrections_for(settings, t, a)
    fixes = [correction(m)[0].source_points for m in pre]  # the affine, or the rotation field's (a roll turns corners)
    stab, moves, framed = _stabilised(pre, steps, fixes, settings, fps, (cols, rows))
    zooms = None if settings.zoom != "dynamic" else dynamic_zoom(
        framed, cols, rows, ZOOM_SMOOTH_S * fps, [m.index for m in pre if m.shot_start])
    if zooms is not None:
        zoom = float(zooms.max())  # each frame's is at least what it needs, at most the largest need: auto's
    else:
        zoom = float(settings.zoom) if settings.zoom != "auto" else auto_zoom(framed, cols, rows)
    framing = Framing(zoom, cols, rows, moves.shifts, moves.turns, zooms)
    return Plan(t, fps, zoom, a, pre, total, framing, stab, bands)


def _stabilised(pre, steps, fixes, settings: CorrectionSettings, fps: float, size: tuple[int, int]):
    """The stabilised path (None without ``stabilize``), the framing's moves and each frame's framed map; the
    Gaussian's strength lowered where its zoom ``auto`` would crop more than ``max_crop``
    (:func:`~rsfix.stabilize.framing.strength_within`; ``StabilisedPath.strength_s`` says what was used)."""
    cols, rows = size
    room = crop_room(fixes, cols, rows, settings.crop_zoom) if settings.stabilize_path == "l1" else None

    def framed_for(strength):
        stab = None if strength is None else stabilise(pre, fps, strength, steps, method=settings.stabilize_path,
                                                       room=room)
        moves = Framing(1.0, cols, rows, None if stab is None else stab.shift_px,
                        None if stab is None else stab.turn_rad)
        return stab, moves, [_framed(f, moves.motion_matrix(k)) for k, f in enumerate(fixes)]

    strength = settings.stabilize
    if strength is not None and settings.stabilize_path == "gaussian" and settings.zoom == "auto":
        strength, _ = strength_within(strength, lambda s: auto_zoom(framed_for(s)[2], cols, rows), settings.crop_zoom)
    stab, moves, framed = framed_for(strength)
    return (None if stab is None else replace(stab, strength_s=strength)), moves, framed


def _expected_frames(src, plan, motions) -> int | None:
    """The frame count the file says it holds, for :attr:`VideoReport.truncated`; where it is guessed from the
    duration (no count in the file: a variable frame rate makes that guess wrong), only when the frames decoded
    end well before the duration does (truncated), else None."""
    info = getattr(src, "info", None)
    if info is None or not info.frames_estimated or not motions or not info.duration_s:
        return plan.total
    period = 1.0 / plan.fps
    span = motions[-1].time_s - motions[0].time_s + period
    return plan.total if span < info.duration_s - max(0.5, 2 * period) else None


def _open_writer(src, output, out_is_seq: bool, encode: EncodeOptions, fps: float, force: bool):
    if out_is_seq:  # checked against the input before any work (correct_video: check_sequence_output)
        writer = SequenceWriter(output, force=force)
        if isinstance(src, VideoSource):  # images hold no audio (nor subtitles, data): said, not dropped unseen
            writer.skipped += [f"stream #{s.index} ({stream_label(s)}): dropped: images hold only the picture"
                               for s in src.container.streams if s.index != src.stream.index]
        return writer
    return VideoWriter(output, src if isinstance(src, VideoSource) else None, codec=encode.codec, crf=encode.crf,
                       preset=encode.preset, fps=fps, replace=force)


def _stop_on_signals(src):
    """A live source: Ctrl-C or SIGTERM (``timeout``, a service manager) ends the input, and the frames so far are
    corrected and written; the restorer."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    previous = {s: signal.signal(s, lambda *_: src.stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    return lambda: [signal.signal(s, h) for s, h in previous.items()]


def _period(src) -> float:
    return 1.0 / (src.info.fps or 30.0)


def _copy_until(copy, src, max_frames: int | None):
    """``copy`` (the writer's, for the other streams' packets), or with a frame limit, ``copy`` of the packets that
    start before the kept frames end (the first frame's time plus ``max_frames`` periods, a hair early: a packet
    starting where the last frame ends, a camera's next second of telemetry, is not of these frames; the decoder
    runs ahead of the frames it gives, and the demuxer with it)."""
    if max_frames is None or not isinstance(src, VideoSource):
        return copy
    s = src.stream
    start = float(s.start_time * s.time_base) if s.start_time is not None and s.time_base else 0.0
    end = start + max_frames * _period(src) * (1 - 1e-6)

    def copy_before_end(packet) -> None:
        t = packet_start_s(packet)
        if t is None or t < end:
            copy(packet)

    return copy_before_end


def _correct_frames(src, writer, plan: Plan, settings: CorrectionSettings, velocity, source,
                    progress: Progress, max_frames: int | None = None
                    ) -> tuple[list[FrameMotion], int, SharpnessSample]:
    """Decode, correct (:class:`~rsfix.video.corrector.Corrector`) and write every frame (at most
    ``max_frames``); their motions, the latency in frames and the sharpness kept (sampled).  The decoder's thread is stopped before this
    returns or raises (the source is closed right after: a thread still decoding from it crashed the process
    when SIGTERM stopped the dense model)."""
    motions: list[FrameMotion] = []
    st = plan.stabilised
    sharp = SharpnessSample()

    def write(done) -> None:
        for c in done:
            m = c.motion
            writer.write(c.frame)
            sharp.written(m.index, c.frame)
            if st is not None and m.index < len(st.camera_px):
                m = replace(m, camera_px=tuple(map(float, st.camera_px[m.index])),
                            smoothed_px=tuple(map(float, st.smoothed_px[m.index])),
                            camera_roll_rad=None if st.camera_rad is None else float(st.camera_rad[m.index]),
                            smoothed_roll_rad=None if st.smoothed_rad is None else float(st.smoothed_rad[m.index]))
            if plan.framing.zooms is not None:
                m = replace(m, zoom=plan.framing.zoom_at(m.index))
            motions.append(m)
            progress("correcting", len(motions), plan.total)

    depth = depth_for(plan.timing.cols, plan.timing.rows)
    copy = _copy_until(writer.copy_packet, src, max_frames)
    frames = prefetch(sharp.tap(islice(src.frames(on_packet=copy), max_frames)), depth)  # a thread
    corrector = Corrector._planned(plan, settings, velocity, str(source))
    last = None
    try:
        for f in frames:
            last = f.time_s
            write(corrector.push(f))
        write(corrector.finish())
    finally:
        corrector.close()
        frames.close()
    if max_frames is not None and last is not None and isinstance(src, VideoSource):  # the rest of what they span
        src.copy_rest(writer.copy_packet, last + _period(src) * (1 - 1e-6))
    return motions, corrector.latency_frames, sharp


def _live_input(source, settings: CorrectionSettings) -> VideoInput:
    """``source`` as a :class:`VideoInput`; a live one (an input format) is read once: no zoom auto, no
    stabilisation."""
    live = source if isinstance(source, VideoInput) else VideoInput(str(source))
    if live.input_format is not None and settings.stabilize is not None:
        raise InputError(f"stabilisation reads the input twice: not a live source (input format "
                         f"{live.input_format!r}); record it to a file first, then stabilise the file")
    if live.input_format is not None and settings.zoom in ZOOMS:
        raise InputError(f"zoom {settings.zoom!r} reads the input twice: not a live source (input format "
                         f"{live.input_format!r}); give a fixed zoom")
    return live


def check_video_output(output, source: str, force: bool) -> bool:
    """Refuse an output that cannot hold a video, or that would overwrite ``source`` (or anything, without
    ``force``); whether it is an image sequence (a pattern or a folder of images)."""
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
    else:
        check_sequence_output(output, [source])
    return out_is_seq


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
    velocity : (vx, vy) or CameraOrientation, optional
        The camera's motion where it is known, so that no motion is searched in the frames: a constant velocity in
        px/s of the scan-oriented frame, or the camera's orientation from a synchronised gyro
        (:class:`rsfix.path.orientation.CameraOrientation`: each row corrected along it, :mod:`rsfix.video.gyro_run`;
        stabilised along its smoothed path; the lens from ``settings``: ``lens`` or ``hfov_deg``).
    force : bool
        Replace an existing output.
    progress : callable, optional
        :data:`Progress`.
    """
    velocity, orientation = split_motion(velocity, settings)  # and checks the settings against it
    live = _live_input(source, settings)
    source = live.spec
    progress = progress or _no_progress
    out_is_seq = check_video_output(output, source, force)
    t_start = time.perf_counter()
    src = open_source(source, fps=timing.fps, input_format=live.input_format)
    writer = None
    restore = _stop_on_signals(src) if live.input_format is not None else None
    try:
        plan = _plan(src, source, timing, settings, velocity, progress, live.max_frames, orientation)
        writer = BackgroundWriter(_open_writer(src, output, out_is_seq, encode, plan.fps, force),
                                  depth_for(plan.timing.cols, plan.timing.rows))  # encodes in a thread
        motions, latency, sharp = _correct_frames(src, writer, plan, settings, velocity, source, progress,
                                                  live.max_frames)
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
                       _expected_frames(src, plan, motions), getattr(src, "bit_depth", 8),
                       getattr(writer, "pix_fmt", ""),
                       getattr(writer, "codec", ""), getattr(writer, "note", ""), getattr(src, "input_pix_fmt", ""),
                       latency, live.input_format is not None and src.stop.is_set(), _strength(plan),
                       _shake_removed(plan, len(motions)), sharp.summary())


#: Below this much motion above 2 Hz (px rms) there is no shake to speak of, and no share of it is stated.
MIN_SHAKE_PX = 0.2


def _shake_removed(plan: Plan, frames: int) -> float | None:
    """The share of the camera's motion above 2 Hz (:func:`~rsfix.stabilize.smooth.shake_above`) that the planned
    stabilisation removes: the measured path against the smoothed one the output follows (along a gyro, the
    turns between frames as image motion at the centre); None without stabilisation or shake."""
    if plan.gyro is not None:
        if plan.gyro.strength_s is None:
            return None
        before, after = (_turn_steps(o, plan, frames) for o in (plan.gyro.orientation, plan.gyro.output))
    elif plan.stabilised is not None:
        before, after = (np.diff(p, axis=0) for p in (plan.stabilised.camera_px, plan.stabilised.smoothed_px))
    else:
        return None
    b = shake_above(before, plan.fps)
    return None if not b >= MIN_SHAKE_PX else float(1.0 - shake_above(after, plan.fps) / b)


def _turn_steps(orientation, plan: Plan, frames: int) -> np.ndarray:
    """The centre's image motion (px) from each frame's anchor instant to the next's along ``orientation``
    (``(-f theta_y, f theta_x)``, docs/conventions.md)."""
    theta = orientation.turns((np.arange(frames) + plan.anchor_row * plan.timing.row_time_s * plan.fps) / plan.fps)
    return np.column_stack([-plan.gyro.focal_px * theta[:, 1], plan.gyro.focal_px * theta[:, 0]])


def _strength(plan: Plan) -> float | None:
    """The Gaussian stabilisation's strength the plan used (None: none, or the L1 path)."""
    if plan.gyro is not None:
        return plan.gyro.strength_s
    return None if plan.stabilised is None else plan.stabilised.strength_s
