"""Does undoing a GoPro's in-camera stabilisation (HyperSmooth) leave the sensor's rolling shutter in the frames?

Issue #34 item 4, #35.  A GoPro with HyperSmooth on records, one per frame, the camera's orientation ``CORI`` and
the image's orientation relative to the camera ``IORI`` (GPMF; read with telemetry-parser).  This script measures,
on such a file (``python benchmarks/gopro_in_camera.py FILE.mp4``, e.g. ``../shared/data/real-clips/gopro_max/
max-heromode.mp4``):

1. **The frames are views of a virtual camera** at ``CORI (x) IORI``: each consecutive pair's global shift
   (phase correlation) against the pair's turn, for every quaternion convention (24 signed axis permutations x
   the order of the product x either factor conjugated), R^2 of ``dx = -s theta_y`` and ``dy = s theta_x``.
2. **The undo**: frame k re-projected from the virtual camera to the camera's own orientation (``CORI``) through
   the lens (the file's lens profile for the stored frames; a pinhole of ``--zoom`` times its focal length for
   the undone view, so that the synchronisation's small-rotation model holds and no border shows).  The undone
   frames' shifts against the camera's turn, then :func:`rsfix.gyro.sync.synchronise` of the raw gyro with them:
   offset, match, and the readout it prefers, with the residual's profile over fixed readouts, for the rows read
   top to bottom and (the frames turned half round) bottom to top.
3. **A control**: a known rolling shutter (``--control`` of the frame period, rows top to bottom) is put back into
   the undone frames along the raw gyro; the same synchronisation must find it.
4. Optionally (``--output FILE``), the no-reference band measure (:func:`rsfix.evaluate.steadiness.clip_motion`,
   ``shake_above``) of the input and of a corrected file.

Readout about 0 after the undo (and the control found) means HyperSmooth corrected the rolling shutter as well:
the frames are global-shutter views, and there is nothing left for rsfix to undo and redo.

Measured on ``max-heromode.mp4`` (GoPro MAX, 315 frames, SROT 20.6 ms = 0.62 of the frame period; about 4.5 min
on 2 shared cores): the best convention is ``conj C (x) conj I`` with the axes as stored (shift R^2 0.976 / 0.981;
CORI alone at best 0.46 / 0.31).  The undone frames follow CORI (R^2 0.993 / 0.988, scale 588 / 604 px for the
590 px pinhole).  The raw gyro synchronises with them at -17.61 ms (+- 0.04), match R^2 0.934, and the readout it
prefers is 0.008 of the frame period (rows bottom to top: 0.003): about 0.39 would be left if the stored rows were
the sensor's (0.62 over the 1.6 zoom).  With the "NO-EIS" lens: -17.55 ms, match 0.937, -0.019 / -0.001.  The
control finds a rolling shutter of 0.5 put back at 0.473 (+- 0.015) and one of 0.2 at 0.178 (+- 0.014).  With
``--zoom 1.0`` the undone view shows the borders IORI turns in, and the match falls to 0.76.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from rsfix.evaluate.steadiness import clip_motion, shake_above  # noqa: E402
from rsfix.gyro.read import embedded_gyro  # noqa: E402
from rsfix.gyro.sync import AXIS_MAPPINGS, _axes_name, synchronise  # noqa: E402
from rsfix.lens import Lens  # noqa: E402
from rsfix.media.source import open_source  # noqa: E402
from rsfix.path.orientation import CameraOrientation, _quat_mul, quat_to_matrix  # noqa: E402

#: Gyroflow's "GoPro Max Wide HS EIS" profile (1920x1080; the stabilised picture's lens) and the "NO-EIS" one.
LENSES = {"hs-eis": Lens(834.714, 834.243, 961.087, 537.861, (0.0646075, 0.0391396, -0.0413737, 0.0148988), 1920, 1080),
          "no-eis": Lens(850.597, 849.955, 958.247, 533.898, (0.0368734, 0.141847, -0.226004, 0.123513), 1920, 1080)}
CONJ = np.array([1.0, -1.0, -1.0, -1.0])
FIXED_READOUTS = (0.001, 0.1, 0.2, 0.3, 0.4, 0.5, 0.62, 0.8, 1.0)


def orientations(path: str) -> tuple[np.ndarray, np.ndarray]:
    """``CORI`` and ``IORI`` (N, 4) as stored, (w, x, y, z) normalised, one per frame."""
    import telemetry_parser

    out = {"CameraOrientation": [], "ImageOrientation": []}
    for block in telemetry_parser.Parser(path).telemetry():
        for group, rows in out.items():
            data = block.get(group, {}).get("Data")
            if data:
                rows.extend([q["w"], q["x"], q["y"], q["z"]] for q in data)
    c, i = (np.array(out[g], np.float64) for g in ("CameraOrientation", "ImageOrientation"))
    return c / np.linalg.norm(c, axis=1, keepdims=True), i / np.linalg.norm(i, axis=1, keepdims=True)


def read_luma(path: str, frames: int | None) -> tuple[np.ndarray, float]:
    with open_source(path) as src:
        luma = [f.luma for f in itertools.islice(src.frames(), frames)]
        return np.array(luma), float(src.info.fps)


def shifts(luma: np.ndarray) -> np.ndarray:
    """Each consecutive pair's global shift (phase correlation, Hann window), px."""
    h, w = luma.shape[1:]
    win = cv2.createHanningWindow((w, h), cv2.CV_64F)
    return np.array([cv2.phaseCorrelate(luma[k].astype(np.float64), luma[k + 1].astype(np.float64), win)[0]
                     for k in range(len(luma) - 1)])


