"""Readout time of the phone_gyro clip from its gyroscope, against the footage-only measurement.

Run:  python benchmarks/gyro_readout.py ../shared/data/real-clips/phone_gyro [--bands-top 5]

Principle.  :func:`rsfix.path.bands.measure_bands` gives, for each pair of consecutive frames, the
displacement of 8 bands of rows (only the top ``--bands-top`` are used: the street; the dashboard
below moves with the camera).  Row r of frame k is read at ``t_k + r tau``, ``tau = R / (F H)``
(``docs/conventions.md``), so a band's displacement is the image motion accumulated over
``[t_k + r tau + delta, t_{k+1} + (r + dy) tau + delta]`` in gyro time (``delta``: clock offset).
The gyro rates are integrated (trapezoid) to a rotation vector; its increment over that interval,
mapped to camera axes (x right, y down, z forward) by one of the 48 signed axis permutations, gives
the predicted displacement through the pinhole small-rotation flow (full form, not only the
centre-of-band approximation): with ``xn = (x - cx) / fx``, ``yn = (y - cy) / fy``,
``u = fx (w_x xn yn - w_y (1 + xn^2) + w_z yn)``, ``v = fy (w_x (1 + yn^2) - w_y xn yn - w_z xn)``,
for the camera's rate w (the static scene moves by -w x P), averaged over the band's sampled columns
(about 4.5 %..95.5 % of the width); skew is ignored.
The mapping, ``delta`` (-0.2..0.2 s, every 5 ms, then every 0.5 ms) and R (0.05..1.0, every 0.05,
then every 0.01) minimise the RMS difference between predicted and measured displacements.

Two models are reported: ``rotation`` (the gyro alone, fixed intrinsics) and ``rotation+bias``
(plus one constant displacement per band: the car's forward motion adds a roughly steady flow that
no rotation explains).  R and delta trade off (a later delta mimics a longer readout for the mean
band), so the curve over R is given both at the best delta and with delta re-fitted for each R
(the profile, the honest one); the spread of R comes from resampling blocks of frame pairs.  A free
scale per camera axis is fitted at the best as a check of the intrinsics only (not used in the fit).
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import numpy as np

from rsfix.image.io import read_image
from rsfix.path.bands import measure_bands
from rsfix.path.fit import fit_bands
from rsfix.readout.estimate import FRACTIONS, readout_from_bands

#: The clip authors' intrinsics for 800x600 (px).
FX, FY, CX, CY = 573.85, 575.04, 406.01, 309.01
#: The two readout guesses in the clip authors' code (s).
GUESSES_S = (0.0333, 0.0151)
COARSE_R = np.round(np.arange(0.05, 1.0001, 0.05), 4)
COARSE_D = np.round(np.arange(-0.2, 0.2001, 0.005), 4)
MODELS = ("rotation", "rotation+bias")


def load(folder: Path, top: int):
    """Band data ``(row, t_k, t_k+1, dx, dy, band)`` of the top ``top`` bands, frame count, (H, W), gyro."""
    stamps = np.loadtxt(folder / "framestamp.txt")
    files = sorted((folder / "frames").glob("frame_*.jpg"))
    out, prev = [], None
    for f in files:
        t, img = stamps[int(f.stem.split("_")[1])], read_image(f)
        if prev is not None:
            bm = measure_bands(prev[1], img)
            if bm is not None:
                out += [(r, prev[0], t, d[0], d[1], b) for b, (r, d, ok)
                        in enumerate(zip(bm.rows, bm.displacements, bm.valid)) if ok and b < top]
        prev = (t, img)
    gyro = np.loadtxt(folder / "gyro.txt", delimiter=",")
    times = stamps[[int(f.stem.split("_")[1]) for f in files]]
    gyro = gyro[(gyro[:, 3] > times[0] - 1.0) & (gyro[:, 3] < times[-1] + 1.0)]
    return np.array(out, np.float64).reshape(-1, 6), len(files), img.shape[:2], gyro, times


def axis_maps() -> np.ndarray:
    """The 48 signed permutations M (camera = M @ gyro), shape (48, 3, 3)."""
    maps = []
    for p in itertools.permutations(range(3)):
        for s in itertools.product((1.0, -1.0), repeat=3):
            m = np.zeros((3, 3))
            m[range(3), p] = s
            maps.append(m)
    return np.array(maps)


def map_name(m: np.ndarray) -> str:
    """E.g. ``cam x = -gyro y, ...`` and whether it is a proper rotation."""
    parts = [f"cam {'xyz'[i]} = {'-' if m[i].sum() < 0 else '+'}gyro {'xyz'[int(np.abs(m[i]).argmax())]}"
             for i in range(3)]
    return ", ".join(parts) + f" (det {np.linalg.det(m):+.0f})"


def flow_jacobian(rows: np.ndarray, w: int) -> np.ndarray:
    """Per band (N, 2, 3): image displacement per small camera rotation (rad), mean over the sampled columns."""
    xn = (np.linspace(0.045 * w, 0.955 * w, 12) - CX) / FX
    yn = (rows - CY) / FY
    j = np.zeros((len(rows), 2, 3))
    j[:, 0, 0], j[:, 0, 1], j[:, 0, 2] = FX * xn.mean() * yn, -FX * (1 + np.mean(xn ** 2)), FX * yn
    j[:, 1, 0], j[:, 1, 1], j[:, 1, 2] = FY * (1 + yn ** 2), -FY * xn.mean() * yn, -FY * xn.mean()
    return j


class Setup:
    """Band data, gyro angle integral and the flow Jacobians, with the residuals they give."""

    def __init__(self, data: np.ndarray, gyro: np.ndarray, h: int, w: int, fps: float):
        self.rows, self.t1, self.t2 = data[:, 0], data[:, 1], data[:, 2]
        self.meas, self.h, self.fps = data[:, 3:5], h, fps
        self.onehot = (data[:, 5:6] == np.unique(data[:, 5])[None]).astype(float)
        self.gt, w_rad = gyro[:, 3], gyro[:, :3]
        steps = 0.5 * (w_rad[1:] + w_rad[:-1]) * np.diff(self.gt)[:, None]
        self.cum = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        self.jac = flow_jacobian(self.rows, w)

    def increments(self, deltas: np.ndarray, r: float) -> np.ndarray:
        """Gyro rotation (rad, gyro axes) over each band's interval, for each offset: (D, N, 3)."""
        tau = r / (self.fps * self.h)
        a = self.t1 + self.rows * tau + deltas[:, None]
        b = self.t2 + (self.rows + self.meas[:, 1]) * tau + deltas[:, None]
        return np.stack([np.interp(b, self.gt, c) - np.interp(a, self.gt, c) for c in self.cum.T], axis=-1)

    def residuals(self, maps: np.ndarray, deltas: np.ndarray, r: float, bias: bool) -> np.ndarray:
        """Measured minus predicted, (M, D, N, 2); with ``bias`` each band's mean residual is removed."""
        cam = np.einsum("mjk,dnk->mdnj", maps, self.increments(deltas, r))
        res = self.meas - np.einsum("nij,mdnj->mdni", self.jac, cam)
        if bias:
            mean = np.swapaxes(res, -1, -2) @ (self.onehot / self.onehot.sum(0))  # (M, D, 2, bands)
            res = res - np.swapaxes(mean @ self.onehot.T, -1, -2)
        return res


