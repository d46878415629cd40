"""The readout measured from footage (issue #11 part 2), against exact rolling-shutter simulation."""

import json

import numpy as np
import pytest

from rsfix import MotionPath, SensorTiming
from rsfix.path.bands import measure_bands
from rsfix.readout.estimate import estimate_readout
from rsfix.rs.scaler import velocity_to_displacement
from rsfix.sim.simulate import render_clip

F = 30.0


def shake(freqs, amps, n, seed=0, pan=(120.0, 40.0)) -> MotionPath:
    return MotionPath.shake(freqs, amps, n, F, pan_px_s=pan, seed=seed)


@pytest.fixture(scope="module")
def big_photo(photo):
    import cv2

    return cv2.resize(photo, (900, 900), interpolation=cv2.INTER_CUBIC)


def clip(scene, path, fraction, n):
    t = SensorTiming.from_readout_fraction(240, 320, fraction, F)
    return [rs for rs, _ in render_clip(scene, path, t, n)]


def test_bands_of_a_steady_pan_all_move_alike(big_photo):
    t = SensorTiming.from_readout_fraction(240, 320, 0.8, F)
    v = (240.0, 60.0)
    a, b = clip(big_photo, MotionPath.constant(v), 0.8, 2)
    bm = measure_bands(a, b)
    assert bm.valid.sum() >= 6
    np.testing.assert_allclose(bm.displacements[bm.valid], [velocity_to_displacement(v, t)] * bm.valid.sum(),
                               atol=0.1)


@pytest.mark.parametrize("fraction", [0.3, 0.7, 1.0])
def test_shake_shows_the_readout(big_photo, fraction):
    """Hand-held shake (2-6 Hz, 2-4 px): within 0.03 of the frame period (measured: exact to 0.01)."""
    est = estimate_readout(clip(big_photo, shake((2.0, 3.5, 6.0), (4.0, 3.0, 2.0), 24), fraction, 24), F)
    assert est.observable and abs(est.readout_fraction - fraction) <= 0.03, est
    assert 0 < est.uncertainty_fraction <= 0.1


def test_steady_motion_is_not_observable(big_photo):
    est = estimate_readout(clip(big_photo, MotionPath.constant((200.0, 50.0)), 0.6, 24), F)
    assert not est.observable and est.readout_fraction is None and "steady" in est.reason
    assert not estimate_readout(clip(big_photo, MotionPath.constant((200.0, 50.0)), 0.6, 3), F).observable


