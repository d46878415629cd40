"""The built-in demo: simulate, detect, correct a real photograph with known motion."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..evaluate.metrics import psnr
from ..image.io import read_image, write_image
from ..options import CorrectionSettings, WarpOptions
from ..rs.scaler import velocity_to_displacement
from ..still import Preview, correct_still
from ..timing import TimingSpec
from .simulate import render_global_shutter, simulate_rolling_shutter

__all__ = ["sample_image", "DemoResult", "run_demo", "NAMES"]

#: The files the demo writes.
NAMES = ("rs_0.png", "rs_1.png", "corrected.png", "truth.png", "compare.png")


def sample_image() -> np.ndarray:
    """The shipped sample photograph (NASA astronaut Eileen Collins, public domain; from scikit-image)."""
    with resources.as_file(resources.files("rsfix") / "data" / "astronaut.jpg") as p:
        return read_image(p)


@dataclass(frozen=True)
class DemoResult:
    true_velocity_px_s: tuple[float, float]
    estimated_velocity_px_s: tuple[float, float]
    true_displacement_px: tuple[float, float]
    estimated_displacement_px: tuple[float, float]
    psnr_raw_db: float
    psnr_corrected_db: float
    files: tuple[Path, ...]


def run_demo(out_dir: str | Path, *, velocity_px_s=(540.0, 150.0), fps: float = 30.0,
             readout_fraction: float = 0.9, size=(400, 300), force: bool = False) -> DemoResult:
    """Simulate two rolling-shutter frames of the sample photo, detect motion, correct frame 1.

    Writes ``rs_0.png``, ``rs_1.png``, ``corrected.png``, ``truth.png`` and
    ``compare.png`` (RS | corrected | truth) to ``out_dir`` (created if
    missing; existing files of these names are replaced only with ``force``).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} is a file: give a folder for the demo's pictures")
    clash = [n for n in NAMES if (out / n).exists()]
    if clash and not force:
        raise InputError(f"{out} already holds {', '.join(clash)} from an earlier run: choose another folder (-o DIR) "
                         "or pass --force")
    out.mkdir(parents=True, exist_ok=True)
    src = sample_image()
    w, h = size
    spec = TimingSpec(readout_fraction=readout_fraction, fps=fps)
    timing = spec.resolve(h, w)
    rs0, rs1 = simulate_rolling_shutter(src, velocity_px_s, timing, frames=2)
    r = correct_still(rs1, spec, CorrectionSettings(warp=WarpOptions("cubic")),
                      preview=Preview(rs0, rs1, is_input=True))
    fixed, v, est = r.image, r.velocity, r.motion
    t_anchor = 1.0 / fps + r.correction.anchor_row * timing.row_time_s
    truth = render_global_shutter(src, velocity_px_s, t_anchor, (w, h))
    # Compare away from the borders, where content enters the frame.
    m = 24
    mask = np.zeros((h, w), bool)
    mask[m:-m, m:-m] = True
    d_true = velocity_to_displacement(velocity_px_s, timing)
    files = []
    for name, img in zip(NAMES, (rs0, rs1, fixed, truth, np.hstack([rs1, fixed, truth]))):
        write_image(out / name, img, replace=force)
        files.append(out / name)
    return DemoResult(tuple(float(x) for x in velocity_px_s), (v.vx_px_s, v.vy_px_s),
                      tuple(float(x) for x in d_true), tuple(float(x) for x in est.global_px),
                      psnr(rs1, truth, mask=mask), psnr(fixed, truth, mask=mask), tuple(files))
