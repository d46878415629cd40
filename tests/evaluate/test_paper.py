"""The paper's experiment (rsfix.evaluate.paper) and ``rsfix bench paper``."""

import json

import numpy as np
import pytest

from rsfix import SensorTiming
from rsfix._cli.main import main
from rsfix.image.io import read_image
from rsfix.evaluate.paper import paper_path, run_paper_experiment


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
