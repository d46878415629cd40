"""The subcommands: each reads files, calls the library, writes files and prints."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..errors import InputError, NoReliableMotion
from ..image.outputs import check_output
from ..image.io import jpeg_exif, read_image, write_image
from ..motion.consensus import MIN_GROUP
from ..motion.detector import estimate_motion
from ..options import ZOOMS
from ..rs.correct import check_plausible
from ..rs.scaler import Velocity
from ..report.draw import draw_motion, side_by_side
from ..sim.simulate import MotionPath
from ..still import Preview, StillResult, correct_still
from ..timing import SensorTiming
from ..media.probe import IMAGE_EXTS, is_sequence, is_still_image, is_video_file, is_video_name, why_not_video
from ..media.encode import format_change
from ..media.source import open_source
from .args import correction_settings, motion_options
from .camera import ResolvedTiming, readout_doc, resolve_timing
from .motion_log import write_motion_log
from .progress import ProgressBar


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def cmd_motion(args: argparse.Namespace) -> int:
    if args.plot:
        check_output(args.plot, [args.prev, args.curr], force=args.force)
    prev = read_image(args.prev)
    curr = read_image(args.curr)
    est = estimate_motion(prev, curr, motion_options(args))
    if args.plot:
        write_image(args.plot, draw_motion(prev, est), replace=args.force)
    if args.json:
        print(json.dumps(est.to_json()))
    else:
        print(f"method: {est.method}")
        groups = est.to_json()["group"]
        tracked = est.tracked if est.tracked is not None else np.ones(len(est.valid), bool)
        for i, (v, ok, w, g, t) in enumerate(zip(est.local_px, est.valid, est.windows, groups, tracked)):
            what = "valid" if ok else f"group {g} (another motion)" if g >= 0 else \
                f"rejected: agrees with no {MIN_GROUP} windows" if t and est.method == "lk" else \
                "rejected: flat, lost, or beyond its search window or the frame" if est.method == "lk" else "rejected"
            print(f"  window {i:2d} at ({w[0]:4d}, {w[1]:4d}) {w[2]}x{w[3]}: {_fmt(v)} {what}")
        if est.global_px is not None:
            print(f"global motion (dx, dy): {_fmt(est.global_px)} px/frame")
        if args.plot:
            print(f"wrote {args.plot}")
    if est.global_px is None:
        raise NoReliableMotion(f"no reliable motion: {est.reason}")
    return 0


def _still_lines(r: StillResult) -> list[str]:
    """What ``rsfix correct`` prints about a still."""
    if r.correction is None:
        lines = [f"dense correction ({r.settings.quality} flow on the preview frames)"]
    else:
        v, c = r.correction.velocity, r.correction
        lines = [f"velocity: {_fmt((v.vx_px_s, v.vy_px_s))} px/s" + (" (clamped to the sensor limits)" if v.clamped
                                                                    else ""),
                 f"row time: {c.row_time_s * 1e6:.3f} us, anchor row {c.anchor_row:g}"]
        if r.rotation is not None:  # the velocity is then the field's at the centre
            f = r.rotation.focal_px
            lines.append(f"rotation: roll {np.degrees(r.rotation.roll_rad_s):.2f} deg/s"
                         + ("" if f is None else f", focal length {f:.0f} px")
                         + (", through the lens" if r.rotation.lens is not None else ""))
    if r.motion is not None:
        lines.insert(0, f"preview motion: {_fmt(r.motion.global_px)} px/frame")
    if r.zoom != 1.0:
        lines.append(f"zoom {r.zoom:.4f}")
    elif r.correction is not None and r.settings.warp.border != "constant":
        need = r.covering_zoom()
        if need > 1.002:  # the border policy invents what the still never saw there
            lines.append(f"note: the correction leaves the edges undefined (filled by --border "
                         f"{r.settings.warp.border}); --zoom auto ({need:.3f}) crops them off")
    return lines


def _truncated(name, rep) -> str:
    return (f"rsfix correct: warning: {name} says it holds {rep.expected_frames} frames but only {rep.frames} could "
            "be decoded (the file is truncated or corrupt); the output holds those")


def _check_still(path: Path) -> None:
    """Refuse a file that is neither a still OpenCV reads nor a video, saying why."""
    with open(path, "rb") as f:
        gif = f.read(4) == b"GIF8"
    if gif or is_still_image(path):
        return
    raise InputError(f"{path}: not a readable image or video: {why_not_video(path)}")


def _preview(args: argparse.Namespace, original: np.ndarray) -> Preview | None:
    if not args.preview:
        return None
    prev, curr = (read_image(p) for p in args.preview)
    # INPUT given as the second preview frame (--preview PREV INPUT): the pair itself is corrected
    is_input = args.preview_readout_ms is None and np.array_equal(original, curr)
    return Preview(prev, curr, args.preview_readout_ms, is_input)


def _preview_shape_note(preview: Preview | None, original: np.ndarray) -> str:
    """A note when the preview frames are not shaped like the still ('' otherwise)."""
    if preview is None:
        return ""
    (ph, pw), (h, w) = preview.curr.shape[:2], original.shape[:2]
    if abs((w / pw) / (h / ph) - 1) <= 0.01:
        return ""
    # capture mode scales the motion by the size ratios, axis by axis
    return (f"note: the preview frames ({pw}x{ph}) are not shaped like the still ({w}x{h}): their motion is scaled "
            f"{w / pw:.3g}x across and {h / ph:.3g}x down; if they are a crop of the sensor, not the whole of it "
            "scaled, the velocity is wrong")


def cmd_correct(args: argparse.Namespace) -> int:
    if getattr(args, "input_format", None) or is_sequence(args.input) or is_video_file(args.input):
        return cmd_correct_video(args)
    if not Path(args.input).exists():
        raise InputError(f"{args.input}: no such file")
    if Path(args.input).is_dir():
        raise InputError(f"{args.input}: a folder without images (a sequence needs image files)")
    _check_still(Path(args.input))
    if args.stabilize is not None or args.stabilize_path:
        raise InputError("--stabilize smooths the camera's path over a video's frames: give a video or an image "
                         "sequence")
    if args.frames is not None or args.duration is not None:
        raise InputError(f"--{'frames' if args.frames is not None else 'duration'} stops a video: INPUT is a still "
                         "image")
    if args.max_crop is not None or args.latency is not None:
        raise InputError(f"--{'max-crop' if args.max_crop is not None else 'latency'} is for video: INPUT is a still "
                         "image")
    settings = correction_settings(args)
    if not args.preview and args.velocity is not None and args.model == "dense":
        raise InputError("the dense model measures a velocity per pixel from preview frames: give --preview PREV "
                         "CURR --fps F instead of --velocity, or keep --velocity with the global model (leave out "
                         "--model dense)")
    if not args.preview and (args.velocity is None or args.model == "dense"):
        raise InputError("a still image needs its motion: give --preview PREV CURR --fps F"
                         + ("" if args.model == "dense" else ", or --velocity VX,VY")
                         + (" (--model dense measures a velocity per pixel)" if args.model == "dense" else ""))
    inputs = [args.input] + list(args.preview or [])
    out_path = check_output(args.output, inputs, force=args.force)
    if args.compare:
        check_output(args.compare, inputs, force=args.force, outputs=[args.output])
    check_report(args, inputs, [args.output, args.compare])
    if args.motion_log:
        raise InputError("--motion-log is for video (per-frame motion); for a still, --json prints its motion")
    original = read_image(args.input)
    timing = resolve_timing(args, original.shape[1], original.shape[0], args.fps)
    preview = _preview(args, original)
    r = correct_still(original, timing.spec, _with_camera(settings, args, timing), velocity=args.velocity,
                      preview=preview)
    shape_note = _preview_shape_note(preview, original)
    if shape_note:  # said once the correction has worked (a failure is one line)
        print(shape_note, file=sys.stderr)
    exif = jpeg_exif(args.input)  # a phone's orientation tag: without it the still shows sideways
    write_image(out_path, r.image, replace=args.force, exif=exif)
    if exif and out_path.suffix.lower() not in (".jpg", ".jpeg"):
        print(f"note: the input's EXIF metadata (orientation, camera) is kept in JPEG output only, not "
              f"{out_path.suffix}; a viewer shows {out_path.name} as it was stored", file=sys.stderr)
    if args.compare:
        write_image(args.compare, side_by_side([original, r.image], ["before", "after"]), replace=args.force)
    if args.report:
        from ..report.build import ReportRun, still_report

        still_report(args.report, ReportRun(args.input, args.output, getattr(args, "command_line", ""), timing.source),
                     original=original, result=r, preview=None if preview is None else preview.prev, replace=args.force)
    print(json.dumps({**r.to_json(), **readout_doc(r.timing, timing)}) if args.json
          else "\n".join(_still_lines(r) + [f"wrote {p}" for p in (out_path, args.compare, args.report) if p]))
    return 0


def check_report(args: argparse.Namespace, inputs, outputs) -> None:
    """Refuse ``--report`` before any work: a path that clashes, or no matplotlib."""
    if not getattr(args, "report", None):
        return
    if Path(args.report).suffix.lower() not in (".html", ".htm"):
        raise InputError(f"--report {args.report}: the report is an HTML page: give a file name ending in .html")
    check_output(args.report, inputs, force=args.force, outputs=[o for o in outputs if o])
    from ..report.build import require_matplotlib

    require_matplotlib()


def _with_camera(settings, args: argparse.Namespace, timing: ResolvedTiming):
    """The settings with the camera table's scan direction and field of view where the options give none."""
    from dataclasses import replace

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


