"""Evaluation on real rolling-shutter pairs with global-shutter ground truth.

A sequence folder holds ``rs_0.png``, ``rs_1.png`` (consecutive RS frames,
rows read top to bottom) and one or more truths of ``rs_1``'s scene:
``gs_1.png`` or ``gs_1_m.png`` (at the middle scanline's instant) and
``gs_1_f.png`` (first scanline).  Each truth is evaluated with the matching
anchor.  ``rs_1`` is corrected with the motion measured between ``rs_0`` and
``rs_1``, with the global model (the paper's) and with the dense model
(:func:`rsfix.still.correct_still`, ``rs_1`` as its own second preview frame);
PSNR and SSIM (:mod:`rsfix.sim.metrics`) of the uncorrected and corrected frames
against the truth are computed over the whole RGB image (alpha dropped).

Only the readout fraction matters: with tau = R / (F H) the frame rate F
cancels between the scaler and the model, so none is needed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError, NoReliableMotion, RsfixError
from ..image.io import read_image
from ..options import CorrectionSettings
from ..still import Preview, correct_still
from ..timing import TimingSpec
from .metrics import psnr, ssim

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
    if not root.exists():
        raise InputError(f"{root}: no such folder")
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


def _read_sequence(seq: Path) -> tuple[np.ndarray, np.ndarray, list[tuple[str, str]]]:
    """``rs_0``, ``rs_1`` and the (truth stem, anchor) pairs of a sequence folder."""
    truths = [(stem, anchor) for stem, anchor in TRUTHS.items() if (seq / f"{stem}.png").exists()]
    missing = [f for f in ("rs_0.png", "rs_1.png") if not (seq / f).exists()]
    if missing or not truths:
        what = ", ".join(missing + ([] if truths else ["gs_1.png (or gs_1_m.png / gs_1_f.png)"]))
        raise InputError(f"missing {what}")
    rs0 = _rgb(read_image(seq / "rs_0.png"))
    rs1 = _rgb(read_image(seq / "rs_1.png"))
    if rs0.shape != rs1.shape:
        raise InputError(f"rs_0.png is {rs0.shape[1]}x{rs0.shape[0]} but rs_1.png is {rs1.shape[1]}x{rs1.shape[0]}")
    return rs0, rs1, truths


def evaluate_sequence(seq: str | Path, readout_fraction: float, settings: CorrectionSettings | None = None, *,
                      dense: bool = True, keep_images: bool = False) -> list[PairResult]:
    """Evaluate one sequence folder against each truth it holds.

    ``psnr_corrected`` / ``ssim_corrected`` are the global model's (the paper's); with ``dense`` the
    dense model's too.  ``settings`` gives the dense model's quality (default ``best``), trajectory
    and field of view and the interpolation (linear by default); the anchor comes from each truth.

    Raises
    ------
    InputError
        Naming the sequence, when a file is missing, unreadable or of the wrong size.
    """
    seq = Path(seq)
    settings = CorrectionSettings(quality="best") if settings is None else settings
    spec = TimingSpec(readout_fraction=readout_fraction, fps=1.0)
    try:
        rs0, rs1, truths = _read_sequence(seq)
        results = []
        for stem, anchor in truths:
            gs = _rgb(read_image(seq / f"{stem}.png"))
            if gs.shape != rs1.shape:
                raise InputError(f"{stem}.png is {gs.shape[1]}x{gs.shape[0]} but rs_1.png is "
                                 f"{rs1.shape[1]}x{rs1.shape[0]}")
            r = _evaluate_truth(seq.name, stem, (rs0, rs1, gs), spec, replace(settings, anchor=anchor), dense)
            results.append(r if keep_images else replace(r, images={}))
        return results
    except RsfixError as e:
        raise InputError(f"sequence {seq.name}: {e}") from None


def _evaluate_truth(name: str, stem: str, frames, spec: TimingSpec, settings: CorrectionSettings,
                    dense: bool) -> PairResult:
    """``rs_1`` of ``frames = (rs_0, rs_1, truth)`` corrected and scored against the truth."""
    rs0, rs1, gs = frames
    pair = Preview(rs0, rs1, is_input=True)
    glob = replace(settings, model="global", trajectory="constant", hfov_deg=None)
    note, motion = "", None
    try:
        r = correct_still(rs1, spec, glob, preview=pair)
        fixed, motion = r.image, r.motion
    except NoReliableMotion as e:
        fixed = rs1
        note = f"no reliable motion ({e.reason}); left uncorrected"
    images = {"rs": rs1, "corrected": fixed, "truth": gs}
    p_dense = s_dense = None
    if dense:
        fixed_dense = correct_still(rs1, spec, replace(settings, model="dense"), preview=pair).image
        p_dense, s_dense = psnr(fixed_dense, gs), ssim(fixed_dense, gs)
        images["dense"] = fixed_dense
    d = None if motion is None else tuple(float(x) for x in motion.global_px)
    return PairResult(name, stem, settings.anchor, d, psnr(rs1, gs), psnr(fixed, gs), ssim(rs1, gs), ssim(fixed, gs),
                      p_dense, s_dense, note, images)


def summarise(results: list[PairResult]) -> dict:
    """Mean of each metric over the results."""
    keys = ("psnr_raw", "psnr_corrected", "ssim_raw", "ssim_corrected", "psnr_dense", "ssim_dense")
    out = {}
    for k in keys:
        vals = [getattr(r, k) for r in results if getattr(r, k) is not None]
        out[k] = float(np.mean(vals)) if vals else None
    return out
