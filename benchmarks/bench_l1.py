"""The L1-optimal path's cost (issue #21): one axis of a hand-held path of 300 and 1800 frames solved by
rsfix's interior-point method, and by HiGHS where ``highspy`` is installed (an independent check of the
optimum, not a dependency).

Run:  python benchmarks/bench_l1.py [--frames 300 1800] [--repeat 3]

Prints the best of ``--repeat`` times, the interior-point steps, the objective and, with HiGHS, its
objective and time on the same programme.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rsfix.stabilize.l1 import _DIFFS, L1_WEIGHTS, l1_path

F = 30.0
MARGIN_PX = 12.0


def hand_held(n: int, seed: int = 1) -> np.ndarray:
    """A wandering pan with 2.5 and 5 Hz shake (px)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    return (np.cumsum(rng.normal(0, 1, n)) * 2 + 3 * np.sin(2 * np.pi * 2.5 * k / F)
            + 2 * np.sin(2 * np.pi * 5 * k / F + 1) + rng.normal(0, 0.3, n))


def highs(p: np.ndarray, margin: float):
    """The same programme through HiGHS: (objective, seconds), or None without highspy."""
    try:
        import highspy
    except ImportError:
        return None
    n = len(p)
    rows = [(k, c, w) for c, w in zip(_DIFFS, L1_WEIGHTS) for k in range(n - len(c) + 1)]
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    inf = highspy.kHighsInf
    nv = n + len(rows)
    h.addVars(nv, np.concatenate([p - margin, np.zeros(len(rows))]),
              np.concatenate([p + margin, np.full(len(rows), inf)]))
    h.changeColsCost(nv, np.arange(nv, dtype=np.int32), np.concatenate([np.zeros(n), [w for _, _, w in rows]]))
    for r, (k, c, _) in enumerate(rows):
        idx = np.array(list(range(k, k + len(c))) + [n + r], np.int32)
        for sign in (1.0, -1.0):
            h.addRow(-inf, 0.0, len(idx), idx, np.array([sign * x for x in c] + [-1.0]))
    t = time.perf_counter()
    h.run()
    return h.getInfo().objective_function_value, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, nargs="+", default=[300, 1800])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for n in args.frames:
        p = hand_held(n)
        best, res = float("inf"), None
        for _ in range(args.repeat):
            t = time.perf_counter()
            res = l1_path(p, MARGIN_PX)
            best = min(best, time.perf_counter() - t)
        line = f"{n:5d} frames: {best:.3f} s, {res.iterations} steps, objective {res.objective:.4f}"
        other = highs(p, MARGIN_PX)
        if other is not None:
            line += f"; HiGHS {other[0]:.4f} in {other[1]:.3f} s"
        print(line)


if __name__ == "__main__":
    main()
