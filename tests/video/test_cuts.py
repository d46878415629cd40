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
    flash is a light jump at the lit frame, bridged at the frame after it (no cut); a hand-held shake of 2-11 Hz
    cuts nowhere."""
    from rsfix.evaluate import harness

    for seed, kind in ((2, "jump"), (8, "jump"), (4, "flash")):
        rng = np.random.default_rng(seed)
        timing, _ = harness._timing(rng)
        got, _, rs, _, start, watch, _ = harness._cut_clip(rng, (), timing)
        det = ShotDetector()
        edges = [(i, e.cut, e.bridge) for i, e in enumerate(det.step(luma_u8(f)) for f in rs) if e.cut or e.bridge]
        assert got == kind
        lit = watch[0] + 1
        want = [(start, True, 0)] if kind == "jump" else [(lit, True, 0), (lit + 1, False, 2)]
        assert edges == want, (seed, edges)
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


def _flashed(fps=30.0):
    """A pan of the built-in photo (readout 0.8, 16 frames) and the same clip with frame 8 lit up by a flash
    (x1.8 + 60, clipped, as the harness's), and the truths."""
    from rsfix.sim.demo import sample_image

    t = SensorTiming.from_readout_fraction(240, 320, 0.8, fps)
    pairs = list(render_clip(sample_image(), MotionPath.constant((-600.0, 240.0)), t, 16))
    clean, truth = [p[0] for p in pairs], [p[1] for p in pairs]
    lit = list(clean)
    lit[8] = np.clip(clean[8].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8)
    return clean, lit, truth, TimingSpec(readout_fraction=0.8, fps=fps)


@pytest.mark.parametrize("model", ["global", "dense"])
def test_a_flash_is_bridged(model):
    """A flash is no cut of the camera's path: the motion is measured from the frame before it to the frame after,
    the lit frame is corrected along it and no cut is reported.  The global model's tracker corrects the lit frame
    from the bridge and each neighbour from its own side (the motion through a lit frame is not seen: a fresh case
    lost 1.8 dB against its shots alone with the bridge's mean)."""
    from rsfix.video.corrector import Corrector

    clean, lit, truth, spec = _flashed()
    settings = CorrectionSettings(model=model, quality="fast", trajectory="constant")

    def run(clip):
        c = Corrector(spec, settings)
        return [o for f in clip for o in c.push(f)] + c.finish()

    got, ref = run(lit), run(clean)
    assert not any(o.motion.shot_start for o in got)
    m = np.zeros((240, 320), bool)
    m[30:-30, 40:-40] = True
    for k in (7, 9):
        assert psnr(got[k].image, truth[k], mask=m) >= psnr(ref[k].image, truth[k], mask=m) - 0.5, (model, k)
    if model == "global":
        assert [got[k].motion.pairs_used for k in (7, 8, 9)] == [1, 2, 1]
        assert np.allclose(got[8].motion.velocity_px_s, (-600.0, 240.0), atol=6.0), got[8].motion
    raw = psnr(lit[8], np.clip(truth[8].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8), mask=m)
    shown = psnr(got[8].image, np.clip(truth[8].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8), mask=m)
    assert got[8].motion.corrected_by != "none" and shown > raw + 3, (model, shown, raw)


def test_dense_frames_beside_a_flash_fill_from_the_other_side():
    """The dense model's frames beside a flash take the flow across it where their own side saw nothing (the
    content entering the frame; where the bridge stays in the frame and passes the forward-backward check): a
    fresh-case flash (harness ``cut_video`` case 7018: a 30 fps pan of 0.7 readout) loses at most 0.5 dB beside it
    against the clip without the flash (1.80 dB with their own side alone)."""
    from rsfix.evaluate.harness import _corrected_runs, _cut_clip, _mask, _timing

    rng = np.random.default_rng(7018)
    timing, drawn = _timing(rng)
    kind, _, rs, gs, _, watch, unlit = _cut_clip(rng, (), timing)
    assert kind == "flash"
    spec, settings, m = TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps), CorrectionSettings(model="dense"), _mask()
    clean = list(rs)
    clean[watch[0] + 1] = unlit
    got = _corrected_runs(rs, range(len(rs)), spec, settings)
    ref = _corrected_runs(clean, range(len(rs)), spec, settings)
    for k in watch:
        assert psnr(got[k].image, gs[k], mask=m) >= psnr(ref[k].image, gs[k], mask=m) - 0.5, k


