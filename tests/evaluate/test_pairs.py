"""Evaluation against ground truth (rsfix.evaluate.pairs, ``rsfix eval``)."""

import json

import numpy as np
import pytest

from rsfix import InputError, SensorTiming, render_global_shutter, simulate_rolling_shutter
from rsfix._cli.main import main
from rsfix.evaluate.pairs import evaluate_sequence, find_sequences
from rsfix.image.io import read_image, write_image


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
        assert r.psnr_global > r.psnr_raw + 8 and r.ssim_global > r.ssim_raw
        assert r.psnr_dense > r.psnr_raw + 8 and r.ssim_dense > r.ssim_raw
    with pytest.raises(ValueError, match="seq_c: missing rs_1.png"):
        evaluate_sequence(tmp_path / "seq_c", 1.0)
    sheet = tmp_path / "sheet.png"
    code = main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--json", "--sheet", str(sheet)])
    out, err = capsys.readouterr()
    assert code == 1  # two sequences failed
    assert "seq_c" in err and "seq_d" in err and "Traceback" not in err
    doc = json.loads(out)
    assert doc["settings"] == {"readout_fraction": 1.0, "model": "both", "quality": "best", "trajectory": "auto",
                               "fov_deg": None, "interp": "cubic-phase"}
    assert [(s["name"], s["truth"]) for s in doc["sequences"]] == [("seq_a", "gs_1"), ("seq_b", "gs_1_m"),
                                                                    ("seq_b", "gs_1_f")]
    assert set(doc["mean"]) == {"psnr_raw", "psnr_global", "ssim_raw", "ssim_global", "psnr_dense",
                                "ssim_dense", "psnr_auto", "ssim_auto", "sharpness_raw", "sharpness_global",
                                "sharpness_dense", "sharpness_auto", "torn_global", "torn_dense", "torn_auto"}
    assert doc["mean"]["psnr_auto"] is None  # not asked for (--model auto)
    for seq in doc["sequences"]:
        assert seq["psnr_dense"] > seq["psnr_raw"] + 8
        # the corrections are about as sharp as the truth and tear nothing; the RS frame's detail is misplaced,
        # not lost (its sharpness near the truth's too)
        for m in ("global", "dense"):
            assert 0.8 < seq[f"sharpness_{m}"] < 1.2 and seq[f"torn_{m}"] == 0.0, seq
        assert 0.8 < seq["sharpness_raw"] < 1.2
    img = read_image(sheet)
    assert img.shape[0] >= 3 * 200 and img.std() > 10
    # a trajectory that needs three frames, on a folder of pairs: refused once, before any work
    assert main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--trajectory", "accelerating"]) == 1
    err = capsys.readouterr().err
    assert err.count("error") == 1 and "holds pairs only" in err
    # a sheet of a format that cannot be written: said before any work
    assert main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--sheet", str(tmp_path / "s.jpgx")]) == 1
    out, err = capsys.readouterr()
    assert "cannot write images with extension '.jpgx'" in err and out == ""


def test_eval_scores_sharpness_and_torn_blocks(tmp_path, texture):
    """A correction blurred by linear interpolation keeps less of the truth's detail than one through the default
    kernel; a pair whose correction is made worse than the RS frame in a region counts those blocks as torn, and a
    truth's mask leaves out the blocks it does not mark whole."""
    from rsfix import CorrectionSettings
    from rsfix.evaluate.quality import torn_share
    from rsfix.options import WarpOptions

    _make_sequences(tmp_path, texture)
    sharp = {i: evaluate_sequence(tmp_path / "seq_a", 1.0, CorrectionSettings(quality="best", warp=WarpOptions(i)))[0]
             for i in ("linear", "cubic-clamped")}
    for m in ("global", "dense"):
        assert sharp["linear"].quality[f"sharpness_{m}"] + 0.1 < sharp["cubic-clamped"].quality[f"sharpness_{m}"], sharp
    gs = read_image(tmp_path / "seq_a" / "gs_1.png")
    rs = read_image(tmp_path / "seq_a" / "rs_1.png")[..., :3]
    bad = gs.copy()
    # the interior starts at (x, y) = (20, 15) and holds 13 x 17 blocks: 4 x 4 of them made worse
    bad[47:111, 52:116] = 255 - bad[47:111, 52:116]
    assert torn_share(bad, gs, rs) == pytest.approx(16 / 221)
    mask = np.ones(gs.shape[:2], bool)
    mask[:, :120] = False  # the torn blocks lie left of x = 120
    assert torn_share(bad, gs, rs, mask=mask) == 0.0 and torn_share(gs, gs, rs, mask=mask) == 0.0