def rms(res: np.ndarray, setup: Setup, bias: bool, weights=None) -> np.ndarray:
    """RMS over bands and axes of (..., N, 2) residuals; ``weights`` per band (bootstrap, biases re-fitted)."""
    if weights is None:
        return np.sqrt(np.mean(res ** 2, axis=(-2, -1)))
    ss = np.einsum("...nc,n->...", res ** 2, weights)
    if bias:
        oh = setup.onehot * weights[:, None]
        sums = np.einsum("...nc,nb->...bc", res, oh)
        ss = ss - np.einsum("...bc->...", sums ** 2 / np.maximum(oh.sum(0), 1e-9)[:, None])
    return np.sqrt(np.maximum(ss, 0) / (2 * weights.sum()))


def coarse_search(setup: Setup, maps: np.ndarray, bias: bool):
    """Best (residual, mapping index, delta) over all mappings, COARSE_D and COARSE_R; runner-up mapping's residual."""
    per_map = np.full(len(maps), np.inf)
    best = (np.inf, 0, 0.0)
    for r in COARSE_R:
        e = rms(setup.residuals(maps, COARSE_D, r, bias), setup, bias)
        per_map = np.minimum(per_map, e.min(axis=1))
        m, d = np.unravel_index(np.argmin(e), e.shape)
        if e[m, d] < best[0]:
            best = (float(e[m, d]), int(m), float(COARSE_D[d]))
    return best, float(np.sort(per_map)[1])


def fine_grid(setup: Setup, m: np.ndarray, d0: float, bias: bool):
    """R grid (0.05..1.0 by 0.01 and the guesses), deltas around ``d0`` by 0.5 ms, residual vectors (R, D, N, 2)."""
    rs = np.unique(np.concatenate([np.round(np.arange(0.05, 1.0001, 0.01), 4),
                                   [g * setup.fps for g in GUESSES_S]]))
    ds = np.round(np.arange(d0 - 0.04, d0 + 0.04001, 0.0005), 5)
    res = np.stack([setup.residuals(m[None], ds, r, bias)[0] for r in rs]).astype(np.float32)
    return rs, ds, res


