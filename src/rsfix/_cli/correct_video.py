"""``rsfix correct`` on a video, an image sequence or a live source: the pipeline run, and what is said about it."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..image.outputs import check_output
from ..media.encode import format_change
from ..media.source import open_source
from ..options import ZOOMS, CorrectionSettings, EncodeOptions, VideoInput
from .args import check_report, correction_settings
from .camera import ResolvedTiming, resolve_timing, with_camera
from .gyro import bias_note, clip_gyro, gyro_doc, gyro_use
from .motion_log import gyro_turns, write_motion_log
from .passthrough import VideoPassedThrough, pass_through, passes_through
from .progress import ProgressBar

if TYPE_CHECKING:
    from ..video.pipeline import VideoReport

__all__ = ["VideoCorrected", "correct_video_input"]


@dataclass(frozen=True)
class VideoCorrected:
    """A video through ``rsfix correct``: the pipeline's report, the settings and timing it ran with, the source,
    what the file or the camera table says of in-camera stabilisation (None: neither says), whether the source was
    live, and the files written (OUTPUT, ``--motion-log``, ``--report``)."""

    report: VideoReport
    settings: CorrectionSettings
    timing: ResolvedTiming
    source: str
    in_camera_stabilisation: bool | None = None
    live: bool = False
    written: tuple[str, ...] = ()
    gyro: dict | None = None  # --json's gyro block (gyro_doc), where the clip has a gyro

    @property
    def frames(self) -> int:
        return self.report.frames

    @property
    def readout_ms(self) -> float:
        return self.report.readout_ms

    @property
    def readout_source(self) -> str:
        return str(self.timing.source)

    def to_json(self) -> dict:
        """The ``--json`` document."""
        rep, settings = self.report, self.settings
        return {"frames": rep.frames, "seconds": rep.seconds, "passed_through": False, "zoom": rep.zoom,
                "uncorrected_frames": rep.uncorrected, "cuts": list(rep.cuts), "padded_to_even": rep.padded,
                "skipped_streams": list(rep.skipped_streams), "readout_ms": rep.readout_ms,
                "readout_source": str(self.timing.source), "readout_detail": self.timing.detail,
                "in_camera_stabilisation": self.in_camera_stabilisation,
                "expected_frames": rep.expected_frames,
                "truncated": rep.truncated, "bit_depth": rep.bit_depth, "pix_fmt": rep.pix_fmt or None,
                "frames_by_model": rep.frames_corrected_by, "gyro": self.gyro,
                "stabilize_s": rep.stabilize_s if settings.stabilize_path != "l1" else None,
                "stabilize_asked_s": settings.stabilize if settings.stabilize_path != "l1" else None,
                "shake_removed": None if rep.shake_removed is None else round(rep.shake_removed, 4),
                "sharpness_kept": rep.sharpness_kept, "flow_unreliable": _flow_doc(rep),
                "stabilize_path": None if settings.stabilize is None else settings.stabilize_path,
                "zoom_mean": _mean_zoom(rep),
                "latency": settings.latency, "latency_frames": rep.latency_frames, "stopped": rep.stopped,
                "notes": self.notes()}

    def notes(self) -> list[str]:
        """The notes said beside the result (the stabilisation's crop and shake, what became of each stream, the
        codec or pixel format changed, padding): printed without ``--json``, its ``notes`` with it."""
        rep, settings = self.report, self.settings
        change = format_change(rep.input_pix_fmt, rep.pix_fmt, rep.codec)
        return _crop_notes(rep, settings) + [n for n in [rep.codec_note, change] + (
            ["the frame size is odd; the output is padded by one replicated row/column for the encoder"]
            if rep.padded else []) + list(rep.skipped_streams) if n]  # each says what became of its stream

    def lines(self) -> list[str]:
        """What is printed without ``--json``: a summary line, then notes and the files written."""
        rep, settings = self.report, self.settings
        lines = [_summary(rep, settings)]
        if rep.stopped:
            lines.append(f"stopped by a signal (Ctrl-C or SIGTERM) after {rep.frames} frames: they are all written")
        two_pass = settings.stabilize is not None or settings.zoom in ZOOMS  # the whole file read first
        if self.live or (settings.latency == "low" and not two_pass):
            lines.append(f"latency: each frame written {rep.latency_frames} frame{'s' * (rep.latency_frames != 1)} "
                         f"after it was read (latency {settings.latency})")
        return lines + [f"note: {n}" for n in self.notes()] + [f"wrote {p}" for p in self.written]

    def warnings(self) -> list[str]:
        """What is said on stderr once the result is printed: a truncated input."""
        rep = self.report
        if not rep.truncated:
            return []
        return [f"rsfix correct: warning: {self.source} says it holds {rep.expected_frames} frames but only "
                f"{rep.frames} could be decoded (the file is truncated or corrupt); the output holds those"]


def _flow_doc(rep) -> dict | None:
    """The dense model's flow over the clip (``--json``'s ``flow_unreliable``; None where no flow was measured):
    the mean and largest share of a frame's pixels whose flow failed the checks, and how they were filled."""
    shares = [m.flow_unreliable for m in rep.motions if m.flow_unreliable is not None]
    if not shares:
        return None
    return {"mean": round(float(np.mean(shares)), 4), "max": round(float(np.max(shares)), 4), "frames": len(shares),
            "filled_with": "the smooth velocity of the reliable surroundings (the global velocity where none is near)"}


