"""Evaluation, the paper's experiment and pictures."""

import json

import numpy as np
import pytest

from rsfix import SensorTiming, render_global_shutter, simulate_rolling_shutter
from rsfix._cli.main import main
from rsfix.sim.evaluate import evaluate_sequence, find_sequences
from rsfix.image.io import read_image, write_image
from rsfix.sim.metrics import psnr, ssim
from rsfix.sim.paper_experiment import paper_path, run_paper_experiment


def test_ssim_known_values():
    rng = np.random.default_rng(42)
    a = (rng.random((64, 80)) * 255).astype(np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-40, 41, a.shape), 0, 255).astype(np.uint8)
    # reference: skimage.metrics.structural_similarity(a, b, gaussian_weights=True, sigma=1.5,
    #            use_sample_covariance=False, data_range=255), scikit-image 0.26
    assert ssim(a, b) == pytest.approx(0.9539740057695547, abs=1e-9)
    c = (rng.random((64, 80, 3)) * 255).astype(np.uint8)
    d = np.clip(c.astype(int) + rng.integers(-40, 41, c.shape), 0, 255).astype(np.uint8)
    assert ssim(c, d) == pytest.approx(0.9533070004257048, abs=1e-9)  # same, channel_axis=2
    # constant images: SSIM = (2 a b + C1) / (a^2 + b^2 + C1)
    c1 = (0.01 * 255) ** 2
    assert ssim(np.full((32, 32), 100, np.uint8), np.full((32, 32), 120, np.uint8)) == pytest.approx(
        (2 * 100 * 120 + c1) / (100 ** 2 + 120 ** 2 + c1))
    assert ssim(a, a) == pytest.approx(1.0)
    assert psnr(np.zeros((4, 4), np.uint8), np.full((4, 4), 255, np.uint8)) == pytest.approx(0.0)


def test_paper_path_construction():
    t = SensorTiming.from_readout_fraction(240, 320, 0.9, 30.0)
    path = paper_path([(10, 2), (25, 5)], t)
    a = 119.5
    for k, d in ((1, (10, 2)), (2, (25, 5))):
        s = k / 30.0 + (a + d[1]) * t.row_time_s
        assert np.allclose(path.position(s), d)
    assert np.allclose(path.position(a * t.row_time_s), 0)


def test_paper_experiment_small_path():
    path = ((2, -1), (7, -2), (15, 0), (24, 2))
    r = run_paper_experiment(path_px=path, engine="opencv")
    assert [f.index for f in r.frames] == [1, 2, 3, 4]
    for f, truth in zip(r.frames, path):
        assert f.truth_px == truth
        assert f.local_px.shape == (16, 2) and f.valid.sum() >= 8
        assert np.hypot(*np.subtract(f.proposed_px, truth)) < 1.0
        assert np.hypot(*np.subtract(f.proposed_px, f.exhaustive_px)) < 1.0
    doc = r.to_json()
    assert set(doc["frames"][0]) >= {"index", "truth", "proposed", "exhaustive"}
    assert r.exhaustive_s > 0 and r.proposed_s > 0


def _make_sequences(root, texture):
    """Two good simulated sequences (middle and first-scanline truth) and two broken ones."""
    t = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)
    v = (240.0, 90.0)
    rs0, rs1 = simulate_rolling_shutter(texture, v, t, frames=2)
    for name, stems in (("seq_a", {"gs_1": 119.5}), ("seq_b", {"gs_1_m": 119.5, "gs_1_f": 0.0})):
        d = root / name
        d.mkdir()
        write_image(d / "rs_0.png", np.dstack([rs0, np.full(rs0.shape[:2], 255, np.uint8)]))  # RGBA
        write_image(d / "rs_1.png", np.dstack([rs1, np.full(rs1.shape[:2], 255, np.uint8)]))
        for stem, a in stems.items():
            write_image(d / f"{stem}.png", render_global_shutter(texture, v, 1 / 30 + a * t.row_time_s, (320, 240)))
    (root / "seq_c").mkdir()
    write_image(root / "seq_c" / "rs_0.png", rs0)
    (root / "seq_d").mkdir()
    for f in ("rs_0.png", "rs_1.png", "gs_1.png"):
        (root / "seq_d" / f).write_bytes(b"garbage")