def bootstrap(setup: Setup, rs: np.ndarray, res: np.ndarray, bias: bool, n: int = 200, block: int = 8):
    """5 %..95 % of the profile's best R when blocks of ``block`` consecutive frame pairs are resampled."""
    pair = np.round((setup.t1 - setup.t1.min()) * setup.fps).astype(int) // block
    # only offsets within 10 ms of each R's best on all the data (the profile's minimum moves little)
    near = np.argmin(rms(res, setup, bias), axis=1)[:, None] + np.arange(-20, 21)
    res = np.take_along_axis(res, np.clip(near, 0, res.shape[1] - 1)[:, :, None, None], axis=1)
    rng, best = np.random.default_rng(0), []
    for _ in range(n):
        counts = np.bincount(rng.integers(0, pair.max() + 1, pair.max() + 1), minlength=pair.max() + 1)
        best.append(rs[np.argmin(rms(res, setup, bias, counts[pair].astype(float)).min(axis=1))])
    return np.percentile(best, [5, 95])


def axis_scales(setup: Setup, m: np.ndarray, d: float, r: float) -> np.ndarray:
    """Least-squares scale per camera axis at the best (check of the intrinsics; not used in the fit)."""
    cols = np.einsum("nik,nk->nik", np.einsum("nij,jk->nik", setup.jac, m), setup.increments(np.array([d]), r)[0])
    return np.linalg.lstsq(cols.reshape(-1, 3), setup.meas.reshape(-1), rcond=None)[0]


def report(setup: Setup, maps: np.ndarray, bias: bool) -> tuple[np.ndarray, float, float]:
    """Search one model and print its best, curves, sharpness and verdict; its (mapping, offset, R)."""
    (c_res, mi, d0), runner = coarse_search(setup, maps, bias)
    rs, ds, res = fine_grid(setup, maps[mi], d0, bias)
    e = rms(res, setup, bias)
    ri, di = np.unravel_index(np.argmin(e), e.shape)
    r_best, d_best, best = rs[ri], ds[di], float(e[ri, di])
    prof, fixed = e.min(axis=1), e[:, di]
    print(f"  mapping {map_name(maps[mi])}; next-best mapping {runner:.3f} px")
    print(f"  best: offset {d_best * 1e3:+.1f} ms, R {r_best:.2f} ({r_best / setup.fps * 1e3:.1f} ms), "
          f"RMS {best:.3f} px (measured displacements: RMS {np.sqrt(np.mean(setup.meas ** 2)):.3f} px)")
    if not bias:
        s = axis_scales(setup, maps[mi], d_best, r_best)
        print(f"  free per-axis scale at the best (check only): x {s[0]:.2f}, y {s[1]:.2f}, z {s[2]:.2f}")
    print(f"  {'R':>6s} {'ms':>5s} {'fixed offset':>12s} {'profile':>8s} {'its offset ms':>13s}")
    show = [i for i, r in enumerate(rs) if round(r * 100) % 10 == 0 or r == rs[0]
            or any(abs(r - g * setup.fps) < 1e-9 for g in GUESSES_S) or i == ri]
    for i in show:
        tag = "  <- best" if i == ri else "".join(f"  <- {g * 1e3:.1f} ms guess" for g in GUESSES_S
                                                  if abs(rs[i] - g * setup.fps) < 1e-9)
        print(f"  {rs[i]:6.4f} {rs[i] / setup.fps * 1e3:5.1f} {fixed[i]:12.3f} {prof[i]:8.3f} "
              f"{ds[np.argmin(e[i])] * 1e3:+13.1f}{tag}")
    near_f, near_p = rs[fixed <= 1.1 * best], rs[prof <= 1.1 * prof.min()]
    lo, hi = bootstrap(setup, rs, res, bias)
    contrast = 1 - prof.min() / np.median(prof)
    print(f"  within 10 % of the best: R {near_f.min():.2f}..{near_f.max():.2f} at the fixed offset, "
          f"{near_p.min():.2f}..{near_p.max():.2f} with the offset re-fitted; block bootstrap 5-95 %: "
          f"R {lo:.2f}..{hi:.2f}; profile contrast (1 - best / median) {contrast:.3f}")
    for g in GUESSES_S:
        i = int(np.argmin(np.abs(rs - g * setup.fps)))
        print(f"  guess {g * 1e3:.1f} ms (R {rs[i]:.4f}): profile {prof[i]:.3f} px "
              f"({(prof[i] / prof.min() - 1) * 100:+.1f} % over the best), fixed offset {fixed[i]:.3f} px")
    if ri == len(rs) - 1:  # at the end of the range: does the residual fall further (no sensor reads slower)?
        beyond = [(r, float(rms(setup.residuals(maps[mi][None], ds, r, bias)[0], setup, bias).min()))
                  for r in (1.1, 1.25)]
        print("  beyond the range (unphysical, diagnostic): " + ", ".join(f"R {r:.2f}: {v:.3f} px" for r, v in beyond))
    wide, rise = near_p.max() - near_p.min() > 0.3, (prof[0] / prof.min() - 1) * 100
    if not wide and hi - lo <= 0.3:
        print(f"  verdict: R is determined by the gyro, about {r_best:.2f} ({r_best / setup.fps * 1e3:.1f} ms)")
    elif hi - lo <= 0.3:
        print(f"  verdict: R is only WEAKLY determined: resampling keeps the best at R {lo:.2f}..{hi:.2f}, but the "
              f"residual changes by only {rise:.0f} % from there to R {rs[0]:.2f}, and within 10 % over "
              f"{near_p.min():.2f}..{near_p.max():.2f} (resampling covers noise, not model errors: parallax, "
              "gyro filtering)")
    else:
        print(f"  verdict: R is NOT determined by the gyro: the residual changes by only {rise:.0f} % over "
              f"R {rs[0]:.2f}..{rs[-1]:.2f} and resampling moves the best over {lo:.2f}..{hi:.2f}")
    return maps[mi], float(d_best), float(r_best)


