"""``rsfix bench paper``: the paper's experiment (Table I, Fig. 9) on exact simulation."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..image.io import write_image
from ..image.outputs import check_output
from ..options import ENGINES
from ..report.draw import line_chart
from .args import table_vector as _v

__all__ = ["add_parser", "cmd_bench_paper"]


#: ``rsfix bench --help``'s description (argparse wraps it to the terminal).
DESCRIPTION = """\
Benchmarks with ground truth. 'rsfix bench paper' reproduces the paper's Section V experiment on exact simulation
(Table I and Fig. 9).
"""

#: ``rsfix bench paper --help``'s description (argparse wraps it to the terminal).
PAPER_DESCRIPTION = """\
Ten 320x240 frames of the shipped photo under the paper's accelerating motion path, rendered with an exact rolling
shutter; global motion from frame 0 to each later frame by the proposed detector and by exhaustive SSD search, with
times and ground truth. Takes about 10 s (the direct exhaustive search dominates).
"""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``rsfix bench``'s parser to the top-level parser's subparsers ``sub``."""
    b = sub.add_parser("bench", help="reproduce the paper's experiment", description=DESCRIPTION)
    bsub = b.add_subparsers(dest="bench", metavar="NAME", required=True)
    p = bsub.add_parser("paper", help="the paper's Table I and Fig. 9", description=PAPER_DESCRIPTION)
    p.set_defaults(func=cmd_bench_paper)
    p.add_argument("--json", action="store_true", help="print frames, truth, results and seconds as JSON")
    p.add_argument("--plot", metavar="FILE", help="write a PNG like the paper's Fig. 9 (x and y per frame); "
                                                  "drawn with OpenCV, no extra package needed")
    p.add_argument("--engine", choices=ENGINES[::-1], default="direct",
                   help="exhaustive search engine: direct (term by term, the paper's; default) or opencv "
                        "(cv2.matchTemplate, same result, much faster)")
    p.add_argument("--force", action="store_true", help="overwrite the plot file")
    return b


def cmd_bench_paper(args: argparse.Namespace) -> int:
    """Run a benchmark with ground truth (``rsfix bench paper``) and print or plot its numbers."""
    from ..evaluate.paper import run_paper_experiment

    if args.plot:
        check_output(args.plot, force=args.force)
    r = run_paper_experiment(engine=args.engine)
    if args.json:
        doc = r.to_json()
        print(json.dumps({"frames": [{k: f[k] for k in ("index", "truth", "proposed", "exhaustive")}
                                     for f in doc["frames"]],
                          "proposed_s": r.proposed_s, "exhaustive_s": r.exhaustive_s}))
    else:
        print("The paper's experiment (Section V, Table I) on exact simulation: 10 frames of 320x240, the shipped")
        print("photo under an accelerating motion along the paper's path; global motion from frame 0 to frame k.")
        print("Proposed: 16 windows 10x10, search 80x80, LK + PMVselect, re-centred on the previous estimate.")
        print(f"Exhaustive: full SSD search of the centred 120x90 template ({r.exhaustive_engine} engine).")
        print("Times: proposed, median of 5 runs per frame; exhaustive, one run.\n")
        print("per-window vectors of the proposed detector (px; * = rejected):")
        for f in r.frames:
            cells = [f"{a:+5.1f},{b:+5.1f}{' ' if ok else '*'}" for (a, b), ok in zip(f.local_px, f.valid)]
            print(f"  frame {f.index}: " + " ".join(cells[:8]))
            print("           " + " ".join(cells[8:]))
        print(f"\n  {'frame':>5s}  {'truth':>13s}  {'proposed':>15s}  {'time':>8s}  {'exhaustive':>13s}  {'time':>8s}")
        for f in r.frames:
            print(f"  {f.index:5d}  {_v(f.truth_px, 0):>13s}  {_v(f.proposed_px):>15s}  {f.proposed_s * 1e3:6.2f}ms"
                  f"  {_v(f.exhaustive_px, 0):>13s}  {f.exhaustive_s:6.3f}s")
        err_t = max(np.hypot(*(np.subtract(f.proposed_px, f.truth_px))) if f.proposed_px else np.inf for f in r.frames)
        err_e = max(np.hypot(*(np.subtract(f.proposed_px, f.exhaustive_px))) if f.proposed_px else np.inf
                    for f in r.frames)
        print(f"\n  total for 9 motions: proposed {r.proposed_s:.4f} s, exhaustive {r.exhaustive_s:.3f} s: "
              f"exhaustive / proposed = {r.exhaustive_s / r.proposed_s:.0f}x (the paper: 25.8 s / 0.054 s = 478x)")
        print(f"  largest distance of the proposed vector from truth {err_t:.2f} px, from exhaustive {err_e:.2f} px "
              "(the paper's claim: within 1 px)")
    if args.plot:
        x = [0] + [f.index for f in r.frames]
        nan2 = (np.nan, np.nan)
        prop = [(0.0, 0.0)] + [f.proposed_px or nan2 for f in r.frames]
        exh = [(0.0, 0.0)] + [f.exhaustive_px for f in r.frames]
        tru = [(0.0, 0.0)] + [f.truth_px for f in r.frames]
        panels = []
        for c, name in ((0, "x"), (1, "y")):
            panels.append(line_chart(x, {"proposed": ([p[c] for p in prop], (220, 40, 40), "o"),
                                         "exhaustive": ([p[c] for p in exh], (40, 90, 220), "s"),
                                         "truth": ([p[c] for p in tru], (30, 30, 30), "x")},
                                     title=f"global motion {name} (px) vs frame", ylabel=f"{name} px"))
        write_image(args.plot, np.vstack(panels), replace=args.force)
        if not args.json:
            print(f"  wrote {args.plot}")
    return 0