def test_eval_library_and_cli(tmp_path, texture, capsys):
    _make_sequences(tmp_path, texture)
    assert [p.name for p in find_sequences(tmp_path)] == ["seq_a", "seq_b", "seq_c", "seq_d"]
    res = evaluate_sequence(tmp_path / "seq_b", 1.0)
    assert [(r.truth, r.anchor) for r in res] == [("gs_1_m", "middle"), ("gs_1_f", "top")]
    for r in res:
        assert r.psnr_corrected > r.psnr_raw + 8 and r.ssim_corrected > r.ssim_raw
        assert r.psnr_dense > r.psnr_raw + 8 and r.ssim_dense > r.ssim_raw
    with pytest.raises(ValueError, match="seq_c: missing rs_1.png"):
        evaluate_sequence(tmp_path / "seq_c", 1.0)
    sheet = tmp_path / "sheet.png"
    code = main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--json", "--sheet", str(sheet)])
    out, err = capsys.readouterr()
    assert code == 1  # two sequences failed
    assert "seq_c" in err and "seq_d" in err and "Traceback" not in err
    doc = json.loads(out)
    assert doc["settings"] == {"readout_fraction": 1.0, "model": "both", "quality": "best", "trajectory": "constant",
                               "fov_deg": None}
    assert [(s["name"], s["truth"]) for s in doc["sequences"]] == [("seq_a", "gs_1"), ("seq_b", "gs_1_m"),
                                                                    ("seq_b", "gs_1_f")]
    assert set(doc["mean"]) == {"psnr_raw", "psnr_corrected", "ssim_raw", "ssim_corrected", "psnr_dense",
                                "ssim_dense"}
    for seq in doc["sequences"]:
        assert seq["psnr_dense"] > seq["psnr_raw"] + 8
    img = read_image(sheet)
    assert img.shape[0] >= 3 * 200 and img.std() > 10


def test_plots_written(tmp_path, texture, capsys):
    t = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)
    rs0, rs1 = simulate_rolling_shutter(texture, (150.0, 30.0), t, frames=2)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_image(a, rs0)
    write_image(b, rs1)
    plot, cmp_ = tmp_path / "plot.png", tmp_path / "cmp.png"
    assert main(["motion", str(a), str(b), "--plot", str(plot)]) == 0
    p = read_image(plot)
    assert p.shape == (240, 320, 3)
    # the drawing changed the frame (vectors, boxes) but kept it recognisable
    assert 0 < np.mean(np.any(p != rs0, axis=2)) < 0.5
    assert np.any(np.all(p == (40, 200, 60), axis=2))  # green: valid windows
    assert main(["correct", str(b), "-o", str(tmp_path / "fixed.png"), "--velocity", "150,30", "--readout-ms",
                 "33", "--compare", str(cmp_)]) == 0
    c = read_image(cmp_)
    assert c.shape == (240, 2 * 320 + 4, 3) and c.std() > 10
    capsys.readouterr()


@pytest.mark.slow
def test_bench_paper_cli_plot(tmp_path, capsys):
    fig = tmp_path / "fig9.png"
    assert main(["bench", "paper", "--engine", "opencv", "--plot", str(fig), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["frames"]) == 9
    for f in doc["frames"]:
        assert np.hypot(*np.subtract(f["proposed"], f["truth"])) <= 1.0
        assert np.hypot(*np.subtract(f["proposed"], f["exhaustive"])) <= 1.0
    img = read_image(fig)
    assert img.shape == (720, 640, 3) and img.std() > 10
