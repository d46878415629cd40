"""``rsfix demo``: the whole pipeline on the built-in sample photo, with known motion."""

from __future__ import annotations

import argparse
from pathlib import Path

from .args import fmt_vector

__all__ = ["add_parser", "cmd_demo"]


#: ``rsfix demo --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
Simulate rolling shutter on the built-in sample photograph with known motion, detect the motion, correct, and write
before/after images to DIR (rs_0.png, rs_1.png, corrected.png, truth.png, compare.png; replaced only with --force).
Prints true vs estimated motion and the PSNR gain.
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix demo``'s parser to the top-level parser's subparsers ``sub``."""
    d = sub.add_parser("demo", help="run the whole pipeline on the built-in sample photo", description=DESCRIPTION)
    d.set_defaults(func=cmd_demo)
    d.add_argument("-o", "--output", default="rsfix-demo", metavar="DIR",
                   help="folder to write to (default rsfix-demo)")
    d.add_argument("--force", action="store_true", help="replace the pictures of an earlier run")
    return d


def cmd_demo(args: argparse.Namespace) -> int:
    """Simulate, detect and correct the sample photo; print true vs estimated motion and the gain."""
    from ..sim.demo import run_demo

    r = run_demo(args.output, force=args.force)
    print("rsfix demo: sample photo (NASA astronaut, public domain) moving with known velocity,")
    print("rendered with an exact rolling shutter (30 fps, readout 0.9 of the frame), then corrected.")
    print(f"  true velocity      {fmt_vector(r.true_velocity_px_s)} px/s   displacement "
          f"{fmt_vector(r.true_displacement_px)} px/frame")
    print(f"  estimated velocity {fmt_vector(r.estimated_velocity_px_s)} px/s   displacement "
          f"{fmt_vector(r.estimated_displacement_px)} px/frame")
    print(f"  PSNR against the global-shutter truth: {r.psnr_raw_db:.2f} dB uncorrected -> "
          f"{r.psnr_corrected_db:.2f} dB corrected ({r.psnr_corrected_db - r.psnr_raw_db:+.2f} dB)")
    print(f"  wrote {', '.join(p.name for p in r.files)} to {Path(args.output).resolve()}")
    return 0
