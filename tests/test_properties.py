"""Property tests (issue #14): over numeric options and over the public API's array shapes and dtypes,
rsfix either works or says what is wrong (RsfixError / exit 1, argparse's exit 2), never crashes."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import textured
from rsfix import RsfixError, SensorTiming, correct_still, estimate_motion
from rsfix._cli.main import main
from rsfix.image.io import write_image

NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                    st.sampled_from([0.0, -0.0, 1e-300, 1e308, -1e308, 1.0, 30.0, 1e6]))
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def still(tmp_path_factory):
    d = tmp_path_factory.mktemp("prop")
    write_image(d / "a.png", textured((120, 160), seed=4))
    return d / "a.png"


def run(argv) -> int:
    try:
        return main([str(a) for a in argv])
    except SystemExit as e:  # argparse: bad usage
        return int(e.code)


@SETTINGS
@given(vx=NUMBERS, vy=NUMBERS, readout=NUMBERS, zoom=NUMBERS)
def test_numeric_options_never_crash(still, tmp_path_factory, capsys, vx, vy, readout, zoom):
    out = tmp_path_factory.mktemp("o") / "o.png"
    code = run(["correct", still, "-o", out, f"--velocity={vx!r},{vy!r}", "--readout-ms", repr(readout),
                "--zoom", repr(zoom)])
    err = capsys.readouterr().err
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    assert (code == 0) == out.exists()


@SETTINGS
@given(fps=NUMBERS, fraction=NUMBERS)
def test_timing_options_never_crash(still, tmp_path_factory, capsys, fps, fraction):
    out = tmp_path_factory.mktemp("o") / "o.png"
    code = run(["correct", still, "-o", out, "--velocity", "30,5", "--readout-fraction", repr(fraction),
                "--fps", repr(fps)])
    err = capsys.readouterr().err
    assert code in (0, 1, 2) and "Traceback" not in err and "internal error" not in err, err


DTYPES = st.sampled_from([np.uint8, np.uint16, np.int16, np.int32, np.int64, np.float32, np.float64, np.bool_])
SHAPES = st.one_of(st.tuples(st.integers(0, 70)), st.tuples(st.integers(0, 70), st.integers(0, 90)),
                   st.tuples(st.integers(1, 70), st.integers(1, 90), st.integers(1, 7)))


@settings(max_examples=60, deadline=None)
@given(dtype=DTYPES, shape=SHAPES, scale=st.sampled_from([1.0, 255.0]))
def test_api_arrays_work_or_say_why(dtype, shape, scale):
    rng = np.random.default_rng(0)
    a = (rng.random(shape) * scale).astype(dtype)
    for call in (lambda: estimate_motion(a, a),
                 lambda: correct_still(a, SensorTiming.from_readout_ms(max(a.shape[0], 1) if a.ndim else 1,
                                                                       max(a.shape[1], 1) if a.ndim > 1 else 1, 20.0),
                                       velocity=(10.0, 2.0))):
        try:
            call()
        except RsfixError:
            pass
