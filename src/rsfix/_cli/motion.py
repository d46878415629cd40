"""``rsfix motion``: the global motion between two frames and each template window's vector."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..errors import NoReliableMotion
from ..image.io import read_image, write_image
from ..image.outputs import check_output
from ..motion.consensus import MIN_GROUP
from ..motion.detector import MotionEstimate, estimate_motion
from ..report.draw import draw_motion
from .args import add_motion_options, fmt_vector, motion_options

__all__ = ["add_parser", "cmd_motion"]


#: ``rsfix motion --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
Measure the global motion between two consecutive frames and the vector of each template window. Prints dx, dy in
pixels (content at (x, y) in PREV is at (x + dx, y + dy) in CURR). Exits 1 when no window gives reliable motion.
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix motion``'s parser to the top-level parser's subparsers ``sub``."""
    m = sub.add_parser("motion", help="measure motion between two frames", description=DESCRIPTION)
    m.set_defaults(func=cmd_motion)
    m.add_argument("prev", metavar="PREV", help="earlier frame (image file)")
    m.add_argument("curr", metavar="CURR", help="later frame, same size")
    add_motion_options(m)
    m.add_argument("--json", action="store_true", help="print the result as JSON")
    m.add_argument("--plot", metavar="FILE", help="write PREV with each window and its vector drawn "
                                                  "(green valid, red rejected, yellow global); OpenCV drawing, no "
                                                  "extra package needed")
    m.add_argument("--force", action="store_true", help="overwrite the plot file")
    return m


def _window_lines(est: MotionEstimate) -> list[str]:
    """A line per template window: where it is, its vector and whether it counted (and if not, why)."""
    groups = est.to_json()["group"]
    tracked = est.tracked if est.tracked is not None else np.ones(len(est.valid), bool)
    lines = []
    for i, (v, ok, w, g, t) in enumerate(zip(est.local_px, est.valid, est.windows, groups, tracked)):
        what = "valid" if ok else f"group {g} (another motion)" if g >= 0 else \
            f"rejected: agrees with no {MIN_GROUP} windows" if t and est.method == "lk" else \
            "rejected: flat, lost, or beyond its search window or the frame" if est.method == "lk" else "rejected"
        lines.append(f"  window {i:2d} at ({w[0]:4d}, {w[1]:4d}) {w[2]}x{w[3]}: {fmt_vector(v)} {what}")
    return lines


def cmd_motion(args: argparse.Namespace) -> int:
    """Print (or plot) the motion between PREV and CURR; exit 1 without reliable motion."""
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
        for line in _window_lines(est):
            print(line)
        if est.global_px is not None:
            source = " (the whole frame's: too few windows textured enough to vote)" if est.whole_frame else ""
            print(f"global motion (dx, dy): {fmt_vector(est.global_px)} px/frame{source}")
        if args.plot:
            print(f"wrote {args.plot}")
    if est.global_px is None:
        raise NoReliableMotion(f"no reliable motion: {est.reason} (--plot FILE draws each window's vector; where "
                               "depth or moving objects break one motion, rsfix correct --model dense corrects per "
                               "pixel; frames that barely overlap or have no texture show no motion to measure)")
    return 0
