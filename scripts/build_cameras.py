"""Build the camera table shipped in the package from the Gyroflow lens-profile extract.

Run:  python scripts/build_cameras.py ../shared/data/cameras/gyroflow_profiles.tsv

Writes ``src/rsfix/data/cameras.tsv.gz``: one row per profile with brand, model, lens, setting,
width, height, fps, the frame readout time in ms (signed: negative = rows read bottom to top;
empty = not measured), the horizontal field of view in degrees from the profile's lens model, and
whether the camera has a global shutter.  Source: the Gyroflow lens-profile collection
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

OUT = Path(__file__).resolve().parent.parent / "src" / "rsfix" / "data" / "cameras.tsv.gz"
COLUMNS = ["brand", "model", "lens", "setting", "width", "height", "fps", "readout_ms", "hfov_deg", "global_shutter"]


def fisheye_angle(r_over_f: float, k) -> float | None:
    """The angle theta (radians) whose distorted radius is ``r / f`` (Newton's method), or None."""
    theta = min(r_over_f, 1.5)
    for _ in range(60):
        t2 = theta * theta
        poly = 1 + k[0] * t2 + k[1] * t2 ** 2 + k[2] * t2 ** 3 + k[3] * t2 ** 4
        dpoly = 1 + 3 * k[0] * t2 + 5 * k[1] * t2 ** 2 + 7 * k[2] * t2 ** 3 + 9 * k[3] * t2 ** 4
        if dpoly <= 1e-9:
            return None
        step = (theta * poly - r_over_f) / dpoly
        theta -= step
        if abs(step) < 1e-10:
            break
    return theta if 0 < theta < math.pi / 2 + 0.5 and abs(theta * poly - r_over_f) < 1e-6 else None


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
                    hfov_deg(r), "1" if r["global_shutter"] == "True" else ""])
    out.sort(key=lambda x: [s.lower() for s in x[:4]] + [int(x[4] or 0), int(x[5] or 0), float(x[6] or 0)])
    with gzip.open(OUT, "wt", newline="", compresslevel=9) as f:
        w = csv.writer(f, delimiter="\t", lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(out)
    print(f"wrote {len(out)} profiles to {OUT} ({OUT.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
