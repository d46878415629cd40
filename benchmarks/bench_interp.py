"""Interpolation speed (issue #36): each ``--interp`` against bilinear, measured in the same run.

Run:  python benchmarks/bench_interp.py [--size 1920x1080] [--repeat 7]

A real-looking 8-bit RGB frame (the shipped photo, resized) is warped through a per-pixel map (the dense model's
``remap_image``), an affine (the global model's ``warp_affine``) and 135 bands of 8 rows (the per-row map's
``warp_strips``), and its three YUV 4:2:0 planes through the map (a decoded video frame).  Printed: the median
milliseconds and the ratio to ``linear``.
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from bench_dense import timed as _timed_s
from rsfix.image.sampling import pixel_grid, remap_image, warp_affine, warp_strips
from rsfix.options import INTERPOLATIONS
from rsfix.sim.demo import sample_image


def timed(fn, repeat: int) -> float:
    """The median of ``repeat`` runs, ms (bench_dense's, in seconds)."""
    return 1000 * _timed_s(fn, repeat)


def cases(w: int, h: int):
    """name -> function of the interpolation."""
    img = cv2.resize(sample_image(), (w, h), interpolation=cv2.INTER_CUBIC)
    y = np.ascontiguousarray(img[:, :, 1])
    uv = np.ascontiguousarray(cv2.resize(img[:, :, 0], (w // 2, h // 2)))
    gx, gy = pixel_grid(h, w)
    rng = np.random.default_rng(0)
    field = cv2.resize(rng.normal(0, 3, (9, 16, 2)).astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
    mx, my = gx + field[..., 0] + 0.37, gy + field[..., 1] - 0.21
    cx, cy = (cv2.resize(m, (w // 2, h // 2)) / 2 for m in (mx, my))
    affine = np.array([[1.002, 0.03, -2.3], [0.001, 0.98, 1.7]])
    strips = [(y0, min(h, y0 + 8), np.array([[1.0, 0.0, 0.3 + 0.002 * y0], [0.0, 1.0, y0 + 0.4]]))
              for y0 in range(0, h, 8)]
    return {"remap RGB": lambda i: remap_image(img, mx, my, interp=i),
            "affine RGB": lambda i: warp_affine(img, affine, interp=i),
            "strips RGB": lambda i: warp_strips(img, strips, interp=i),
            "remap YUV420": lambda i: (remap_image(y, mx, my, interp=i), remap_image(uv, cx, cy, interp=i),
                                       remap_image(uv, cx, cy, interp=i))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--interp", default=",".join(INTERPOLATIONS))
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    cv2.setNumThreads(1)  # as rsfix corrects frames (one BLAS / OpenCV thread per stage)
    interps = args.interp.split(",")
    print(f"{args.size}, one thread; ms (ratio to linear)")
    print(f"{'case':14s}" + "".join(f" {i:>20s}" for i in interps))
    for name, fn in cases(w, h).items():
        base = timed(lambda: fn("linear"), args.repeat)
        row = [timed(lambda: fn(i), args.repeat) if i != "linear" else base for i in interps]
        print(f"{name:14s}" + "".join(f" {t:11.1f} ({t / base:4.2f}x)" for t in row), flush=True)


if __name__ == "__main__":
    main()
