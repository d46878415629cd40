"""Video and image-sequence input/output (rsfix.media)."""

from fractions import Fraction

import av
import numpy as np
import pytest

from helpers import clip_frames, decode_y, make_clip, textured

from rsfix import MotionPath
from rsfix._cli.main import main
from rsfix.errors import InputError
from rsfix.image.io import read_image, write_image
from rsfix.image.frame import RgbFrame, rgb_to_yuv420
from rsfix.media.sequence import SequenceWriter
from rsfix.media.writer import VideoWriter
from rsfix.media.probe import is_sequence, is_video_file
from rsfix.media.source import open_source


def test_timestamps_audio_rotation_metadata(tmp_path, texture):
    n = 20
    rs, _, _ = clip_frames(texture, MotionPath.constant((120.0, 30.0)), n)
    pts = np.cumsum([0] + [1 / 30 if i % 3 else 1 / 20 for i in range(n - 1)])  # variable frame rate
    src, out = tmp_path / "in.mp4", tmp_path / "out.mp4"
    make_clip(src, rs, audio=True, rotation=90, pts=pts)
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--quiet", "--crf", "30",
                 "--preset", "ultrafast"]) == 0
    a, b = decode_y(src), decode_y(out)
    assert len(a) == len(b) == n
    assert np.allclose([x[1] for x in a], [x[1] for x in b], atol=1e-6)
    assert all(x[2] == 90 for x in b)
    ca, cb = av.open(str(src)), av.open(str(out))
    assert cb.metadata.get("title") == "rsfix test clip"
    pa = [bytes(p) for p in ca.demux(audio=0) if p.size]
    pb = [bytes(p) for p in cb.demux(audio=0) if p.size]
    assert len(pa) > 10 and pa == pb
    ca.close()
    cb.close()


def test_corrupt_and_truncated(tmp_path, texture, capsys):
    rs, _, _ = clip_frames(texture, MotionPath.constant((100.0, 0.0)), 8)
    src = tmp_path / "in.mp4"
    make_clip(src, rs)
    data = src.read_bytes()
    trunc = tmp_path / "trunc.mp4"
    trunc.write_bytes(data[: len(data) // 2])
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\x00\x00\x00\x18ftypisom" + bytes(range(256)) * 40)
    for bad in (trunc, junk):
        out = tmp_path / "out.mp4"
        code = main(["correct", str(bad), "-o", str(out), "--readout-ms", "30", "--quiet"])
        err = capsys.readouterr().err
        assert code == 1 and "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert not out.exists() and not list(tmp_path.glob(".out*"))


def test_interrupt_leaves_no_output(tmp_path, texture, monkeypatch):
    """Ctrl-C in the middle of a clip: no output file, no temporary file left behind."""
    import rsfix.media.writer as vio

    rs, _, _ = clip_frames(texture, MotionPath.constant((100.0, 0.0)), 8)
    src, out = tmp_path / "in.mp4", tmp_path / "out.mp4"
    make_clip(src, rs)
    real = vio.VideoWriter.write
    calls = {"n": 0}

    def interrupted(self, frame):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        real(self, frame)

    monkeypatch.setattr(vio.VideoWriter, "write", interrupted)
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--quiet"]) == 130
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["in.mp4"]


def test_other_encoder(tmp_path, texture):
    rs, _, _ = clip_frames(texture, MotionPath.constant((100.0, 0.0)), 5)
    src, out = tmp_path / "in.mp4", tmp_path / "out.mkv"
    make_clip(src, rs)
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "30", "--quiet", "--codec", "mpeg4"]) == 0
    c = av.open(str(out))
    assert c.streams.video[0].codec_context.name == "mpeg4" and len(list(c.decode(video=0))) == 5
    c.close()
    assert main(["correct", str(src), "-o", str(tmp_path / "x.mp4"), "--readout-ms", "30", "--quiet", "--codec",
                 "no-such-codec"]) == 1
    assert not (tmp_path / "x.mp4").exists()


# -- what is a sequence, what is a video ------------------------------------------------


def _write_sequence(folder, n, shape=(20, 30)):
    folder.mkdir()
    frames = [textured(shape, seed=i) for i in range(n)]
    for i, f in enumerate(frames):
        write_image(folder / f"{i:03d}.png", f)
    return frames


def _encode(path, frames, fps=30, **kw):
    """Frames (RGB) through VideoWriter without a source, lossless; the writer is returned closed."""
    w = VideoWriter(path, None, crf=0, preset="ultrafast", fps=fps, **kw)
    for i, f in enumerate(frames):
        w.write(RgbFrame(f, i / fps, i, f"{i}"))
    w.close()
    return w


