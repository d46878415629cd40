"""What the subcommands share: argument types, the timing and motion option groups, the settings they describe,
the ``--report`` check and the way a vector is printed."""

from __future__ import annotations

import argparse
import math
import re
import textwrap
from pathlib import Path

from ..errors import InputError
from ..image.outputs import check_output
from ..options import (
    DEFAULT_MAX_CROP,
    DEFAULT_STRENGTH_S,
    INTERPOLATIONS,
    METHODS,
    ZOOMS,
    CorrectionSettings,
    MotionOptions,
    WarpOptions,
)
from ..timing import EffectiveArea, TimingSpec

#: Options whose value may start with "-" (negative numbers): "--velocity -12.5,3" must work.
VECTOR_OPTIONS = ("--velocity", "--gyro-bias")


def add_interp_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--interp``, the warp's kernel (``rsfix correct``'s and ``rsfix eval``'s), ``what`` naming what it samples."""
    p.add_argument("--interp", choices=INTERPOLATIONS, default=str(WarpOptions().interp),
                   help=f"{what} (default {WarpOptions().interp}: bicubic clamped to the 2x2 pixels around each point, "
                        "without halos, then given back the detail interpolation takes at each pixel's sub-pixel "
                        "position, so video does not breathe from frame to frame; cubic-clamped skips that step; "
                        "linear is faster and softer; lanczos, clamped, sharp and slowest; the paper used nearest)")


def fix_negative_values(argv: list[str]) -> list[str]:
    """Join ``--velocity -12.5,3`` into ``--velocity=-12.5,3`` so argparse does not take it for an option."""
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok in VECTOR_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def size_pair(text: str) -> tuple[int, int]:
    """``"4x4"`` -> (4, 4)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (for example 4x4 or 320x240)")
    return int(m.group(1)), int(m.group(2))


def vector(text: str) -> tuple[float, float]:
    """``"-12.5,3"`` -> (-12.5, 3.0)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        vx, vy = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not VX,VY (for example -12.5,3)") from None
    if not (math.isfinite(vx) and math.isfinite(vy)):
        raise argparse.ArgumentTypeError(f"{text!r} must be finite numbers")
    return vx, vy


def rates(text: str) -> tuple[float, float, float]:
    """``"0,20,5"`` -> (0.0, 20.0, 5.0): three finite numbers."""
    try:
        r = tuple(float(p) for p in text.split(","))
    except ValueError:
        r = ()
    if len(r) != 3 or not all(math.isfinite(v) for v in r):
        raise argparse.ArgumentTypeError(f"{text!r} is not WX,WY,WZ (three rates in deg/s, for example 0,20,5)")
    return r


def _float(text: str, what: str) -> float:
    """``text`` as a float, or the usage error ``'TEXT' WHAT``."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} {what}") from None


def number(text: str) -> float:
    """A float that may be NaN or negative: the timing checks give the clear message."""
    return _float(text, "is not a number")


def frame_rate(text: str) -> float:
    """``--fps``: a positive finite number of frames per second."""
    f = number(text)
    if not (f > 0 and f < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: the frame rate must be a positive number of frames per second")
    return f


def zoom_value(text: str) -> str | float:
    """``--zoom``: 'auto', 'dynamic' or a number (its range, 1 to 4, is checked with the other settings)."""
    if text in ZOOMS:
        return text
    return _float(text, "is not a zoom: give auto, dynamic or a factor from 1 to 4 (1.2: 20 % larger)")


def positive_int(text: str) -> int:
    """A whole number >= 1 (``--frames``)."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: give a whole number >= 1")
    return n