def cmd_correct_video(args: argparse.Namespace) -> int:
    from ..video.pipeline import correct_video
    from ..options import EncodeOptions, VideoInput

    if args.preview:
        raise InputError("--preview is for still images; a video's motion is measured between its own frames")
    if args.compare:
        raise InputError("--compare writes one picture of a still: for a video, --report FILE.html shows the frames "
                         "with the largest correction before and after")
    encode = EncodeOptions(args.codec, args.crf, args.preset)  # checked before any work
    settings = correction_settings(args)
    if args.motion_log is not None:
        check_output(args.motion_log, [args.input], force=args.force, outputs=[args.output])
    check_report(args, [args.input], [args.output, args.motion_log])
    live = getattr(args, "input_format", None)
    if live and args.report:
        raise InputError("--report shows frames of the input before and after correction, and a live source is read "
                         "once and not kept: record it to a file first, then correct the file with --report")
    if args.max_crop is not None and settings.stabilize_path != "l1":
        raise InputError("--max-crop bounds the l1 path's crop: add --stabilize-path l1 (the Gaussian path's crop is "
                         "the zoom's: --zoom auto finds the smallest that hides the borders)")
    if args.max_crop is not None and settings.zoom not in ZOOMS:
        raise InputError("--max-crop and a fixed --zoom both set the l1 path's crop: give one of them")
    with open_source(args.input, fps=args.fps, input_format=live) as probe:
        info = probe.info
    timing = resolve_timing(args, info.width, info.height, info.fps or args.fps, info.camera,
                            video=None if live else args.input, file_camera=info.file_camera)
    settings = _with_camera(settings, args, timing)
    limit = getattr(args, "frames", None)
    if getattr(args, "duration", None) is not None:
        limit = max(1, int(round(args.duration * (info.fps or args.fps or 30.0))))
    source = VideoInput(str(args.input), live, limit) if (live or limit) else args.input
    bar = ProgressBar(enabled=not args.quiet and sys.stderr.isatty())
    try:
        rep = correct_video(source, args.output, timing.spec, settings,
                            encode=encode, velocity=args.velocity,
                            force=args.force, progress=bar)
    finally:
        bar.close()
    if args.motion_log is not None:
        write_motion_log(Path(args.motion_log), rep.motions, replace=args.force,
                         about={"input": str(args.input), "readout_ms": rep.readout_ms,
                                "readout_source": timing.source, "model": settings.model,
                                "trajectory": settings.trajectory, "anchor": settings.anchor})
    if args.report:
        from ..report.build import ReportRun, video_report

        video_report(args.report, ReportRun(args.input, args.output, getattr(args, "command_line", ""), timing.source),
                     rep=rep, settings=settings, replace=args.force)
    eis = info.file_camera.stabilised  # the file's word first, then the camera table's mode
    _print_video_report(args, rep, settings, timing, eis if eis is not None else timing.stabilised)
    return 0