def test_is_sequence_and_is_video_file(tmp_path):
    seq = tmp_path / "seq"
    _write_sequence(seq, 2)
    assert is_sequence(seq) and is_sequence("frames/%05d.png") and is_sequence(str(tmp_path / "f_%d.png"))
    assert not is_sequence(seq / "000.png") and not is_sequence("clip.mp4") and not is_sequence("100%.png")
    clip = tmp_path / "clip.mp4"
    _encode(clip, [textured((48, 64))] * 3)
    assert is_video_file(clip)
    notes = tmp_path / "notes.txt"
    notes.write_text("not a video")
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(bytes(range(256)) * 8)
    for path in (seq / "000.png", seq, tmp_path / "missing.mp4", notes, junk):
        assert not is_video_file(path), path


# -- sources ----------------------------------------------------------------------------


def test_open_source_on_a_folder_of_images(tmp_path):
    seq = tmp_path / "seq"
    frames = _write_sequence(seq, 3)
    (seq / "readme.txt").write_text("not an image, not a frame")
    with open_source(seq, fps=24) as src:
        assert src.info.width == 30 and src.info.height == 20 and src.info.fps == 24.0 and src.info.frames == 3
        got = list(src.frames())
    assert [f.name for f in got] == ["000.png", "001.png", "002.png"] and [f.pts for f in got] == [0, 1, 2]
    assert [f.time_s for f in got] == [0.0, 1 / 24, 2 / 24]
    assert all(np.array_equal(f.image, frames[i]) for i, f in enumerate(got))
    # a printf pattern, also one starting at 1
    assert len(open_source(str(seq / "%03d.png"), fps=24).files) == 3
    ones = tmp_path / "ones"
    ones.mkdir()
    for i in (1, 2):
        write_image(ones / f"im{i}.png", frames[i])
    assert [p.name for p in open_source(str(ones / "im%d.png"), fps=24).files] == ["im1.png", "im2.png"]


def test_open_source_refuses(tmp_path):
    seq = tmp_path / "seq"
    _write_sequence(seq, 3)
    with pytest.raises(InputError, match="fps"):
        open_source(seq)  # an image sequence does not say its frame rate
    write_image(seq / "003.png", textured((22, 30)))
    frames = open_source(seq, fps=24).frames()
    for _ in range(3):
        next(frames)
    with pytest.raises(InputError, match="003.png"):
        next(frames)  # the size changed at the fourth frame: the error names it
    (tmp_path / "empty").mkdir()
    for bad, kw in ((tmp_path / "empty", {"fps": 24}), (tmp_path / "missing.mp4", {})):
        with pytest.raises(InputError, match=bad.name):
            open_source(bad, **kw)
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(InputError, match="junk.mp4"):
        open_source(junk)


# -- writers ----------------------------------------------------------------------------


def test_video_writer_round_trip(tmp_path):
    """RGB frames in, the same luma planes out (lossless), one frame per write at i / fps."""
    frames = [textured((48, 64), seed=i) for i in range(4)]
    for fps in (30, 25):
        out = tmp_path / f"out{fps}.mp4"
        w = _encode(out, frames, fps=fps)
        assert w.frames_written == 4 and not w.padded and out.exists()
        with open_source(out) as src:
            assert (src.info.width, src.info.height, src.info.fps, src.info.frames) == (64, 48, float(fps), 4)
            got = list(src.frames())
        assert np.allclose([f.time_s for f in got], np.arange(4) / fps, atol=1e-9)
        for f, img in zip(got, frames):
            expect = rgb_to_yuv420(RgbFrame(img, 0.0))
            assert np.array_equal(f.y, expect.y) and np.array_equal(f.u, expect.u) and np.array_equal(f.v, expect.v)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out25.mp4", "out30.mp4"]  # no temporary left


def test_video_writer_pads_odd_sizes(tmp_path):
    frames = [textured((121, 161), seed=i) for i in range(3)]
    w = _encode(tmp_path / "odd.mp4", frames)
    assert w.padded
    with open_source(tmp_path / "odd.mp4") as src:
        got = [f.y for f in src.frames()]
    assert len(got) == 3 and got[0].shape == (122, 162)  # one replicated row and column
    for y, img in zip(got, frames):
        assert np.array_equal(y[:121, :161], rgb_to_yuv420(RgbFrame(img, 0.0)).y)
        assert np.array_equal(y[:, 161], y[:, 160]) and np.array_equal(y[121], y[120])


