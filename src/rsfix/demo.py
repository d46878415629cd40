"""The built-in demo: simulate, detect, correct a real photograph with known motion."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .correct import apply_correction, plan_correction
from .imageio import read_image, write_image
from .metrics import psnr
from .motion import estimate_motion
from .scaler import displacement_to_velocity, velocity_to_displacement
from .simulate import render_global_shutter, simulate_rolling_shutter
from .timing import SensorTiming

__all__ = ["sample_image", "DemoResult", "run_demo"]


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
             readout_fraction: float = 0.9, size=(400, 300)) -> DemoResult:
    """Simulate two rolling-shutter frames of the sample photo, detect motion, correct frame 1.

    Writes ``rs_0.png``, ``rs_1.png``, ``corrected.png``, ``truth.png`` and
    ``compare.png`` (RS | corrected | truth) to ``out_dir`` (created if
    missing; these five names are overwritten, nothing else is touched).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    src = sample_image()
    w, h = size
    timing = SensorTiming.from_readout_fraction(h, w, readout_fraction, fps)
    rs0, rs1 = simulate_rolling_shutter(src, velocity_px_s, timing, frames=2)
    est = estimate_motion(rs0, rs1)
    if est.global_px is None:  # pragma: no cover - the sample is textured
        raise RuntimeError(f"demo: no reliable motion ({est.reason})")
    v = displacement_to_velocity(est.global_px, timing)
    corr = plan_correction(v, timing, anchor="middle")
    fixed = apply_correction(rs1, corr, interp="cubic")
    t_anchor = 1.0 / fps + corr.anchor_row * timing.row_time_s
    truth = render_global_shutter(src, velocity_px_s, t_anchor, (w, h))
    # Compare away from the borders, where content enters the frame.
    m = 24
    mask = np.zeros((h, w), bool)
    mask[m:-m, m:-m] = True
    d_true = velocity_to_displacement(velocity_px_s, timing)
    files = []
    for name, img in (("rs_0.png", rs0), ("rs_1.png", rs1), ("corrected.png", fixed), ("truth.png", truth),
                      ("compare.png", np.hstack([rs1, fixed, truth]))):
        write_image(out / name, img)
        files.append(out / name)
    return DemoResult(tuple(float(x) for x in velocity_px_s), (v.vx_px_s, v.vy_px_s),
                      tuple(float(x) for x in d_true), tuple(float(x) for x in est.global_px),
                      psnr(rs1, truth, mask=mask), psnr(fixed, truth, mask=mask), tuple(files))
