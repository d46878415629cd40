"""``rsfix eval``: correction quality on real rolling-shutter pairs and sequences with ground truth."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ..errors import InputError, RsfixError
from ..evaluate.pairs import (
    MODEL_FIELDS,
    evaluate_sequence,
    find_sequences,
    is_frame_sequence,
    summarise,
)
from ..image.dtype import to_rgb8
from ..image.io import check_image_extension, write_image
from ..image.outputs import check_output
from ..options import MODELS, QUALITIES, TRAJECTORIES, CorrectionSettings, Trajectory, WarpOptions
from ..report.draw import side_by_side
from .args import add_interp_option, check_report, table_vector
from .flags import worded

__all__ = ["add_parser", "cmd_eval"]


#: ``rsfix eval --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
Evaluate on folders of real rolling-shutter pairs: each sequence subfolder holds rs_0.png, rs_1.png and a
global-shutter truth gs_1.png or gs_1_m.png (middle scanline) and/or gs_1_f.png (first scanline). rs_1 is corrected
with the motion between rs_0 and rs_1. A folder of three or more frames (rs_0.png, rs_1.png, rs_2.png, ... with
truths gs_K.png / gs_K_m.png / gs_K_f.png for some frames K) is corrected as a video, each frame with both
neighbours, and every frame with a truth scored. PSNR and SSIM of uncorrected and corrected against each truth are
printed per sequence and as a mean, over the whole image or, where a gs_..._mask.png lies beside the truth, over its
white pixels. Sequences that cannot be read are named and skipped; the exit code is then 1. Give a dataset's folder
(of sequence folders) or one sequence. Example: rsfix eval ../shared/data/rs-pairs/fastec --readout-fraction 1.0
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix eval``'s parser to the top-level parser's subparsers ``sub``."""
    e = sub.add_parser("eval", help="measure correction quality on real RS pairs with ground truth",
                       description=DESCRIPTION)
    e.set_defaults(func=cmd_eval)
    e.add_argument("dir", metavar="DIR", help="folder of sequence folders (or one sequence folder)")
    e.add_argument("--readout-fraction", type=float, required=True, metavar="R",
                   help="readout time / frame interval of the RS frames (about 1.0 for Fastec-RS and Carla-RS)")
    e.add_argument("--model", choices=("both",) + MODELS, default="both",
                   help="the models run and scored: global: only the paper's one-velocity model (and its "
                        "motion); dense: only the per-pixel velocity from optical flow (no global model, no motion "
                        "column); auto: one velocity where one fits the frame's flow, per pixel where it does not "
                        "(the note says which); both (default): global and dense, side by side")
    e.add_argument("--quality", choices=QUALITIES, default="best",
                   help="dense flow quality (default best; see rsfix correct --help)")
    e.add_argument("--trajectory", choices=TRAJECTORIES, default="auto",
                   help="auto (default, as rsfix correct's: on pairs the global model constant and the dense model "
                        "rigid; on sequence folders of three or more frames the global model's per-frame choice and "
                        "the dense model's accelerating, rigid at their ends); constant; rigid (dense model); "
                        "accelerating (sequence folders of three or more frames); rigid+accelerating (dense model: "
                        "accelerating where a frame has both neighbours, else rigid: auto's dense model); path "
                        "(global model: add --model global); see rsfix correct --help")
    e.add_argument("--fov", type=float, metavar="DEG",
                   help="horizontal field of view of the lens, for --trajectory rigid and rigid+accelerating "
                        "(see rsfix correct --help)")
    add_interp_option(e, "the warp's interpolation")
    e.add_argument("--json", action="store_true", help="print the results as JSON, with each correction's sharpness "
                                                       "kept against the truth and its share of torn blocks")
    e.add_argument("--sheet", metavar="FILE", help="write a contact sheet: RS | each model's correction (global, "
                                                    "dense) | truth | difference")
    e.add_argument("--report", metavar="FILE.html", help="write a self-contained HTML report: the table and each "
                                                       "sequence's RS | each model's correction | truth (needs "
                                                       "matplotlib: pip install matplotlib)")
    e.add_argument("--force", action="store_true", help="overwrite the sheet and report files")
    return e


def _diff(a, b) -> np.ndarray:
    return np.clip(np.abs(to_rgb8(a).astype(np.int16) - to_rgb8(b).astype(np.int16)) * 3, 0, 255).astype(np.uint8)


def _eval_settings(args: argparse.Namespace) -> CorrectionSettings:
    if not 0 < args.readout_fraction <= 1:
        raise InputError(f"--readout-fraction {args.readout_fraction:g}: give the readout time over the frame period, "
                         "in (0, 1]")
    settings = CorrectionSettings(model="dense" if args.model == "both" else args.model, quality=args.quality,
                                  trajectory=args.trajectory, hfov_deg=args.fov, warp=WarpOptions(args.interp))
    settings.check_fov_used()
    return settings