def _mean_zoom(rep) -> float:
    """The clip's mean zoom (a dynamic zoom's frames' own, else the fixed one)."""
    zooms = [m.zoom for m in rep.motions if m.zoom is not None]
    return float(sum(zooms) / len(zooms)) if zooms else rep.zoom


def _stabilised(settings) -> str:
    if settings.stabilize_path == "l1":
        return f", stabilised (L1 path within a {100 * (1 - 1 / settings.crop_zoom):.3g} % crop)"
    return f", stabilised ({settings.stabilize:g} s)"


def _print_video_report(args: argparse.Namespace, rep, settings, timing: ResolvedTiming,
                        in_camera_stabilisation: bool | None = None) -> None:
    """What ``correct`` says about a video: the ``--json`` document, or a summary line and notes
    (``in_camera_stabilisation``: what the file says, :class:`rsfix.media.telemetry.FileCamera`, else the camera
    table's mode; None when neither says)."""
    if args.json:
        print(json.dumps({"frames": rep.frames, "seconds": rep.seconds, "zoom": rep.zoom,
                          "uncorrected_frames": rep.uncorrected, "cuts": list(rep.cuts), "padded_to_even": rep.padded,
                          "skipped_streams": list(rep.skipped_streams), "readout_ms": rep.readout_ms,
                          "readout_source": timing.source, "in_camera_stabilisation": in_camera_stabilisation,
                          "expected_frames": rep.expected_frames,
                          "truncated": rep.truncated, "bit_depth": rep.bit_depth, "pix_fmt": rep.pix_fmt or None,
                          "frames_by_model": rep.frames_corrected_by,
                          "stabilize_s": settings.stabilize if settings.stabilize_path != "l1" else None,
                          "stabilize_path": None if settings.stabilize is None else settings.stabilize_path,
                          "zoom_mean": _mean_zoom(rep),
                          "latency": settings.latency, "latency_frames": rep.latency_frames, "stopped": rep.stopped}))
        if rep.truncated:
            print(_truncated(args.input, rep), file=sys.stderr)
        return
    done = "corrected" if rep.uncorrected < rep.frames else "no reliable motion in any frame: wrote"
    print(f"{done} {rep.frames} frames in {rep.seconds:.1f} s ({rep.frames / max(rep.seconds, 1e-9):.1f} fps)"
          + (_stabilised(settings) if settings.stabilize is not None else "")
          + (f", zoom {rep.zoom:.3f}" if rep.zoom != 1.0 and settings.zoom != "dynamic" else "")
          + (f", zoom {_mean_zoom(rep):.3f} on average, at most {rep.zoom:.3f} (dynamic)"
             if settings.zoom == "dynamic" else "")
          + (f", {rep.uncorrected} of them without reliable motion, left as they were"
             if 0 < rep.uncorrected < rep.frames else " as they were" if rep.uncorrected else "")
          + (f", {rep.frames_corrected_by['path']} frames along the sub-frame path (jello)"
             if rep.frames_corrected_by.get("path") and settings.trajectory == "auto" else "")
          + (f", {len(rep.cuts)} cut{'s' * (len(rep.cuts) != 1)} (new shot{'s' * (len(rep.cuts) != 1)} at "
             f"frame{'s' * (len(rep.cuts) != 1)} {', '.join(map(str, rep.cuts))})" if rep.cuts else ""))
    if rep.stopped:
        print(f"stopped by a signal (Ctrl-C or SIGTERM) after {rep.frames} frames: they are all written")
    two_pass = settings.stabilize is not None or settings.zoom in ZOOMS  # the whole file read first
    if getattr(args, "input_format", None) or (settings.latency == "low" and not two_pass):
        print(f"latency: each frame written {rep.latency_frames} frame{'s' * (rep.latency_frames != 1)} after it was "
              f"read (latency {settings.latency})")
    if rep.truncated:
        print(_truncated(args.input, rep), file=sys.stderr)
    change = format_change(rep.input_pix_fmt, rep.pix_fmt, rep.codec)
    for note in [rep.codec_note, change] + (
            ["the frame size is odd; the output is padded by one replicated row/column for the encoder"]
            if rep.padded else []) + [f"not copied, the output container does not take it: {s}"
                                      for s in rep.skipped_streams]:
        if note:
            print(f"note: {note}")
    for path in (args.output, args.motion_log, args.report):
        if path:
            print(f"wrote {path}")


