"""The gyro of a clip on the command line: found (``--gyro FILE``, or the camera's own), synchronised with the
footage, said on stderr and in ``--json``'s ``gyro``."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

from ..errors import InputError

__all__ = ["clip_gyro", "gyro_use", "bias_note", "gyro_doc"]


def _said(sync, stabilised: bool | None) -> str:
    """The line stderr says of a sync."""
    if not sync.synced:
        return (f"rsfix: gyro: cannot synchronise: {sync.reason}"
                + ("; the file says in-camera stabilisation was on, which takes the camera's turn out of the picture"
                   if stabilised and not sync.in_camera else ""))
    through = f" through the camera's recorded stabilisation ({sync.in_camera})" if sync.in_camera else ""
    left = ""
    if sync.in_camera and sync.readout_fraction is not None:
        left = (f"; the rolling shutter left in the frames: {sync.readout_fraction:.3f} of the frame period "
                f"(+- {sync.readout_sigma:.3f})")
    return (f"rsfix: gyro synchronised{through}: offset {sync.offset_s * 1e3:.1f} ms "
            f"(+- {sync.offset_sigma_s * 1e3:.1f}), axes {sync.to_json()['axes']}, focal {sync.focal_px:.0f} px, "
            f"match R^2 {sync.match:.3f}" + left
            + (f"; {sync.readout_note}" if sync.readout_note else "")
            + (" (the file says in-camera stabilisation was on: the frames were re-warped, so the match is of "
               "the stabilised picture)" if stabilised and not sync.in_camera else ""))


def _in_camera(args: argparse.Namespace, video):
    """The orientations the camera's own stabilisation recorded in ``video`` (GoPro CORI/IORI), where it recorded
    some that turn the image and the rows are read top to bottom; else None."""
    from ..gyro.in_camera import recorded_orientation
    from ..media.probe import is_video_file

    if video is None or not is_video_file(video):
        return None
    found = recorded_orientation(video)
    if found is None or not found.turns_image:
        return None
    if (args.scan or "top-to-bottom") != "top-to-bottom":
        print(f"rsfix: gyro: the camera's recorded stabilisation ({found.source}) is in the stored frame's axes: "
              f"with --scan {args.scan} the gyro is synchronised without it", file=sys.stderr)
        return None
    return found


def _log(args: argparse.Namespace, video):
    """The clip's gyro log: ``--gyro FILE``, or the camera's own (None without one)."""
    from ..gyro.read import embedded_gyro, read_gyro
    from ..media.probe import is_video_file

    if getattr(args, "gyro", None):
        return read_gyro(args.gyro)
    if video is not None and is_video_file(video):
        try:
            return embedded_gyro(video)
        except InputError as e:  # not asked for: the correction goes on without it
            print(f"rsfix: warning: the camera's own gyro is left out: {e}", file=sys.stderr)
    return None


def _given_readout(args: argparse.Namespace):
    """The readout the flags give (``--readout-ms`` or ``--readout-fraction``) as a TimingSpec, or None."""
    ms, fraction = getattr(args, "readout_ms", None), getattr(args, "readout_fraction", None)
    if ms is None and fraction is None:
        return None
    from ..timing import TimingSpec

    return TimingSpec(readout_ms=ms) if ms is not None else TimingSpec(readout_fraction=fraction)


def clip_gyro(args: argparse.Namespace, video, stabilised: bool | None):
    """``(log, sync, frame_times)`` of the clip's gyro (all None without one, or with ``--no-gyro``); ``video``: the
    clip's path (None for a live source).  ``--frame-times`` places the frames on the log's clock: ``frame_times``,
    read once, in seconds of it (None without the flag)."""
    from ..gyro.read import read_frame_times
    from ..readout.measure import synchronise_gyro

    frame_times = getattr(args, "frame_times", None)
    if getattr(args, "no_gyro", False):
        if frame_times:
            raise InputError("--frame-times places the frames on a gyro log's clock, and --no-gyro leaves the gyro "
                             "alone: give one of them")
        return None, None, None
    log = _log(args, video)
    if log is None:
        if frame_times:
            raise InputError("--frame-times places the frames on a gyro log's clock: give the log with --gyro FILE",
                             param="gyro")
        return None, None, None
    if video is None:
        raise InputError("--gyro is synchronised with a clip's frames: not with a live source", param="gyro")
    in_camera = _in_camera(args, video)
    print(f"rsfix: gyro: {log.source}, {log.samples} samples at {log.rate_hz:.0f} Hz; synchronising it with the "
          "footage" + (f" through the camera's recorded stabilisation ({in_camera.source}, {in_camera.frames} "
                       "frames)" if in_camera is not None else "") + " ...", file=sys.stderr)
    times = None if not frame_times else read_frame_times(frame_times, log)
    try:
        sync = synchronise_gyro(video, log, scan=args.scan or "top-to-bottom", fps=args.fps,
                                fov_deg=getattr(args, "fov", None), frame_times_s=times,
                                readout=_given_readout(args), in_camera=in_camera)
    except InputError as e:
        if e.param != "frame_times":
            raise
        raise InputError(f"--frame-times {frame_times}: {e}", param="frame_times") from None
    print(_said(sync, stabilised), file=sys.stderr)
    return log, sync, times


def gyro_use(log, sync, settings, stabilised: bool | None, width: int, velocity=None, frame_times=None,
             fps: float | None = None):
    """``(orientation, settings, reason)``: the camera's orientation the correction follows (None: vision alone, and
    ``reason`` says why), and the settings with the sync's focal length (over the stored ``width``) where nothing
    else gave the lens.  ``frame_times`` (s, on the log's clock: :func:`clip_gyro`'s, from ``--frame-times``): the
    orientation is moved onto the clock the frames are corrected at (frame k at ``k / fps``)."""
    from ..lens import fov_from_focal
    from ..path.orientation import CameraOrientation

    if log is None:
        return None, settings, ""
    why = _not_used(sync, settings, stabilised, velocity)
    if why:
        return None, settings, why
    if settings.hfov_deg is None and settings.lens is None:  # the focal length the sync measured
        settings = replace(settings, hfov_deg=fov_from_focal(width, sync.focal_px))
    orientation = CameraOrientation.from_gyro(log, sync)
    if frame_times is not None:
        step = 1.0 / fps if fps else float(np.median(np.diff(frame_times)))
        orientation = orientation.retimed(frame_times, np.arange(len(frame_times)) * step)
    how = "synchronised: each row corrected along the gyro" + (
        ", the dense model on top (what the gyro does not see: the camera moving past the scene, things moving)"
        if settings.model == "dense" else "")
    note = bias_note(sync, settings)
    return orientation, settings, how + (f"; {note}" if note else "")


def bias_note(sync, settings) -> str:
    """What to say where the bias the sync found is none a gyro could have ('' where it is)."""
    if sync.bias_plausible:
        return ""
    return (f"the image moves in a way no gyro bias explains (the fit's {np.abs(sync.bias_rad_s).max():.2f} rad/s: "
            "the camera moves past a near scene, or the scene moves), so the rates are taken as they are"
            + ("" if settings.model == "dense" else ": --model dense adds what vision sees on top"))


def _not_used(sync, settings, stabilised: bool | None, velocity) -> str:
    """Why the gyro does not drive the correction ('' where it does)."""
    if sync.rolling_shutter_removed and sync.in_camera:
        return (f"the camera stabilised each frame and removed the rolling shutter itself (synchronised through its "
                f"recorded stabilisation, {sync.in_camera}, the gyro finds {sync.readout_fraction:.3f} of the frame "
                f"period, +- {sync.readout_sigma:.3f}, left in the frames): the raw gyro does not drive a per-row "
                "correction")
    if sync.in_camera and sync.synced:
        return ("the camera stabilised each frame (synchronised through its recorded stabilisation, "
                f"{sync.in_camera}): the frames are views of its virtual orientation, so the raw gyro cannot drive a "
                "per-row correction")
    if stabilised:
        return ("in-camera stabilisation was on: each frame was re-warped after it was read, so the raw gyro "
                "cannot drive a per-row correction")
    if not sync.synced:
        return f"not synchronised: {sync.reason}"
    if velocity is not None:
        return "--velocity gives the motion"
    if settings.stabilize_path == "l1":
        return "--stabilize-path l1 smooths vision's path; along the gyro the orientation is smoothed by a Gaussian"
    return ""


def gyro_doc(log, sync, reason: str, used: bool) -> dict | None:
    """``--json``'s ``gyro`` block: where it came from, what synchronising it found, whether it drove the
    correction and why (:func:`gyro_use`)."""
    if log is None:
        return None
    synced = sync.to_json()
    synced["sync_reason"] = synced.pop("reason")
    return {"source": log.source, "samples": log.samples, "rate_hz": round(log.rate_hz, 3), "used": used,
            "reason": reason, "undoes_in_camera_stabilisation": False, **synced}
