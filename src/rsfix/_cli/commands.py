"""The subcommands: each reads files, calls the library, writes files and prints."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..correct import apply_correction, plan_correction, velocity_from_preview
from ..draw import draw_motion, side_by_side
from ..errors import InputError, NoReliableMotion, RsfixError
from ..imageio import check_output, read_image, write_image
from ..motion import estimate_motion
from ..simulate import MotionPath, render_frame
from ..timing import SensorTiming
from .args import timing_from_args


def _motion_options(args: argparse.Namespace) -> dict:
    return {"method": args.method, "grid": args.grid, "template": args.template, "search": args.search}


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def cmd_motion(args: argparse.Namespace) -> int:
    if args.plot:
        check_output(args.plot, [args.prev, args.curr], force=args.force)
    prev = read_image(args.prev)
    curr = read_image(args.curr)
    est = estimate_motion(prev, curr, **_motion_options(args))
    if args.plot:
        write_image(args.plot, draw_motion(prev, est))
    if args.json:
        print(json.dumps(est.to_json()))
    else:
        print(f"method: {est.method}")
        for i, (v, ok, w) in enumerate(zip(est.local_px, est.valid, est.windows)):
            print(f"  window {i:2d} at ({w[0]:4d}, {w[1]:4d}) {w[2]}x{w[3]}: {_fmt(v)} {'valid' if ok else 'rejected'}")
        if est.global_px is not None:
            print(f"global motion (dx, dy): {_fmt(est.global_px)} px/frame")
    if est.global_px is None:
        raise NoReliableMotion(f"no reliable motion: {est.reason}")
    return 0


def _preview_timing(args, timing: SensorTiming, shape) -> SensorTiming:
    ph, pw = shape[:2]
    if args.fps is None:
        raise RsfixError("--preview needs --fps (the preview frame rate) to turn displacement into velocity")
    if args.preview_readout_ms is not None:
        return SensorTiming.from_readout_ms(ph, pw, args.preview_readout_ms, fps=args.fps)
    return timing.rescaled(ph, pw)


def cmd_correct(args: argparse.Namespace) -> int:
    inputs = [args.input] + list(args.preview or [])
    out_path = check_output(args.output, inputs, force=args.force)
    if args.compare:
        check_output(args.compare, inputs + [args.output], force=args.force)
    image = read_image(args.input)
    h, w = image.shape[:2]
    timing = timing_from_args(args, h, w)
    motion = None
    if args.preview:
        prev = read_image(args.preview[0])
        curr = read_image(args.preview[1])
        if prev.shape != curr.shape:
            raise InputError(f"preview frames {args.preview[0]} ({prev.shape[1]}x{prev.shape[0]}) and "
                             f"{args.preview[1]} ({curr.shape[1]}x{curr.shape[0]}) differ in size: "
                             "give two frames of the same stream")
        ptiming = _preview_timing(args, timing, prev.shape)
        velocity, motion = velocity_from_preview(prev, curr, ptiming, (w, h), exact=args.scaler == "exact",
                                                 **_motion_options(args))
    else:
        velocity = args.velocity
    corr = plan_correction(velocity, timing, anchor=args.anchor, model=args.model)
    fixed = apply_correction(image, corr, interp=args.interp, border=args.border)
    write_image(out_path, fixed)
    if args.compare:
        write_image(args.compare, side_by_side([image, fixed], ["before", "after"]))
    if args.json:
        doc = corr.to_json()
        if motion is not None:
            doc["motion"] = motion.to_json()
        print(json.dumps(doc))
    else:
        v = corr.velocity
        if motion is not None:
            print(f"preview motion: {_fmt(motion.global_px)} px/frame")
        print(f"velocity: {_fmt((v.vx_px_s, v.vy_px_s))} px/s{' (clamped to the sensor limits)' if v.clamped else ''}")
        print(f"row time: {corr.row_time_s * 1e6:.3f} us, anchor row {corr.anchor_row:g}")
        print(f"wrote {out_path}")
    return 0


def _pattern_paths(pattern: str, n: int) -> list[Path]:
    try:
        names = [pattern % i for i in range(n)]
    except (TypeError, ValueError):
        raise InputError(f"output pattern {pattern!r} needs one printf field for the frame number, e.g. rs_%02d.png") \
            from None
    if n > 1 and len(set(names)) != n:
        raise InputError(f"output pattern {pattern!r} gives the same name to every frame: add a field like %02d")
    return [Path(s) for s in names]


def cmd_simulate(args: argparse.Namespace) -> int:
    if args.frames < 1:
        raise InputError(f"--frames must be at least 1, got {args.frames}")
    source = read_image(args.input)
    w, h = args.size if args.size else (source.shape[1], source.shape[0])
    timing = SensorTiming.from_readout_ms(h, w, args.readout_ms, fps=args.fps)
    outs = _pattern_paths(args.output, args.frames)
    truths = _pattern_paths(args.truth, args.frames) if args.truth else []
    for p in outs + truths:
        p.parent.mkdir(parents=True, exist_ok=True)
        check_output(p, [args.input], force=args.force)
    path = MotionPath.constant(args.velocity)
    anchor = (h - 1) / 2.0
    for i, p in enumerate(outs):
        t0 = i / args.fps
        write_image(p, render_frame(source, path, frame_time_s=t0, row_time_s=timing.row_time_s, size=(w, h)))
        if truths:
            write_image(truths[i], render_frame(source, path, frame_time_s=t0 + anchor * timing.row_time_s,
                                                row_time_s=0.0, size=(w, h)))
    print(f"wrote {len(outs)} rolling-shutter frames {outs[0]} .. {outs[-1]}"
          + (f" and global-shutter truth {truths[0]} .. {truths[-1]}" if truths else ""))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from ..demo import run_demo

    r = run_demo(args.output)
    print("rsfix demo: sample photo (NASA astronaut, public domain) moving with known velocity,")
    print("rendered with an exact rolling shutter (30 fps, readout 0.9 of the frame), then corrected.")
    print(f"  true velocity      {_fmt(r.true_velocity_px_s)} px/s   displacement {_fmt(r.true_displacement_px)} px/frame")
    print(f"  estimated velocity {_fmt(r.estimated_velocity_px_s)} px/s   displacement "
          f"{_fmt(r.estimated_displacement_px)} px/frame")
    print(f"  PSNR against the global-shutter truth: {r.psnr_raw_db:.2f} dB uncorrected -> "
          f"{r.psnr_corrected_db:.2f} dB corrected ({r.psnr_corrected_db - r.psnr_raw_db:+.2f} dB)")
    print(f"  wrote {', '.join(p.name for p in r.files)} to {Path(args.output).resolve()}")
    return 0
