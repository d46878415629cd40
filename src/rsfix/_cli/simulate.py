"""``rsfix simulate``: frames of a still image moving past an exact rolling shutter (and their global-shutter
truth), written as a video, a printf pattern or folder of frames, or one image; with a turning camera, the gyro log its IMU would write (``--gyro-log``)."""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..image.frame import RgbFrame
from ..image.io import read_image, write_image
from ..image.outputs import check_output
from ..media.probe import IMAGE_EXTS, is_pattern, is_video_file, is_video_name
from ..media.sequence import SequenceWriter, check_sequence_output
from ..media.writer import VideoWriter
from ..rs.correct import check_plausible
from ..rs.scaler import Velocity
from ..sim.simulate import MotionPath
from ..timing import SensorTiming
from .args import frame_rate, number, rates, size_pair, vector

__all__ = ["add_parser", "cmd_simulate"]


#: ``rsfix simulate --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
Render frames 0..N-1 of INPUT moving at a constant velocity (--velocity) or along a per-frame velocity path (--path)
with an exact rolling shutter (row r of frame i read at t = i/F + r tau), sub-pixel accurate. OUT_PATTERN is a
printf pattern such as rs_%02d.png, a folder, or a video file (.mp4, .mkv, .mov). --truth writes the global-shutter
frames alongside. With --rotation (and --shake), --gyro-log writes the log the camera's gyroscope would write (a
CSV t,gx,gy,gz or Gyroflow's .gcsv), with its axes, clock offset, rate, noise and bias as given: the truth
rsfix correct --gyro is checked against.
"""


def shake_tone(text: str) -> tuple:
    """``"4:0.5,-0.3,0.2[:1.1]"`` -> (4.0, (0.5, -0.3, 0.2), 1.1): a shake tone's frequency (Hz), amplitudes (deg
    about x, y, z) and phase (rad, default 0)."""
    parts = text.split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError
        freq, amp = float(parts[0]), rates(parts[1])
        phase = float(parts[2]) if len(parts) == 3 else 0.0
    except (ValueError, argparse.ArgumentTypeError):
        raise argparse.ArgumentTypeError(f"{text!r} is not HZ:AX,AY,AZ[:PHASE] (a tone of HZ, amplitudes in "
                                         "degrees about x, y, z, phase in rad; for example 4:0.5,-0.3,0.2)") from None
    if not (0 < freq < float("inf") and np.isfinite(phase)):
        raise argparse.ArgumentTypeError(f"{text!r}: the tone's frequency must be a positive number of Hz")
    return freq, amp, phase


def _add_gyro_options(s: argparse.ArgumentParser) -> None:
    g = s.add_argument_group("the camera's gyroscope (with --rotation)")
    g.add_argument("--shake", type=shake_tone, action="append", metavar="HZ:AX,AY,AZ[:PHASE]",
                   help="--rotation: add a shake tone of HZ with amplitudes AX,AY,AZ degrees about x, y, z "
                        "(repeat it for more tones); a steady turn alone cannot be synchronised with a gyro")
    g.add_argument("--gyro-log", metavar="FILE.csv|FILE.gcsv",
                   help="also write the log the camera's gyroscope would write: a CSV with the header t,gx,gy,gz "
                        "(s, rad/s, the IMU's axes) or Gyroflow's .gcsv (its orientation stated). The IMU's clock "
                        "starts at its first sample, which is at video time --gyro-offset-ms")
    g.add_argument("--imu-axes", default="x=x, y=y, z=z", metavar="AXES",
                   help="the IMU's axes: each camera axis as the IMU's, as --json's gyro.axes says it (default "
                        "\"x=x, y=y, z=z\"; e.g. \"x=-y, y=x, z=z\")")
    g.add_argument("--gyro-offset-ms", type=number, default=-50.0, metavar="MS",
                   help="video time minus gyro time for the same instant (gyro.offset_ms): the IMU starts "
                        "logging at this video time (default -50: 50 ms before frame 0)")
    g.add_argument("--gyro-rate", type=frame_rate, default=400.0, metavar="HZ", help="samples a second (default 400)")
    g.add_argument("--gyro-noise", type=number, default=0.005, metavar="RAD_S",
                   help="white noise of each sample, rad/s rms (default 0.005)")
    g.add_argument("--gyro-bias", type=rates, default=(0.0, 0.0, 0.0), metavar="BX,BY,BZ",
                   help="constant bias, rad/s in the IMU's axes (default 0,0,0)")
    g.add_argument("--gyro-jitter-ms", type=number, default=0.0, metavar="MS",
                   help="sample-time jitter, ms rms (default 0)")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix simulate``'s parser to the top-level parser's subparsers ``sub``."""
    s = sub.add_parser("simulate", help="render rolling-shutter frames or a clip of a still image with known motion",
                       description=DESCRIPTION)
    s.set_defaults(func=cmd_simulate)
    s.add_argument("input", metavar="INPUT", help="still image (the scene)")
    s.add_argument("-o", "--output", required=True, metavar="OUT_PATTERN", help="e.g. frames/rs_%%02d.png")
    s.add_argument("--velocity", type=vector, metavar="VX,VY", help="constant content velocity, px/s")
    s.add_argument("--path", metavar="FILE", help="per-frame velocities: CSV lines 'vx,vy' (px/s) or a JSON list "
                                                  "[[vx, vy], ...]; velocity k holds from frame k to k+1")
    s.add_argument("--rotation", type=rates, metavar="WX,WY,WZ",
                   help="a camera turning at these rates (deg/s about x right, y down, z forward: tilt, pan, roll) "
                        "in place of --velocity/--path; INPUT is its view at t = 0 (needs --fov or --lens)")
    s.add_argument("--fov", type=float, metavar="DEG", help="--rotation: the pinhole lens's horizontal field of view "
                                                            "over the output's width")
    s.add_argument("--lens", metavar="FILE", help="--rotation through this fisheye lens instead (a Gyroflow lens "
                                                  "profile, OpenCV fisheye model, scaled to the output's size; its "
                                                  "focal length and k1..k4, about the frame's centre)")
    s.add_argument("--fps", type=frame_rate, required=True, metavar="F", help="frame rate")
    s.add_argument("--readout-ms", type=float, required=True, metavar="MS", help="readout time of a frame")
    s.add_argument("--frames", type=int, default=2, metavar="N", help="number of frames (default 2)")
    s.add_argument("--size", type=size_pair, metavar="WxH", help="output size, a window centred in INPUT "
                                                                 "(default: INPUT's size)")
    s.add_argument("--truth", metavar="GS_OUT",
                   help="also write the global-shutter frame at each frame's middle-row instant (pattern, folder "
                        "or video)")
    s.add_argument("--crf", type=float, default=18, help="libx264 quality of a video output (default 18; 0 is "
                                                         "lossless)")
    s.add_argument("--force", action="store_true", help="overwrite existing files")
    _add_gyro_options(s)
    return s