def _mean_zoom(rep) -> float:
    """The clip's mean zoom (a dynamic zoom's frames' own, else the fixed one)."""
    zooms = [m.zoom for m in rep.motions if m.zoom is not None]
    return float(sum(zooms) / len(zooms)) if zooms else rep.zoom


def _stabilised(rep, settings: CorrectionSettings) -> str:
    if settings.stabilize_path == "l1":
        return f", stabilised (L1 path within a {100 * (1 - 1 / settings.crop_zoom):.3g} % crop)"
    return f", stabilised ({rep.stabilize_s or settings.stabilize:.3g} s)"


#: Stabilisation that removes less than this share of the shake above 2 Hz is said to.
LITTLE_REMOVED = 0.5


def _little_removed(rep, settings: CorrectionSettings) -> str:
    """The note that stabilisation took out little of the shake ('' where it did its job, or was not asked)."""
    share = rep.shake_removed
    if settings.stabilize is None or share is None or share >= LITTLE_REMOVED:
        return ""
    room = (f"within a {100 * (1 - 1 / settings.crop_zoom):.3g} % crop" if settings.zoom not in ZOOMS
            or settings.stabilize_path == "l1" else f"at {rep.stabilize_s or settings.stabilize:.3g} s")
    return (f"note: stabilisation removed {100 * max(share, 0.0):.0f} % of the shake above 2 Hz ({room}): a larger "
            "crop (--max-crop PERCENT, or --zoom Z) leaves it room to hold the view steady")


def _lowered(rep, settings: CorrectionSettings) -> str:
    """The note that the Gaussian's smoothing was lowered to keep the crop ('' where it was not)."""
    asked, used = settings.stabilize, rep.stabilize_s
    if asked is None or used is None or used >= asked or settings.stabilize_path == "l1":
        return ""
    return (f"note: --stabilize {asked:g} would crop more than {100 * settings.max_crop:.3g} % of the picture: it "
            f"was lowered to {used:.3g} s (zoom {rep.zoom:.3f}); --max-crop PERCENT allows a larger crop, a fixed "
            "--zoom takes the smoothing as asked")


