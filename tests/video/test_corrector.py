"""The streaming Corrector (issue #16): the video path's own core, frames in and corrected frames out, with the
latency each model documents.

Ground truth: clips rendered with an exact rolling shutter (a pan, and a pan with vibration)."""

import numpy as np
import pytest

from helpers import dense
from rsfix import CorrectionSettings, Corrector, InputError, MotionPath, SensorTiming, TimingSpec, correct_video
from rsfix.image.io import read_image, write_image
from rsfix.evaluate.metrics import psnr
from rsfix.sim.simulate import render_clip

FPS = 30.0
T = SensorTiming.from_readout_ms(240, 320, 30.0, fps=FPS)
SPEC = TimingSpec(readout_ms=30.0, fps=FPS)


def _clip(photo, n=12, path=None):
    return [p for p in render_clip(photo, path or MotionPath.constant((240.0, -60.0)), T, n)]


def _stream(corrector, frames):
    """Each output's (index, image, frames pushed when it came out)."""
    out = []
    for f in frames:
        out += [(c.index, c.image, corrector.pushed) for c in corrector.push(f)]
    out += [(c.index, c.image, corrector.pushed) for c in corrector.finish()]
    return out


@pytest.mark.parametrize("settings, held", [
    (CorrectionSettings(trajectory="constant"), 4), (CorrectionSettings(latency="low"), 1),
    (CorrectionSettings(trajectory="auto"), 5), (dense(), 2), (dense(latency="low"), 1)],
    ids=["global-full", "global-low", "global-path", "dense-full", "dense-low"])
def test_each_frame_comes_out_as_soon_as_its_model_allows(photo, settings, held):
    """Frames come out in order, each once ``held`` more frames were pushed (fewer at the end), and the
    corrector reports that latency."""
    clip = _clip(photo)
    c = Corrector(SPEC, settings)
    out = _stream(c, [rs for rs, _ in clip])
    assert [i for i, _, _ in out] == list(range(len(clip)))
    assert all(pushed == min(i + 1 + held, len(clip)) for i, _, pushed in out[:-1])
    assert c.latency_frames == held


@pytest.mark.parametrize("settings", [CorrectionSettings(), dense("fast")], ids=["global", "dense"])
def test_the_video_path_gives_what_the_corrector_gives(tmp_path, photo, settings):
    """correct_video on an image sequence writes exactly the Corrector's frames (it is built on it)."""
    clip = _clip(photo, 9)
    src = tmp_path / "rs"
    src.mkdir()
    for i, (rs, _) in enumerate(clip):
        write_image(src / f"{i:03d}.png", rs)
    correct_video(src, tmp_path / "out", SPEC, settings)
    mine = _stream(Corrector(SPEC, settings), [rs for rs, _ in clip])
    files = sorted((tmp_path / "out").iterdir())
    assert len(files) == len(mine)
    for (_, img, _), f in zip(mine, files):
        np.testing.assert_array_equal(read_image(f), img)


def test_low_latency_corrects_as_well_on_a_pan_and_on_vibration(photo):
    """With latency 'low' (the check looks back only) a pan and a vibrating camera are corrected within 0.5 dB
    of the full lookahead's constant model, and far above uncorrected (measured: the same on the pan, 0.36 dB
    below on the shake, 10-19 dB above uncorrected)."""
    shake = MotionPath.shake((4.0, 7.0), (6.0, 3.0), 16, FPS, pan_px_s=(180.0, 0.0))
    mask = np.zeros((240, 320), bool)
    mask[24:-24, 24:-24] = True
    for path in (None, shake):
        clip = _clip(photo, 16, path)
        scores = {}
        for name, s in (("low", CorrectionSettings(latency="low")),
                        ("full", CorrectionSettings(trajectory="constant"))):
            out = _stream(Corrector(SPEC, s), [rs for rs, _ in clip])
            scores[name] = np.mean([psnr(img, clip[i][1], mask=mask) for i, img, _ in out[1:-1]])
        raw = np.mean([psnr(rs, gs, mask=mask) for rs, gs in clip[1:-1]])
        assert scores["low"] > scores["full"] - 0.5 and scores["low"] > raw + 5, (scores, raw)