def _refuse(args: argparse.Namespace) -> None:
    """Refuse options that do not go together, and a video as the scene."""
    if args.frames < 1:
        raise InputError(f"--frames must be at least 1, got {args.frames}")
    if sum(v is not None for v in (args.velocity, args.path, args.rotation)) != 1:
        raise InputError("give the motion as --velocity VX,VY (constant), --path FILE (per frame) or --rotation "
                         "WX,WY,WZ (a turning camera, with --fov)")
    if args.rotation is not None and (args.fov is None) == (args.lens is None):
        raise InputError("--rotation needs its lens: --fov DEG (a pinhole) or --lens FILE (a fisheye profile), "
                         "one of them: the lens sets how far a turn moves the pixels")
    if (args.fov is not None or args.lens is not None) and args.rotation is None:
        raise InputError(f"--{'fov' if args.fov is not None else 'lens'} is the lens of --rotation's turning camera; "
                         "--velocity and --path move the picture itself, with no lens: leave it out")
    if (args.gyro_log is not None or args.shake) and args.rotation is None:
        raise InputError(f"--{'gyro-log' if args.gyro_log is not None else 'shake'} is of the turning camera: add "
                         "--rotation WX,WY,WZ (0,0,0 for shake alone) and its lens (--fov or --lens)")
    if args.gyro_log is not None:
        _refuse_gyro(args)
    if is_video_file(args.input):
        raise InputError(f"{args.input} is a video: simulate moves a still image (the scene) past a rolling "
                         "shutter; give one of its frames as a PNG or JPEG")


