"""Build the camera table shipped in the package from the Gyroflow lens-profile extract.

Run:  python scripts/build_cameras.py ../shared/data/cameras/gyroflow_profiles.tsv

Writes ``src/rsfix/data/cameras.tsv.gz``: one row per profile with brand, model, lens, setting,
width, height, fps, the frame readout time in ms (signed: negative = rows read bottom to top;
empty = not measured), the horizontal field of view in degrees from the profile's lens model,
whether the camera has a global shutter, and the lens's intrinsics (fx, fy, cx, cy in the profile's
pixels, and k1..k4 of OpenCV's fisheye model; empty for other models and digital lenses).
Source: the Gyroflow lens-profile collection
(https://github.com/gyroflow/lens_profiles), CC0 1.0 (``src/rsfix/data/cameras-LICENSE.txt``).

The field of view: Gyroflow's default lens model is OpenCV's fisheye (Kannala-Brandt) model,
``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)`` with image radius
``r = f theta_d``; the horizontal field of view is the sum of the angles ``theta`` whose radius
reaches the left and right edges of the frame along the centre row (``cx`` and ``W - cx``).  The
pinhole formula from fx alone is far off for wide lenses.  Digital lenses (GoPro SuperView and
the like stretch the picture after the lens) get no field of view.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import math
from pathlib import Path

from rsfix.lens import fisheye_angle

OUT = Path(__file__).resolve().parent.parent / "src" / "rsfix" / "data" / "cameras.tsv.gz"
COLUMNS = ["brand", "model", "lens", "setting", "width", "height", "fps", "readout_ms", "hfov_deg", "global_shutter",
           "fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"]


def hfov_deg(row: dict) -> str:
    try:
        w, fx, cx = float(row["width"]), float(row["fx_px"]), float(row["cx_px"])
        k = [float(row[f"k{i}"] or 0) for i in range(1, 5)]
    except ValueError:
        return ""
    if row["digital_lens"] or fx <= 0 or not 0 < cx < w:
        return ""
    left, right = fisheye_angle(cx / fx, k), fisheye_angle((w - cx) / fx, k)
    if left is None or right is None:
        return ""
    deg = math.degrees(left + right)
    return f"{deg:.1f}" if 1 <= deg <= 179 else ""


def intrinsics(row: dict) -> list[str]:
    """fx, fy, cx, cy, k1..k4 of an OpenCV fisheye lens (Gyroflow's default model); blanks otherwise."""
    if row["digital_lens"] or (row["distortion_model"] or "opencv_fisheye") != "opencv_fisheye" or not hfov_deg(row):
        return [""] * 8
    try:
        px = [f"{float(row[k]):.1f}" for k in ("fx_px", "fy_px", "cx_px", "cy_px")]
        return px + [f"{float(row[f'k{i}'] or 0):.5g}" for i in range(1, 5)]
    except ValueError:
        return [""] * 8


def readout(row: dict) -> str:
    try:
        ms = float(row["frame_readout_time_ms"] or 0)
    except ValueError:
        return ""
    if ms == 0:
        return ""
    if row["readout_direction"] == "BottomToTop":
        ms = -abs(ms)
    return f"{ms:g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tsv", help="gyroflow_profiles.tsv")
    a = ap.parse_args()
    with open(a.tsv, newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    out = []
    for r in rows:
        out.append([r["brand"], r["model"], r["lens"], r["setting"], r["width"], r["height"], r["fps"], readout(r),
                    hfov_deg(r), "1" if r["global_shutter"] == "True" else ""] + intrinsics(r))
    out.sort(key=lambda x: [s.lower() for s in x[:4]] + [int(x[4] or 0), int(x[5] or 0), float(x[6] or 0)])
    with gzip.open(OUT, "wt", newline="", compresslevel=9) as f:
        w = csv.writer(f, delimiter="\t", lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(out)
    print(f"wrote {len(out)} profiles to {OUT} ({OUT.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
