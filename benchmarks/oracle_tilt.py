"""How much of the dense model's remaining error is a change of vertical motion over the pair (issue #5).

Run:  python benchmarks/oracle_tilt.py ../shared/data/rs-pairs/fastec [--trajectory rigid]

An *oracle* measurement, not a method: it uses the truth ``gs_1`` to choose a number.

The flow from ``rs_0`` to ``rs_1`` gives, at row r, the mean velocity over the
interval from that row's instant in ``rs_0`` to its instant in ``rs_1``
(readout fraction 1: frame times [r tau, 1 + r tau]).  Correcting row r needs
the velocity between its instant in ``rs_1`` and the anchor's, i.e. over
[1 + r tau, 1.5] for the top rows and [1.5, 1 + r tau] for the bottom ones.
The bottom rows' two intervals overlap; the top rows' are 0.5-1 frame apart.
If the camera's tilt rate changes (a vehicle pitching), the top rows are
corrected with the wrong vertical velocity and the bottom ones nearly right.

For each pair this script corrects ``rs_1`` (the frame's own view, no
neighbour blending, so only the geometry is compared) with the velocity field
plus a uniform vertical offset ``dv`` (px per frame interval) and reports the
offset the truth prefers, over the whole frame and over its top and bottom
halves, with the PSNR gain.  A model that knew this one number per pair would
gain what the last column says.  Two frames do not show it: the tilt rate's
change and the height of the focus of expansion trade off when near content
(large flow) is at the bottom of the frame, as it is from a vehicle.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rsfix.dense import dense_settings, dense_source_map, measure_flows, rigid_change, velocity_from_flows
from rsfix.evaluate.pairs import find_sequences
from rsfix.image.io import read_image
from rsfix.image.luma import luma_u8
from rsfix.image.sampling import remap_image

OFFSETS = np.arange(-6.0, 6.01, 0.5)


def _psnr(a: np.ndarray, b: np.ndarray, rows: slice) -> float:
    d = a[rows].astype(np.float64) - b[rows]
    return float(10 * np.log10(255.0 ** 2 / np.mean(d * d)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", help="a folder of sequences (rs_0.png, rs_1.png, gs_1.png)")
    ap.add_argument("--quality", default="best")
    ap.add_argument("--trajectory", default="rigid", choices=("constant", "rigid"))
    a = ap.parse_args()
    s = dense_settings(a.quality)
    print(f"{'sequence':10s} {'own view':>8s}  {'whole: dv':>9s} {'gain':>6s}  {'top: dv':>7s} {'gain':>6s}"
          f"  {'bottom: dv':>10s} {'gain':>6s}")
    gains = []
    for seq in find_sequences(Path(a.data)):
        r0, r1, gs = (read_image(seq / f)[..., :3] for f in ("rs_0.png", "rs_1.png", "gs_1.png"))
        h = r1.shape[0]
        tau, anchor, dt = 1.0 / h, (h - 1) / 2, 1.0  # readout fraction 1, frame interval 1 s: px/s = px/frame
        flows = measure_flows(r1, [(r0, -dt)], s)
        vf = velocity_from_flows(flows, tau, quality=s)
        v, reliable = vf.velocity, vf.reliable
        if a.trajectory == "rigid":
            v = rigid_change(flows, v, reliable, tau, anchor, luma_u8(r1))

        def corrected(dv: float) -> np.ndarray:
            mx, my = dense_source_map(v + np.float32([0.0, dv / dt]), tau, anchor,
                                      iterations=s.fixed_point_iterations)
            return remap_image(r1, mx, my)

        outs = {dv: corrected(dv) for dv in OFFSETS}
        row = [seq.name]
        for rows in (slice(None), slice(0, h // 2), slice(h // 2, None)):
            score = {dv: _psnr(o, gs, rows) for dv, o in outs.items()}
            best = max(score, key=score.get)
            row.append((best, score[best] - score[0.0]))
            if rows == slice(None):
                base = score[0.0]
                gains.append(score[best] - base)
        (wdv, wg), (tdv, tg), (bdv, bg) = row[1:]
        print(f"{row[0]:10s} {base:8.2f}  {wdv:+9.1f} {wg:+6.2f}  {tdv:+7.1f} {tg:+6.2f}  {bdv:+10.1f} {bg:+6.2f}")
    print(f"mean gain of the whole-frame offset chosen with the truth: {np.mean(gains):+.2f} dB")


if __name__ == "__main__":
    main()
