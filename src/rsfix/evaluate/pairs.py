"""Evaluation on real rolling-shutter pairs with global-shutter ground truth.

A sequence folder holds ``rs_0.png``, ``rs_1.png`` (consecutive RS frames,
rows read top to bottom) and one or more truths of ``rs_1``'s scene:
``gs_1.png`` or ``gs_1_m.png`` (at the middle scanline's instant) and
``gs_1_f.png`` (first scanline).  Each truth is evaluated with the matching
anchor.  ``rs_1`` is corrected with the motion measured between ``rs_0`` and
``rs_1``, with the global model (the paper's) and/or with the dense model
(:func:`rsfix.still.correct_still`, ``rs_1`` as its own second preview frame);
PSNR and SSIM (:mod:`rsfix.evaluate.metrics`) of the uncorrected and corrected frames
against the truth are computed over the whole RGB image (alpha dropped), or over the white pixels of a
``<truth>_mask.png`` beside the truth where there is one (Carla-RS's first-scanline truths mark the
pixels the RS frame never saw).  Beside them, what a viewer sees (:data:`QUALITY_FIELDS`,
:mod:`rsfix.evaluate.quality`): the sharpness kept against the truth and the share of torn blocks.

Only the readout fraction matters: with tau = R / (F H) the frame rate F
cancels between the scaler and the model, so none is needed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError, NoReliableMotion, RsfixError
from ..image.io import read_image
from ..options import CorrectedBy, CorrectionSettings, Model, Trajectory
from ..still import Preview, correct_still
from ..timing import TimingSpec
from .metrics import psnr, ssim
from .quality import sharpness_kept, torn_share

__all__ = ["TRUTHS", "MODEL_FIELDS", "QUALITY_FIELDS", "PairResult", "is_frame_sequence", "find_sequences", "evaluate_sequence",
           "summarise"]

#: Truth file stem -> anchor.
TRUTHS = {"gs_1": "middle", "gs_1_m": "middle", "gs_1_f": "top"}
#: What a viewer sees beside PSNR (:mod:`rsfix.evaluate.quality`), in :attr:`PairResult.quality`: the sharpness
#: kept against the truth of the RS frame and of each model's correction, and each correction's torn share.
QUALITY_FIELDS = ("sharpness_raw", "sharpness_global", "sharpness_dense", "sharpness_auto", "torn_global",
                  "torn_dense", "torn_auto")
#: Model -> its key in :attr:`PairResult.images`, its PSNR and its SSIM field, in the order shown.
MODEL_FIELDS = {"global": ("corrected", "psnr_global", "ssim_global"),
                "dense": ("dense", "psnr_dense", "ssim_dense"), "auto": ("auto", "psnr_auto", "ssim_auto")}


@dataclass(frozen=True)
class PairResult:
    """One (sequence, truth) evaluation; a model's scores are None when it did not run (``*_global``: the
    global model's, whose motion ``displacement_px`` is)."""

    name: str
    truth: str
    anchor: str
    displacement_px: tuple[float, float] | None
    psnr_raw: float
    psnr_global: float | None
    ssim_raw: float
    ssim_global: float | None
    psnr_dense: float | None = None
    ssim_dense: float | None = None
    psnr_auto: float | None = None
    ssim_auto: float | None = None
    note: str = ""
    images: dict = field(default_factory=dict, repr=False, compare=False)
    quality: dict = field(default_factory=dict)

    @property
    def models(self) -> tuple[str, ...]:
        """The models scored (of :data:`MODEL_FIELDS`), in the order shown."""
        return tuple(m for m, (_, p, _) in MODEL_FIELDS.items() if getattr(self, p) is not None)

    def to_json(self) -> dict:
        return {"name": self.name, "truth": self.truth, "anchor": self.anchor,
                "displacement": None if self.displacement_px is None else list(self.displacement_px),
                "psnr_raw": self.psnr_raw, "psnr_global": self.psnr_global,
                "ssim_raw": self.ssim_raw, "ssim_global": self.ssim_global,
                "psnr_dense": self.psnr_dense, "ssim_dense": self.ssim_dense,
                "psnr_auto": self.psnr_auto, "ssim_auto": self.ssim_auto,
                **{k: self.quality.get(k) for k in QUALITY_FIELDS}, "note": self.note}


