"""The reports of ``rsfix correct`` (video and stills) and ``rsfix eval``."""

from __future__ import annotations

import os
from dataclasses import dataclass
from itertools import islice

import numpy as np

from ..evaluate.pairs import MODEL_FIELDS
from ..image.dtype import to_rgb8
from .charts import gyro_chart, motion_chart, path_chart, require_matplotlib
from .draw import draw_motion, side_by_side
from .page import Page

__all__ = ["ReportRun", "video_report", "still_report", "eval_report", "require_matplotlib"]

#: Frames shown before and after in a video's report.
SHOWN = 3


@dataclass(frozen=True)
class ReportRun:
    """What a correction's report is of: its input and output (as given), the command line that ran (the summary's
    first line, when given), where the readout came from (beside the readout, when given) and the notes the run
    said (a section of their own)."""

    source: str | os.PathLike
    output: str | os.PathLike
    command: str = ""
    readout_source: str = ""
    notes: tuple[str, ...] = ()  # what the run said beside its result: warnings, streams dropped, the gyro

    def summary(self) -> dict:
        """The summary's first rows: the command, the input and the output."""
        return {**({"command": self.command} if self.command else {}), "input": self.source, "output": self.output}


def _frames_at(spec, indices: set[int], fps: float | None) -> dict:
    """RGB pictures of the frames ``indices`` of a video or sequence, as stored."""
    from ..media.source import open_source

    out = {}
    with open_source(spec, fps=fps or 30.0) as src:
        for k, f in enumerate(islice(src.frames(), max(indices) + 1 if indices else 0)):
            if k in indices:
                out[k] = f.to_rgb() if hasattr(f, "to_rgb") else f.image
    return out


def _largest(motions, n: int) -> list[int]:
    """The frames with the largest correction (speed), in order of time."""
    valid = [m for m in motions if m.valid]
    return sorted(m.index for m in sorted(valid, key=lambda m: -np.hypot(*m.velocity_px_s))[:n])


def _zoom_text(rep, settings) -> str:
    """The zoom the clip was written with: fixed, or per frame (``--zoom dynamic``: its mean and range)."""
    zooms = [m.zoom for m in rep.motions if getattr(m, "zoom", None) is not None]
    if settings.zoom != "dynamic" or not zooms:
        return f"{rep.zoom:.3f}"
    return f"dynamic: {min(zooms):.3f} to {max(zooms):.3f}, mean {sum(zooms) / len(zooms):.3f}"


def _gyro_section(page: Page, sync) -> None:
    """The gyro's sync: what it found and the chart of gyro-predicted beside measured band motion, or why it
    could not be synchronised."""
    page.heading("Gyro synchronisation")
    if not sync.synced:
        page.text(f"cannot synchronise: {sync.reason}", note=True)
        return
    doc = sync.to_json()
    page.summary({"offset (video minus gyro time)": f"{doc['offset_ms']:.2f} ms (+- {doc['offset_uncertainty_ms']:.2f})",
                  "IMU axes": doc["axes"], "focal length": f"{sync.focal_px:.0f} px",
                  "readout": "not observable" if sync.readout_fraction is None else
                  f"{sync.readout_fraction:.3f} of the frame period (+- {sync.readout_sigma:.3f})",
                  "match": f"R^2 {sync.match:.3f}, {sync.residual_px:.2f} px rms left over {sync.pairs} frame pairs"})
    if sync.readout_note:
        page.text(sync.readout_note, note=True)
    if sync.check is not None:
        page.image(gyro_chart(sync.check), "gyro-predicted and measured band motion")