def _refuse_gyro(args: argparse.Namespace) -> None:
    """Refuse a gyro log's settings that no IMU has, before any work."""
    from ..gyro.sync import parse_axes
    from ..gyro.write import LogFormat

    LogFormat.of(args.gyro_log)
    parse_axes(args.imu_axes)
    if args.gyro_offset_ms / 1e3 >= args.frames / args.fps:
        raise InputError(f"--gyro-offset-ms {args.gyro_offset_ms:g}: the IMU would start logging after the clip's "
                         "last frame: give a smaller offset (negative: it starts before frame 0)")
    for flag, v in (("--gyro-noise", args.gyro_noise), ("--gyro-jitter-ms", args.gyro_jitter_ms)):
        if not 0 <= v < float("inf"):
            raise InputError(f"{flag} {v:g}: give a finite number, 0 or more")
    if not np.isfinite(args.gyro_offset_ms):
        raise InputError(f"--gyro-offset-ms {args.gyro_offset_ms:g}: give a finite number of milliseconds")
    check_output(args.gyro_log, [args.input], force=args.force, outputs=[args.output, args.truth])


def _read_path(file: str, fps: float, frames: int) -> MotionPath:
    """Per-frame velocities from a CSV (columns vx,vy; header optional) or JSON ([[vx, vy], ...]) file."""
    p = Path(file)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    try:
        if p.suffix.lower() == ".json":
            v = np.asarray(json.loads(p.read_text()), dtype=np.float64)
        else:
            rows = [r for r in p.read_text().splitlines() if r.strip() and not r.lstrip().startswith("#")]
            if rows and not rows[0].split(",")[0].strip().lstrip("-").replace(".", "", 1).isdigit():
                rows = rows[1:]
            v = np.array([[float(x) for x in r.split(",")[:2]] for r in rows])
    except (ValueError, json.JSONDecodeError) as e:
        raise InputError(f"{p}: not a list of vx,vy velocities ({e})") from None
    if v.ndim != 2 or v.shape[1] != 2 or len(v) == 0 or not np.isfinite(v).all():
        raise InputError(f"{p}: expected one 'vx,vy' pair (px/s) per frame")
    if len(v) < frames:
        v = np.vstack([v, np.repeat(v[-1:], frames - len(v), axis=0)])
    return MotionPath.per_frame(v, fps)


def _motion(args: argparse.Namespace, w: int, h: int):
    """The motion (a turning camera, or the picture's own path) and the velocities it moves the content at."""
    if args.rotation is None:
        path = MotionPath.constant(args.velocity) if args.velocity is not None else \
            _read_path(args.path, args.fps, args.frames)
        return path, np.diff(path.positions_px, axis=0) / np.diff(path.times_s)[:, None]
    from ..lens import focal_from_fov, read_lens
    from ..sim.rotating import RotatingCamera

    if args.lens is not None:
        lens = read_lens(args.lens).scaled(w, h)  # the principal point at the centre, fx for both axes
        path = RotatingCamera(args.rotation, lens.fx, fisheye=lens.k, shake=tuple(args.shake or ()))
    else:
        path = RotatingCamera(args.rotation, focal_from_fov(w, args.fov), shake=tuple(args.shake or ()))
    return path, [path.flow_rotation[:2]]


class _OneImage:
    """The one frame of ``--frames 1`` to an image file (written atomically; removed if the run fails)."""

    def __init__(self, path: Path, replace: bool):
        self.path, self.replace, self.written = path, replace, False

    def write(self, frame: RgbFrame) -> None:
        write_image(self.path, frame.image, replace=self.replace)
        self.written = True

    def close(self, ok: bool = True) -> None:
        if not ok and self.written:
            self.path.unlink(missing_ok=True)


def _writer(spec: str, args: argparse.Namespace):
    """The writer of the frames to ``spec``: a video file, a printf pattern or folder of frames, or one image."""
    if Path(spec).suffix.lower() in IMAGE_EXTS and not is_pattern(spec):
        if args.frames != 1:
            raise InputError(f"{spec}: one image name for {args.frames} frames: give a pattern with the frame "
                             "number (e.g. rs_%02d.png), a folder or a video file (.mp4, .mkv, .mov)")
        return _OneImage(check_output(spec, [args.input], force=args.force), args.force)
    if is_video_name(spec):
        check_output(spec, [args.input], force=args.force)
        return VideoWriter(spec, None, crf=args.crf, fps=args.fps, replace=args.force)
    check_sequence_output(spec, [args.input])
    return SequenceWriter(spec, force=args.force, parents=True)


def _close(writers, ok: bool) -> None:
    for w in writers:
        if w is not None:
            w.close(ok=ok)


@contextmanager
def _writers(args: argparse.Namespace):
    """The writers of the rolling-shutter frames and of their truth (None without ``--truth``), closed at the end;
    on a failure (or Ctrl-C), what they wrote is removed."""
    writers = []
    try:
        for spec in (args.output, args.truth):
            writers.append(None if spec is None else _writer(spec, args))
        yield writers
        _close(writers, ok=True)
    except BaseException:
        _close(writers, ok=False)
        raise


