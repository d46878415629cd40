"""Where the timing comes from: the options, ``--readout auto`` (measured from the footage), the ``--lens``
profile's own readout, the readout the file itself gives (GoPro), ``--camera`` or the camera named in a file's
metadata (the camera table); and the settings the camera table's mode completes (:func:`with_camera`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace

from ..cameras import choose_mode
from ..errors import InputError, RsfixError
from ..options import CorrectionSettings
from ..timing import TimingSpec
from .args import timing_spec

TIMING_FLAGS = ("readout_ms", "readout_fraction", "blank_ms", "pixel_clock")


@dataclass(frozen=True)
class ResolvedTiming:
    """The timing to use and where it came from (``source``: "given" or "camera table: ...")."""

    spec: TimingSpec
    source: str
    scan: str | None = None
    hfov_deg: float | None = None
    lens: object = None  # rsfix.lens.Lens of the camera table's mode
    stabilised: bool | None = None  # the camera table's mode names in-camera stabilisation (None: no mode used)


def _given(args: argparse.Namespace) -> bool:
    return any(getattr(args, k) is not None for k in TIMING_FLAGS)


def _measured(args: argparse.Namespace, video) -> ResolvedTiming | None:
    """``--readout auto``: the readout measured from ``video``, or None (said on stderr) when not observable."""
    from ..readout.measure import measure_readout

    if video is None:
        raise InputError("--readout auto measures the readout from a video's motion: for a still give the readout "
                         "time (--readout-ms ...) or --camera NAME")
    est, rate = measure_readout(video, scan=args.scan or "top-to-bottom", fps=args.fps,
                                fov_deg=getattr(args, "fov", None))
    if not est.observable:
        print(f"rsfix: the readout cannot be measured from this footage: {est.reason}", file=sys.stderr)
        return None
    print(f"rsfix: readout measured from {est.frames_used} frames: {est.readout_fraction:.2f} of the frame period "
          f"(+- {est.uncertainty_fraction:.2f}), {est.readout_fraction / rate * 1e3:.2f} ms", file=sys.stderr)
    return ResolvedTiming(TimingSpec(readout_fraction=est.readout_fraction, fps=args.fps, area=args.area), "measured")


def resolve_timing(args: argparse.Namespace, width: int, height: int, fps: float | None,
                   metadata_camera: str = "", video=None, file_camera=None) -> ResolvedTiming:
    """The timing the options give; else measured (``--readout auto`` on ``video``); else the ``--lens``
    profile's; else the file's own (``file_camera``: :class:`rsfix.media.telemetry.FileCamera`); else the camera
    table's for ``--camera`` or the file's metadata.  Warns when the file says in-camera stabilisation was on."""
    if file_camera is not None and file_camera.stabilised:
        _warn_stabilised(f"the file's metadata says in-camera stabilisation was on ({file_camera.stabilisation})")
    table_warns = file_camera is None or file_camera.stabilised is None  # the file's word comes first
    if _given(args):
        if getattr(args, "camera", None):  # the readout given; the table's scan direction, field of view and lens
            mode = choose_mode(args.camera, width, height, fps)
            _announce(mode, "--camera", "readout as given", table_warns)
            return ResolvedTiming(timing_spec(args), "given", mode.scan if mode.readout_ms is not None else None,
                                  mode.hfov_deg, mode.lens_model, mode.stabilised)
        return ResolvedTiming(timing_spec(args), "given")
    if getattr(args, "readout", None) == "auto":
        measured = _measured(args, video)
        if measured is not None:
            return measured
    profile = _profile_readout(args)
    if profile is not None:
        return profile
    query, how = args.camera, "--camera"
    if not query and metadata_camera:
        query, how = metadata_camera, "the file's metadata"
    if file_camera is not None and file_camera.readout_ms is not None and not args.camera:
        return _file_readout(args, file_camera.readout_ms, query, width, height, fps, table_warns)
    if not query:
        raise InputError("the sensor's readout time is needed: give --readout-ms, --readout-fraction, --blank-ms or "
                         "--pixel-clock, or --camera NAME to take it from the camera table (rsfix cameras NAME)"
                         + (f" (the lens profile {args.lens} has no frame_readout_time)"
                            if getattr(args, "lens", None) else "")
                         + ("" if getattr(args, "readout", None) == "auto" or video is None else
                            ", or --readout auto to measure it from a shaky video"))
    try:
        mode = choose_mode(query, width, height, fps)
    except RsfixError as e:
        if how == "--camera":
            raise
        raise InputError(f"the file's metadata names the camera {query!r}, but {e}; give the readout time "
                         "(--readout-ms ...) or --camera NAME") from None
    if mode.readout_ms is None:
        raise InputError(f"the camera table has no usable readout time for {mode.name}"
                         + (f" ({mode.note})" if mode.note else "") + ": give --readout-ms or --readout-fraction "
                         "(with --camera, the table's lens and scan direction are still used)")
    if mode.readout_spread_ms > 0.25 * mode.readout_ms:  # e.g. a phone's wide and ultra-wide cameras
        options = sorted({f"{p.lens or 'no lens named'}: {abs(p.readout_ms):g} ms" for p in mode.profiles
                          if p.readout_ms is not None})
        raise InputError(f"the camera table's profiles for {mode.name} disagree on the readout ({'; '.join(options)}): "
                         "give --readout-ms with the one of the lens that shot it")
    spread = f", spread {mode.readout_spread_ms:.2f} ms over {len(mode.profiles)} profiles" \
        if mode.readout_spread_ms else ""
    _announce(mode, how, f"readout {mode.readout_ms:g} ms{spread}, {mode.scan}", table_warns)
    spec = TimingSpec(readout_ms=mode.readout_ms, fps=args.fps, area=args.area)
    return ResolvedTiming(spec, f"camera table: {mode.name}", mode.scan, mode.hfov_deg, mode.lens_model,
                          mode.stabilised)


def _profile_readout(args: argparse.Namespace) -> ResolvedTiming | None:
    """The readout time and direction the ``--lens`` profile gives (Gyroflow's ``frame_readout_time``), if any."""
    from ..lens import read_profile_readout

    got = read_profile_readout(args.lens) if getattr(args, "lens", None) else None
    if got is None:
        return None
    ms, scan = got
    print(f"rsfix: lens profile {args.lens}: readout {ms:g} ms, {scan}", file=sys.stderr)
    return ResolvedTiming(TimingSpec(readout_ms=ms, fps=args.fps, area=args.area), f"lens profile: {args.lens}",
                          scan)


def _file_readout(args: argparse.Namespace, readout_ms: float, query: str, width: int, height: int,
                  fps: float | None, warn: bool) -> ResolvedTiming:
    """The readout the file gives (GoPro ``SROT``), with the camera table's scan, field of view and lens where the
    file names a camera the table has."""
    mode = None
    if query:
        try:
            mode = choose_mode(query, width, height, fps)
        except RsfixError:
            mode = None
    print(f"rsfix: the file's metadata (GoPro SROT): readout {readout_ms:g} ms", file=sys.stderr)
    if mode is not None:
        _announce(mode, "the file's metadata", "readout from the file", warn)
    spec = TimingSpec(readout_ms=readout_ms, fps=args.fps, area=args.area)
    if mode is None:
        return ResolvedTiming(spec, "the file's metadata (GoPro SROT)")
    return ResolvedTiming(spec, "the file's metadata (GoPro SROT)", mode.scan if mode.readout_ms is not None else None,
                          mode.hfov_deg, mode.lens_model, mode.stabilised)


def _warn_stabilised(why: str) -> None:
    """The in-camera stabilisation warning."""
    print(f"rsfix: warning: {why}: each frame was warped after it was read, so its rows are no longer the "
          "sensor's; the correction still removes most of the skew where the stabilisation crops little, but film "
          "with it off for a correction that holds", file=sys.stderr)


def _announce(mode, how: str, readout: str, warn: bool = True) -> None:
    """What the camera table gives, on stderr, and a warning (``warn``) when the mode had in-camera stabilisation
    on."""
    other_mode = not mode.exact and mode.readout_ms is not None
    print(f"rsfix: camera table ({how}): {mode.name}: {readout}"
          + (f", field of view {mode.hfov_deg:.1f} deg" if mode.hfov_deg else "")
          + (", its fisheye lens" if mode.lens_model is not None else "")
          + (f" ({mode.note})" if mode.note and not other_mode else ""), file=sys.stderr)
    if other_mode:
        print(f"rsfix: warning: {mode.note}: each mode reads its rows at its own rate, so that readout may not be "
              "this clip's; give --readout-ms (or --readout auto on a shaky video) if you know the clip's mode is "
              "not that one", file=sys.stderr)
    if mode.stabilised and warn:
        _warn_stabilised("this mode has in-camera stabilisation (EIS) on")


def readout_doc(timing, resolved: ResolvedTiming) -> dict:
    """The readout used and its source, for ``--json``."""
    return {"readout_ms": timing.readout_s * 1e3, "readout_source": resolved.source}


def with_camera(settings: CorrectionSettings, args: argparse.Namespace, timing: ResolvedTiming) -> CorrectionSettings:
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