def _summary(rep, settings: CorrectionSettings) -> str:
    """The line that says what was done: frames, speed, stabilisation, zoom, frames left as they were, cuts."""
    done = "corrected" if rep.uncorrected < rep.frames else "no reliable motion in any frame: wrote"
    s = "s" * (len(rep.cuts) != 1)
    return (f"{done} {rep.frames} frames in {rep.seconds:.1f} s ({rep.frames / max(rep.seconds, 1e-9):.1f} fps)"
            + (_stabilised(rep, settings) if settings.stabilize is not None else "")
            + (f", zoom {rep.zoom:.3f}" if rep.zoom != 1.0 and settings.zoom != "dynamic" else "")
            + (f", zoom {_mean_zoom(rep):.3f} on average, at most {rep.zoom:.3f} (dynamic)"
               if settings.zoom == "dynamic" else "")
            + (f", {rep.uncorrected} of them without reliable motion, left as they were"
               if 0 < rep.uncorrected < rep.frames else " as they were" if rep.uncorrected else "")
            + (f", {rep.frames_corrected_by['path']} frames along the sub-frame path (jello)"
               if rep.frames_corrected_by.get("path") and settings.trajectory == "auto" else "")
            + (f", {len(rep.cuts)} cut{s} (new shot{s} at frame{s} {', '.join(map(str, rep.cuts))})"
               if rep.cuts else ""))


def _refuse(args: argparse.Namespace, settings: CorrectionSettings) -> None:
    """Refuse, before any work, outputs that clash and options that do not go together."""
    from ..video.pipeline import check_video_output

    check_video_output(args.output, str(args.input), args.force)  # before the gyro's sync and the readout's search
    if args.motion_log is not None:
        check_output(args.motion_log, [args.input], force=args.force, outputs=[args.output])
    check_report(args, [args.input], [args.output, args.motion_log])
    if getattr(args, "input_format", None) and args.report:
        raise InputError("--report shows frames of the input before and after correction, and a live source is read "
                         "once and not kept: record it to a file first, then correct the file with --report")
    if args.max_crop is not None and settings.stabilize is None:
        raise InputError("--max-crop bounds the crop of stabilisation: add --stabilize (or --stabilize-path l1)")
    if args.max_crop is not None and settings.zoom not in ZOOMS:
        raise InputError("--max-crop and a fixed --zoom both set the stabilisation's crop: give one of them")


def _source(args: argparse.Namespace, live: str | None, fps: float | None):
    """What the pipeline reads: INPUT, or INPUT read live or up to ``--frames`` / ``--duration``."""
    limit = getattr(args, "frames", None)
    if getattr(args, "duration", None) is not None:
        limit = max(1, int(round(args.duration * (fps or args.fps or 30.0))))
    return VideoInput(str(args.input), live, limit) if (live or limit) else args.input


def _report_notes(rep, settings: CorrectionSettings, eis: bool | None, gyro: dict | None) -> tuple[str, ...]:
    """What the report says beside the result: in-camera stabilisation, the gyro, the stabilisation's crop and
    shake, the streams not copied."""
    notes = []
    if eis:
        notes.append("in-camera stabilisation was on: each frame was warped after it was read, so its rows are no "
                     "longer the sensor's; film with it off for a correction that holds")
    if gyro is not None:
        notes.append(f"gyro ({gyro['source']}): " + ("drove the correction" if gyro["used"] else "not used")
                     + f": {gyro['reason']}")
    return tuple(notes + _crop_notes(rep, settings)) + tuple(rep.skipped_streams)


def _crop_notes(rep, settings: CorrectionSettings) -> list[str]:
    """The stabilisation's notes (its smoothing lowered for the crop, little shake removed), without "note: "."""
    return [n.removeprefix("note: ") for n in (_lowered(rep, settings), _little_removed(rep, settings)) if n]


def _fps_from_frame_times(args: argparse.Namespace) -> None:
    """A folder of frames with ``--frame-times`` and no ``--fps``: the frame rate the times state (said)."""
    if getattr(args, "fps", None) is not None or not getattr(args, "frame_times", None):
        return
    from ..gyro.read import frame_rate_of_times
    from ..media.probe import is_video_file

    if is_video_file(args.input):  # a video states its own rate
        return

    rate = frame_rate_of_times(args.frame_times)
    if rate is not None:
        args.fps = rate
        print(f"rsfix: frame rate {rate:.4g} fps, from --frame-times (--fps overrides it)", file=sys.stderr)


