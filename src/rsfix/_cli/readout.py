"""``rsfix readout``: the sensor's readout time measured from a shaky video."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..errors import InputError
from ..media.probe import is_sequence, is_video_file
from ..options import SCANS
from .args import frame_rate

__all__ = ["add_parser", "cmd_readout"]


#: ``rsfix readout --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
Measure the readout time from the footage: between two frames each band of rows moved by the camera's motion over
one frame period starting at that band's read instant; when the motion changes within frames (hand-held shake,
vibration), only the right readout lets one smooth motion explain every band of every pair. With steady motion the
readout cannot be seen: it says so (exit code 1). Reads at most --frames frames.
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix readout``'s parser to the top-level parser's subparsers ``sub``."""
    r = sub.add_parser("readout", help="measure the sensor's readout time from a shaky video", description=DESCRIPTION)
    r.set_defaults(func=cmd_readout)
    r.add_argument("input", metavar="INPUT", help="video file, folder of images or pattern (frames/%%05d.png)")
    r.add_argument("--scan", choices=SCANS, default="top-to-bottom", help="readout direction (default top-to-bottom)")
    r.add_argument("--fps", type=frame_rate, metavar="F", help="frame rate of an image sequence")
    r.add_argument("--frames", type=int, default=300, metavar="N", help="frames to read at the most (default 300)")
    r.add_argument("--fov", type=float, metavar="DEG",
                   help="the lens's horizontal field of view, if known (a phone's main camera: about 65-75); a turning "
                        "camera's off-centre motion is then modelled with it instead of the one that fits best")
    r.add_argument("--gyro", metavar="FILE",
                   help="a gyroscope log (CSV with a header naming t, gx, gy, gz; Gyroflow .gcsv; a camera file): "
                        "the readout that makes gyro and footage agree is reported beside the footage's own; a "
                        "camera's embedded gyro is used without asking (pip install 'rsfix[gyro]')")
    r.add_argument("--no-gyro", action="store_true", help="leave any gyro alone")
    r.add_argument("--frame-times", metavar="FILE",
                   help="when each frame of INPUT was read, one a line on the gyro log's clock (as rsfix correct "
                        "takes it): it places a folder of frames for the sync")
    r.add_argument("--json", action="store_true",
                   help='print {"observable", "readout_fraction", "readout_ms", "uncertainty_fraction", "scan", '
                        '"frames_used", "reason", "model"} from the footage alone (model: the camera motion the bands '
                        'were fitted with), "gyro" (what the gyro found, its own "readout_fraction"; "used": the '
                        'readout was measured along it), "file_readout_ms" (what the file states, GoPro SROT) and '
                        '"answer" (the readout measured in the frames as they are: the gyro\'s where it synchronised '
                        'and measured one, else the footage\'s; {"source", "readout_fraction", "readout_ms", '
                        '"uncertainty_fraction"}, null where neither measured one; a GoPro whose in-camera '
                        'stabilisation removed the rolling shutter answers about 0, beside its SROT in '
                        'file_readout_ms)')
    return r


def cmd_readout(args: argparse.Namespace) -> int:
    """Measure and print the readout time; exit 1 when the footage does not show it."""
    from ..readout.measure import measure_readout

    if args.frames < 4:
        raise InputError(f"--frames {args.frames}: the readout needs at least 4 frames")
    if not is_sequence(args.input) and not Path(args.input).exists():
        raise InputError(f"{args.input}: no such file")
    if not (is_sequence(args.input) or is_video_file(args.input)):
        raise InputError(f"{args.input}: not a video file or image sequence (the readout is measured from motion "
                         "over time)")
    est, rate = measure_readout(args.input, scan=args.scan, fps=args.fps, max_frames=args.frames, fov_deg=args.fov)
    from .gyro import clip_gyro, gyro_doc

    log, sync, _ = clip_gyro(args, args.input, None)
    stated = _file_readout_ms(args.input)
    by_gyro = sync is not None and sync.synced and sync.readout_fraction is not None
    if args.json:
        print(json.dumps({**est.to_json(rate, args.scan), "gyro": gyro_doc(log, sync, _readout_reason(sync), by_gyro),
                          "file_readout_ms": stated, "answer": _answer(est, sync if by_gyro else None, rate)}))
        return 0 if est.observable or by_gyro else 1
    if stated is not None:
        removed = sync is not None and bool(sync.in_camera) and sync.rolling_shutter_removed
        print(f"the file states its readout: {stated:g} ms (GoPro SROT); rsfix correct "
              + ("passes the frames through unchanged (the camera removed the rolling shutter: below); give "
                 "--readout-ms to correct them with a readout anyway" if removed else "uses it unless told otherwise"))
    if by_gyro:
        left = (f" (the rolling shutter left in the frames the camera stabilised, synchronised through its recorded "
                f"stabilisation, {sync.in_camera}{': it removed it' if sync.rolling_shutter_removed else ''})"
                if sync.in_camera else "")
        print(f"readout from the gyro and the footage{left}: {sync.readout_fraction:.3f} of the frame period "
              f"(+- {sync.readout_sigma:.3f}), {sync.readout_fraction / rate * 1e3:.2f} ms at {rate:g} fps; offset "
              f"{sync.offset_s * 1e3:.1f} ms, match R^2 {sync.match:.3f}")
    if est.observable:
        print(f"readout: {est.readout_fraction:.2f} of the frame period (+- {est.uncertainty_fraction:.2f}), "
              f"{est.readout_fraction / rate * 1e3:.2f} ms at {rate:g} fps, from {est.frames_used} frames")
        fps = f" --fps {args.fps:g}" if args.fps else ""
        print(f"use it with: rsfix correct {args.input} -o OUTPUT --readout-fraction {est.readout_fraction:.2f}{fps}")
        return 0
    if by_gyro:  # exit 0, as with --json: the answer is the gyro's line above
        print(f"(from the footage alone, {est.frames_used} frames, it is not observable: {est.reason})")
        return 0
    print(f"readout not observable from {est.frames_used} frames: {est.reason}; give rsfix correct the readout "
          "time if you know it (--readout-ms or --readout-fraction), or look the camera up (rsfix cameras NAME, then "
          "--camera NAME)")
    return 1


def _answer(est, sync, rate: float) -> dict | None:
    """The readout measured in the frames (``--json``'s ``answer``): the gyro's, where it synchronised and measured one
    (``sync``), else the footage's where it is observable, else None (what the file states is not measured)."""
    if sync is not None:
        f, sigma, source = sync.readout_fraction, sync.readout_sigma, "gyro and footage"
    elif est.observable:
        f, sigma, source = est.readout_fraction, est.uncertainty_fraction, "footage"
    else:
        return None
    return {"source": source, "readout_fraction": float(f), "readout_ms": float(f) / rate * 1e3,
            "uncertainty_fraction": float(sigma)}


def _readout_reason(sync) -> str:
    """What the gyro did for ``rsfix readout``."""
    if sync is None:
        return ""
    return "synchronised: the readout measured along it" if sync.synced else f"not synchronised: {sync.reason}"


def _file_readout_ms(path) -> float | None:
    """The readout a camera file states of itself (GoPro ``SROT``), ms; None where it states none."""
    from ..media.probe import is_video_file
    from ..media.source import open_source

    if is_sequence(path) or not is_video_file(path):
        return None
    with open_source(path) as src:
        return src.info.file_camera.readout_ms
