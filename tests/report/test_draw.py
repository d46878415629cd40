"""Pictures (rsfix.report.draw) as the command line writes them."""

import numpy as np

from rsfix import SensorTiming, simulate_rolling_shutter
from rsfix._cli.main import main
from rsfix.image.io import read_image, write_image


def test_plots_written(tmp_path, texture, capsys):
    t = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)
    rs0, rs1 = simulate_rolling_shutter(texture, (150.0, 30.0), t, frames=2)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    write_image(a, rs0)
    write_image(b, rs1)
    plot, cmp_ = tmp_path / "plot.png", tmp_path / "cmp.png"
    assert main(["motion", str(a), str(b), "--plot", str(plot)]) == 0
    p = read_image(plot)
    assert p.shape == (240, 320, 3)
    # the drawing changed the frame (vectors, boxes) but kept it recognisable
    assert 0 < np.mean(np.any(p != rs0, axis=2)) < 0.5
    assert np.any(np.all(p == (40, 200, 60), axis=2))  # green: valid windows
    assert main(["correct", str(b), "-o", str(tmp_path / "fixed.png"), "--velocity", "150,30", "--readout-ms",
                 "33", "--compare", str(cmp_)]) == 0
    c = read_image(cmp_)
    assert c.shape == (240, 2 * 320 + 4, 3) and c.std() > 10
    capsys.readouterr()