def test_readout_command_and_auto(tmp_path, big_photo, capsys):
    from helpers import make_clip
    from rsfix._cli.main import main

    shaky, steady = tmp_path / "shaky.mp4", tmp_path / "steady.mp4"
    make_clip(shaky, clip(big_photo, shake((2.0, 3.5, 6.0), (4.0, 3.0, 2.0), 24), 0.6, 24), fps=30, crf=18)
    make_clip(steady, clip(big_photo, MotionPath.constant((200.0, 50.0)), 0.6, 12), fps=30, crf=18)
    assert main(["readout", str(shaky), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # the fractions are on a 0.01 grid: 0.63 is within 0.03 (the float difference 0.030000000000000027)
    assert doc["observable"] and abs(doc["readout_fraction"] - 0.6) <= 0.03 + 1e-9 and doc["frames_used"] == 24
    assert doc["readout_ms"] == pytest.approx(doc["readout_fraction"] / 30 * 1e3)
    assert doc["answer"] == {"source": "footage", "readout_fraction": doc["readout_fraction"],
                             "readout_ms": pytest.approx(doc["readout_ms"]),
                             "uncertainty_fraction": doc["uncertainty_fraction"]}
    assert main(["readout", str(shaky), "--fov", "70", "--json"]) == 0  # a lens given (unused by a pan's model)
    assert abs(json.loads(capsys.readouterr().out)["readout_fraction"] - 0.6) <= 0.03 + 1e-9
    assert main(["readout", str(steady), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["observable"] is False and doc["answer"] is None
    assert "--" not in doc["reason"]  # the library's reason names no option; the command says what to give
    assert main(["readout", str(steady)]) == 1
    assert "--readout-ms" in capsys.readouterr().out
    assert main(["correct", str(shaky), "-o", str(tmp_path / "o.mp4"), "--readout", "auto", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["readout_source"] == "footage"
    # steady footage: not measurable, said so; the chain goes on to an announced assumption (#32)
    assert main(["correct", str(steady), "-o", str(tmp_path / "p.mp4"), "--readout", "auto", "--json"]) == 0
    said = capsys.readouterr()
    assert "cannot be measured" in said.err and "assumed" in said.err and "--readout-ms" in said.err
    assert json.loads(said.out)["readout_source"] == "assumed"


@pytest.mark.parametrize("rate,shake_tones,fraction", [
    ((0.0, 5.0, 0.0), ((3.0, (0.6, 0.8, 1.5), 0.3), (6.0, (0.3, 0.3, 0.8), 1.0)), 0.4),
    ((0.0, 5.0, 20.0), ((3.0, (0.6, 0.8, 0.0), 0.3), (6.0, (0.3, 0.3, 0.0), 1.0)), 0.8)])
def test_a_turning_camera_shows_the_readout(big_photo, rate, shake_tones, fraction):
    """A camera shaking in roll (and pitch and yaw), and one rolling steadily while it shakes, through a 70-degree
    pinhole: the translation's path leaves 0.55-0.6 px at every fraction (not observable); the turning camera's
    model (the roll, and the growth off-centre with the focal length it picks) finds the readout (measured:
    within 0.03, contrast 0.36-0.60)."""
    from rsfix.lens import focal_from_fov
    from rsfix.sim.rotating import RotatingCamera

    cam = RotatingCamera(rate, focal_from_fov(320, 70.0), shake=shake_tones)
    est = estimate_readout(clip(big_photo, cam, fraction, 24), F)
    assert est.observable and abs(est.readout_fraction - fraction) <= 0.03, est
    assert est.model.startswith("rotation (roll, pinhole")
    given = estimate_readout(clip(big_photo, cam, fraction, 24), F, focal_px=focal_from_fov(320, 70.0))
    assert given.observable and abs(given.readout_fraction - fraction) <= 0.03, given
    assert given.model.endswith("pinhole 70 degrees, given)"), given.model


def test_a_steadily_turning_camera_is_not_observable(big_photo):
    """Steady rotation looks the same for every readout time, with the turning camera's model too."""
    from rsfix.lens import focal_from_fov
    from rsfix.sim.rotating import RotatingCamera

    cam = RotatingCamera((10.0, 15.0, 25.0), focal_from_fov(320, 60.0))
    est = estimate_readout(clip(big_photo, cam, 0.6, 24), F)
    assert not est.observable and est.readout_fraction is None


def test_bad_arguments_are_input_errors():
    from rsfix import InputError

    frames = [np.zeros((60, 80), np.uint8)] * 5
    for fps, times, said in ((float("nan"), None, "fps nan"), (0, None, "fps 0"), (np.int64(30), [0, 1, 1, 2, 3],
                                                                                    "increasing")):
        with pytest.raises(InputError, match=said):
            estimate_readout(frames, fps, times)
    with pytest.raises(InputError, match="differ"):
        estimate_readout([frames[0], np.zeros((60, 82), np.uint8)], 30)
    with pytest.raises(InputError, match="0..1 scale"):
        estimate_readout([np.full((60, 80), 200.0)] * 5, 30)


def test_a_readout_near_the_frame_period_is_observable():
    """Fresh shaky clips of the harness at readouts 0.95-0.96 (seeds 783, 793: texture, 25 and 50 fps): their
    residual's valley runs into the fraction 1.0, the bound of any readout; they were "not observable" and are
    found within 0.03 (measured 0.002)."""
    from rsfix.evaluate.harness import run_case

    for seed in (783, 793):
        r = run_case("readout_shaky", seed)
        assert r.case["readout"] > 0.94 and r.failure == "", (seed, r.failure)
        assert r.measures["readout_error"] < 0.03


def test_a_translating_camera_is_not_given_a_pinhole():
    """Fresh case 113 of the harness (24 fps, 20 frames, shake 6-8 Hz, readout 0.568): a fixed pinhole's growth
    fitted its bands a little better than none and took the readout to 0.60; the growth must explain clearly more
    (FOCAL_GAIN) to be used."""
    from rsfix.evaluate import harness

    found = {}

    def spy(frames, fps, **kw):
        found["estimate"] = estimate_readout(frames, fps, **kw)
        return found["estimate"]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(harness, "estimate_readout", spy)
        r = harness.run_case("readout_shaky", 113)
    assert found["estimate"].model == "translation"
    assert r.measures["readout_error"] <= 0.03
