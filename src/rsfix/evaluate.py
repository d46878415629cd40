"""Evaluation on real rolling-shutter pairs with global-shutter ground truth.

A sequence folder holds ``rs_0.png``, ``rs_1.png`` (consecutive RS frames,
rows read top to bottom) and one or more truths of ``rs_1``'s scene:
``gs_1.png`` or ``gs_1_m.png`` (at the middle scanline's instant) and
``gs_1_f.png`` (first scanline).  Each truth is evaluated with the matching
anchor.  ``rs_1`` is corrected with the motion measured between ``rs_0`` and
``rs_1``, with the global model (the paper's) and with the dense model;
PSNR and SSIM (:mod:`rsfix.metrics`) of the uncorrected and corrected frames
against the truth are computed over the whole RGB image (alpha dropped).

Only the readout fraction matters: with tau = R / (F H) the frame rate F
cancels between the scaler and the model, so none is needed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .correct import apply_correction, plan_correction
from .dense import correct_dense
from .trajectory import focal_from_fov
from .model import anchor_row
from .errors import InputError, RsfixError
from .imageio import read_image
from .metrics import psnr, ssim
from .motion import estimate_motion
from .scaler import displacement_to_velocity
from .timing import SensorTiming

__all__ = ["TRUTHS", "PairResult", "find_sequences", "evaluate_sequence", "summarise"]

#: Truth file stem -> anchor.
TRUTHS = {"gs_1": "middle", "gs_1_m": "middle", "gs_1_f": "top"}


@dataclass(frozen=True)
class PairResult:
    """One (sequence, truth) evaluation."""

    name: str
    truth: str
    anchor: str
    displacement_px: tuple[float, float] | None
    psnr_raw: float
    psnr_corrected: float
    ssim_raw: float
    ssim_corrected: float
    psnr_dense: float | None = None
    ssim_dense: float | None = None
    note: str = ""
    images: dict = field(default_factory=dict, repr=False, compare=False)

    def to_json(self) -> dict:
        return {"name": self.name, "truth": self.truth, "anchor": self.anchor,
                "displacement": None if self.displacement_px is None else list(self.displacement_px),
                "psnr_raw": self.psnr_raw, "psnr_corrected": self.psnr_corrected,
                "ssim_raw": self.ssim_raw, "ssim_corrected": self.ssim_corrected,
                "psnr_dense": self.psnr_dense, "ssim_dense": self.ssim_dense, "note": self.note}


def find_sequences(folder: str | Path) -> list[Path]:
    """Sequence folders under ``folder`` (or ``folder`` itself if it holds ``rs_0.png``), sorted."""
    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"{root}: not a folder of sequences")
    if (root / "rs_0.png").exists() or (root / "rs_1.png").exists():
        return [root]
    seqs = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not seqs:
        raise InputError(f"{root}: holds no sequence folders (each with rs_0.png, rs_1.png and gs_1*.png)")
    return seqs


def _rgb(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3 and img.shape[2] == 4:
        return img[:, :, :3]
    return img


def evaluate_sequence(seq: str | Path, readout_fraction: float, *, interp: str = "linear",
                      keep_images: bool = False, dense: bool = True, quality: str = "best",
                      trajectory: str = "constant", hfov_deg: float | None = None) -> list[PairResult]:
    """Evaluate one sequence folder against each truth it holds.

    ``psnr_corrected`` / ``ssim_corrected`` are the global model's (the
    paper's); with ``dense`` the dense model (:mod:`rsfix.dense`, ``quality``,
    ``trajectory``; ``hfov_deg``, the lens's horizontal field of view, for the rigid
    trajectories) is evaluated too.  Linear interpolation measured 0.3 dB better than cubic
    on the shared pairs for both models.

    Raises
    ------
    InputError
        Naming the sequence, when a file is missing, unreadable or of the wrong size.
    """
    seq = Path(seq)
    name = seq.name
    truths = [(stem, anchor) for stem, anchor in TRUTHS.items() if (seq / f"{stem}.png").exists()]
    missing = [f for f in ("rs_0.png", "rs_1.png") if not (seq / f).exists()]
    if missing or not truths:
        what = ", ".join(missing + ([] if truths else ["gs_1.png (or gs_1_m.png / gs_1_f.png)"]))
        raise InputError(f"sequence {name}: missing {what}")
    try:
        rs0 = _rgb(read_image(seq / "rs_0.png"))
        rs1 = _rgb(read_image(seq / "rs_1.png"))
        if rs0.shape != rs1.shape:
            raise InputError(f"rs_0.png is {rs0.shape[1]}x{rs0.shape[0]} but rs_1.png is {rs1.shape[1]}x{rs1.shape[0]}")
        est = estimate_motion(rs0, rs1)
        h, w = rs1.shape[:2]
        timing = SensorTiming.from_readout_fraction(h, w, readout_fraction, 1.0)
        results = []
        for stem, anchor in truths:
            gs = _rgb(read_image(seq / f"{stem}.png"))
            if gs.shape != rs1.shape:
                raise InputError(f"{stem}.png is {gs.shape[1]}x{gs.shape[0]} but rs_1.png is {w}x{h}")
            note = ""
            if est.global_px is None:
                fixed = rs1
                note = f"no reliable motion ({est.reason}); left uncorrected"
            else:
                v = displacement_to_velocity(est.global_px, timing)
                fixed = apply_correction(rs1, plan_correction(v, timing, anchor=anchor), interp=interp)
            p_dense = s_dense = None
            images = {"rs": rs1, "corrected": fixed, "truth": gs}
            if dense:
                g = None if est.global_px is None else (v.vx_px_s, v.vy_px_s)
                fixed_dense = correct_dense(rs1, [(rs0, -1.0)], timing.row_time_s,
                                            anchor_row=anchor_row(timing, anchor), quality=quality, interp=interp,
                                            trajectory=trajectory, global_velocity=g,
                                            focal_px=None if hfov_deg is None else focal_from_fov(w, hfov_deg))
                p_dense, s_dense = psnr(fixed_dense, gs), ssim(fixed_dense, gs)
                images["dense"] = fixed_dense
            results.append(PairResult(name, stem, anchor,
                                      None if est.global_px is None else tuple(float(x) for x in est.global_px),
                                      psnr(rs1, gs), psnr(fixed, gs), ssim(rs1, gs), ssim(fixed, gs), p_dense, s_dense,
                                      note, images if keep_images else {}))
        return results
    except RsfixError as e:
        raise InputError(f"sequence {name}: {e}") from None


def summarise(results: list[PairResult]) -> dict:
    """Mean of each metric over the results."""
    keys = ("psnr_raw", "psnr_corrected", "ssim_raw", "ssim_corrected", "psnr_dense", "ssim_dense")
    out = {}
    for k in keys:
        vals = [getattr(r, k) for r in results if getattr(r, k) is not None]
        out[k] = float(np.mean(vals)) if vals else None
    return out
