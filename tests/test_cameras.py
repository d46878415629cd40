"""The camera table (issue #11 part 1): matching, mode choice, readout and field of view, the CLI."""

import json

import av
import numpy as np
import pytest

from rsfix.cameras import choose_mode, find, profiles
from rsfix.errors import InputError
from rsfix._cli.main import main


def test_table_is_shipped_and_sane():
    ps = profiles()
    assert len(ps) > 9000
    ro = [p for p in ps if p.readout_ms is not None]
    assert len(ro) > 900
    assert all(abs(p.readout_ms) <= 1000 / p.fps + 1e-9 for p in ro)  # longer than the frame period: dropped
    assert all(1 <= p.hfov_deg <= 179 for p in ps if p.hfov_deg is not None)


def test_matching_ignores_case_spaces_and_punctuation():
    a, b, c = find("gopro hero 9"), find("GoPro HERO9"), find("hero9")
    assert a and a == b and set(a) <= set(c)
    assert all(p.brand == "GoPro" and p.model.upper().startswith("HERO9") for p in a)
    assert find("sony a7s iii") and all(p.model.lower() == "a7siii" for p in find("sony a7s iii"))


def test_wide_lens_field_of_view_is_from_the_lens_model():
    """GoPro wide modes: the fisheye model's field of view (the data README: about 116 degrees where the
    pinhole formula from fx gives about 94); measured median 110 over 115 profiles."""
    wide = [p.hfov_deg for p in find("gopro hero") if p.lens == "Wide" and p.hfov_deg]
    assert len(wide) > 50 and 105 < np.median(wide) < 125


def test_fisheye_angle_inverts_the_lens_model():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "build_cameras.py"
    spec = importlib.util.spec_from_file_location("build_cameras", path)
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    k = (-0.05, 0.01, -0.002, 0.0003)
    theta = 0.9
    r = theta * (1 + k[0] * theta ** 2 + k[1] * theta ** 4 + k[2] * theta ** 6 + k[3] * theta ** 8)
    assert build.fisheye_angle(r, k) == pytest.approx(theta, abs=1e-9)
    row = {"width": "1000", "fx_px": "500", "cx_px": "500", "k1": "", "k2": "", "k3": "", "k4": "", "digital_lens": ""}
    assert float(build.hfov_deg(row)) == pytest.approx(np.degrees(2.0), abs=0.1)  # equidistant: theta = r / f


def test_mode_choice_median_and_spread():
    m = choose_mode("sony a7s iii", 3840, 2160, 23.976)
    assert m.exact and m.readout_ms == pytest.approx(8.7, abs=0.2) and m.scan == "top-to-bottom"
    assert m.readout_spread_ms >= 0 and all(p.width == 3840 for p in m.profiles)
    near = choose_mode("sony a7s iii", 3000, 1700, 24.0)
    assert not near.exact and "nearest" in near.note
    r5 = choose_mode("canon r5", 3840, 2160, 25)
    readouts = [abs(p.readout_ms) for p in r5.profiles]
    assert r5.readout_ms == pytest.approx(np.median(readouts)) and r5.readout_spread_ms == pytest.approx(np.ptp(readouts))


def test_model_codes_in_files_match_the_table():
    from rsfix.cameras import _alias

    assert _alias("Sony ILCE-7SM3") == "Sony a7siii" and _alias("ILCE-7M3") == "a7iii" and _alias("ILCE-6400") == "a6400"
    assert choose_mode("Sony ILCE-7SM3", 3840, 2160, 23.976).readout_ms == pytest.approx(8.7, abs=0.2)


def test_bottom_to_top_and_errors():
    osmo = choose_mode("dji osmo action 1", 4000, 3000, 29.97)
    assert osmo.scan == "bottom-to-top" and osmo.readout_ms > 0
    with pytest.raises(InputError, match="closest"):
        choose_mode("nokia 3310", 640, 480, 30)
    with pytest.raises(InputError, match="matches .* cameras"):
        choose_mode("iphone", 1920, 1080, 30)


