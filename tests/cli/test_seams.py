"""The CLI's seams (issue #31): errors name their parameters as fields that each front end spells its own way, the
correct command's result is a value (batch keeps it, nothing scraped from stdout), and simulate writes its frames
with the library's sequence writer."""

import pickle

import pytest

from helpers import textured
from rsfix._cli.flags import CLI_SPELLING, FLAGS, worded
from rsfix._cli.main import main
from rsfix.errors import InputError, NoReliableMotion, TimingError
from rsfix.image.io import read_image, write_image
from rsfix.options import CorrectionSettings
from rsfix.timing import TimingSpec


def test_an_error_names_its_parameters_as_the_library_and_the_cli_spell_them():
    e = InputError("{trajectory} 'rigid' is part of the dense model: {set} {model=dense}", param="model")
    assert str(e) == "trajectory 'rigid' is part of the dense model: set model='dense'" and e.param == "model"
    assert e.spelled(CLI_SPELLING) == "--trajectory 'rigid' is part of the dense model: add --model dense"
    assert str(InputError("a {w, h} pair and {'a': 1}")) == "a {w, h} pair and {'a': 1}"  # other braces are text
    assert InputError("plain").param is None and str(InputError("plain")) == "plain"
    again = pickle.loads(pickle.dumps(NoReliableMotion("no motion on the {preview}", "flat", param="preview")))
    assert (again.reason, again.param, again.spelled(CLI_SPELLING)) == ("flat", "preview", "no motion on the --preview")


def test_library_messages_in_the_cli_words():
    with pytest.raises(InputError) as e:
        CorrectionSettings(model="dense", trajectory="path")
    assert worded(e.value).startswith("--trajectory 'path' works") and worded(e.value).endswith("add --model global")
    assert str(e.value).endswith("set model='global'")  # the library names its own keyword
    with pytest.raises(TimingError) as e:
        TimingSpec(readout_fraction=0.5).resolve(240, 320)
    assert worded(e.value).startswith("--readout-fraction needs the frame rate (--fps)")
    hint = worded(NoReliableMotion("no reliable motion between the preview frames: flat", "flat", param="preview"))
    assert hint.endswith("(the dense model does not need it: --model dense; or give --velocity VX,VY)")


def test_every_flag_in_the_table_is_an_option_of_a_command():
    from rsfix._cli.main import build_parser

    parser = build_parser()
    options = {s for sub in parser._subparsers._group_actions[0].choices.values() for a in sub._actions
               for s in a.option_strings}
    assert set(FLAGS.values()) <= options


def test_correct_input_returns_what_correct_prints(tmp_path, capsys):
    from rsfix._cli.batch import run_one
    from rsfix._cli.correct import correct_input
    from rsfix._cli.main import build_parser

    src = tmp_path / "s.png"
    write_image(src, textured((120, 160), seed=4))
    args = build_parser().parse_args(["correct", str(src), "-o", str(tmp_path / "o.png"), "--velocity", "20,0",
                                      "--readout-ms", "20"])
    done = correct_input(args)
    assert capsys.readouterr().out == ""  # printing is the command's, not the correction's
    assert (done.frames, done.readout_ms, done.readout_source) == (1, pytest.approx(20.0), "given")
    assert done.to_json()["readout_ms"] == done.readout_ms and done.lines()[-1] == f"wrote {tmp_path / 'o.png'}"
    options = {k: v for k, v in vars(args).items() if k not in ("input", "output", "func", "command")}
    r = run_one(options, str(src), str(tmp_path / "b" / "o.png"))
    assert r["status"] == "ok" and r["frames"] == 1 and r["readout_ms"] == pytest.approx(20.0), r
    assert capsys.readouterr().out == ""
    r = run_one({**options, "fps": None, "readout_ms": None, "readout_fraction": 0.5}, str(src),
                str(tmp_path / "c" / "o.png"))
    assert r["status"] == "failed" and "--readout-fraction needs the frame rate (--fps)" in r["reason"], r


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_writes_patterns_folders_and_one_image(tmp_path, capsys):
    scene = tmp_path / "scene.png"
    write_image(scene, textured((160, 200), seed=5))
    base = ["simulate", scene, "--velocity", "30,0", "--fps", "30", "--readout-ms", "20", "--size", "120x90"]
    code, _, err = run(capsys, *base, "-o", tmp_path / "one.png", "--frames", "1")
    assert code == 0 and read_image(tmp_path / "one.png").shape == (90, 120, 3), err
    code, _, err = run(capsys, *base, "-o", tmp_path / "frames", "--frames", "2")
    assert code == 0 and sorted(p.name for p in (tmp_path / "frames").iterdir()) == ["000000.png", "000001.png"]
    (tmp_path / "pat").mkdir()
    write_image(tmp_path / "pat" / "rs_01.png", textured((90, 120), seed=1))  # a later frame of an earlier run
    before = (tmp_path / "pat" / "rs_01.png").read_bytes()
    code, _, err = run(capsys, *base, "-o", tmp_path / "pat" / "rs_%02d.png", "--frames", "2")
    assert code == 1 and "--force" in err and (tmp_path / "pat" / "rs_01.png").read_bytes() == before, err
    code, _, err = run(capsys, *base, "-o", tmp_path / "pat" / "rs_%02d.png", "--frames", "2", "--force")
    assert code == 0 and (tmp_path / "pat" / "rs_01.png").read_bytes() != before, err
    code, _, err = run(capsys, *base, "-o", tmp_path / "x_%d%d.png", "--frames", "2")
    assert code == 1 and "needs one printf field" in err, err
    code, _, err = run(capsys, *base, "-o", tmp_path / "scene_%d.png", "--frames", "2", "--force")
    assert code == 0, err  # beside the scene, not over it
    code, _, err = run(capsys, "simulate", tmp_path / "scene_0.png", "--velocity", "30,0", "--fps", "30",
                       "--readout-ms", "20", "--frames", "2", "--force", "-o", tmp_path / "scene_%d.png")
    assert code == 1 and "would replace or remove the input frames" in err, err
    assert not list(tmp_path.rglob("*.part*"))