def video_report(path, run: ReportRun, *, rep, settings, replace: bool = False, gyro_sync=None) -> None:
    """A video's report: summary, the motion chart (and the stabilised path), the gyro's sync (``gyro_sync``: a
    :class:`rsfix.gyro.sync.GyroSync`, where the clip has a gyro), the per-frame table, and the frames with the
    largest correction before and after."""
    page = Page(f"rsfix: {run.source}")
    models = ", ".join(f"{k} {v}" for k, v in sorted(rep.frames_corrected_by.items()))
    page.summary({**run.summary(), "frames": rep.frames, "time taken": f"{rep.seconds:.1f} s",
                  "model": settings.model, "trajectory": f"{settings.trajectory} (frames: {models})",
                  "readout": f"{rep.readout_ms:.2f} ms ({run.readout_source})" if rep.readout_ms else "-",
                  "zoom": _zoom_text(rep, settings),
                  "stabilised": ("no" if not settings.stabilize else
                                 f"L1 path (crop at most {100 * (1 - 1 / settings.crop_zoom):.3g} %)"
                                 if settings.stabilize_path == "l1" else f"{rep.stabilize_s or settings.stabilize:.3g} s")
                  + ("" if rep.shake_removed is None else f", {100 * rep.shake_removed:.0f} % of the shake above 2 Hz "
                     "removed"),
                  "sharpness kept": "-" if not rep.sharpness_kept else (
                      f"{rep.sharpness_kept['mean']:.2f} on average, {rep.sharpness_kept['min']:.2f} at least "
                      f"({rep.sharpness_kept['frames']} frames)"),
                  "uncorrected frames": rep.uncorrected, "cuts (new shots at)": ", ".join(map(str, rep.cuts)) or "none",
                  "encoded": f"{rep.codec or 'image sequence'} {rep.pix_fmt}".strip()})
    if run.notes:
        page.heading("Notes")
        for n in run.notes:
            page.text(n, note=True)
    page.heading("Motion")
    page.image(motion_chart(rep.motions), "velocity and acceleration per frame")
    if settings.stabilize and rep.motions and rep.motions[0].camera_px is not None:
        page.image(path_chart(rep.motions), "measured and smoothed camera path")
    if gyro_sync is not None:
        _gyro_section(page, gyro_sync)
    page.heading("Before and after (the frames with the largest correction)")
    shown = _largest(rep.motions, SHOWN)
    before, after = _frames_at(run.source, set(shown), None), _frames_at(run.output, set(shown), None)
    for k in shown:
        if k in before and k in after and before[k].shape == after[k].shape:
            m = rep.motions[k]
            page.compare(before[k], after[k], f"frame {k} at {m.time_s:.2f} s, velocity "
                                              f"({m.velocity_px_s[0]:.0f}, {m.velocity_px_s[1]:.0f}) px/s")
            a, b = to_rgb8(after[k]).astype(np.int32), to_rgb8(before[k]).astype(np.int32)
            page.image(np.clip(np.abs(a - b).max(axis=2) * 4, 0, 255).astype(np.uint8),
                       f"frame {k}", caption=f"frame {k}: where the correction moved the picture, |after - before| x4")
    page.heading("Every frame")
    page.table(["frame", "time s", "vx px/s", "vy px/s", "ax px/s²", "ay px/s²", "model", "valid", "new shot"],
               [[m.index, m.time_s, m.velocity_px_s[0], m.velocity_px_s[1], m.acceleration_px_s2[0],
                 m.acceleration_px_s2[1], m.corrected_by, m.valid, m.shot_start] for m in rep.motions], scroll=True)
    page.write(path, replace=replace)


def still_report(path, run: ReportRun, *, original, result, preview=None, replace: bool = False) -> None:
    """A still's report: summary (the velocity, the readout and where it came from, the settings), the windows'
    vectors on the preview frame (``preview``, if given), ``original`` and the corrected ``result`` side by side."""
    page = Page(f"rsfix: {run.source}")
    doc, s, t = result.to_json(), result.settings, result.timing
    v = doc.get("velocity") or doc.get("global_velocity")  # the global model's; the dense model's global vote
    page.summary({**run.summary(),
                  "model": s.model if s.model == "global" else f"{doc.get('model', s.model)} ({s.quality} flow, "
                  f"trajectory {s.trajectory}" + (", chosen by --model auto)" if s.model == "auto" else ")"),
                  "sharpness kept": "-" if doc.get("sharpness_kept") is None else f"{doc['sharpness_kept']:.2f} of the input's",
                  "flow judged unreliable": "-" if doc.get("flow_unreliable") is None else
                  f"{100 * doc['flow_unreliable']:.1f} % of pixels (filled from reliable surroundings)",
                  "velocity (px/s)": "-" if v is None else f"({v[0]:+.1f}, {v[1]:+.1f})"
                  + (" (the global vote; each pixel has its own)" if doc.get("model") == "dense" else ""),
                  "readout": f"{t.readout_s * 1e3:.2f} ms" + (f" ({run.readout_source})" if run.readout_source else "")
                  + (f" at {t.fps:g} fps" if t.fps else ""),
                  "anchor": s.anchor, "scan": s.scan, "zoom": f"{result.zoom:.3f}"})
    if result.motion is not None and preview is not None:
        page.heading("Motion vectors of the windows (green: used, red: rejected; yellow: the global motion)")
        page.image(draw_motion(preview, result.motion), "motion vectors")
    page.heading("Before and after")
    page.compare(original, result.image, "the still")
    page.write(path, replace=replace)


def eval_report(path, results, mean: dict, settings_doc: dict, *, replace: bool = False) -> None:
    """``rsfix eval``'s report: the per-sequence table (the models that ran) and each sequence's RS |
    corrected (by each model) | truth."""
    page = Page("rsfix eval")
    page.summary(settings_doc)
    models = [m for m in MODEL_FIELDS if any(m in r.models for r in results)]
    psnr, ssim = ([MODEL_FIELDS[m][col] for m in models] for col in (1, 2))
    head = ["sequence", "truth", "PSNR RS"] + [f"PSNR {m}" for m in models] + \
        ["SSIM RS"] + [f"SSIM {m}" for m in models] + ["note"]
    rows = [[r.name, r.truth] + [getattr(r, k) for k in ["psnr_raw", *psnr, "ssim_raw", *ssim]] + [r.note]
            for r in results]
    rows.append(["mean", ""] + [mean.get(k) for k in ["psnr_raw", *psnr, "ssim_raw", *ssim]] + [""])
    page.heading("Results")
    page.table(head, rows)
    for r in results:
        im = getattr(r, "images", None) or {}
        if "rs" in im:
            panels = [im["rs"]] + [im[MODEL_FIELDS[m][0]] for m in r.models] + [im["truth"]]
            page.heading(f"{r.name} ({r.truth})")
            page.image(side_by_side(panels, ["RS", *r.models, "truth"], height=240),
                       f"{r.name}: RS, corrected ({', '.join(r.models)}), truth")
    page.write(path, replace=replace)