def test_video_writer_keeps_the_sources_timestamps(tmp_path):
    """Variable frame rate through VideoSource -> VideoWriter: every timestamp and luma plane kept."""
    frames = [textured((48, 64), seed=i) for i in range(5)]
    pts = [0.0, 1 / 30, 2 / 30, 2 / 30 + 1 / 20, 2 / 30 + 2 / 20]
    make_clip(tmp_path / "in.mp4", frames, pts=pts)
    with open_source(tmp_path / "in.mp4") as src:
        w = VideoWriter(tmp_path / "out.mp4", src, crf=0, preset="ultrafast")
        planes = []
        for f in src.frames(on_packet=w.copy_packet):
            planes.append(f.y.copy())
            w.write(f)
        w.close()
    with open_source(tmp_path / "out.mp4") as out:
        got = list(out.frames())
    assert np.allclose([f.time_s for f in got], pts, atol=1e-6)
    assert all(np.array_equal(f.y, p) for f, p in zip(got, planes))


def test_video_writer_leaves_nothing_when_not_ok(tmp_path):
    w = VideoWriter(tmp_path / "bad.mp4", None, fps=30)
    w.write(RgbFrame(textured((48, 64)), 0.0, 0))
    w.close(ok=False)
    VideoWriter(tmp_path / "empty.mp4", None, fps=30).close()  # no frame written: no file either
    assert list(tmp_path.iterdir()) == []


def test_video_writer_publishes_nothing_when_the_flush_fails(tmp_path):
    """A full disk (or an encoder error) while the last frames are flushed: no truncated file at the target."""
    w = VideoWriter(tmp_path / "full.mp4", None, fps=30)
    for i in range(5):
        w.write(RgbFrame(textured((48, 64), seed=i), i / 30, i))
    muxed = w._mux

    def full(packet, n=[0]):
        n[0] += 1
        if n[0] > 1:
            raise OSError(28, "No space left on device")
        muxed(packet)

    w._mux = full
    with pytest.raises(OSError):
        w.close(ok=True)
    assert list(tmp_path.iterdir()) == []


def test_sequence_writer_is_atomic(tmp_path):
    img = textured((20, 30))
    target = tmp_path / "out"
    w = SequenceWriter(target)
    w.write(RgbFrame(img, 0.0, 0))
    w.write(RgbFrame(img, 0.1, 1))
    assert not target.exists()  # frames go to a temporary folder beside the target
    w.close(ok=False)
    assert list(tmp_path.iterdir()) == []
    w = SequenceWriter(target)
    for i in range(2):
        w.write(RgbFrame(img, i / 10, i))
    w.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in target.iterdir()) == ["000000.png", "000001.png"]
    assert np.array_equal(read_image(target / "000001.png"), img)


def test_sequence_writer_does_not_replace_frames_unless_forced(tmp_path):
    img = textured((20, 30))
    target = tmp_path / "out"
    target.mkdir()
    (target / "000000.png").write_bytes(b"old frame")
    with pytest.raises(InputError, match="force"):
        SequenceWriter(target)
    assert (target / "000000.png").read_bytes() == b"old frame"
    w = SequenceWriter(target, force=True)
    w.write(RgbFrame(img[::-1].copy(), 0.0, 0))
    w.close()
    assert np.array_equal(read_image(target / "000000.png"), img[::-1])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the temporary folder is gone
    empty = tmp_path / "empty"
    empty.mkdir()
    w = SequenceWriter(empty)  # an existing empty folder needs no force
    w.write(RgbFrame(img, 0.0, 0))
    w.close()
    assert [p.name for p in empty.iterdir()] == ["000000.png"]
    # a pattern may share its folder with other files, but not with its own first frame
    shared = tmp_path / "shared"
    shared.mkdir()
    (shared / "notes.txt").write_text("keep")
    w = SequenceWriter(shared / "f_%03d.png")
    w.write(RgbFrame(img, 0.0, 0))
    w.close()
    assert sorted(p.name for p in shared.iterdir()) == ["f_000.png", "notes.txt"]
    with pytest.raises(InputError, match="force"):
        SequenceWriter(shared / "f_%03d.png")
    with pytest.raises(InputError, match="missing"):
        SequenceWriter(tmp_path / "missing" / "out")  # the parent folder must exist


