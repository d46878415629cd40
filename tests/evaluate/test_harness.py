"""The fresh-case harness (rsfix.evaluate.harness, benchmarks/validate.py) in CI's short mode, and the quality
measures it reports (rsfix.evaluate.quality)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import cv2
import numpy as np
import pytest

from rsfix.evaluate import harness
from rsfix.evaluate.quality import flicker, sharpness_kept, torn_share
from rsfix.sim.demo import sample_image
from rsfix.sim.simulate import MotionPath
from rsfix.timing import SensorTiming


def test_centre_displacement_is_the_exact_one_of_a_pan():
    """v / (F (1 - v_y tau)) for a pan (docs/conventions.md), from the iteration for any path."""
    t = SensorTiming.from_readout_fraction(harness.H, harness.W, 0.8, 30.0)
    v = np.array([300.0, -600.0])
    got = harness._centre_displacement(MotionPath.constant(v), t)
    np.testing.assert_allclose(got, v / (30.0 * (1 - v[1] * t.row_time_s)), rtol=1e-9)


def test_a_case_is_its_seed():
    a, b = harness.run_case("motion_pair", 11), harness.run_case("motion_pair", 11)
    assert a.case == b.case and a.measures == b.measures and a.failure == b.failure
    assert harness.run_case("motion_pair", 12).case != a.case


def test_a_case_that_raises_is_a_failure_with_its_seed(monkeypatch):
    def broken(rng, photos=()):
        raise ValueError("boom")

    monkeypatch.setitem(harness.FEATURES, "broken", broken)
    (r,) = harness.run(["broken"], 1, 70)
    assert r.seed == 70 and r.failure == "crashed: ValueError: boom"
    assert harness.summarise([r])["broken"]["failures"] == {"crashed: ValueError: boom": [70]}


def test_short_mode_runs_every_feature_and_reports_tails(capsys):
    spec = importlib.util.spec_from_file_location("validate", Path(__file__).parents[2] / "benchmarks" / "validate.py")
    validate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(validate)
    assert validate.main(["--short"]) == 0
    out = capsys.readouterr().out
    for name in harness.FEATURES:
        assert f"{name}: 3 cases" in out
    results = harness.run(["still_global"], 2, 0)
    doc = harness.summarise(results)["still_global"]
    assert doc["cases"] == 2 and set(doc["measures"].get("torn", {"median": 0, "p95": 0})) == {"median", "p95"}


def test_sharpness_kept_falls_with_interpolation_and_torn_finds_a_block():
    img = cv2.cvtColor(sample_image(), cv2.COLOR_RGB2GRAY)
    half = cv2.warpAffine(img, np.float32([[1, 0, 0.5], [0, 1, 0.5]]), img.shape[::-1], flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REFLECT)
    kept = sharpness_kept(half, img)
    assert 0.2 < kept < 0.7, kept  # a half-pixel linear shift averages neighbours: softer
    assert sharpness_kept(img, img) == pytest.approx(1.0)
    truth = img.copy()
    out = img.copy()
    out[100:132, 100:132] = 255 - out[100:132, 100:132]  # a region made much worse than the input (the truth)
    share = torn_share(out, truth, img)
    assert 0 < share < 0.05
    assert torn_share(img, truth, img) == 0.0
    assert flicker([0.5, 0.9, 0.7]) == pytest.approx(1.8)


def test_the_pair_features_score_each_model_and_say_what_auto_chose():
    """object_pair draws an object moving its own way (said in the case), pan_pair none and approach_pair a camera
    moving forward past a near rectangle; each scores the global model, the dense model and auto on the same pair."""
    obj, pan, ahead = (harness.run_case(f, 5) for f in ("object_pair", "pan_pair", "approach_pair"))
    # the same case with the dense model along another trajectory (validate.py --dense-trajectory): the same
    # draw, the global model's score the same, the dense model's not (rigid by default on a pair)
    assert harness.features("auto") is harness.FEATURES
    same = harness.run_case("approach_pair", 5, table=harness.features("constant"))
    assert same.case == ahead.case and same.measures["gain_global_db"] == ahead.measures["gain_global_db"]
    assert same.measures["gain_dense_db"] != ahead.measures["gain_dense_db"]
    assert "object_px_s" in obj.case and "object_px_s" not in pan.case
    assert 0.3 <= ahead.case["near_depth"] <= 0.7 and 0.005 <= ahead.case["grow_frame"] <= 0.03
    for r in (obj, pan, ahead):
        for m in ("global", "dense", "auto"):
            assert {f"gain_{m}_db", f"sharpness_{m}", f"torn_{m}"} <= set(r.measures)
        assert r.measures["auto_global"] in (0.0, 1.0)
        # per pixel, auto is the dense model exactly
        assert r.measures["auto_global"] == 1.0 or r.measures["gain_auto_db"] == r.measures["gain_dense_db"]
