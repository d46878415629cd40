"""What a file says about its capture: GoPro's GPMF settings (stabilisation, readout) and stabilisation tags."""

import json
import struct

import numpy as np
import pytest

from rsfix._cli.main import main
from rsfix.media.source import open_source
from rsfix.media.telemetry import FileCamera, parse_gpmf, read_file_camera, stabilisation_tags
from tests.helpers import make_clip, textured


def klv(key: str, kind: str, payload: bytes, size: int | None = None) -> bytes:
    """One GPMF key-length-value entry (``size`` per sample; the payload padded to 4 bytes)."""
    size = len(payload) if size is None else size
    head = key.encode() + (b"\0" if kind == "\0" else kind.encode()) + bytes([size]) + \
        struct.pack(">H", len(payload) // size)
    return head + payload + b"\0" * (-len(payload) % 4)


def gopro_settings(eise="Y", eisa="HS High", srot=8.2, model="HERO8 Black") -> bytes:
    """A GoPro ``udta/GPMF`` payload: a DEVC container with the settings' keys, and a nested stream."""
    inner = klv("STNM", "c", b"settings") + (klv("SROT", "f", struct.pack(">f", srot)) if srot else b"")
    body = klv("DVID", "L", struct.pack(">I", 1)) + klv("MINF", "c", model.encode())
    if eise:
        body += klv("EISE", "c", eise.encode())
    if eisa:
        body += klv("EISA", "c", eisa.encode())
    body += klv("STRM", "\0", inner, size=1)
    return klv("DEVC", "\0", body, size=1)


def box(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", 8 + len(payload)) + kind + payload


def add_gpmf(path, payload: bytes) -> None:
    """Put a ``udta/GPMF`` box at the end of the file's ``moov`` (the last box: no chunk offset moves)."""
    data = bytearray(path.read_bytes())
    pos = 0
    while pos < len(data):
        size, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind == b"moov":
            break
        pos += size
    assert kind == b"moov" and pos + size == len(data), "the test needs the moov box last"
    data += box(b"udta", box(b"GPMF", payload))
    data[pos:pos + 4] = struct.pack(">I", size + 16 + len(payload))
    path.write_bytes(bytes(data))


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """A short clip panning at 300 px/s (lossless H.264, 30 fps)."""
    scene = textured((300, 700), seed=3)
    frames = [np.ascontiguousarray(scene[30:270, 40 + 10 * i:360 + 10 * i]) for i in range(8)]
    path = tmp_path_factory.mktemp("telemetry") / "plain.mp4"
    make_clip(path, frames)
    return path


def test_gpmf_values_are_read_from_nested_blocks():
    got = parse_gpmf(gopro_settings())
    assert got["MINF"] == "HERO8 Black" and got["EISE"] == "Y" and got["EISA"] == "HS High"
    assert got["SROT"] == pytest.approx(8.2, abs=1e-6) and got["DVID"] == 1 and got["STNM"] == "settings"


def test_a_plain_file_says_nothing(clip):
    assert read_file_camera(clip) == FileCamera()
    assert read_file_camera(clip.with_suffix(".missing")) == FileCamera()


@pytest.mark.parametrize("eise, eisa, on", [("Y", "HS High", True), ("N", "N/A", False), ("", "HS EIS", True),
                                            ("", "N/A", False), ("", "", None)])
def test_gopro_settings_say_whether_stabilisation_was_on(clip, tmp_path, eise, eisa, on):
    path = tmp_path / "gopro.mp4"
    path.write_bytes(clip.read_bytes())
    add_gpmf(path, gopro_settings(eise, eisa))
    got = read_file_camera(path)
    assert got.stabilised is on and got.model == "HERO8 Black"
    assert got.readout_ms == pytest.approx(8.2, abs=1e-5)
    assert (eise or eisa or "GoPro") in got.stabilisation or on is None
    with open_source(path) as src:
        assert src.info.camera == "GoPro HERO8 Black" and src.info.file_camera == got
        assert src.info.frames == 8  # the video is read as before


def test_stabilisation_tags():
    assert stabilisation_tags({"com.example.video.stabilization": "1"})[0] is True
    assert stabilisation_tags({"Stabilisation": "off"})[0] is False
    assert stabilisation_tags({"title": "stabilised"}) == (None, "")
    assert stabilisation_tags({"stabilization_mode": "cinematic"}) == (None, "")


def test_correct_takes_the_files_readout_and_warns_of_stabilisation(clip, tmp_path, capsys):
    path = tmp_path / "gopro.mp4"
    path.write_bytes(clip.read_bytes())
    add_gpmf(path, gopro_settings("Y", "HS High", srot=30.0, model="HERO Test 1"))
    out = tmp_path / "out.mp4"
    assert main(["correct", str(path), "-o", str(out), "--json", "--quiet"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["readout_ms"] == pytest.approx(30.0, abs=1e-4) and doc["readout_source"] == "metadata" \
        and "GoPro SROT" in doc["readout_detail"]
    assert doc["in_camera_stabilisation"] is True
    assert "in-camera stabilisation was on (GoPro EISE 'Y', EISA 'HS High')" in captured.err
    # the camera's udta boxes go into the output (FFmpeg writes none): its model kept, its readout now 0
    import struct as _struct

    kept = read_file_camera(out)
    assert kept.model == "HERO Test 1" and kept.readout_ms is None and kept.stabilised is True, kept
    assert b"SROTf\x04\x00\x01" + _struct.pack(">f", 0.0) in out.read_bytes()
    import av

    with av.open(str(out)) as c:
        assert sum(1 for _ in c.decode(video=0)) == 8  # the file still decodes, every frame
    # a given readout comes first; the warning stays
    assert main(["correct", str(path), "-o", str(tmp_path / "b.mp4"), "--json", "--quiet", "--readout-ms", "20"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["readout_ms"] == pytest.approx(20.0) and "warning" in captured.err
    # a plain file says nothing: an announced assumption (#32)
    assert main(["correct", str(clip), "-o", str(tmp_path / "c.mp4"), "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["readout_source"] == "assumed"


def test_rsfix_readout_says_the_readout_the_file_states(clip, tmp_path, capsys):
    """rsfix readout on a camera file that states its readout (SROT) says it beside its own measurement (it
    ignored it), and --json carries it as file_readout_ms."""
    path = tmp_path / "gopro.mp4"
    path.write_bytes(clip.read_bytes())
    add_gpmf(path, gopro_settings("N", "", srot=25.0, model="HERO Test 1"))
    main(["readout", str(path), "--no-gyro"])
    assert "the file states its readout: 25 ms (GoPro SROT)" in capsys.readouterr().out
    main(["readout", str(path), "--no-gyro", "--json"])
    assert json.loads(capsys.readouterr().out)["file_readout_ms"] == pytest.approx(25.0, abs=1e-4)


def test_the_report_says_what_the_run_said(clip, tmp_path):
    """--report of a camera file with in-camera stabilisation on: the page's notes say so (they were on stderr
    only), beside the summary's sharpness kept."""
    pytest.importorskip("matplotlib")
    path = tmp_path / "gopro.mp4"
    path.write_bytes(clip.read_bytes())
    add_gpmf(path, gopro_settings("Y", "HS High", srot=30.0, model="HERO Test 1"))
    page = tmp_path / "r.html"
    assert main(["correct", str(path), "-o", str(tmp_path / "o.mp4"), "--quiet", "--report", str(page)]) == 0
    html = page.read_text()
    assert "Notes" in html and "in-camera stabilisation was on" in html and "sharpness kept" in html
