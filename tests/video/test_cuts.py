"""Shot boundaries (issue #12): found where the match collapses, and never corrected across.

Ground truth: shots of different scenes rendered with an exact rolling shutter, joined by cuts."""

import numpy as np
import pytest

from helpers import shots
from rsfix import CorrectionSettings, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.image.io import read_image, write_image
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import render_clip
from rsfix.video.cuts import ShotDetector
from rsfix.image.luma import luma_u8

FPS = 30.0
T = SensorTiming.from_readout_ms(240, 320, 30.0, fps=FPS)


def test_cuts_are_found_and_nothing_else(photo):
    clip = [f for rs, _ in shots(photo) for f in rs]
    det = ShotDetector()
    starts = [i for i, f in enumerate(clip) if det.push(luma_u8(f))]
    assert starts == [5, 9]
    # within shots with fast motion, a zoom and a vibration: no cut
    det = ShotDetector()
    fast = [p[0] for p in render_clip(photo, MotionPath.constant((900.0, -400.0)), T, 6)]
    assert not any(det.push(luma_u8(f)) for f in fast)


def test_jump_cuts_flashes_and_shake():
    """Fresh-case clips of the harness (rsfix.evaluate.harness.cut_video's): a jump to another place of the same
    scene is a cut (it keeps the histogram; seeds 2 and 8: one still overlaps the shot before, one does not); a
    flash is a shot of its own (a cut on both sides); a hand-held shake of 2-11 Hz cuts nowhere."""
    from rsfix.evaluate import harness

    for seed, kind in ((2, "jump"), (8, "jump"), (4, "flash")):
        rng = np.random.default_rng(seed)
        timing, _ = harness._timing(rng)
        got, _, rs, _, start, watch, _ = harness._cut_clip(rng, (), timing)
        det = ShotDetector()
        starts = [i for i, f in enumerate(rs) if det.push(luma_u8(f))]
        assert got == kind
        assert starts == ([start] if kind == "jump" else [watch[0] + 1, watch[0] + 2]), (seed, starts)
    scene = harness.draw_content(np.random.default_rng(5))[0]
    path = MotionPath.shake((2.3, 7.1, 10.7), (4.0, 3.0, 4.0), 40, 24.0, pan_px_s=(900.0, 300.0), seed=1)
    det = ShotDetector()
    t = SensorTiming.from_readout_fraction(240, 320, 0.9, 24.0)
    assert not any(det.push(luma_u8(rs)) for rs, _ in render_clip(scene, path, t, 40))


def _write(folder, frames):
    folder.mkdir()
    for i, f in enumerate(frames):
        write_image(folder / f"{i:03d}.png", f)


@pytest.mark.parametrize("model", ["global", "dense"])
def test_joined_shots_are_corrected_as_each_alone(tmp_path, photo, model):
    """Every frame of the joined clip within 0.5 dB of correcting its shot on its own (measured: equal)."""
    parts = shots(photo)
    settings = CorrectionSettings(model=model, quality="fast")
    spec = TimingSpec(readout_ms=30.0, fps=FPS)
    _write(tmp_path / "joined", [f for rs, _ in parts for f in rs])
    rep = correct_video(tmp_path / "joined", tmp_path / "out", spec, settings)
    assert rep.cuts == (5, 9) and rep.frames == 14
    m = np.zeros((240, 320), bool)
    m[16:-16, 16:-16] = True
    i = 0
    for k, (rs, gs) in enumerate(parts):
        _write(tmp_path / f"shot{k}", rs)
        correct_video(tmp_path / f"shot{k}", tmp_path / f"alone{k}", spec, settings)
        for j in range(len(rs)):
            joined = psnr(read_image(tmp_path / "out" / f"{i:06d}.png"), gs[j], mask=m)
            alone = psnr(read_image(tmp_path / f"alone{k}" / f"{j:06d}.png"), gs[j], mask=m)
            raw = psnr(rs[j], gs[j], mask=m)
            assert joined >= alone - 0.5, (model, i, joined, alone)
            assert joined > raw + 3, (model, i, joined, raw)
            i += 1