def _pattern_paths(pattern: str, n: int) -> list[Path]:
    try:
        names = [pattern % i for i in range(n)]
    except (TypeError, ValueError):
        raise InputError(f"output pattern {pattern!r} needs one printf field for the frame number, e.g. rs_%02d.png") \
            from None
    if n > 1 and len(set(names)) != n:
        raise InputError(f"output pattern {pattern!r} gives the same name to every frame: add a field like %02d")
    return [Path(s) for s in names]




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


def cmd_simulate(args: argparse.Namespace) -> int:
    from ..sim.simulate import render_clip
    from ..image.frame import RgbFrame
    from ..media.sequence import SequenceWriter
    from ..media.writer import VideoWriter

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
    if is_video_file(args.input):
        raise InputError(f"{args.input} is a video: simulate moves a still image (the scene) past a rolling "
                         "shutter; give one of its frames as a PNG or JPEG")
    source = read_image(args.input)
    w, h = args.size if args.size else (source.shape[1], source.shape[0])
    timing = SensorTiming.from_readout_ms(h, w, args.readout_ms, fps=args.fps)
    if args.rotation is not None:
        from ..lens import focal_from_fov
        from ..sim.rotating import RotatingCamera

        if args.lens is not None:
            from ..lens import read_lens

            lens = read_lens(args.lens).scaled(w, h)  # the principal point at the centre, fx for both axes
            path = RotatingCamera(args.rotation, lens.fx, fisheye=lens.k)
        else:
            path = RotatingCamera(args.rotation, focal_from_fov(w, args.fov))
        velocities = [path.flow_rotation[:2]]
    else:
        path = MotionPath.constant(args.velocity) if args.velocity is not None else \
            _read_path(args.path, args.fps, args.frames)
        velocities = np.diff(path.positions_px, axis=0) / np.diff(path.times_s)[:, None]
    for v in velocities:
        check_plausible(Velocity(float(v[0]), float(v[1])), timing)

    if args.truth is not None and Path(args.truth).resolve() == Path(args.output).resolve():
        raise InputError("--truth and -o name the same output: give the global-shutter frames another name")

    def sink(spec):
        if spec is None:
            return None
        if Path(spec).suffix.lower() in IMAGE_EXTS and "%" not in str(spec):
            if args.frames == 1:
                return _ImageSink([Path(spec)], args.input, args.force)
            raise InputError(f"{spec}: one image name for {args.frames} frames: give a pattern with the frame "
                             "number (e.g. rs_%02d.png), a folder or a video file (.mp4, .mkv, .mov)")
        if is_video_name(spec):
            check_output(spec, [args.input], force=args.force)
            return VideoWriter(spec, None, crf=args.crf, fps=args.fps, replace=args.force)
        if "%" in str(spec):
            return _ImageSink(_pattern_paths(spec, args.frames), args.input, args.force)
        return SequenceWriter(spec, force=args.force)

    sinks = [sink(args.output), sink(args.truth)]
    if args.rotation is None:
        _warn_if_the_scene_runs_out(source, (w, h), path, timing, args.frames, args.fps)
    if args.size and (w % 2 or h % 2) and is_video_name(args.output):
        print(f"note: {w}x{h} is padded to {w + w % 2}x{h + h % 2} in the video (4:2:0 encoders need even sizes)",
              file=sys.stderr)
    try:
        for i, frames in enumerate(render_clip(source, path, timing, args.frames)):
            for s, img in zip(sinks, frames):
                if s is not None:
                    s.write(RgbFrame(img, i / args.fps, i))
        for s in sinks:
            if s is not None:
                s.close(ok=True)
    except BaseException:
        for s in sinks:
            if s is not None:
                s.close(ok=False)
        raise
    print(f"wrote {args.frames} rolling-shutter frames to {args.output}"
          + (f" and their global-shutter truth (middle-row instant) to {args.truth}" if args.truth else ""))
    return 0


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


