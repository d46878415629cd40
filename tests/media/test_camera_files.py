"""Camera files in, camera files out (issue #32): every stream of a GoPro-like file is kept, or dropped with a
one-line note where the output container cannot take it, and never an error after the work."""

from __future__ import annotations

import json

from fractions import Fraction

import av
import numpy as np
import pytest

from rsfix._cli.main import main
from tests.helpers import textured
from tests.media.camera_files import camera_file, packets


@pytest.fixture(scope="module")
def frames():
    img = textured((96, 128), seed=5)
    return [np.ascontiguousarray(np.roll(img, 2 * i, axis=1)) for i in range(12)]


def _correct(src, out, capsys, *extra):
    code = main(["correct", str(src), "-o", str(out), "--readout-ms", "20", "--velocity", "60,0", "--json", *extra])
    said = capsys.readouterr()
    return code, json.loads(said.out), said.err


def _handlers(path) -> dict:
    with av.open(str(path)) as c:
        return {s.type + ":" + (s.metadata.get("handler_name") or ""): s for s in c.streams}


@pytest.mark.parametrize("src_ext", [".mp4", ".mov"])
@pytest.mark.parametrize("out_ext", [".mp4", ".mov"])
def test_iso_outputs_keep_audio_timecode_and_telemetry(tmp_path, frames, capsys, src_ext, out_ext):
    src = camera_file(tmp_path / f"cam{src_ext}", frames)
    out = tmp_path / f"out{out_ext}"
    code, doc, err = _correct(src, out, capsys)
    assert code == 0, err
    assert packets(out, "audio") == packets(src, "audio") and len(packets(src, "audio")) > 10  # bit-exact
    assert packets(out, "data") == packets(src, "data") and len(packets(src, "data")) == 1  # the GPMF
    with av.open(str(out)) as c:
        tc = [s.metadata.get("timecode") for s in c.streams if s.metadata.get("timecode")]
        gpmf = [s for s in c.streams if s.type == "data" and s.name is not None]
        assert tc and set(tc) == {"01:02:03:04"}
        assert [s.metadata.get("handler_name") for s in gpmf] == ["GoPro MET"]
        assert sum(1 for _ in c.decode(video=0)) == len(frames)
    assert doc["skipped_streams"] == []


def test_matroska_keeps_audio_and_says_what_it_dropped(tmp_path, frames, capsys):
    src = camera_file(tmp_path / "cam.mp4", frames)
    out = tmp_path / "out.mkv"
    code, doc, err = _correct(src, out, capsys)
    assert code == 0, err
    assert packets(out, "audio") == packets(src, "audio")
    notes = doc["skipped_streams"]
    assert len(notes) == 2, notes  # the telemetry dropped, the timecode kept as a tag: one line each
    assert any("GoPro MET" in n and "dropped" in n and ".mp4 or .mov" in n for n in notes)
    assert any("timecode" in n and "TIMECODE tag" in n for n in notes)
    assert all(n in doc["notes"] for n in notes)  # --json keeps the notes a run without it prints
    with av.open(str(out)) as c:
        assert [s.type for s in c.streams] == ["video", "audio"]
        assert {k.lower(): v for k, v in c.streams.video[0].metadata.items()}.get("timecode") == "01:02:03:04"


def test_a_data_stream_without_a_codec_is_dropped_with_a_note(tmp_path, frames, capsys):
    """A codec-less data track that is not a timecode (GoPro's SOS recovery index) cannot be copied: a note."""
    from rsfix.media.streams import StreamAction, _data_plan

    class Stream:
        index, type, name, codec_context, metadata = 4, "data", None, None, {"handler_name": "\x0bGoPro SOS  "}

    plan = _data_plan(Stream(), "mp4")
    assert plan.action is StreamAction.DROP and "GoPro SOS" in plan.note() and plan.note().startswith("stream #4")
    assert _data_plan(Stream(), "matroska").action is StreamAction.DROP


def test_surround_audio_into_webm_keeps_its_channels(tmp_path, frames, capsys):
    """5.1 AAC into WebM is re-encoded as Opus with its six channels (it became stereo)."""
    src = camera_file(tmp_path / "cam.mp4", frames, audio_layout="5.1", gpmf=False, timecode=None)
    out = tmp_path / "out.webm"
    code, doc, err = _correct(src, out, capsys)
    assert code == 0, err
    with av.open(str(out)) as c:
        (a,) = c.streams.audio
        assert a.codec_context.name == "opus" and a.codec_context.layout.nb_channels == 6


def test_handler_names_lose_the_cameras_length_byte():
    from rsfix.media.streams import clean_handler

    assert clean_handler("\x0bGoPro AVC  ") == "GoPro AVC"
    assert clean_handler("\x05Hello world") == "\x05Hello world"  # a first character that is not its length
    assert clean_handler("") is None and clean_handler(None) is None


def test_a_shorter_run_keeps_the_telemetry_of_the_frames_it_kept(tmp_path, capsys):
    """--frames 5 of a 1 s camera file: the GPMF second that covers them comes after them in the file, and is
    kept (it was lost without a note: the reading stopped at the last frame)."""
    img = textured((96, 128), seed=7)
    src = camera_file(tmp_path / "cam.mp4", [np.roll(img, i, axis=1) for i in range(30)])
    out = tmp_path / "short.mp4"
    code, doc, err = _correct(src, out, capsys, "--frames", "5")
    assert code == 0, err
    assert packets(out, "data") == packets(src, "data") and len(packets(src, "data")) == 1
    assert 0 < len(packets(out, "audio")) < len(packets(src, "audio"))  # the audio of those frames, not all


def test_a_run_of_whole_seconds_keeps_those_seconds_of_telemetry(tmp_path, capsys):
    """--frames 30 of a 2 s file at 29.97 fps: the frames end where the second GPMF packet starts (1.001 s), so the
    output keeps the first packet only (the sum of the last frame's time and the period had rounded above its start,
    and the telemetry spanned 2.0 s for 1.0 s of video)."""
    img = textured((96, 128), seed=8)
    src = camera_file(tmp_path / "cam.mp4", [np.roll(img, i, axis=1) for i in range(60)], fps=Fraction(30000, 1001),
                      packet_s=1.001)
    out = tmp_path / "second.mp4"
    code, doc, err = _correct(src, out, capsys, "--frames", "30")
    assert code == 0, err
    assert len(packets(src, "data")) == 2 and packets(out, "data") == packets(src, "data")[:1]