def test_a_live_lavfi_source_with_a_frame_limit(tmp_path, capsys):
    """Anything FFmpeg opens as an input format works as INPUT (a filter graph here), read once, stopped by
    --frames; its raw frames are encoded as H.264 without a note."""
    from rsfix._cli.main import main
    from rsfix.media.source import VideoSource

    out = tmp_path / "live.mp4"
    assert main(["correct", "testsrc2=size=320x240:rate=30", "--input-format", "lavfi", "-o", str(out),
                 "--readout-ms", "20", "--frames", "24", "--quiet"]) == 0
    assert "note" not in capsys.readouterr().out
    with VideoSource(out) as v:
        assert sum(1 for _ in v.frames()) == 24 and v.stream.codec_context.name == "h264"
    assert main(["correct", "testsrc2", "--input-format", "lavfi", "-o", str(tmp_path / "s.mp4"), "--readout-ms",
                 "20", "--stabilize"]) == 1
    assert "reads the input twice" in capsys.readouterr().err


def test_an_avi_output_keeps_the_frames_in_order(tmp_path):
    """AVI stores no presentation order: without B-frames the decoded frames come in order (they were
    shuffled: 1, 3, 4, 2, ...)."""
    import av

    from rsfix._cli.main import main

    out = tmp_path / "live.avi"
    assert main(["correct", "testsrc2=size=320x240:rate=30", "--input-format", "lavfi", "-o", str(out),
                 "--readout-ms", "20", "--frames", "12", "--quiet"]) == 0
    with av.open(str(out)) as c:
        pts = [f.pts for f in c.decode(video=0)]
    assert len(pts) == 12 and pts == sorted(pts)


def test_an_avi_from_a_file_keeps_its_frame_rate_and_a_webm_gets_vp9(tmp_path, capsys):
    """AVI has no timestamps: its time base is one frame (an MP4's 1/15360 read back as 15360 fps, with a
    frame count of every tick); WebM takes VP8/VP9/AV1 only, so H.264 input becomes VP9 there."""
    import av

    from rsfix._cli.main import main

    src = tmp_path / "in.mp4"
    assert main(["correct", "testsrc2=size=320x240:rate=30", "--input-format", "lavfi", "-o", str(src),
                 "--readout-ms", "20", "--frames", "10", "--quiet"]) == 0
    with av.open(str(src)) as c:
        assert c.streams.video[0].time_base != Fraction(1, 30)  # the case: a finer time base than the rate
    out = tmp_path / "o.avi"
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "20", "--quiet"]) == 0
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.average_rate == 30 and s.frames == 10 and sum(1 for _ in c.decode(s)) == 10
    assert main(["correct", str(out), "-o", str(tmp_path / "back.mp4"), "--readout-ms", "20", "--quiet"]) == 0
    web = tmp_path / "o.webm"
    capsys.readouterr()
    assert main(["correct", str(src), "-o", str(web), "--readout-ms", "20"]) == 0
    said = capsys.readouterr()
    assert "written as VP9" in said.out + said.err
    with av.open(str(web)) as c:
        assert c.streams.video[0].codec_context.name == "vp9" and sum(1 for _ in c.decode(video=0)) == 10


def test_audio_a_container_refuses_is_re_encoded_not_dropped(tmp_path, capsys):
    """WebM takes no AAC: the audio comes out as Opus, as long as it went in (it was dropped with a note)."""
    from fractions import Fraction

    src = tmp_path / "in.mp4"
    with av.open(str(src), "w") as o:
        v = o.add_stream("libx264", rate=30)
        v.width, v.height, v.pix_fmt = 160, 120, "yuv420p"
        a = o.add_stream("aac", rate=44100)
        a.layout = "stereo"
        img = textured((120, 160), seed=3)
        for i in range(15):
            f = av.VideoFrame.from_ndarray(np.ascontiguousarray(np.roll(img, 3 * i, axis=1)), format="rgb24")
            f.pts, f.time_base = i, Fraction(1, 30)
            for p in v.encode(f):
                o.mux(p)
        for k in range(22):  # 22 x 1024 samples: 0.51 s
            x = (0.3 * np.sin(2 * np.pi * 440 * (np.arange(1024) + 1024 * k) / 44100)).astype(np.float32)
            af = av.AudioFrame.from_ndarray(np.stack([x, x]), format="fltp", layout="stereo")
            af.sample_rate, af.pts = 44100, 1024 * k
            for p in a.encode(af):
                o.mux(p)
        for s in (v, a):
            for p in s.encode():
                o.mux(p)
    out = tmp_path / "o.webm"
    assert main(["correct", str(src), "-o", str(out), "--readout-ms", "20"]) == 0
    said = capsys.readouterr()
    assert "re-encoded as Opus" in said.out + said.err
    with av.open(str(out)) as c:
        assert [s.codec_context.name for s in c.streams] == ["vp9", "opus"]
        seconds = sum(f.samples for f in c.decode(audio=0)) / 48000
    assert seconds == pytest.approx(22 * 1024 / 44100, abs=0.03)