def _asked_models(model: str) -> tuple[str, ...]:
    """The models ``--model`` runs, in the order shown."""
    return ("global", "dense") if model == "both" else (model,)


def _print_table(results, mean, models: tuple[str, ...]) -> None:
    """The per-result table and the mean: PSNR and SSIM of the RS frame and of each of ``models``; the motion
    (the global model's) with it."""
    if not results:
        return
    nw = max([10] + [len(r.name) for r in results])
    tw = max([7] + [len(r.truth) for r in results])
    motion = "global" in models
    print(f"{'sequence':{nw}s} {'truth':{tw}s}" + (f" {'motion px':>16s}" if motion else "") +
          "".join(f" {metric + ' raw':>8s}" + "".join(f" {x:>7s}" for x in models) for metric in ("PSNR", "SSIM")))

    def num(v, width: int, nd: int) -> str:
        return f" {'-' if v is None else f'{v:.{nd}f}':>{width}s}"

    def row(name, truth, shift, m):
        line = f"{name:{nw}s} {truth:{tw}s}" + (f" {shift:>16s}" if motion else "")
        for raw, col, nd in (("psnr_raw", 1, 2), ("ssim_raw", 2, 3)):  # col: the field in MODEL_FIELDS
            line += num(m[raw], 8, nd) + "".join(num(m[MODEL_FIELDS[x][col]], 7, nd) for x in models)
        return line

    for r in results:
        print(row(r.name, r.truth, table_vector(r.displacement_px), r.to_json()) + (f"  {r.note}" if r.note else ""))
    print(row("mean", "", "", mean))


def _write_sheet(path, results, force: bool) -> None:
    """RS | each model's correction (global, dense) | truth | difference of the last one, a row per result."""
    rows = []
    for r in results:
        im, fields = r.images, [MODEL_FIELDS[m] for m in r.models]
        panels = [im["rs"]] + [im[key] for key, _, _ in fields] + [im["truth"], _diff(im[fields[-1][0]], im["truth"])]
        labels = [f"{r.name} RS {r.psnr_raw:.2f} dB"] + \
            [f"{m} {getattr(r, p):.2f} dB" + (" (no motion: as RS)" if m == "global" and r.displacement_px is None
                                              else "") for m, (_, p, _) in zip(r.models, fields)] + \
            [f"truth {r.truth}", f"|{r.models[-1]} - truth| x3"]
        rows.append(side_by_side(panels, labels, height=200))
    width = max(x.shape[1] for x in rows)
    rows = [np.pad(x, ((0, 4), (0, width - x.shape[1]), (0, 0)), constant_values=255) for x in rows]
    write_image(path, np.vstack(rows), replace=force)


def cmd_eval(args: argparse.Namespace) -> int:
    """Score the corrections of every sequence under DIR; exit 1 if any could not be evaluated."""
    settings, models = _eval_settings(args), _asked_models(args.model)
    if args.sheet:
        check_output(args.sheet, force=args.force)
        check_image_extension(args.sheet)
    if args.report:
        check_report(args, [], [args.sheet])
    seqs = find_sequences(args.dir)
    if Trajectory(args.trajectory).needs_both_neighbours and seqs and not any(map(is_frame_sequence, seqs)):
        raise InputError(f"--trajectory {args.trajectory} needs the frames around each one: {args.dir} holds pairs "
                         "only (rs_0, rs_1); give it sequences of three or more frames, or use constant, auto or "
                         "rigid")
    results, failures = [], []
    for s in seqs:
        try:
            results += evaluate_sequence(s, args.readout_fraction, settings, dense="dense" in models,
                                         global_model="global" in models, keep_images=bool(args.sheet or args.report),
                                         auto="auto" in models)
        except RsfixError as e:
            failures.append(str(e))
            print(f"rsfix eval: error: {worded(e)}", file=sys.stderr)
    mean = summarise(results)
    if args.json:
        doc = {"readout_fraction": args.readout_fraction, "model": args.model,
               "quality": args.quality if args.model != "global" else None,  # the dense model's flow
               "trajectory": args.trajectory, "fov_deg": args.fov, "interp": args.interp}
        print(json.dumps({"settings": doc, "sequences": [r.to_json() for r in results], "mean": mean,
                          "failed": failures}))
    else:
        _print_table(results, mean, models)
    if args.sheet and results:
        _write_sheet(args.sheet, results, args.force)
        if not args.json:
            print(f"wrote {args.sheet}")
    if args.report and results:
        from ..report.build import eval_report

        about = {"command": getattr(args, "command_line", ""), "folder": args.dir,
                 "readout fraction": args.readout_fraction, "model": args.model, "quality": args.quality,
                 "trajectory": args.trajectory, "interpolation": args.interp}
        eval_report(args.report, results, mean, about, replace=args.force)
        if not args.json:
            print(f"wrote {args.report}")
    if failures:
        raise InputError(f"{len(failures)} of {len(seqs)} sequences could not be evaluated (see above)")
    return 0
