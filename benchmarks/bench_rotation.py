"""Rotation benchmark (issue #20): clips of a camera turning at a constant rate, against the exact correction.

Run:  python benchmarks/bench_rotation.py [--frames 12] [--size 640x360] [--only steady|jello]

Clips of the shipped photo seen by a camera turning (roll; yaw + pitch; all three axes) through a
pinhole lens of 40, 60 and 90 degrees, readout fraction 0.9, 30 fps, exact rolling shutter
(:class:`rsfix.sim.rotating.RotatingCamera`), written as PNG sequences; corrected by the default
command, by ``--trajectory constant``, and with the lens's field of view given (``--fov``); then
through a fisheye lens (a GoPro wide mode) by default, with ``--fov`` and with the lens (``--lens``);
and a pure pan (translation) for reference.  Prints the mean PSNR (a border of 24 px left out) against the
global-shutter truth and each method's share of the exact correction's gain (target >= 85 %).

Then jello on turning cameras (issue #20): 16 frames of 320x240, readout 0.8, a 70-degree pinhole panning at
8 deg/s with an 8 Hz vibration in pan and tilt, in roll (1.5 degrees), and hand-held shake on three axes (2-6 Hz),
corrected by the default, ``--trajectory constant`` and ``--trajectory path`` (a border of 16 px left out).
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from bench_jello import clip_scores
from rsfix import MotionPath, SensorTiming
from rsfix.lens import focal_from_fov
from rsfix.lens import Lens
from rsfix.sim.demo import sample_image
from rsfix.sim.rotating import RotatingCamera

F = 30.0
READOUT = 0.9
BORDER = 24
MOTIONS = {"roll 30": (0.0, 0.0, 30.0), "yaw 20 + pitch 8": (8.0, 20.0, 0.0), "all three": (10.0, 15.0, 25.0)}
#: Shaking turning cameras: rate (deg/s) and shake tones ``(freq_hz, (ax, ay, az) deg, phase_rad)``.
SHAKES = {"pan/tilt 8 Hz": ((0.0, 8.0, 0.0), ((8.0, (0.5, 0.6, 0.0), 0.3),)),
          "roll 8 Hz, 1.5 deg": ((0.0, 8.0, 0.0), ((8.0, (0.0, 0.0, 1.5), 0.3),)),
          "hand-held, 3 axes": ((2.0, 8.0, 5.0), ((2.0, (0.8, 1.0, 1.0), 0.3), (3.5, (0.5, 0.6, 0.8), 1.0),
                                                  (6.0, (0.3, 0.3, 0.5), 2.0)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--only", choices=("steady", "jello"), help="run one part")
    a = ap.parse_args()
    if a.only != "jello":
        steady(a)
    if a.only != "steady":
        jello()


def jello() -> None:
    """Shaking turning cameras (module docstring): the default, constant and path against the exact correction."""
    w, h = 320, 240
    photo = cv2.resize(sample_image(), (900, 900), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(h, w, 0.8, F)
    methods = {"default": {}, "constant": {"trajectory": "constant"}, "path": {"trajectory": "path"},
               "--fov": {"hfov_deg": 70.0}}
    print(f"\njello on turning cameras, {w}x{h}, readout 0.8, 70-degree pinhole, 16 frames:")
    print(f"{'clip':28s} {'raw':>6s} {'exact':>6s} " + " ".join(f"{k:>15s}" for k in methods))
    for name, (rate, tones) in SHAKES.items():
        cam = RotatingCamera(rate, focal_from_fov(w, 70.0), shake=tones)
        raw, ex, got, _ = clip_scores(photo, cam, t, 16, methods)
        print(f"{name:28s} {raw:6.2f} {ex:6.2f} "
              + " ".join(f"{v:6.2f} ({(v - raw) / (ex - raw) * 100:4.0f} %)" for v in got.values()))


def steady(a) -> None:
    """Steadily turning cameras (module docstring)."""
    w, h = (int(v) for v in a.size.split("x"))
    photo = cv2.resize(sample_image(), (int(w * 2.2), int(h * 2.6)), interpolation=cv2.INTER_CUBIC)
    t = SensorTiming.from_readout_fraction(h, w, READOUT, F)
    print(f"{w}x{h}, {F:g} fps, readout fraction {READOUT}, {a.frames} frames; PSNR dB (share of the exact gain)")
    print(f"{'clip':28s} {'raw':>6s} {'exact':>6s} {'default':>15s} {'constant':>15s} {'--fov':>15s}")
    shares = {"default": [], "constant": [], "--fov": []}
    for fov in (40.0, 60.0, 90.0):
        focal = focal_from_fov(w, fov)
        methods = {"default": {}, "constant": {"trajectory": "constant"}, "--fov": {"hfov_deg": fov}}
        for name, rate in MOTIONS.items():
            raw, ex, got, _ = clip_scores(photo, RotatingCamera(rate, focal), t, a.frames, methods, border=BORDER)
            cells = []
            for k, v in got.items():
                share = (v - raw) / (ex - raw)
                shares[k].append(share)
                cells.append(f"{v:6.2f} ({share * 100:4.0f} %)")
            print(f"{name + f', fov {fov:g}':28s} {raw:6.2f} {ex:6.2f} " + " ".join(f"{c:>15s}" for c in cells))
    # a fisheye lens from the camera table (GoPro HERO6 Black wide, 117 degrees), with and without it given
    k = (0.0460807, 0.0463912, -0.0572097, 0.0280224)
    fx = 879.574 * w / 1920
    lens = Lens(fx, fx, (w - 1) / 2, (h - 1) / 2, k, w, h)
    methods = {"default": {}, "--fov": {"hfov_deg": lens.hfov_deg}, "--lens": {"lens": lens}}
    print(f"\nfisheye lens, {lens.hfov_deg:.0f} degrees:{'':11s} {'raw':>6s} {'exact':>6s} "
          + " ".join(f"{k:>15s}" for k in methods))
    for name, rate in MOTIONS.items():
        raw, ex, got, _ = clip_scores(photo, RotatingCamera(rate, fx, fisheye=k), t, a.frames, methods,
                                      border=BORDER)
        print(f"{name + ', fisheye':28s} {raw:6.2f} {ex:6.2f} "
              + " ".join(f"{v:6.2f} ({(v - raw) / (ex - raw) * 100:4.0f} %)" for v in got.values()))
    pan = MotionPath.constant((-300.0, 60.0))
    raw, ex, got, _ = clip_scores(photo, pan, t, a.frames, {"default": {}, "constant": {"trajectory": "constant"}},
                                  border=BORDER)
    print(f"{'pan (translation)':28s} {raw:6.2f} {ex:6.2f} "
          + " ".join(f"{v:6.2f} ({(v - raw) / (ex - raw) * 100:4.0f} %)" for v in got.values()))
    print()
    for k, v in shares.items():
        v = np.array(v)
        print(f"{k:9s} share of the exact gain on rotating pinhole clips: mean {v.mean() * 100:.0f} %, "
              f"min {v.min() * 100:.0f} %")


if __name__ == "__main__":
    main()