def test_arrays_of_any_kind_and_clear_errors(photo):
    """Grey and 16-bit frames come back in their own kind; zoom auto, stabilisation, a path with low latency,
    a size change and an unknown frame rate are refused with what to do."""
    clip = _clip(photo, 4)
    grey = [(rs[..., 1].astype(np.uint16) * 257) for rs, _ in clip]
    out = _stream(Corrector(SPEC), grey)
    assert all(img.dtype == np.uint16 and img.shape == (240, 320) for _, img, _ in out)
    with pytest.raises(InputError, match="whole clip"):
        Corrector(SPEC, CorrectionSettings(zoom="auto"))
    with pytest.raises(InputError, match="whole clip"):
        Corrector(SPEC, CorrectionSettings(stabilize=0.5))
    with pytest.raises(InputError, match="whole clip"):
        Corrector(SPEC, CorrectionSettings(zoom="dynamic"))
    with pytest.raises(InputError, match="latency"):
        CorrectionSettings(trajectory="path", latency="low")
    with pytest.raises(InputError, match="frame rate"):
        Corrector(TimingSpec(readout_ms=30.0))
    c = Corrector(SPEC)
    c.push(clip[0][0])
    with pytest.raises(InputError, match="one size"):
        c.push(clip[1][0][:200])
    with pytest.raises(InputError, match="two frames"):
        d = Corrector(SPEC, dense())
        d.push(clip[0][0])
        d.finish()
    for bad, says in (([1, 2, 3], "push an array"), (None, "push an array"), (np.zeros(10), "shape"),
                      (clip[0][0].astype(np.float64), "0..1 scale"), (clip[0][0].astype(np.int32), "dtype")):
        with pytest.raises(InputError, match=says):
            Corrector(SPEC).push(bad)
    c = Corrector(SPEC)
    c.push(clip[0][0], time_s=1.0)
    with pytest.raises(InputError, match="increasing times"):
        c.push(clip[1][0], time_s=0.5)
    c.finish()
    assert c.finish() == []
    with pytest.raises(InputError, match="new Corrector"):
        c.push(clip[1][0])
    for fps in (0, -30, float("nan")):
        with pytest.raises(InputError, match="more than 0"):
            Corrector(TimingSpec(readout_ms=30.0), fps=fps)


def test_a_live_source_streams_with_low_latency(tmp_path, capsys):
    """A lavfi source: low latency by default, printed; --latency full holds the robust check's frames."""
    from rsfix._cli.main import main
    import json

    args = ["correct", "testsrc2=size=320x240:rate=30", "--input-format", "lavfi", "--readout-ms", "20",
            "--frames", "12", "--json"]
    assert main(args + ["-o", str(tmp_path / "live.mp4")]) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[0])
    assert rep["latency"] == "low" and rep["latency_frames"] == 1 and rep["frames"] == 12
    assert main(args + ["-o", str(tmp_path / "live.mp4"), "--force", "--latency", "full"]) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[0])
    assert rep["latency"] == "full" and rep["latency_frames"] == 5


def test_sigterm_ends_a_live_source_and_keeps_what_was_read(tmp_path):
    """A live source stopped by SIGTERM (as `timeout` does) writes the frames read so far and says so, exit 0;
    --report and --max-crop without the l1 path are refused before any work."""
    import json
    import signal
    import subprocess
    import sys
    import time

    from rsfix._cli.main import main
    from rsfix.media.source import VideoSource

    out = tmp_path / "live.mp4"
    p = subprocess.Popen([sys.executable, "-m", "rsfix", "correct", "testsrc2=size=320x240:rate=30", "--input-format",
                          "lavfi", "-o", str(out), "--readout-ms", "20", "--json"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob(".*part*")):
        time.sleep(0.05)
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    stdout, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    rep = json.loads(stdout.decode().splitlines()[0])
    assert rep["stopped"] and rep["frames"] > 0
    with VideoSource(out) as v:
        assert sum(1 for _ in v.frames()) == rep["frames"]
    live = ["correct", "testsrc2", "--input-format", "lavfi", "-o", str(tmp_path / "r.mp4"), "--readout-ms", "20"]
    assert main(live + ["--report", str(tmp_path / "r.html")]) == 1
    assert not (tmp_path / "r.mp4").exists()
    assert main(live + ["--max-crop", "5"]) == 1


def test_a_refused_frame_leaves_the_stream_able_to_go_on(photo):
    """One frame of the wrong size is refused; the next valid frame is taken (it was refused as 'not after the
    frame before it', the refused frame's time having been kept), and the clip comes out whole."""
    clip = _clip(photo, n=6)
    c = Corrector(SPEC)
    out = c.push(clip[0][0]) + c.push(clip[1][0])
    with pytest.raises(InputError, match="one stream, one size"):
        c.push(clip[2][0][:200])
    for rs, _ in clip[2:]:
        out += c.push(rs)
    out += c.finish()
    assert [o.index for o in out] == list(range(6))
