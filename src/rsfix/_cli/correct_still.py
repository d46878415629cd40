"""``rsfix correct`` on a still image: motion from two preview frames or given, one correction, the files written."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..image.io import jpeg_exif, read_image, write_image
from ..image.outputs import check_output
from ..media.probe import is_still_image, why_not_video
from ..report.draw import side_by_side
from ..still import Preview, StillResult, correct_still
from .args import check_report, correction_settings, fmt_vector
from .camera import ResolvedTiming, readout_doc, resolve_timing, with_camera

__all__ = ["StillCorrected", "correct_still_input"]


@dataclass(frozen=True)
class StillCorrected:
    """A still through ``rsfix correct``: the library's result, where its timing came from and the files written
    (OUTPUT, then ``--compare`` and ``--report`` where given)."""

    result: StillResult
    timing: ResolvedTiming
    written: tuple[str, ...]

    frames = 1

    @property
    def readout_ms(self) -> float:
        return self.result.timing.readout_s * 1e3

    @property
    def readout_source(self) -> str:
        return str(self.timing.source)

    def to_json(self) -> dict:
        """The ``--json`` document."""
        return {**self.result.to_json(), **readout_doc(self.result.timing, self.timing)}

    def lines(self) -> list[str]:
        """What is printed without ``--json``."""
        return _still_lines(self.result) + [f"wrote {p}" for p in self.written]

    def warnings(self) -> list[str]:
        """What is said on stderr once the result is printed (nothing, for a still)."""
        return []


def _still_lines(r: StillResult) -> list[str]:
    """What ``rsfix correct`` prints about a still."""
    if r.correction is None:
        chosen = "" if r.flow is None or r.settings.model != "auto" else (
            f"; auto: {'one velocity fits' if r.flow.model == 'global' else 'one velocity does not fit'} "
            f"({100 * r.flow.departing_share:.1f} % of pixels depart)")
        used = "constant: the preview's flow on another image" if r.flow is None else r.flow.trajectory
        lines = [f"dense correction ({r.settings.quality} flow on the preview frames{chosen}; trajectory {used})"]
    else:
        v, c = r.correction.velocity, r.correction
        lines = [f"velocity: {fmt_vector((v.vx_px_s, v.vy_px_s))} px/s"
                 + (" (clamped to the sensor limits)" if v.clamped else ""),
                 f"row time: {c.row_time_s * 1e6:.3f} us, anchor row {c.anchor_row:g}"]
        if r.rotation is not None:  # the velocity is then the field's at the centre
            f = r.rotation.focal_px
            lines.append(f"rotation: roll {np.degrees(r.rotation.roll_rad_s):.2f} deg/s"
                         + ("" if f is None else f", focal length {f:.0f} px")
                         + (", through the lens" if r.rotation.lens is not None else ""))
    if r.motion is not None:
        lines.insert(0, f"preview motion: {fmt_vector(r.motion.global_px)} px/frame")
    if r.zoom != 1.0:
        lines.append(f"zoom {r.zoom:.4f}")
    elif r.correction is not None and r.settings.warp.border != "constant":
        need = r.covering_zoom()
        if need > 1.002:  # the border policy invents what the still never saw there
            lines.append(f"note: the correction leaves the edges undefined (filled by --border "
                         f"{r.settings.warp.border}); --zoom auto ({need:.3f}) crops them off")
    return lines


def _check_still(path: Path) -> None:
    """Refuse a file that is neither a still OpenCV reads nor a video, saying why."""
    with open(path, "rb") as f:
        gif = f.read(4) == b"GIF8"
    if gif or is_still_image(path):
        return
    raise InputError(f"{path}: not a readable image or video: {why_not_video(path)}")


def _refuse_video_options(args: argparse.Namespace) -> None:
    """Refuse INPUT that is no still, and the options that are for video."""
    if not Path(args.input).exists():
        raise InputError(f"{args.input}: no such file")
    if Path(args.input).is_dir():
        raise InputError(f"{args.input}: a folder without images (a sequence needs image files)")
    _check_still(Path(args.input))
    if getattr(args, "horizon_lock", False):
        raise InputError("--horizon-lock levels a video along its gyro: INPUT is a still image")
    if args.stabilize is not None or args.stabilize_path:
        raise InputError("--stabilize smooths the camera's path over a video's frames: give a video or an image "
                         "sequence")
    if args.frames is not None or args.duration is not None:
        raise InputError(f"--{'frames' if args.frames is not None else 'duration'} stops a video: INPUT is a still "
                         "image")
    if args.max_crop is not None or args.latency is not None:
        raise InputError(f"--{'max-crop' if args.max_crop is not None else 'latency'} is for video: INPUT is a still "
                         "image")


def _refuse_without_motion(args: argparse.Namespace) -> None:
    """Refuse a still whose motion is neither measured (``--preview``) nor given as the model needs it."""
    if not args.preview and args.velocity is not None and args.model in ("dense", "auto"):
        raise InputError("the dense model measures a velocity per pixel from preview frames: give --preview PREV "
                         "CURR --fps F instead of --velocity, or keep --velocity with the global model (leave out "
                         "--model dense)")
    if not args.preview and (args.velocity is None or args.model in ("dense", "auto")):
        raise InputError("a still image needs its motion: give --preview PREV CURR --fps F"
                         + ("" if args.model in ("dense", "auto") else ", or --velocity VX,VY")
                         + (" (--model dense measures a velocity per pixel)" if args.model in ("dense", "auto") else ""))


def _check_outputs(args: argparse.Namespace) -> Path:
    """Refuse, before any work, outputs that clash with the inputs or each other; OUTPUT's path."""
    inputs = [args.input] + list(args.preview or [])
    out_path = check_output(args.output, inputs, force=args.force)
    if args.compare:
        check_output(args.compare, inputs, force=args.force, outputs=[args.output])
    check_report(args, inputs, [args.output, args.compare])
    if args.motion_log:
        raise InputError("--motion-log is for video (per-frame motion); for a still, --json prints its motion")
    return out_path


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