def is_frame_sequence(seq: str | Path) -> bool:
    """Whether a sequence folder holds three or more frames (``rs_2.png``), corrected as video, not a pair."""
    return (Path(seq) / "rs_2.png").exists()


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
        if any((d / "rs_0.png").exists() for d in seq.iterdir() if d.is_dir()):  # a dataset, one level up
            raise InputError(f"missing {what}: {seq} is a dataset's folder of sequences; evaluate it on its own "
                             f"(rsfix eval {seq})")
        raise InputError(f"missing {what}")
    rs0 = _rgb(read_image(seq / "rs_0.png"))
    rs1 = _rgb(read_image(seq / "rs_1.png"))
    if rs0.shape != rs1.shape:
        raise InputError(f"rs_0.png is {rs0.shape[1]}x{rs0.shape[0]} but rs_1.png is {rs1.shape[1]}x{rs1.shape[0]}")
    return rs0, rs1, truths


def evaluate_sequence(seq: str | Path, readout_fraction: float, settings: CorrectionSettings | None = None, *,
                      dense: bool = True, global_model: bool = True, keep_images: bool = False,
                      auto: bool = False) -> list[PairResult]:
    """Evaluate one sequence folder against each truth it holds.

    With ``global_model``, ``psnr_global`` / ``ssim_global`` and the motion are the global model's
    (the paper's); with ``dense``, ``psnr_dense`` / ``ssim_dense`` the dense model's; a model not run is
    not computed (its fields None); with ``auto``, ``psnr_auto`` / ``ssim_auto`` are ``--model auto``'s (the note
    says what it chose).  ``settings`` gives the dense model's quality (default ``best``), trajectory
    and field of view and the interpolation (linear by default); the anchor comes from each truth.

    Raises
    ------
    InputError
        Naming the sequence, when a file is missing, unreadable or of the wrong size.
    ValueError
        When neither model is asked for.
    """
    seq = Path(seq)
    settings = CorrectionSettings(quality="best") if settings is None else settings
    if is_frame_sequence(seq):
        return evaluate_frames(seq, readout_fraction, settings, dense=dense, global_model=global_model,
                               keep_images=keep_images, auto=auto)
    models = _models(settings, dense, global_model, "constant", auto)
    if settings.trajectory.needs_both_neighbours:
        raise InputError(f"sequence {seq.name}: trajectory {settings.trajectory!r} needs the frames around each one: "
                         "a sequence of three or more (rs_0, rs_1, rs_2, ...)")
    spec = TimingSpec(readout_fraction=readout_fraction, fps=1.0)
    try:
        rs0, rs1, truths = _read_sequence(seq)
        results = []
        for stem, anchor in truths:
            gs = _rgb(read_image(seq / f"{stem}.png"))
            if gs.shape != rs1.shape:
                raise InputError(f"{stem}.png is {gs.shape[1]}x{gs.shape[0]} but rs_1.png is "
                                 f"{rs1.shape[1]}x{rs1.shape[0]}")
            r = _evaluate_truth(seq.name, stem, (rs0, rs1, gs), spec, anchor,
                                [(m, replace(s, anchor=anchor)) for m, s in models], _truth_mask(seq, stem, gs.shape))
            results.append(r if keep_images else replace(r, images={}))
        return results
    except RsfixError as e:
        raise InputError(f"sequence {seq.name}: {e}") from None


def _models(settings: CorrectionSettings, dense: bool, global_model: bool,
            trajectory: str, auto: bool = False) -> list[tuple[str, CorrectionSettings]]:
    """The models to run, each with its settings (the global model's with ``trajectory`` and no field of view)."""
    if not (dense or global_model or auto):
        raise ValueError("nothing to evaluate: give dense=True, global_model=True and/or auto=True")
    out = [("global", replace(settings, model="global", trajectory=trajectory, hfov_deg=None))] if global_model else []
    return out + [(m, replace(settings, model=m)) for m, asked in (("dense", dense), ("auto", auto)) if asked]