def test_dense_frames_beside_a_flash_are_corrected_as_each_side_alone(monkeypatch):
    """Issue #33's measure: the frames beside a flash lose at most 0.5 dB against correcting each side of it alone.
    A harness flash (``cut_video`` drawing flashes only, seed 7111: a 25 fps shaking pan, readout 0.84) lost 5.3 dB
    with the bridge as the dense model's other side wherever it passed its checks; with it only where the own side
    saw nothing, 0.00 dB."""
    from rsfix.evaluate import harness
    from rsfix.evaluate.harness import _corrected_runs, _cut_clip, _mask, _timing

    monkeypatch.setattr(harness, "CUT_KINDS", ("flash",))
    rng = np.random.default_rng(7111)
    timing, drawn = _timing(rng)
    _, _, rs, gs, _, watch, _ = _cut_clip(rng, (), timing)
    spec, m = TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps), _mask()
    settings = CorrectionSettings(model="dense")
    got = _corrected_runs(rs, range(len(rs)), spec, settings)
    a = watch[0] + 1  # the lit frame
    alone = {**dict(enumerate(_corrected_runs(rs[:a], range(a), spec, settings))),
             **{a + 1 + j: o for j, o in enumerate(_corrected_runs(rs[a + 1:], range(a + 1, len(rs)), spec, settings))}}
    for k in watch:
        assert psnr(got[k].image, gs[k], mask=m) >= psnr(alone[k].image, gs[k], mask=m) - 0.5, k


def test_a_pan_onto_brighter_content_is_no_change_of_light(photo):
    """The light is compared on the content both frames show: a pan onto a bright part of the scene raises the
    frame's mean past the light-jump threshold (the harness's case 9102: 83 -> 104 levels at 50 fps, taken for a
    flash, which then hid the real flash two frames later), but the same content keeps its light: no cut, and a
    flash after it is bridged."""
    from rsfix.video.cuts import LIGHT_JUMP

    scene = photo.astype(np.float32) * 0.3
    scene[:, 340:] = photo[:, 340:] * 0.15 + 215  # a bright, textured part to the right
    scene = scene.astype(np.uint8)
    frames = [np.ascontiguousarray(scene[100:340, 64 * k:320 + 64 * k]) for k in range(6)]
    means = [float(luma_u8(f).mean()) for f in frames]
    rises = [abs(b - a) > max(LIGHT_JUMP * max(a, b), 20.0) for a, b in zip(means, means[1:])]
    assert any(rises)  # the whole frames' means jump somewhere on the pan
    det = ShotDetector()
    assert not any(det.push(luma_u8(f)) for f in frames)
    det = ShotDetector()  # the pan's first four frames, then a flash, then the frame after it (2 px on)
    assert not any(det.push(luma_u8(f)) for f in frames[:4])
    lit = np.clip(frames[3].astype(np.float32) * 0.6 + 110, 0, 255).astype(np.uint8)
    after = np.ascontiguousarray(scene[102:342, 194:514])
    steps = [det.step(luma_u8(f)) for f in (lit, after)]
    assert steps[0].cut and steps[1].bridge == 2


def test_a_flash_on_a_bright_scene_is_found(photo):
    """A flash clips a bright scene: its mean cannot rise by a fifth (a fresh case: 201 -> 247 levels on a blurred
    bright photo, the flash missed and the dense model lost 16 dB beside it).  A rise past half the darker frame's
    headroom is a change of light; a pan's small change of exposure is not."""
    import cv2

    from rsfix.video.cuts import LIGHT_JUMP

    bright = np.clip(cv2.GaussianBlur(photo, (0, 0), 1.5).astype(np.float32) * 0.4 + 150, 0, 255).astype(np.uint8)
    pairs = list(render_clip(bright, MotionPath.constant((300.0, 900.0)), T, 8))
    frames = [luma_u8(p[0]) for p in pairs]
    lit = np.clip(frames[4].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8)
    a, b = float(frames[3].mean()), float(lit.mean())
    assert b - a < LIGHT_JUMP * b  # the old test missed it
    det = ShotDetector()
    edges = [det.step(f) for f in frames[:4] + [lit] + frames[5:]]
    assert [(i, e.cut, e.bridge) for i, e in enumerate(edges) if e.cut or e.bridge] == [(4, True, 0), (5, False, 2)]
    det = ShotDetector()  # exposure 8 % up from one frame to the next: no change of light
    assert not any(det.push(np.clip(f.astype(np.float32) * (1.08 if k >= 4 else 1.0), 0, 255).astype(np.uint8))
                   for k, f in enumerate(frames))