def turns(r: np.ndarray) -> np.ndarray:
    m = np.einsum("nji,njk->nik", r[:-1], r[1:])
    return np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], -1) / 2


def fit(pred: np.ndarray, obs: np.ndarray) -> tuple[float, float]:
    """R^2 and scale of ``obs ~ a + s pred`` (``a``: the drift a walk forward past a near scene adds)."""
    a = np.column_stack([np.ones_like(pred), pred])
    coef = np.linalg.lstsq(a, obs, rcond=None)[0]
    res = obs - a @ coef
    return float(1 - res @ res / max(((obs - obs.mean()) ** 2).sum(), 1e-300)), float(coef[1])


def shift_match(sh: np.ndarray, r: np.ndarray) -> dict:
    th = turns(r)[:len(sh)]
    (r2x, sx), (r2y, sy) = fit(-th[:, 1], sh[:, 0]), fit(th[:, 0], sh[:, 1])
    return {"r2_dx": round(r2x, 4), "r2_dy": round(r2y, 4), "scale_dx_px": round(sx, 1), "scale_dy_px": round(sy, 1)}


def conventions(cori: np.ndarray, iori: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Every candidate orientation of the virtual camera: ``P R(q) P^T`` for the 24 signed axis permutations P and
    q = C^a (x) I^b or I^b (x) C^a, a and b the quaternion or its conjugate."""
    out = []
    for (a, ca), (b, cb) in itertools.product([("C", cori), ("conj C", cori * CONJ)],
                                              [("I", iori), ("conj I", iori * CONJ)]):
        n = min(len(ca), len(cb))
        for name, q in ((f"{a} x {b}", _quat_mul(ca[:n], cb[:n])), (f"{b} x {a}", _quat_mul(cb[:n], ca[:n]))):
            r = quat_to_matrix(q)
            for p in AXIS_MAPPINGS:
                out.append((f"{name}, axes {_axes_name(p)}", np.einsum("ij,njk,lk->nil", p, r, p)))
    return out


def undone(luma: np.ndarray, iori: np.ndarray, lens: Lens, zoom: float) -> np.ndarray:
    """Each frame seen from the camera's own orientation: a pinhole of ``zoom`` x the lens's focal length about the
    frame's centre; a ray ``d`` of the camera's view is ``R(IORI) d`` in the virtual camera's (``conj C (x) conj I``
    is the virtual camera's orientation, ``conj C`` the camera's: docs/gyro-correction.md)."""
    h, w = luma.shape[1:]
    lens = lens.scaled(w, h)
    f, cx, cy = lens.fx * zoom, (w - 1) / 2.0, (h - 1) / 2.0
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    ray = np.stack([(xs - cx) / f, (ys - cy) / f, np.ones_like(xs)], -1)
    out = np.empty_like(luma)
    for k in range(len(luma)):
        d = ray @ quat_to_matrix(iori[k]).T
        z = np.where(d[..., 2] > 1e-6, d[..., 2], np.nan)
        qx, qy = lens.distort(lens.cx + lens.fx * d[..., 0] / z, lens.cy + lens.fy * d[..., 1] / z)
        out[k] = cv2.remap(luma[k], qx.astype(np.float32), qy.astype(np.float32), cv2.INTER_LINEAR)
    return out


def with_rolling_shutter(frames: np.ndarray, log, offset_s: float, fps: float, rho: float, focal: float) -> np.ndarray:
    """``frames`` (global-shutter views at ``k / fps``, video clock = gyro clock + ``offset_s``) as a sensor reading
    its rows top to bottom over ``rho`` of the frame period about that instant would have seen them."""
    ori = CameraOrientation.from_rates(log.t_s + offset_s, log.rate_rad_s)
    h, w = frames.shape[1:]
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    ray = np.stack([(xs - cx) / focal, (ys - cy) / focal, np.ones_like(xs)], -1)
    out = np.empty_like(frames)
    for k in range(len(frames)):
        t = k / fps
        rows = ori.rotations(t + (np.arange(h) - (h - 1) / 2.0) * rho / (fps * h))
        m = np.einsum("ji,yjk->yik", ori.rotations([t])[0], rows)
        d = np.einsum("yij,yxj->yxi", m, ray)
        out[k] = cv2.remap(frames[k], (cx + focal * d[..., 0] / d[..., 2]).astype(np.float32),
                           (cy + focal * d[..., 1] / d[..., 2]).astype(np.float32), cv2.INTER_LINEAR)
    return out


def sync_report(frames: np.ndarray, log, fps: float) -> dict:
    """The free synchronisation and the residual's profile over fixed readouts."""
    times = np.arange(len(frames)) / fps
    s = synchronise(list(frames), times, log)
    free = {k: s.to_json()[k] for k in ("synced", "reason", "offset_ms", "offset_uncertainty_ms", "axes",
                                        "focal_px", "readout_fraction", "readout_uncertainty", "match",
                                        "residual_px", "pairs", "readout_note")}
    profile = []
    for rho in FIXED_READOUTS:
        r = synchronise(list(frames), times, log, readout_fraction=rho)
        profile.append({"readout": rho, "residual_px": r.residual_px and round(r.residual_px, 4),
                        "match": r.match and round(r.match, 4),
                        "offset_ms": r.offset_s and round(r.offset_s * 1e3, 2)})
    rss = np.array([(p["residual_px"] or np.nan) ** 2 for p in profile])
    fr = np.array(FIXED_READOUTS)
    near = fr <= 0.45  # a parabola through the low end of the profile: where its vertex lies
    c = np.polyfit(fr[near], rss[near], 2)
    return {"free": free, "profile": profile, "parabola_vertex": round(float(-c[1] / (2 * c[0])), 4)}