def _say_gyro_use(log, sync, settings: CorrectionSettings, used: bool, reason: str) -> None:
    """On stderr: how the gyro drives the correction, or why it does not (a sync that failed said why already)."""
    if used:
        print("rsfix: gyro: each row is corrected along the gyro's orientation"
              + (", the dense model on top" if settings.model.uses_flow else "")
              + (" (stabilised along its smoothed path)" if settings.stabilize is not None else ""), file=sys.stderr)
        bias = bias_note(sync, settings)
        if bias:
            print(f"rsfix: gyro: {bias}", file=sys.stderr)
    elif log is not None:
        print("rsfix: gyro: not used: not synchronised (above)" if not sync.synced else
              f"rsfix: gyro: not used: {reason}", file=sys.stderr)


def correct_video_input(args: argparse.Namespace) -> VideoCorrected | VideoPassedThrough:
    """Correct the video (or image sequence, or live source) INPUT as the options say; write OUTPUT, and
    ``--motion-log`` and ``--report`` where given."""
    from ..video.pipeline import correct_video

    if args.preview:
        raise InputError("--preview is for still images; a video's motion is measured between its own frames")
    if args.compare:
        raise InputError("--compare writes one picture of a still: for a video, --report FILE.html shows the frames "
                         "with the largest correction before and after")
    started = time.perf_counter()
    encode = EncodeOptions(args.codec, args.crf, args.preset)  # checked before any work
    settings = correction_settings(args)
    _refuse(args, settings)
    live = getattr(args, "input_format", None)
    _fps_from_frame_times(args)
    with open_source(args.input, fps=args.fps, input_format=live) as probe:
        info = probe.info
    log, sync, frame_times = clip_gyro(args, None if live else args.input, info.file_camera.stabilised)
    if passes_through(args, sync, bool(live)):  # the camera removed the rolling shutter itself
        why = gyro_use(log, sync, settings, info.file_camera.stabilised, info.width)[2]
        return pass_through(args, settings, info, sync, gyro_doc(log, sync, why, False), started)
    timing = resolve_timing(args, info.width, info.height, info.fps or args.fps, info.camera,
                            video=None if live else args.input, file_camera=info.file_camera, gyro_sync=sync)
    settings = with_camera(settings, args, timing)
    eis = info.file_camera.stabilised  # the file's word first, then the camera table's mode
    eis = eis if eis is not None else timing.stabilised
    orientation, settings, gyro_reason = gyro_use(log, sync, settings, eis, info.width, args.velocity,
                                                   frame_times, info.fps or args.fps)
    _say_gyro_use(log, sync, settings, orientation is not None, gyro_reason)
    bar = ProgressBar(enabled=not args.quiet and sys.stderr.isatty())
    try:
        rep = correct_video(_source(args, live, info.fps), args.output, timing.spec, settings, encode=encode,
                            velocity=orientation if orientation is not None else args.velocity, force=args.force,
                            progress=bar)
    finally:
        bar.close()
    if args.motion_log is not None:
        write_motion_log(Path(args.motion_log), rep.motions, replace=args.force,
                         about={"input": str(args.input), "readout_ms": rep.readout_ms,
                                "readout_source": str(timing.source), "model": settings.model,
                                "trajectory": settings.trajectory, "anchor": settings.anchor},
                         gyro_turns=gyro_turns(log, sync, rep.motions, frame_times))
    if args.report:
        from ..report.build import ReportRun, video_report

        notes = _report_notes(rep, settings, eis, gyro_doc(log, sync, gyro_reason, orientation is not None))
        video_report(args.report, ReportRun(args.input, args.output, getattr(args, "command_line", ""),
                                            timing.describe(), notes),
                     rep=rep, settings=settings, replace=args.force, gyro_sync=sync)
    return VideoCorrected(rep, settings, timing, str(args.input), eis, bool(live),
                          tuple(str(p) for p in (args.output, args.motion_log, args.report) if p),
                          gyro_doc(log, sync, gyro_reason, orientation is not None))
