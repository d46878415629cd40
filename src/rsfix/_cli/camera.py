"""Where the timing comes from, said on stderr: the chain of :func:`rsfix.readout.choice.choose_readout` (the
options, the ``--lens`` profile, the file's own readout, the camera table, the footage, an announced
assumption), and the settings the camera table's mode completes (:func:`with_camera`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from ..errors import InputError
from ..options import CorrectionSettings
from ..readout.choice import (
    ReadoutChoice,
    ReadoutRequest,
    ReadoutSource,
    choose_readout,
)
from .args import timing_spec

TIMING_FLAGS = ("readout_ms", "readout_fraction", "blank_ms", "pixel_clock")

#: What the command line calls the timing it resolved (the library's :class:`ReadoutChoice`).
ResolvedTiming = ReadoutChoice


def _given(args: argparse.Namespace) -> bool:
    return any(getattr(args, k) is not None for k in TIMING_FLAGS)


def _measure(args: argparse.Namespace, video):
    """The footage measurement of ``video`` (None for a still), run only if the chain comes to it."""
    if video is None:
        return None

    def measure():
        from ..readout.measure import measure_readout

        print("rsfix: measuring the readout from the footage ...", file=sys.stderr)
        return measure_readout(video, scan=args.scan or "top-to-bottom", fps=args.fps,
                               fov_deg=getattr(args, "fov", None))

    return measure


def _profile(args: argparse.Namespace) -> tuple | None:
    """``(ms, scan, path)`` of the ``--lens`` profile's readout (Gyroflow's ``frame_readout_time``; ms and scan
    None where it has none), or None without a profile."""
    from ..lens import read_profile_readout

    if not getattr(args, "lens", None):
        return None
    got = read_profile_readout(args.lens)
    return (None, None, args.lens) if got is None else (got[0], got[1], args.lens)


def resolve_timing(args: argparse.Namespace, width: int, height: int, fps: float | None,
                   metadata_camera: str = "", video=None, file_camera=None, gyro_sync=None) -> ReadoutChoice:
    """The timing the chain gives for a ``width`` x ``height`` still or clip (``video``: its path, for the footage
    measurement), with each step said on stderr; warns when the file or the mode says in-camera stabilisation
    was on."""
    if file_camera is not None and file_camera.stabilised:
        _warn_stabilised(f"the file's metadata says in-camera stabilisation was on ({file_camera.stabilisation})")
    auto = getattr(args, "readout", None) == "auto"
    if auto and video is None:
        raise InputError("--readout auto measures the readout from a video's motion: for a still give the readout "
                         "time (--readout-ms ...) or --camera NAME", param="readout")
    request = ReadoutRequest(width, height, fps, given=timing_spec(args) if _given(args) else None,
                             profile=_profile(args), file_camera=file_camera, camera=args.camera or "",
                             metadata_camera=metadata_camera, measure=_measure(args, video), prefer_footage=auto,
                             area=args.area, user_fps=args.fps, gyro_sync=gyro_sync)
    choice = choose_readout(request)
    for note in choice.notes:
        print(f"rsfix: {note}", file=sys.stderr)
    for warning in choice.warnings:
        print(f"rsfix: warning: {warning}", file=sys.stderr)
    if choice.source is not ReadoutSource.GIVEN or choice.notes:  # the user's own readout needs no word
        print(f"rsfix: readout: {choice.detail} [{choice.source}]", file=sys.stderr)
    if choice.stabilised and (file_camera is None or file_camera.stabilised is None):  # the file's word first
        _warn_stabilised("this mode has in-camera stabilisation (EIS) on")
    return choice


def _warn_stabilised(why: str) -> None:
    """The in-camera stabilisation warning."""
    print(f"rsfix: warning: {why}: each frame was warped after it was read, so its rows are no longer the "
          "sensor's, and the camera may have removed the rolling shutter itself (GoPro's HyperSmooth does: undone "
          "from the file's orientations, the shared GoPro MAX clip shows under 0.01 of the frame period where its "
          "sensor reads in 0.62: benchmarks/gopro_in_camera.py); a correction with the sensor's readout can then "
          "add skew: film with it off for a correction that holds", file=sys.stderr)


def readout_doc(timing, resolved: ReadoutChoice) -> dict:
    """The readout used, its source (one word of :class:`rsfix.readout.choice.ReadoutSource`) and the detail, for
    ``--json``."""
    return {"readout_ms": timing.readout_s * 1e3, "readout_source": str(resolved.source),
            "readout_detail": resolved.detail}


def with_camera(settings: CorrectionSettings, args: argparse.Namespace, timing: ReadoutChoice) -> CorrectionSettings:
    """The settings with the camera table's scan direction, field of view and lens where the options give none."""
    if args.scan is None and timing.scan is not None:
        settings = replace(settings, scan=timing.scan)
    if args.fov is None and timing.hfov_deg is not None and settings.trajectory.is_rigid:
        settings = replace(settings, hfov_deg=timing.hfov_deg)
    if settings.lens is None and timing.lens is not None and args.fov is None and settings.model == "global" \
            and settings.scan == "top-to-bottom" and settings.affine == "exact":
        # the global model's rotation field in the lens's geometry
        settings = replace(settings, lens=timing.lens, undistort=getattr(args, "undistort", False))
    if getattr(args, "undistort", False) and settings.lens is None:
        raise InputError("--undistort needs the lens: give its profile with --lens FILE, or --camera NAME for a "
                         "mode of the camera table that has one (rsfix cameras NAME)")
    return settings