def path_against_gyro(setup: Setup, gyro: np.ndarray, m: np.ndarray, delta: float, r: float) -> None:
    """The path rsfix fits from the footage's bands alone (:func:`rsfix.path.fit.fit_bands`, the one the
    jello correction uses) against the gyro's: image velocity at the frame's centre over time."""
    tau = r / (setup.fps * setup.h)
    bands = np.column_stack([setup.rows, setup.t1, setup.t2, setup.meas])
    fit = fit_bands(bands, tau, setup.fps)
    t = 0.5 * (fit.times_s[1:] + fit.times_s[:-1])
    inside = (t > setup.t1.min() + 0.1) & (t < setup.t2.max() - 0.1)
    v_path = (np.diff(fit.positions_px, axis=0) / np.diff(fit.times_s)[:, None])[inside]
    rate = np.stack([np.interp(t[inside] + delta, gyro[:, 3], gyro[:, c]) for c in range(3)], axis=1)
    v_gyro = np.einsum("ij,jk,nk->ni", flow_jacobian(np.array([setup.h / 2]), 2 * CX)[0], m, rate)
    corr = [np.corrcoef(v_path[:, c], v_gyro[:, c])[0, 1] for c in (0, 1)]
    rms_g = np.sqrt(np.mean(v_gyro ** 2, axis=0))
    err = np.sqrt(np.mean((v_path - v_gyro) ** 2, axis=0))
    print(f"\nthe footage's path (fit_bands at R {r:.2f}) against the gyro (rotation model's mapping and offset): "
          f"velocity at the centre over {inside.sum()} knots: correlation x {corr[0]:.2f}, y {corr[1]:.2f}; "
          f"RMS difference x {err[0]:.0f}, y {err[1]:.0f} px/s (gyro's RMS x {rms_g[0]:.0f}, y {rms_g[1]:.0f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path, help="the phone_gyro folder (frames/, framestamp.txt, gyro.txt)")
    ap.add_argument("--bands-top", type=int, default=5, help="bands (of 8) used, from the top (default 5)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    data, n, (h, w), gyro, times = load(a.folder, a.bands_top)
    fps = 1.0 / np.median(np.diff(times))
    print(f"{n} frames {w}x{h}, nominal {fps:.3f} fps; top {a.bands_top} of 8 bands: {len(data)} valid band "
          f"displacements; {len(gyro)} gyro samples; measured in {time.perf_counter() - t0:.1f} s")
    setup, maps = Setup(data, gyro, h, w, fps), axis_maps()
    best = {}
    for name in MODELS:
        print(f"\nmodel {name}:")
        best[name] = report(setup, maps, name.endswith("bias"))
    path_against_gyro(setup, gyro, *best["rotation"])
    e = readout_from_bands(data[:, :5], n, (h, w), fps)
    r = np.array(e.residuals_px)
    print(f"\nfootage only (rsfix.readout.estimate.readout_from_bands, same bands): observable {e.observable}, "
          f"R {e.readout_fraction}; residual {r.min():.3f} px at R {FRACTIONS[np.argmin(r)]:.2f}, "
          f"median {np.median(r):.3f}, contrast {1 - r.min() / np.median(r):.3f} (needs 0.3)")
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