class _ImageSink:
    """Frames to the names of a printf pattern (each written atomically)."""

    def __init__(self, paths, source, force):
        self.made = []  # folders made for the frames (removed again, if left empty, when the run fails)
        for d in sorted({p.parent for p in paths}):
            missing = [a for a in [d, *d.parents] if not a.exists()]
            d.mkdir(parents=True, exist_ok=True)
            self.made += missing
        for p in paths:
            check_output(p, [source], force=force)
        self.paths, self.force, self.written = paths, force, []

    def write(self, frame) -> None:
        write_image(self.paths[frame.pts], frame.image, replace=self.force)
        self.written.append(self.paths[frame.pts])

    def close(self, ok: bool = True) -> None:
        if not ok:  # interrupted or failed: no partial set of frames is left, nor the folders made for it
            for p in self.written:
                p.unlink(missing_ok=True)
            for d in self.made:  # deepest first
                if d.is_dir() and not any(d.iterdir()):
                    d.rmdir()


def cmd_readout(args: argparse.Namespace) -> int:
    from ..readout.measure import measure_readout

    if args.frames < 4:
        raise InputError(f"--frames {args.frames}: the readout needs at least 4 frames")
    if not is_sequence(args.input) and not Path(args.input).exists():
        raise InputError(f"{args.input}: no such file")
    if not (is_sequence(args.input) or is_video_file(args.input)):
        raise InputError(f"{args.input}: not a video file or image sequence (the readout is measured from motion "
                         "over time)")
    est, rate = measure_readout(args.input, scan=args.scan, fps=args.fps, max_frames=args.frames, fov_deg=args.fov)
    if args.json:
        print(json.dumps(est.to_json(rate, args.scan)))
        return 0 if est.observable else 1
    if est.observable:
        print(f"readout: {est.readout_fraction:.2f} of the frame period (+- {est.uncertainty_fraction:.2f}), "
              f"{est.readout_fraction / rate * 1e3:.2f} ms at {rate:g} fps, from {est.frames_used} frames")
        fps = f" --fps {args.fps:g}" if args.fps else ""
        print(f"use it with: rsfix correct {args.input} -o OUTPUT --readout-fraction {est.readout_fraction:.2f}{fps}")
        return 0
    print(f"readout not observable from {est.frames_used} frames: {est.reason}")
    return 1


def cmd_demo(args: argparse.Namespace) -> int:
    from ..sim.demo import run_demo

    r = run_demo(args.output, force=args.force)
    print("rsfix demo: sample photo (NASA astronaut, public domain) moving with known velocity,")
    print("rendered with an exact rolling shutter (30 fps, readout 0.9 of the frame), then corrected.")
    print(f"  true velocity      {_fmt(r.true_velocity_px_s)} px/s   displacement "
          f"{_fmt(r.true_displacement_px)} px/frame")
    print(f"  estimated velocity {_fmt(r.estimated_velocity_px_s)} px/s   displacement "
          f"{_fmt(r.estimated_displacement_px)} px/frame")
    print(f"  PSNR against the global-shutter truth: {r.psnr_raw_db:.2f} dB uncorrected -> "
          f"{r.psnr_corrected_db:.2f} dB corrected ({r.psnr_corrected_db - r.psnr_raw_db:+.2f} dB)")
    print(f"  wrote {', '.join(p.name for p in r.files)} to {Path(args.output).resolve()}")
    return 0