def test_cameras_command(capsys):
    assert main(["cameras", "gopro", "hero", "9", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["cameras"] and set(doc["cameras"][0]) == {"brand", "model", "lens", "setting", "width", "height",
                                                         "fps", "readout_ms", "readout_direction", "hfov_deg",
                                                         "global_shutter"}
    assert main(["cameras", "nokia", "3310"]) == 1
    assert "closest" in capsys.readouterr().err
    # the table: every column lined up on the terminal (a CJK setting takes two columns a character), settings uncut
    from rsfix._cli.cameras import _width

    assert main(["cameras", "sony", "a7s", "iii", "--readout-only", "--limit", "0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    at = lines[0].index("hfov") + len("hfov")
    assert all(_width(line[:at]) == at for line in lines[1:] if not line.startswith("...")), lines[:5]
    assert any("无防抖" in line for line in lines) and any(line.endswith("Sigma 19mm on FF") for line in lines)


def _clip(path, frames, make=None, model=None):
    with av.open(str(path), "w") as c:
        if make:
            c.metadata["make"], c.metadata["model"] = make, model
        s = c.add_stream("libx264", rate=30)
        s.width, s.height, s.pix_fmt = frames[0].shape[1], frames[0].shape[0], "yuv420p"
        for f in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(f, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


def test_correct_takes_the_readout_from_the_table(tmp_path, capsys, photo):
    from rsfix import MotionPath, SensorTiming
    from rsfix.sim.simulate import render_clip

    t = SensorTiming.from_readout_ms(240, 320, 8.7, fps=30.0)
    frames = [rs for rs, _ in render_clip(photo, MotionPath.constant((300.0, 40.0)), t, 4)]
    plain, tagged = tmp_path / "plain.mov", tmp_path / "tagged.mov"
    _clip(plain, frames)
    _clip(tagged, frames, "Sony", "ILCE-7SM3")  # the model code the camera writes, not the marketing name
    assert main(["correct", str(plain), "-o", str(tmp_path / "a.mp4"), "--json"]) == 0  # nothing names it (#32)
    said = capsys.readouterr()
    assert json.loads(said.out)["readout_source"] == "assumed" and "warning: the readout time is assumed" in said.err
    assert main(["correct", str(plain), "-o", str(tmp_path / "o.mp4"), "--camera", "sony a7s iii", "--json"]) == 0
    out = capsys.readouterr()
    doc = json.loads(out.out)
    assert doc["readout_ms"] == pytest.approx(8.7, abs=0.2) and doc["readout_source"] == "camera-table" \
        and doc["readout_detail"].startswith("Sony")
    assert "warning: no 320x240 30 fps mode in the table; using the nearest" in out.err  # another mode: said so
    assert doc["in_camera_stabilisation"] is False  # the table's mode names none
    assert main(["correct", str(plain), "-o", str(tmp_path / "e.mp4"), "--camera", "gopro hero5(2018)", "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["in_camera_stabilisation"] is True and "warning: this mode has in-camera" in out.err
    assert main(["correct", str(tagged), "-o", str(tmp_path / "m.mp4"), "--json"]) == 0  # the metadata names it
    out = capsys.readouterr()
    assert json.loads(out.out)["readout_source"] == "camera-table" and "metadata" in out.err
    assert main(["correct", str(tagged), "-o", str(tmp_path / "g.mp4"), "--readout-ms", "20", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["readout_ms"] == pytest.approx(20.0) and doc["readout_source"] == "given"


def test_the_table_gives_a_modes_fisheye_lens_where_the_picture_has_the_clips_shape():
    from rsfix.cameras import choose_mode

    mode = choose_mode("gopro hero6 black wide", 2704, 1520, 29.97)
    assert mode.lens_model is not None and (mode.lens_model.width, mode.lens_model.height) == (2704, 1520)
    assert mode.lens_model.hfov_deg == pytest.approx(mode.hfov_deg, abs=2.0)  # the table's fov is the lens model's
    assert mode.hfov_deg > 100  # the wide mode, through the fisheye model
    assert choose_mode("gopro hero6 black wide", 1000, 1000, 29.97).lens_model is None  # another crop
    assert choose_mode("gopro hero6 black", 2704, 1520, 29.97).lens_model is None  # its Wide and Linear modes


def test_in_camera_stabilisation_is_recognised_in_names():
    from rsfix.cameras import _eis

    for on in ("EIS", "EIS on", "HS EIS", "2.7k EIS", "Steadyshot Active", "HyperSmooth"):
        assert _eis(on), on
    for off in ("NO EIS", "EIS off", "wide mode no EIS", "SteadyShot off", "Wide", ""):
        assert not _eis(off), off


def test_a_lens_named_whole_and_one_name_a_camera():
    from rsfix.cameras import choose_mode

    wide = choose_mode("iphone 12 wide", 1920, 1080, 24.0)  # not the 12 Pro's, nor the Ultra Wide's
    assert {p.model for p in wide.profiles} == {"iPhone 12"} and {p.lens for p in wide.profiles} == {"Wide"}
    assert wide.readout_ms == pytest.approx(6.6, abs=0.05) and wide.readout_spread_ms == 0.0
    both = choose_mode("iphone 12", 1920, 1080, 24.0)  # both lenses: the CLI asks which
    assert {p.lens for p in both.profiles} == {"Wide", "Ultra Wide"}
    with pytest.raises(InputError) as e:
        choose_mode("iphone 12 p", 1920, 1080, 24.0)  # "p" is no lens: the Pro, the Pro Max (spelt two ways)
    msg = str(e.value)
    n = int(msg.split(" matches ")[1].split()[0])
    assert n >= 2 and n == len(msg.split(": ", 1)[1].split("; give")[0].split(", "))  # as many names as it counts


def test_modes_a_user_cannot_tell_apart_are_one_row(capsys):
    """The HERO5 Black has many profiles alike in every column but their lens model's field of view: one row
    each, with the range and the count (they were dozens of rows that looked the same)."""
    import re

    from rsfix.cameras import find

    assert main(["cameras", "gopro", "hero5", "black", "--limit", "0"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("GoPro")]
    hits = find("gopro hero5 black")
    assert len(lines) < len(hits)
    blind = [re.sub(r"\s+([\d.]+(-[\d.]+)?|-) \(\d+\)|\s+[\d.]+$", "", ln) for ln in lines]  # the hfov cell removed
    assert len(set(blind)) == len(blind)
    counts = [int(n) for n in re.findall(r"\((\d+)\)", "\n".join(lines))]
    assert sum(counts) + sum(1 for ln in lines if not re.search(r"\(\d+\)", ln)) == len(hits)
