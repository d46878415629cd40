"""Every bad input and fault a new user hits (issue #14): a corpus generated here, run through the commands.

The contract (README): no crash, no traceback, one line on stderr, exit code 1 (2 for usage), no
partial output, the input unchanged.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import make_clip, textured
from rsfix._cli.main import main
from rsfix.image.io import read_image, write_image


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("corpus")
    tex = textured((300, 400), seed=2)
    frames = [np.ascontiguousarray(tex[i * 2:i * 2 + 240, i * 3:i * 3 + 320]) for i in range(12)]
    make_clip(d / "good.mp4", frames, fps=30, crf=18)
    data = (d / "good.mp4").read_bytes()
    files = {"good.mp4": None, "empty.mp4": b"", "text.mp4": b"this is not a video\n" * 20,
             "trunc_10.mp4": data[:len(data) // 10], "trunc_50.mp4": data[:len(data) // 2],
             "flipped.mp4": data[:2000] + bytes(b ^ 0xFF for b in data[2000:4000]) + data[4000:],
             "image_as.mp4": None, "video_as.png": data}
    for name, content in files.items():
        if content is not None:
            (d / name).write_bytes(content)
    write_image(d / "a.png", frames[0])
    write_image(d / "b.png", frames[1])
    (d / "image_as.mp4").write_bytes((d / "a.png").read_bytes())
    write_image(d / "tiny.png", frames[0][:1, :1])
    write_image(d / "strip.png", frames[0][:2, :])
    write_image(d / "deep.png", frames[0].astype(np.uint16) * 257)
    write_image(d / "gray.png", frames[0][..., 0])
    return d


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def clean(code, err, *, ok=(1,)):
    """The error contract: the exit code, one line, no traceback."""
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("rsfix: ")]
    assert code in ok, (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    assert len(lines) <= 1, err


def no_partial(folder: Path):
    assert not [p for p in folder.rglob("*") if ".part" in p.name], list(folder.rglob("*.part*"))


BAD_VIDEOS = ["empty.mp4", "text.mp4", "trunc_10.mp4", "image_as.mp4"]


@pytest.mark.parametrize("name", BAD_VIDEOS)
def test_unreadable_video_is_named(corpus, capsys, name, tmp_path):
    before = (corpus / name).read_bytes()
    code, out, err = run(capsys, "correct", corpus / name, "-o", tmp_path / "o.mp4", "--readout-ms", "20")
    if name == "image_as.mp4":  # an image named .mp4 is a still: it needs its motion
        clean(code, err)
        assert "needs its motion" in err
    else:
        clean(code, err)
        assert "not a readable image or video" in err or "no video frame" in err, err
    assert (corpus / name).read_bytes() == before and not (tmp_path / "o.mp4").exists()
    no_partial(tmp_path)


def test_truncated_video_is_reported(corpus, capsys, tmp_path):
    code, out, err = run(capsys, "correct", corpus / "trunc_50.mp4", "-o", tmp_path / "o.mp4", "--readout-ms", "20",
                         "--quiet")
    clean(code, err, ok=(0, 1))
    assert code == 1 or "truncated" in err, err
    no_partial(tmp_path)


def test_a_variable_frame_rate_mkv_is_not_called_truncated(capsys, tmp_path):
    """Matroska says no frame count: the duration at the average rate over-counts a variable frame rate (33 and
    60 ms gaps here), which was reported as a truncated file; a file cut short still is."""
    import av
    from fractions import Fraction

    tex = textured((300, 400), seed=1)
    src = tmp_path / "vfr.mkv"
    with av.open(str(src), "w") as c:
        s = c.add_stream("libx264", rate=30)
        s.width, s.height, s.pix_fmt, s.time_base = 320, 240, "yuv420p", Fraction(1, 1000)
        for i in range(40):
            f = av.VideoFrame.from_ndarray(np.ascontiguousarray(tex[i:i + 240, i:i + 320]),
                                           format="rgb24")
            f.pts, f.time_base = sum(33 if k % 2 else 60 for k in range(i)), Fraction(1, 1000)
            for p in s.encode(f):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    code, out, err = run(capsys, "correct", src, "-o", tmp_path / "o.mkv", "--readout-ms", "15")
    clean(code, err, ok=(0,))
    assert "corrected 40 frames" in out and "truncated" not in err, err
    (tmp_path / "cut.mkv").write_bytes(src.read_bytes()[:int(src.stat().st_size * 0.7)])
    code, out, err = run(capsys, "correct", tmp_path / "cut.mkv", "-o", tmp_path / "c.mkv", "--readout-ms", "15")
    assert code == 0 and "truncated" in err, err


def test_flipped_bytes_do_not_crash(corpus, capsys, tmp_path):
    code, out, err = run(capsys, "correct", corpus / "flipped.mp4", "-o", tmp_path / "o.mp4", "--readout-ms", "20",
                         "--quiet")
    clean(code, err, ok=(0, 1))
    no_partial(tmp_path)


@pytest.mark.parametrize("name", ["tiny.png", "strip.png"])
def test_tiny_images(corpus, capsys, name, tmp_path):
    for argv in (["motion", corpus / name, corpus / name],
                 ["correct", corpus / name, "-o", tmp_path / "o.png", "--velocity", "10,0", "--readout-ms", "20"],
                 ["correct", corpus / name, "-o", tmp_path / "o.png", "--preview", corpus / name, corpus / name,
                  "--fps", "30", "--readout-ms", "20", "--model", "dense"]):
        code, out, err = run(capsys, *argv)
        clean(code, err, ok=(0, 1))
    no_partial(tmp_path)


def test_sixteen_bit_to_jpeg_is_scaled(corpus, capsys, tmp_path):
    code, out, err = run(capsys, "correct", corpus / "deep.png", "-o", tmp_path / "o.jpg", "--velocity", "0,0",
                         "--readout-ms", "20")
    clean(code, err, ok=(0,))
    got = read_image(tmp_path / "o.jpg").astype(np.float64)
    want = read_image(corpus / "a.png").astype(np.float64)
    # saturated (the bug) would be near 255 everywhere; JPEG of this fine texture differs by ~5 levels per pixel
    assert abs(got.mean() - want.mean()) < 2 and np.abs(got - want).mean() < 10, (got.mean(), want.mean())


@pytest.mark.parametrize("ext", [".png", ".ppm", ".tif"])
def test_float_images_keep_their_levels_in_integer_formats(corpus, capsys, tmp_path, ext):
    want = read_image(corpus / "a.png").astype(np.float64) / 255
    write_image(tmp_path / "in.exr", want.astype(np.float32))
    code, out, err = run(capsys, "correct", tmp_path / "in.exr", "-o", tmp_path / f"o{ext}", "--velocity", "0,0",
                         "--readout-ms", "20")
    clean(code, err, ok=(0,))
    got = read_image(tmp_path / f"o{ext}")
    scale = 1.0 if got.dtype.kind == "f" else 65535.0  # PNG and PNM: 16 bits (it wrote 0 and 1: black); TIFF: float
    assert got.dtype in (np.uint16, np.float32) and np.abs(got / scale - want).max() < 1e-3


@pytest.mark.parametrize("argv", [
    ["--readout-ms", "1e308", "--velocity", "100,0"], ["--readout-ms", "20", "--velocity", "1e6,0"],
    ["--readout-ms", "20", "--velocity", "-1e308,0"], ["--pixel-clock", "1e-300", "--velocity", "10,0"],
    ["--readout-fraction", "0.9", "--fps", "1e-300", "--velocity", "10,0"], ["--readout-ms", "20", "--velocity", "1,1",
                                                                            "--zoom", "1e9"],
    ["--readout-ms", "20", "--velocity", "1,1", "--grid", "500x500"]])
def test_extreme_values_are_refused(corpus, capsys, tmp_path, argv):
    code, out, err = run(capsys, "correct", corpus / "a.png", "-o", tmp_path / "o.png", *argv)
    clean(code, err)
    assert not (tmp_path / "o.png").exists()


def test_simulate_mistakes(corpus, capsys, tmp_path):
    base = ["simulate", corpus / "a.png", "--velocity", "100,0", "--fps", "30", "--readout-ms", "20", "--frames", "2"]
    clean(*run(capsys, *base, "-o", tmp_path / "a.mp4", "--truth", tmp_path / "a.mp4")[::2])
    clean(*run(capsys, *base, "-o", tmp_path / "name.png")[::2])
    assert not (tmp_path / "name.png").exists()
    clean(*run(capsys, "simulate", corpus / "a.png", "--velocity", "1e9,0", "--fps", "30", "--readout-ms", "20",
               "-o", tmp_path / "x_%02d.png")[::2])


def test_outputs_named_against_each_other(corpus, capsys, tmp_path):
    out = tmp_path / "o.png"
    code, _, err = run(capsys, "correct", corpus / "a.png", "-o", out, "--velocity", "1,1", "--readout-ms", "20",
                       "--compare", out)
    clean(code, err)
    assert "another output" in err
    code, _, err = run(capsys, "correct", corpus / "a.png", "-o", out, "--velocity", "1,1", "--readout-ms", "20",
                       "--motion-log", tmp_path / "log.csv")
    clean(code, err)
    assert "video" in err


def test_codec_that_is_not_a_video_encoder(corpus, capsys, tmp_path):
    code, _, err = run(capsys, "correct", corpus / "good.mp4", "-o", tmp_path / "o.mp4", "--readout-ms", "20",
                       "--codec", "aac", "--quiet")
    clean(code, err)
    assert "audio encoder" in err
    no_partial(tmp_path)


def test_demo_does_not_overwrite(capsys, tmp_path):
    assert main(["demo", "-o", str(tmp_path)]) == 0
    before = (tmp_path / "compare.png").stat().st_mtime_ns
    code, _, err = run(capsys, "demo", "-o", tmp_path)
    clean(code, err)
    assert "--force" in err and (tmp_path / "compare.png").stat().st_mtime_ns == before


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX file names")
def test_non_utf8_file_name(corpus, tmp_path):
    name = os.fsencode(str(tmp_path)) + b"/caf\xe9.png"
    with open(name, "wb") as f:
        f.write((corpus / "a.png").read_bytes())
    out = os.fsencode(str(tmp_path)) + b"/out\xe9.png"
    r = subprocess.run([sys.executable, "-m", "rsfix", "correct", name, "-o", out, "--velocity", "10,0",
                        "--readout-ms", "20"], capture_output=True)
    assert r.returncode == 0, r.stderr
    assert os.path.exists(out)


def test_output_that_appears_meanwhile_is_kept(tmp_path):
    from rsfix.errors import InputError
    from rsfix.image.outputs import atomic_path

    target = tmp_path / "o.txt"
    with pytest.raises(InputError, match="appeared"):
        with atomic_path(target) as tmp:
            tmp.write_text("mine")
            target.write_text("theirs")  # another process got there first
    assert target.read_text() == "theirs" and not [p for p in tmp_path.iterdir() if ".part" in p.name]
    # a file that was there before is the caller's to replace, not a race: the message says how
    from rsfix.image.io import write_image

    png = tmp_path / "o.png"
    png.write_bytes(b"theirs")
    with pytest.raises(InputError, match="exists and was left as it is.*replace=True"):
        write_image(png, np.zeros((4, 4), np.uint8))
    assert png.read_bytes() == b"theirs"


def test_sigterm_leaves_no_partial_output(corpus, tmp_path):
    import signal
    import time

    out = tmp_path / "o.mp4"
    p = subprocess.Popen([sys.executable, "-m", "rsfix", "correct", str(corpus / "good.mp4"), "-o", str(out),
                          "--readout-ms", "20", "--model", "dense", "--quality", "best", "--quiet"],
                         stderr=subprocess.PIPE)
    deadline = time.time() + 20
    while time.time() < deadline and not [q for q in tmp_path.iterdir() if ".part" in q.name]:
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    assert p.returncode in (143, 0), err
    if p.returncode == 143:
        assert b"terminated" in err and not out.exists()
    no_partial(tmp_path)


def test_ctrl_c_while_starting_ends_quietly():
    """Ctrl-C while numpy, OpenCV and PyAV load (the first half second): exit 130, one line, no traceback."""
    import signal

    # -X importtime reports each module as it is loaded: the signal comes while numpy loads
    p = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "rsfix", "correct", "--help"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    seen = []
    for line in p.stderr:
        seen.append(line.decode())
        if "numpy" in seen[-1]:  # loaded by the entry point, inside its guard
            break
    p.send_signal(signal.SIGINT)
    err = "".join(seen) + p.communicate(timeout=30)[1].decode()
    said = [line for line in err.splitlines() if not line.startswith("import time:")]
    assert p.returncode == 130, err
    assert "Traceback" not in err and said == ["rsfix: interrupted while starting"], said


def test_ten_bit_video_stays_ten_bit(tmp_path, capsys):
    import av

    tex = textured((300, 420), seed=6, sigma=3.0).astype(np.uint16) * 257
    src = tmp_path / "ten.mp4"
    with av.open(str(src), "w") as c:
        s = c.add_stream("libx264", rate=30)
        s.width, s.height, s.pix_fmt, s.options = 320, 240, "yuv420p10le", {"crf": "4"}
        for i in range(5):
            f = av.VideoFrame.from_ndarray(np.ascontiguousarray(tex[i * 2:i * 2 + 240, i * 3:i * 3 + 320]),
                                           format="rgb48le").reformat(format="yuv420p10le")
            for p in s.encode(f):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    out = tmp_path / "o.mp4"
    code, o, err = run(capsys, "correct", src, "-o", out, "--velocity", "0,0", "--readout-ms", "20", "--quiet")
    clean(code, err, ok=(0,))
    assert "note" not in o  # kept as it came: nothing to say

    def y_planes(path):
        from rsfix.image.frame import plane_array

        with av.open(str(path)) as c:
            assert c.streams.video[0].codec_context.pix_fmt == "yuv420p10le"
            return [plane_array(f.planes[0], np.uint16).astype(np.int64) for f in c.decode(video=0)]

    a, b = y_planes(src), y_planes(out)
    assert len(a) == len(b) == 5 and max(x.max() for x in b) > 255  # 10-bit values, not 8
    # no motion: the input again, up to the re-encoding (of 1023 levels)
    assert np.mean([np.abs(x - y).mean() for x, y in zip(a, b)]) < 4


def test_a_sixteen_bit_sequence_reports_its_depth(tmp_path, capsys):
    import json

    tex = textured((260, 360), seed=7, sigma=3.0)
    src = tmp_path / "deep"
    src.mkdir()
    for i in range(3):
        write_image(src / f"f{i}.png", tex[i:i + 240, 2 * i:2 * i + 320].astype(np.uint16) * 257)
    code, o, err = run(capsys, "correct", src, "-o", tmp_path / "out", "--fps", "30", "--readout-fraction", "0.5",
                       "--velocity", "0,0", "--json")
    clean(code, err, ok=(0,))
    doc = json.loads(o)
    assert doc["frames"] == 3 and doc["bit_depth"] == 16 and doc["pix_fmt"] is None  # images: no pixel format


def test_a_frame_folder_output_never_replaces_the_input_frames(tmp_path, capsys):
    tex = textured((260, 360), seed=8, sigma=3.0)
    src = tmp_path / "seq"
    src.mkdir()
    for i in range(3):
        write_image(src / f"f{i}.png", tex[i:i + 240, 2 * i:2 * i + 320])
    before = {p.name: p.read_bytes() for p in src.iterdir()}
    common = ("--velocity", "10,0", "--readout-ms", "30", "--fps", "30")
    for out in (src, src / "f%d.png", tmp_path / "." / "seq"):  # the folder itself, a pattern naming the inputs
        code, _, err = run(capsys, "correct", src if out != src / "f%d.png" else out, "-o", out, "--force", *common)
        clean(code, err)
        assert "would replace or remove the input frames" in err, err
    assert {p.name: p.read_bytes() for p in src.iterdir()} == before
    code, _, err = run(capsys, "correct", src / "f%d.png", "-o", src / "fixed_%d.png", *common)  # beside them: fine
    clean(code, err, ok=(0,))
    assert {p.name for p in src.iterdir()} == set(before) | {"fixed_0.png", "fixed_1.png", "fixed_2.png"}
    assert all((src / n).read_bytes() == b for n, b in before.items())


def test_ctrl_c_after_one_output_names_it(tmp_path, capsys, monkeypatch):
    """Ctrl-C while a later output (the report) is made: the finished one is named, not "no output was written"."""
    from rsfix._cli import correct as commands

    def video_then_interrupted(args):
        write_image(args.output, textured((20, 30)))  # the corrected output, moved into place
        raise KeyboardInterrupt  # while the report was being made

    monkeypatch.setattr(commands, "cmd_correct", video_then_interrupted)
    code, _, err = run(capsys, "correct", "in.mp4", "-o", tmp_path / "o.png", "--readout-ms", "20")
    assert code == 130 and f"interrupted; finished before it: {tmp_path / 'o.png'};" in err, err
    monkeypatch.setattr(commands, "cmd_correct", lambda args: (_ for _ in ()).throw(KeyboardInterrupt))
    code, _, err = run(capsys, "correct", "in.mp4", "-o", tmp_path / "p.png", "--readout-ms", "20")
    assert code == 130 and "interrupted; no output was written" in err, err


def test_audio_into_frames_is_said_not_dropped_unseen(tmp_path, capsys):
    import json

    frames = [textured((240, 320), seed=3)[:, :] for _ in range(4)]
    make_clip(tmp_path / "a.mp4", frames, audio=True)
    code, o, err = run(capsys, "correct", tmp_path / "a.mp4", "-o", tmp_path / "f_%03d.png", "--velocity", "0,0",
                       "--readout-ms", "15", "--json")
    clean(code, err, ok=(0,))
    skipped = json.loads(o)["skipped_streams"]
    assert len(skipped) == 1 and "audio" in skipped[0] and "images hold only the picture" in skipped[0], skipped


def test_a_phone_jpeg_keeps_its_orientation(tmp_path, capsys):
    """A portrait phone photo is stored sideways with EXIF orientation 6: the corrected JPEG keeps the tag (it
    came out without EXIF, shown sideways); a PNG output cannot, and that is said."""
    Image = pytest.importorskip("PIL.Image")

    src = tmp_path / "phone.jpg"
    exif = Image.Exif()
    exif[0x0112], exif[0x010F] = 6, "Phone maker"  # orientation: rotate 90 degrees to show; make
    Image.fromarray(textured((240, 320), seed=4)).save(src, exif=exif, quality=95)
    code, _, err = run(capsys, "correct", src, "-o", tmp_path / "o.jpg", "--velocity", "300,0", "--readout-ms", "20")
    clean(code, err, ok=(0,))
    with Image.open(tmp_path / "o.jpg") as im:
        assert im.getexif().get(0x0112) == 6 and im.getexif().get(0x010F) == "Phone maker" and im.size == (320, 240)
        assert np.abs(np.asarray(im).astype(int) - read_image(tmp_path / "o.jpg")).max() <= 1  # the same picture
    code, _, err = run(capsys, "correct", src, "-o", tmp_path / "o.png", "--velocity", "300,0", "--readout-ms", "20")
    assert code == 0 and "kept in JPEG output only" in err, err


def test_a_preview_of_another_shape_is_said(tmp_path, capsys):
    import cv2

    tex = textured((300, 420), seed=5)
    shot = tex[:300, :400]
    write_image(tmp_path / "shot.png", shot)
    for k in (0, 1):  # 16:9 previews of a 4:3 still
        write_image(tmp_path / f"p{k}.png", cv2.resize(tex[:225, 3 * k:3 * k + 400], (320, 180)))
    code, _, err = run(capsys, "correct", tmp_path / "shot.png", "-o", tmp_path / "o.png", "--preview",
                       tmp_path / "p0.png", tmp_path / "p1.png", "--fps", "30", "--readout-ms", "20")
    assert code == 0 and "are not shaped like the still (400x300)" in err, err


def test_a_still_is_told_when_its_edges_are_invented(corpus, tmp_path, capsys):
    code, out, _ = run(capsys, "correct", corpus / "a.png", "-o", tmp_path / "o.png", "--velocity", "600,100",
                       "--readout-ms", "30")
    assert code == 0 and "leaves the edges undefined (filled by --border replicate); --zoom auto (1.0" in out, out
    for extra in (["--zoom", "auto"], ["--border", "constant"]):  # hidden, or left black as asked: nothing to say
        code, out, _ = run(capsys, "correct", corpus / "a.png", "-o", tmp_path / "p.png", "--velocity", "600,100",
                           "--readout-ms", "30", "--force", *extra)
        assert code == 0 and "undefined" not in out, out


def test_paths_through_a_file_are_errors_not_bugs(capsys, tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("x")
    code, _, err = run(capsys, "demo", "-o", f / "sub")
    clean(code, err)


def test_force_replaces_a_whole_frame_folder(corpus, capsys, tmp_path):
    out = tmp_path / "frames"
    out.mkdir()
    for i in range(20):  # an earlier, longer run
        write_image(out / f"{i:06d}.png", np.zeros((8, 8, 3), np.uint8))
    (out / "notes.txt").write_text("mine")
    code, _, err = run(capsys, "correct", corpus / "good.mp4", "-o", out, "--readout-ms", "20", "--force", "--quiet")
    clean(code, err, ok=(0,))
    frames = sorted(p.name for p in out.glob("*.png"))
    assert frames == [f"{i:06d}.png" for i in range(12)] and (out / "notes.txt").read_text() == "mine"


def test_pattern_starting_anywhere(corpus, capsys, tmp_path):
    for i in range(99, 105):
        (tmp_path / f"frame_{i:04d}.png").write_bytes((corpus / ("a.png" if i % 2 else "b.png")).read_bytes())
    (tmp_path / "frame_0107.png").write_bytes((corpus / "a.png").read_bytes())  # after a gap: not part of it
    code, out, err = run(capsys, "correct", tmp_path / "frame_%04d.png", "-o", tmp_path / "o", "--fps", "30",
                         "--readout-ms", "20", "--quiet", "--json")
    clean(code, err, ok=(0,))
    assert '"frames": 6' in out


def test_path_trajectory_respects_cuts(photo, capsys, tmp_path):
    from helpers import shots

    parts = shots(photo)
    src = tmp_path / "joined"
    src.mkdir()
    for i, f in enumerate(f for rs, _ in parts for f in rs):
        write_image(src / f"{i:03d}.png", f)
    code, out, err = run(capsys, "correct", src, "-o", tmp_path / "o", "--fps", "30", "--readout-ms", "30",
                         "--trajectory", "path", "--json", "--quiet")
    clean(code, err, ok=(0,))
    import json
    assert json.loads(out)["cuts"] == [5, 9]


@pytest.mark.parametrize("extra, message", [
    (["-o", "{t}/out.mp"], "is not a video file extension"),
    (["-o", "{t}/o.mp4", "--crf", "99"], "crf 99"),
    (["-o", "{t}/o.mp4", "--preset", "nonsense"], "use one of ultrafast"),
    (["-o", "{t}/o.mp4", "--compare", "{t}/c.png"], "--report FILE.html"),
    (["-o", "{t}/o.mp4", "--fps", "0"], "positive number of frames per second"),
])
def test_what_a_new_user_tripped_on(corpus, capsys, tmp_path, extra, message):
    """From a first-use trial: each is refused before any work, in one line, naming the fix."""
    args = [a.format(t=tmp_path) for a in extra]
    try:
        code, _, err = run(capsys, "correct", corpus / "good.mp4", "--readout-ms", "20", *args)
    except SystemExit as e:  # a usage error (argparse)
        code, err = e.code, capsys.readouterr().err
    clean(code, err, ok=(1, 2))
    assert message in err, err
    assert not list(tmp_path.iterdir())


def test_usage_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        main(["correct", "x.mp4", "-o", "y.mp4", "--velocity", "5"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and len(err.strip().splitlines()) == 1 and "see rsfix correct --help" in err, err


def test_path_trajectory_falls_back_per_frame(tmp_path):
    """A shot of two frames has one pair, too few for a path: its frames get the per-frame model, not none."""
    from rsfix import CorrectionSettings, MotionPath, SensorTiming, TimingSpec, correct_video
    from rsfix.sim.simulate import render_clip

    t = SensorTiming.from_readout_ms(240, 320, 20.0, fps=30.0)
    src = tmp_path / "in"
    src.mkdir()
    k = 0
    for seed, n, v, gain in ((2, 6, (200.0, 30.0), 1.0), (7, 2, (-150.0, 60.0), 0.5), (11, 6, (90.0, -40.0), 1.0)):
        scene = (textured((500, 640), seed=seed, sigma=2.5) * gain).astype(np.uint8)  # shots differ in brightness
        for rs, _ in render_clip(scene, MotionPath.constant(v), t, n):
            write_image(src / f"{k:03d}.png", rs)
            k += 1
    rep = correct_video(src, tmp_path / "out", TimingSpec(readout_ms=20.0, fps=30.0),
                        CorrectionSettings(trajectory="path"))
    models = [m.corrected_by for m in rep.motions]
    assert rep.cuts == (6, 8), rep.cuts
    assert models[6:8] == ["constant", "constant"] and models.count("path") == 12, models


def test_stopping_early_is_not_truncation(corpus, capsys, tmp_path):
    code, out, err = run(capsys, "correct", corpus / "good.mp4", "-o", tmp_path / "o.mp4", "--readout-ms", "20",
                         "--frames", "5", "--quiet")
    clean(code, err, ok=(0,))
    assert "truncated" not in err and "corrected 5 frames" in out
    with pytest.raises(SystemExit):
        main(["correct", str(corpus / "good.mp4"), "-o", str(tmp_path / "p.mp4"), "--readout-ms", "20",
              "--frames", "0"])
    assert "whole number >= 1" in capsys.readouterr().err


def test_a_zoom_not_of_its_form_is_a_usage_error(tmp_path, capsys):
    """``--zoom banana`` is not of the option's form: exit 2 (argparse's usage error), as ``--frames 0``; a zoom of
    that form outside 1-4 is a value the settings refuse: exit 1, as a readout fraction of 1.5."""
    img = tmp_path / "s.png"
    write_image(img, textured((120, 160), seed=1))
    with pytest.raises(SystemExit) as e:
        main(["correct", str(img), "-o", str(tmp_path / "o.png"), "--velocity", "10,0", "--readout-ms", "20",
              "--zoom", "banana"])
    assert e.value.code == 2 and "'banana' is not a zoom" in capsys.readouterr().err
    code, _, err = run(capsys, "correct", img, "-o", tmp_path / "o.png", "--velocity", "10,0", "--readout-ms", "20",
                       "--zoom", "0.5")
    assert code == 1 and "a number from 1 to 4" in err and not (tmp_path / "o.png").exists()


def test_video_only_options_on_a_still_are_refused(tmp_path, capsys):
    img = tmp_path / "s.png"
    write_image(img, textured((120, 160), seed=1))
    code, _, err = run(capsys, "correct", img, "-o", tmp_path / "o.png", "--velocity", "10,0", "--readout-ms", "20",
                       "--frames", "5")
    clean(code, err)
    assert "INPUT is a still image" in err


def test_signal_inside_a_wrapped_error_is_a_signal(monkeypatch, capsys):
    """SIGTERM landing while Python builds a class (a lazy import) comes out as RuntimeError('Error calling
    __set_name__'): it is still a termination (exit 143), not an internal error."""
    from rsfix._cli.main import Terminated

    def wrapped(args):
        try:
            raise Terminated()
        except Terminated as e:
            raise RuntimeError("Error calling __set_name__ on 'Field' instance") from e

    from rsfix._cli import main as cli_main

    parser = cli_main.build_parser()
    args = parser.parse_args(["cameras", "gopro"])
    monkeypatch.setattr(args, "func", wrapped, raising=False)
    monkeypatch.setattr(cli_main, "build_parser", lambda: type("P", (), {
        "parse_known_args": lambda self, argv: (args, [])})())
    assert cli_main.main(["cameras", "gopro"]) == 143
    err = capsys.readouterr().err
    assert "terminated" in err and "internal error" not in err


def test_an_existing_output_is_refused_before_any_slow_work(corpus, tmp_path, monkeypatch, capsys):
    """The output's clash is said before the gyro's sync and the readout's search (a new user waited 13-16 s on the
    GoPro file for it)."""
    import rsfix._cli.correct_video as cv

    def no_work(*a, **k):
        raise AssertionError("the gyro was read before the output was checked")

    monkeypatch.setattr(cv, "clip_gyro", no_work)
    out = tmp_path / "out.mp4"
    out.write_bytes(b"keep me")
    assert main(["correct", str(corpus / "good.mp4"), "-o", str(out), "--readout-fraction", "0.5"]) == 1
    assert "already exists" in capsys.readouterr().err and out.read_bytes() == b"keep me"
    assert main(["correct", str(corpus / "good.mp4"), "-o", str(corpus / "good.mp4"), "--force"]) == 1
    assert "is the input file" in capsys.readouterr().err


def test_main_gives_back_the_callers_sigterm_handler():
    import signal

    def mine(signum, frame):
        pass

    before = signal.signal(signal.SIGTERM, mine)
    try:
        assert main(["cameras", "gopro hero5", "--readout-only"]) in (0, 1)
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, before)


def test_a_stop_names_only_the_outputs_still_there(tmp_path):
    from rsfix._cli.main import _unfinished
    from rsfix.image.outputs import finished_outputs, mark_finished

    before = len(finished_outputs())
    kept, gone = tmp_path / "kept.mp4", tmp_path / ".seq.part" / "000001.png"
    kept.write_bytes(b"x")
    mark_finished(kept)
    mark_finished(gone)  # a frame of a sequence whose temporary folder was removed
    said = _unfinished(before)
    assert str(kept) in said and str(gone) not in said