def _frame_sequence(root, size, scene_size, seed, velocity, frames, middle_truth):
    """A folder ``root/seq`` of ``frames`` RS frames of a textured scene moving at ``velocity``, with frame 1's
    middle-scanline truth named ``middle_truth`` and frame 2's first-scanline truth ``gs_2_f``; and that truth."""
    import cv2

    from helpers import textured

    from rsfix import MotionPath
    from rsfix.sim.simulate import render_clip, render_frame

    w, h = size
    t = SensorTiming.from_readout_fraction(h, w, 1.0, 30.0)
    scene = cv2.resize(textured((300, 380), seed=seed), scene_size)
    path = MotionPath.constant(velocity)
    seq = root / "seq"
    seq.mkdir()
    for k, (rs, gs) in enumerate(render_clip(scene, path, t, frames)):
        write_image(seq / f"rs_{k}.png", rs)
        if k == 1:
            write_image(seq / f"{middle_truth}.png", gs)
    top = render_frame(scene, path, frame_time_s=2 / 30.0, row_time_s=0.0, size=(w, h))
    write_image(seq / "gs_2_f.png", top)
    return seq, top


def test_a_sequence_is_corrected_as_video_and_scored(tmp_path):
    """Four frames with truths for frames 1 (middle scanline) and 2 (first scanline): each truth frame is
    corrected with both its neighbours, as in video, and beats the uncorrected frame clearly."""
    seq, top = _frame_sequence(tmp_path, (240, 180), (700, 600), 4, (400.0, 60.0), 4, "gs_1_m")
    results = evaluate_sequence(seq, 1.0, None, dense=False)
    assert [(r.name, r.truth, r.anchor) for r in results] == [("seq/1", "gs_1_m", "middle"), ("seq/2", "gs_2_f", "top")]
    for r in results:
        assert r.psnr_global > r.psnr_raw + 8, r
    # a truth with a mask (Carla-RS's first-scanline truths mark what the RS frame never saw) is scored there only
    spoilt = top.copy()
    spoilt[:, :40] = 255 - spoilt[:, :40]  # pixels no correction can get right
    write_image(seq / "gs_2_f.png", spoilt, replace=True)
    plain = evaluate_sequence(seq, 1.0, None, dense=False)[1]
    mask = np.full(top.shape[:2], 255, np.uint8)
    mask[:, :40] = 0
    write_image(seq / "gs_2_f_mask.png", mask)
    masked = evaluate_sequence(seq, 1.0, None, dense=False)
    assert [r.truth for r in masked] == ["gs_1_m", "gs_2_f"]  # the mask is no truth of its own
    assert masked[1].psnr_global > plain.psnr_global + 5 and "83.3 % of pixels" in masked[1].note
    assert masked[1].psnr_global == pytest.approx(results[1].psnr_global, abs=1.5)  # as without the spoilt band
    assert masked[0].psnr_global == results[0].psnr_global and masked[0].note == ""


def test_trajectories_that_need_neighbours_need_a_sequence(tmp_path):
    from rsfix import CorrectionSettings
    from rsfix.evaluate.pairs import evaluate_sequence

    pair = tmp_path / "pair"
    pair.mkdir()
    with pytest.raises(InputError, match="three or more"):
        evaluate_sequence(pair, 1.0, CorrectionSettings(trajectory="accelerating"))


def _count_models(monkeypatch, module, name):
    """Wrap ``module.name`` (a correction taking its settings third) to record each call's model."""
    real, calls = getattr(module, name), []

    def counted(*a, **k):
        calls.append(a[3].model if name == "correct_video" else a[2].model)
        return real(*a, **k)

    monkeypatch.setattr(module, name, counted)
    return calls