def steadiness(path: str, frames: int | None, fps: float) -> dict:
    luma, _ = read_luma(path, frames)
    m = clip_motion(list(luma))
    return {"file": path, "median_spread_px": round(m.median_spread_px, 4),
            "mean_spread_px": round(float(np.nanmean(m.spread_px)), 4),
            "shake_above_2hz_px": round(shake_above(m.displacement_px, fps), 4)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("video", help="a GoPro file with CORI/IORI and HyperSmooth on")
    ap.add_argument("--frames", type=int, default=None, help="the first N frames (default: all)")
    ap.add_argument("--lens", choices=sorted(LENSES), default="hs-eis", help="the stored frames' lens profile")
    ap.add_argument("--zoom", type=float, default=1.6, help="the undone pinhole view's focal over the lens's")
    ap.add_argument("--control", type=float, default=0.5, help="rolling shutter put back for the control")
    ap.add_argument("--output", action="append", default=[], help="a corrected file to measure (repeatable)")
    ap.add_argument("--json", help="write the results here too")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cori, iori = orientations(args.video)
    luma, fps = read_luma(args.video, args.frames)
    log = embedded_gyro(args.video)
    n = len(luma)
    res: dict = {"frames": n, "fps": fps, "cori": len(cori), "iori": len(iori),
                 "iori_angle_deg": {"median": round(float(np.median(np.degrees(2 * np.arccos(np.clip(np.abs(
                     iori[:, 0]), 0, 1))))), 2), "max": round(float(np.degrees(2 * np.arccos(np.clip(np.abs(
                         iori[:, 0]), 0, 1))).max()), 2)}}
    sh = shifts(luma)
    ranked = sorted(((shift_match(sh, r), name) for name, r in conventions(cori, iori)),
                    key=lambda m: -(m[0]["r2_dx"] + m[0]["r2_dy"]) if m[0]["scale_dx_px"] > 0 < m[0]["scale_dy_px"]
                    else np.inf)  # the content moves against the turn: a positive scale
    res["conventions_best"] = [{"convention": name, **m} for m, name in ranked[:3]]
    alone = [(shift_match(sh, np.einsum("ij,njk,lk->nil", p, quat_to_matrix(q), p)), f"{name}, axes {_axes_name(p)}")
             for name, q in (("C", cori), ("conj C", cori * CONJ)) for p in AXIS_MAPPINGS]
    m, name = max(alone, key=lambda a: a[0]["r2_dx"] + a[0]["r2_dy"] if a[0]["scale_dx_px"] > 0 < a[0]["scale_dy_px"]
                  else -np.inf)
    res["camera_alone_best"] = {"convention": name, **m}
    lens = LENSES[args.lens]
    u = undone(luma, iori, lens, args.zoom)
    res["undone_vs_camera"] = shift_match(shifts(u), quat_to_matrix(cori * CONJ))
    res["undone_vs_virtual"] = shift_match(shifts(u), quat_to_matrix(_quat_mul(cori * CONJ, iori * CONJ)))
    res["sync_undone_top_to_bottom"] = sync_report(u, log, fps)
    res["sync_undone_bottom_to_top"] = sync_report(np.ascontiguousarray(u[:, ::-1, ::-1]), log, fps)
    off = res["sync_undone_top_to_bottom"]["free"]["offset_ms"]
    if off is not None:
        rs = with_rolling_shutter(u, log, off / 1e3, fps, args.control, lens.scaled(*luma.shape[:0:-1]).fx * args.zoom)
        res["control"] = {"rolling_shutter_put_back": args.control, **sync_report(rs, log, fps)}
    res["steadiness"] = [steadiness(p, args.frames, fps) for p in [args.video, *args.output]]
    res["seconds"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(res, indent=1, default=float)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