def _truth_mask(folder: Path, stem: str, shape) -> np.ndarray | None:
    """The pixels a truth is scored on: the white ones of ``<stem>_mask.png`` if there is one, else None (all)."""
    path = folder / f"{stem}_mask.png"
    if not path.exists():
        return None
    m = read_image(path)
    m = m if m.ndim == 2 else m[..., :3].max(axis=2)
    if m.shape[:2] != tuple(shape[:2]):
        raise InputError(f"{path.name} is {m.shape[1]}x{m.shape[0]} but {stem}.png is {shape[1]}x{shape[0]}")
    mask = m > (m.max() / 2 if m.max() > 0 else 0)
    if not mask.any():
        raise InputError(f"{path.name} marks no pixel to score")
    return mask


def _scores(images: dict, mask) -> tuple:
    """PSNR and SSIM of the RS frame and each correction in ``images`` against ``images["truth"]`` (over
    ``mask``): raw, the global model's and the dense model's (None for a model not in ``images``)."""
    gs = images["truth"]

    def both(key):
        return (psnr(images[key], gs, mask=mask), ssim(images[key], gs, mask=mask)) if key in images else (None, None)

    (pr, sr), (pc, sc), (pd, sd), (pa, sa) = both("rs"), both("corrected"), both("dense"), both("auto")
    return pr, pc, sr, sc, pd, sd, pa, sa


def _quality(images: dict, mask) -> dict:
    """:data:`QUALITY_FIELDS` of ``images`` (the RS frame, the truth and each correction): sharpness against the
    truth over the interior; torn blocks over those ``mask`` (if any) marks whole.  A model not run: None."""
    gs, rs = images["truth"], images["rs"]
    out = {"sharpness_raw": sharpness_kept(rs, gs)}
    for model, key in (("global", "corrected"), ("dense", "dense"), ("auto", "auto")):
        img = images.get(key)
        out[f"sharpness_{model}"] = None if img is None else sharpness_kept(img, gs)
        out[f"torn_{model}"] = None if img is None else torn_share(img, gs, rs, mask=mask)
    return out


def _evaluate_truth(name: str, stem: str, frames, spec: TimingSpec, anchor: str, models: list, mask=None) -> PairResult:
    """``rs_1`` of ``frames = (rs_0, rs_1, truth)`` corrected with each of ``models`` (:func:`_models`) and
    scored against the truth (over ``mask``)."""
    rs0, rs1, gs = frames
    pair = Preview(rs0, rs1, is_input=True)
    images = {"rs": rs1, "truth": gs}
    note, motion = "", None
    for model, s in models:
        try:
            r = correct_still(rs1, spec, s, preview=pair)
        except NoReliableMotion as e:
            if model != "global":
                raise
            r, note = None, f"no reliable motion ({e.reason}); left uncorrected"
        images[MODEL_FIELDS[model][0]] = rs1 if r is None else r.image
        if model == "global" and r is not None:
            motion = r.motion
        if model == "auto" and r.flow is not None:
            note = "; ".join(x for x in (note, f"auto: {r.flow.model}") if x)
    d = None if motion is None else tuple(float(x) for x in motion.global_px)
    return PairResult(name, stem, anchor, d, *_scores(images, mask), _masked(note, mask), images,
                      _quality(images, mask))


def _masked(note: str, mask) -> str:
    said = "" if mask is None else f"scored on the {100 * mask.mean():.1f} % of pixels its mask marks"
    return "; ".join(x for x in (note, said) if x)


def summarise(results: list[PairResult]) -> dict:
    """Mean of each metric over the results."""
    keys = ("psnr_raw", "psnr_global", "ssim_raw", "ssim_global", "psnr_dense", "ssim_dense", "psnr_auto", "ssim_auto")
    out = {}
    for k in keys + QUALITY_FIELDS:
        vals = [getattr(r, k) if k in keys else r.quality.get(k) for r in results]
        vals = [v for v in vals if v is not None]
        out[k] = float(np.mean(vals)) if vals else None
    return out