def test_model_dense_runs_and_shows_the_dense_model_only(tmp_path, texture, capsys, monkeypatch):
    import shutil

    import rsfix.evaluate.pairs as ev
    from rsfix import CorrectionSettings

    _make_sequences(tmp_path, texture)
    for broken in ("seq_c", "seq_d"):
        shutil.rmtree(tmp_path / broken)
    calls = _count_models(monkeypatch, ev, "correct_still")
    fast = CorrectionSettings(quality="fast")
    both = evaluate_sequence(tmp_path / "seq_b", 1.0, fast)
    assert calls == ["global", "dense"] * 2 and all(r.models == ("global", "dense") for r in both)
    calls.clear()
    res = evaluate_sequence(tmp_path / "seq_b", 1.0, fast, global_model=False)
    assert calls == ["dense", "dense"]  # the global model not run
    for r, b in zip(res, both):
        assert r.models == ("dense",) and r.psnr_global is None and r.ssim_global is None
        assert r.displacement_px is None and r.note == "" and r.psnr_dense == b.psnr_dense
    with pytest.raises(ValueError, match="nothing to evaluate"):
        evaluate_sequence(tmp_path / "seq_b", 1.0, fast, dense=False, global_model=False)

    def cli(model, *more):
        calls.clear()
        code = main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--quality", "fast", "--model", model, *more])
        out, err = capsys.readouterr()
        assert code == 0, err
        return out

    doc = json.loads(cli("dense", "--json"))
    assert calls == ["dense"] * 3 and len(doc["sequences"]) == 3
    for seq in doc["sequences"]:
        assert seq["psnr_global"] is None and seq["ssim_global"] is None and seq["displacement"] is None
        assert seq["psnr_dense"] > seq["psnr_raw"] + 8
    assert doc["mean"]["psnr_global"] is None and doc["mean"]["ssim_global"] is None
    assert doc["mean"]["psnr_dense"] > doc["mean"]["psnr_raw"] + 8
    head, *rows = cli("dense").splitlines()
    assert head.split() == ["sequence", "truth", "PSNR", "raw", "dense", "SSIM", "raw", "dense"]
    assert len(rows) == 4 and rows[-1].split()[0] == "mean" and all(len(r.split()) == 6 for r in rows[:-1])
    head, *rows = cli("both").splitlines()
    assert head.split().count("global") == 2 and head.split().count("dense") == 2 and "motion px" in head
    assert calls == ["global", "dense"] * 3 and all("(+" in r or "(-" in r for r in rows[:-1])
    head = cli("global").splitlines()[0]
    assert calls == ["global"] * 3 and "dense" not in head and head.split().count("global") == 2
    widths = {}
    for model in ("dense", "both"):
        sheet = tmp_path / f"{model}.png"
        assert f"wrote {sheet}" in cli(model, "--sheet", str(sheet))
        widths[model] = read_image(sheet).shape[1]
    assert widths["dense"] < widths["both"]  # RS | dense | truth | difference: no global panel


def test_a_sequence_with_the_dense_model_only(tmp_path, monkeypatch):
    """A sequence of frames with --model dense: correct_video runs once per anchor with the dense model only,
    and no global model's motion or note is reported."""
    import rsfix.video.pipeline as pipeline
    from rsfix import CorrectionSettings

    seq, _ = _frame_sequence(tmp_path, (160, 120), (500, 400), 5, (300.0, 40.0), 3, "gs_1")
    calls = _count_models(monkeypatch, pipeline, "correct_video")
    res = evaluate_sequence(seq, 1.0, CorrectionSettings(quality="fast", trajectory="accelerating"),
                            global_model=False)
    assert calls == ["dense", "dense"]  # the middle and the top anchor
    assert [(r.name, r.truth) for r in res] == [("seq/1", "gs_1"), ("seq/2", "gs_2_f")]
    for r in res:
        assert r.models == ("dense",) and r.psnr_global is None and r.displacement_px is None and r.note == ""
        assert r.psnr_dense > r.psnr_raw + 5, r
    calls.clear()
    both = evaluate_sequence(seq, 1.0, CorrectionSettings(quality="fast"))
    assert sorted(calls) == ["dense", "dense", "global", "global"]
    assert all(r.models == ("global", "dense") for r in both) and both[0].displacement_px is not None


def test_model_auto_is_scored_in_its_own_column_and_says_what_it_chose(tmp_path, texture, capsys):
    """``--model auto`` on a pan: one velocity fits, the note says so, and auto's scores are its own."""
    import shutil

    _make_sequences(tmp_path, texture)
    for broken in ("seq_c", "seq_d"):
        shutil.rmtree(tmp_path / broken)
    code = main(["eval", str(tmp_path), "--readout-fraction", "1.0", "--quality", "fast", "--model", "auto", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)
    assert doc["settings"]["model"] == "auto" and doc["settings"]["quality"] == "fast"
    for seq in doc["sequences"]:
        assert seq["psnr_dense"] is None and seq["psnr_global"] is None
        assert seq["psnr_auto"] > seq["psnr_raw"] + 8 and seq["torn_auto"] == 0.0
        assert "auto: global" in seq["note"]
    assert doc["mean"]["psnr_auto"] > doc["mean"]["psnr_raw"] + 8