def _write(args: argparse.Namespace, out_path: Path, original: np.ndarray, r: StillResult) -> None:
    """OUTPUT (with the input's EXIF where it is a JPEG) and the ``--compare`` picture."""
    exif = jpeg_exif(args.input)  # a phone's orientation tag: without it the still shows sideways
    write_image(out_path, r.image, replace=args.force, exif=exif)
    if exif and out_path.suffix.lower() not in (".jpg", ".jpeg"):
        print(f"note: the input's EXIF metadata (orientation, camera) is kept in JPEG output only, not "
              f"{out_path.suffix}; a viewer shows {out_path.name} as it was stored", file=sys.stderr)
    if args.compare:
        write_image(args.compare, side_by_side([original, r.image], ["before", "after"]), replace=args.force)


def correct_still_input(args: argparse.Namespace) -> StillCorrected:
    """Correct the still INPUT as the options say and write OUTPUT (and ``--compare``, ``--report``)."""
    _refuse_video_options(args)
    settings = correction_settings(args)
    _refuse_without_motion(args)
    out_path = _check_outputs(args)
    original = read_image(args.input)
    timing = resolve_timing(args, original.shape[1], original.shape[0], args.fps)
    preview = _preview(args, original)
    r = correct_still(original, timing.spec, with_camera(settings, args, timing), velocity=args.velocity,
                      preview=preview)
    shape_note = _preview_shape_note(preview, original)
    if shape_note:  # said once the correction has worked (a failure is one line)
        print(shape_note, file=sys.stderr)
    _write(args, out_path, original, r)
    if args.report:
        from ..report.build import ReportRun, still_report

        still_report(args.report, ReportRun(args.input, args.output, getattr(args, "command_line", ""),
                                        timing.describe()),
                     original=original, result=r, preview=None if preview is None else preview.prev, replace=args.force)
    return StillCorrected(r, timing, tuple(str(p) for p in (out_path, args.compare, args.report) if p))