def positive_seconds(text: str) -> float:
    """A duration > 0 in seconds (``--duration``)."""
    f = number(text)
    if not (0 < f < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: give a duration in seconds, more than 0")
    return f


def seconds(text: str) -> float:
    """``--stabilize``'s optional value; a file name caught by it gets a hint."""
    return _float(text, "is not a number of seconds: give it as --stabilize 0.5, or put INPUT before --stabilize "
                        "(or write --stabilize=0.5)")


def percent(text: str) -> float:
    """``--max-crop``: a percentage as a share (10 -> 0.1)."""
    f = number(text)
    if not 0 < f <= 75:
        raise argparse.ArgumentTypeError(f"{text!r}: give the crop in percent of the width and height, more than 0 "
                                         "and at most 75 (default 10)")
    return f / 100.0


def area(text: str) -> EffectiveArea:
    """``"MxN+X+Y"`` -> EffectiveArea."""
    m = re.fullmatch(r"\s*(\d+)[xX](\d+)\+(\d+)\+(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not MxN+X+Y (for example 600x440+20+20)")
    w, h, x, y = (int(g) for g in m.groups())
    return EffectiveArea(x, y, w, h)


#: The timing options (one of them is given): flag, metavar, help.  Each takes any number: the timing checks
#: say what is wrong with a bad one.
TIMING_OPTIONS = (
    ("--readout-ms", "MS", "readout time of the whole frame in milliseconds (first row to after the last)"),
    ("--readout-fraction", "R", "readout time / frame period, in (0, 1] (After Effects' 'rolling shutter rate', "
                                "Deshaker's 'amount'); needs --fps for stills and image sequences (a video file "
                                "says its own)"),
    ("--blank-ms", "B", "vertical blank time in ms; row time = (1 - b F) / (H F) (the paper's Eq. 1); needs --fps "
                        "(except for a video file)"),
    ("--pixel-clock", "HZ", "pixel clock in Hz; row time = W / f"))


def add_timing_options(p: argparse.ArgumentParser, *, camera: bool = False) -> None:
    if camera:
        g = p.add_argument_group("sensor timing (at most one)", textwrap.fill(
            "Without one, the readout comes from the --lens profile, the file's own readout (GoPro SROT), the camera "
            "table for --camera or the camera the file names, a measurement from the footage, or else an announced "
            "assumption of 0.4 of the frame period (it under-corrects, which is safe); stderr says each step, "
            "--json says which in readout_source.", 78))
    else:
        g = p.add_argument_group("sensor timing (give one; readout time = rows x row time)")
    x = g.add_mutually_exclusive_group(required=not camera)
    for flag, metavar, text in TIMING_OPTIONS:
        x.add_argument(flag, type=number, metavar=metavar, help=text)
    if camera:
        x.add_argument("--readout", choices=("auto",),
                       help="auto: measure the readout from the video's shake first (rsfix readout); when the "
                            "footage does not show it (steady motion), the rest of the chain above")
        g.add_argument("--camera", metavar="NAME",
                       help="take the readout time, scan direction and field of view from the camera table for "
                            "the mode that fits INPUT (e.g. \"gopro hero5 black wide\"; see rsfix cameras); a mode "
                            "whose profiles disagree on the readout (a Linear and a Wide lens) is passed over: "
                            "name the lens")
    if camera:
        g.add_argument("--gyro", metavar="FILE",
                       help="a gyroscope log: a CSV whose header names t, gx, gy, gz (s, rad/s; any order; ax, ay, "
                            "az optional), a Gyroflow .gcsv log or a camera file. A camera's own gyro (GoPro, Sony, "
                            "DJI, ...) is read without asking. It is synchronised with the footage (offset, axes, "
                            "bias, focal length, readout; --json's gyro) and, where that holds, the global model "
                            "corrects every row along it (and --stabilize smooths its orientation); with --model "
                            "dense the dense model works on top of its rotation (what a gyro cannot see: the "
                            "camera moving past a near scene, things moving); not where in-camera stabilisation "
                            "was on. A GoPro's gyro is synchronised through the orientations its stabilisation "
                            "recorded (HyperSmooth's CORI/IORI: offset -17.2 ms, match R^2 0.86 on a GoPro MAX "
                            "clip); where that shows the camera removed the rolling shutter, the frames are passed "
                            "through unchanged (a readout given corrects them anyway). Needs pip install "
                            "'rsfix[gyro]'")
        g.add_argument("--no-gyro", action="store_true", help="leave any gyro alone (embedded or given)")
        g.add_argument("--frame-times", metavar="FILE",
                       help="when each frame of INPUT was read (its first row), one a line on the gyro log's clock "
                            "(s, ms, us or ns: the unit that puts them within the log; an index column before it, "
                            "or a header naming it, is taken too): it places a folder of frames, or overrides a "
                            "video's own times, and the sync searches +-0.2 s about it. Without it frame 0 is at "
                            "the log's time 0")
    g.add_argument("--fps", type=frame_rate, metavar="F", help="frame rate in frames per second (a video file's own "
                                                          "rate is used when omitted)")
    g.add_argument("--area", type=area, metavar="MxN+X+Y",
                   help="effective (kept) area inside the sensor; enables the velocity limits (default: whole frame)")


def add_motion_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("motion detection")
    g.add_argument("--method", choices=METHODS, default="lk",
                   help="lk (default): a coarse stage on a small copy finds motion up to half the frame, the 16 "
                        "windows refine it, and their vectors count when they agree (moving objects split off "
                        "as groups; no agreement: no reliable motion); paper: the paper's detector as published; "
                        "exhaustive: full SSD search (the paper's baseline)")
    g.add_argument("--grid", type=size_pair, default=(4, 4), metavar="GxG",
                   help="window grid, columns x rows (default 4x4; the default method needs 5 windows or more)")
    g.add_argument("--template", type=size_pair, metavar="MxN",
                   help="template window size (default 10x10 at 320x240, scaled with the image)")
    g.add_argument("--search", type=size_pair, metavar="UxV",
                   help="search window size (default 80x80 at 320x240, scaled with the image)")


def timing_spec(args: argparse.Namespace) -> TimingSpec:
    """The :class:`TimingSpec` the timing options describe."""
    return TimingSpec(readout_ms=args.readout_ms, readout_fraction=args.readout_fraction, blank_ms=args.blank_ms,
                      pixel_clock_hz=args.pixel_clock, fps=args.fps, area=args.area)


def motion_options(args: argparse.Namespace) -> MotionOptions:
    """The :class:`MotionOptions` of the motion detection options."""
    return MotionOptions(method=args.method, grid=args.grid, template=args.template, search=args.search)


def correction_settings(args: argparse.Namespace) -> CorrectionSettings:
    """The :class:`CorrectionSettings` of ``rsfix correct``'s options."""
    from ..lens import read_lens

    stabilize = args.stabilize if args.stabilize is not None or not args.stabilize_path else DEFAULT_STRENGTH_S
    zoom = args.zoom if args.zoom is not None else "auto" if stabilize is not None else 1.0
    return CorrectionSettings(model=args.model, anchor=args.anchor, warp=WarpOptions(args.interp, args.border),
                              zoom=zoom, scan=args.scan or "top-to-bottom",
                              affine=args.affine, scaler=args.scaler, quality=args.quality,
                              trajectory=args.trajectory, hfov_deg=args.fov, motion=motion_options(args),
                              smooth=not args.no_smooth, stabilize=stabilize,
                              stabilize_path=args.stabilize_path or "gaussian",
                              max_crop=DEFAULT_MAX_CROP if args.max_crop is None else args.max_crop,
                              horizon_lock=getattr(args, "horizon_lock", False),
                              lens=None if args.lens is None else read_lens(args.lens),
                              undistort=args.undistort and args.lens is not None,  # else the camera table's lens
                              latency=getattr(args, "latency", None) or (
                                  "low" if getattr(args, "input_format", None) else "full"))


def check_report(args: argparse.Namespace, inputs, outputs) -> None:
    """Refuse ``--report`` before any work: a path that clashes, or no matplotlib."""
    if not getattr(args, "report", None):
        return
    if Path(args.report).suffix.lower() not in (".html", ".htm"):
        raise InputError(f"--report {args.report}: the report is an HTML page: give a file name ending in .html")
    check_output(args.report, inputs, force=args.force, outputs=[o for o in outputs if o])
    from ..report.build import require_matplotlib

    require_matplotlib()


def fmt_vector(v) -> str:
    """A vector as printed: ``(+1.000, -2.500)``."""
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def table_vector(v, nd: int = 2) -> str:
    """A vector in a table's column: ``(+1.00,-2.50)``, or a dash for none."""
    return "      -      " if v is None else f"({v[0]:+.{nd}f},{v[1]:+.{nd}f})"