def _notes(args: argparse.Namespace, source: np.ndarray, path, timing: SensorTiming) -> None:
    """Said on stderr before the frames are made: the window leaving the scene, an odd size padded in a video."""
    w, h = timing.cols, timing.rows
    if args.rotation is None:
        _warn_if_the_scene_runs_out(source, (w, h), path, timing, args.frames, args.fps)
    if args.size and (w % 2 or h % 2) and is_video_name(args.output):
        print(f"note: {w}x{h} is padded to {w + w % 2}x{h + h % 2} in the video (4:2:0 encoders need even sizes)",
              file=sys.stderr)


def cmd_simulate(args: argparse.Namespace) -> int:
    """Render the frames (and their truth) and write them."""
    from ..sim.simulate import render_clip

    _refuse(args)
    source = read_image(args.input)
    w, h = args.size if args.size else (source.shape[1], source.shape[0])
    timing = SensorTiming.from_readout_ms(h, w, args.readout_ms, fps=args.fps)
    path, velocities = _motion(args, w, h)
    for v in velocities:
        check_plausible(Velocity(float(v[0]), float(v[1])), timing)
    if args.truth is not None and Path(args.truth).resolve() == Path(args.output).resolve():
        raise InputError("--truth and -o name the same output: give the global-shutter frames another name")
    with _writers(args) as writers:
        _notes(args, source, path, timing)
        for i, frames in enumerate(render_clip(source, path, timing, args.frames)):
            for writer, img in zip(writers, frames):
                if writer is not None:
                    writer.write(RgbFrame(img, i / args.fps, i))
    print(f"wrote {args.frames} rolling-shutter frames to {args.output}"
          + (f" and their global-shutter truth (middle-row instant) to {args.truth}" if args.truth else ""))
    if args.gyro_log is not None:
        _write_gyro_log(args, path)
    return 0


def _write_gyro_log(args: argparse.Namespace, camera) -> None:
    """The log of the camera's IMU (``--gyro-log``): from video time ``--gyro-offset-ms`` (its clock's 0) to a
    quarter second after the last frame."""
    from ..gyro.sync import parse_axes
    from ..gyro.write import write_gyro_log
    from ..sim.gyro import ImuSetup, simulated_log

    axes = parse_axes(args.imu_axes)
    imu = ImuSetup(axes=tuple(map(tuple, axes)), offset_s=args.gyro_offset_ms / 1e3, rate_hz=args.gyro_rate,
                   noise_rad_s=args.gyro_noise, bias_rad_s=tuple(args.gyro_bias), jitter_s=args.gyro_jitter_ms / 1e3)
    log = simulated_log(camera, imu.offset_s, args.frames / args.fps + 0.25, imu)
    write_gyro_log(args.gyro_log, log, axes=axes, readout_ms=args.readout_ms, replace=args.force)
    print(f"wrote the gyro log of {log.samples} samples at {args.gyro_rate:g} Hz to {args.gyro_log} (axes "
          f"{args.imu_axes}, offset {args.gyro_offset_ms:g} ms: video minus gyro time, noise {args.gyro_noise:g} "
          f"rad/s, bias {','.join(f'{b:g}' for b in args.gyro_bias)} rad/s)"
          + ("; it starts after frame 0: the first frames have no gyro" if imu.offset_s > 0 else ""))


def _warn_if_the_scene_runs_out(source, size, path, timing, frames: int, fps: float) -> None:
    """Warn when the moving window leaves the still: beyond its edges the frames show its mirror image."""
    from ..sim.simulate import _offset

    (w, h), (hs, ws) = size, source.shape[:2]
    ox, oy = _offset(source.shape, size, None)
    t = np.arange(frames) / fps
    p0, p1 = path.position(t), path.position(t + (h - 1) * timing.row_time_s)
    out = np.zeros(frames, bool)
    for p in (p0, p1):
        x0, y0 = ox - p[:, 0], oy - p[:, 1]
        out |= (x0 < -0.5) | (x0 + w - 1 > ws - 0.5) | (y0 < -0.5) | (y0 + h - 1 > hs - 0.5)
    if out.any():
        first = int(np.argmax(out))
        print(f"warning: from frame {first} on the {w}x{h} window moves past the edge of the {ws}x{hs} image, "
              "where the frames show its mirror image (not a scene a camera could see): use a larger image, a "
              "smaller --size, a slower motion or fewer --frames", file=sys.stderr)