_FRAME_TRUTH = re.compile(r"^gs_(\d+)(?:_(m|f))?\.png$")


def _frame_truths(seq: Path) -> list[tuple[int, str, str]]:
    """``(frame, stem, anchor)`` of every ``gs_K.png`` / ``gs_K_m.png`` (middle) / ``gs_K_f.png`` (top)."""
    out = []
    for p in sorted(seq.iterdir()):
        m = _FRAME_TRUTH.match(p.name)
        if m:
            out.append((int(m.group(1)), p.stem, "top" if m.group(2) == "f" else "middle"))
    return out


def evaluate_frames(seq: str | Path, readout_fraction: float, settings: CorrectionSettings, *, dense: bool = True,
                    global_model: bool = True, keep_images: bool = False, auto: bool = False) -> list[PairResult]:
    """A sequence of frames (``rs_0.png, rs_1.png, ...``): every frame with a truth is corrected as in video,
    with both neighbours (:func:`rsfix.video.pipeline.correct_video` on the whole sequence, once per
    anchor and model asked for), and scored.  The global model runs with ``settings``' trajectory where it is
    one of its own (``auto``, ``constant``, ``accelerating``, ``path``), else ``auto``."""
    import tempfile

    from ..video.pipeline import correct_video

    seq = Path(seq)
    truths = _frame_truths(seq)
    if not truths:
        raise InputError(f"sequence {seq.name}: no truth (gs_K.png, gs_K_m.png or gs_K_f.png)")
    spec = TimingSpec(readout_fraction=readout_fraction, fps=30.0)  # the time scale cancels: tau is R / (F H)
    glob_traj = settings.trajectory if settings.trajectory.works_with(Model.GLOBAL) else Trajectory.AUTO
    models = _models(settings, dense, global_model, glob_traj, auto)
    images: dict = {}   # (anchor, model) -> {frame: corrected image}
    motions: dict = {}  # (anchor, model) -> its FrameMotion per frame
    with tempfile.TemporaryDirectory(prefix="rsfix-eval-") as tmp:
        for anchor in sorted({a for _, _, a in truths}):
            for name, s in models:
                out = Path(tmp) / f"{anchor}-{name}"
                try:
                    rep = correct_video(seq / "rs_%d.png", out, spec, replace(s, anchor=anchor))
                except RsfixError as e:
                    raise InputError(f"sequence {seq.name}: {e}") from None
                images[anchor, name] = {int(p.stem): read_image(p) for p in out.iterdir()}
                motions[anchor, name] = rep.motions
    results = []
    for k, stem, anchor in truths:
        rs = _rgb(read_image(seq / f"rs_{k}.png"))
        gs = _rgb(read_image(seq / f"{stem}.png"))
        shown = {"rs": rs, "truth": gs, **{MODEL_FIELDS[name][0]: _rgb(images[anchor, name][k]) for name, _ in models}}
        d, note = _global_motion(motions[anchor, "global"][k], glob_traj) if global_model else (None, "")
        if auto:
            note = "; ".join(x for x in (note, f"auto: {motions[anchor, 'auto'][k].corrected_by}") if x)
        mask = _truth_mask(seq, stem, gs.shape)
        r = PairResult(f"{seq.name}/{k}", stem, anchor, d, *_scores(shown, mask), _masked(note, mask), shown,
                       _quality(shown, mask))
        results.append(r if keep_images else replace(r, images={}))
    return results


def _global_motion(m, trajectory: str) -> tuple[tuple[float, float] | None, str]:
    """A frame's displacement by the global model (its ``FrameMotion`` ``m``) and the note it calls for."""
    d = None if m.displacement_px is None else tuple(float(x) for x in m.displacement_px)
    note = "" if m.valid else "no reliable motion (global model); left uncorrected"
    if m.valid and Trajectory(trajectory).needs_both_neighbours and m.corrected_by != CorrectedBy(trajectory):
        note = f"global model: {m.corrected_by} for this frame, not the {trajectory} trajectory"  # said, not silent
    return d, note
