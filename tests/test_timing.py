import math

import pytest

from rsfix import EffectiveArea, SensorTiming, TimingError


def test_eq1_blank_time():
    t = SensorTiming.from_blank(480, 640, fps=30.0, blank_s=0.002)
    assert t.row_time_s == pytest.approx((1 - 0.002 * 30) / (480 * 30))
    assert t.readout_s + 0.002 == pytest.approx(1 / 30)


def test_all_forms_agree():
    H, W, F = 480, 640, 25.0
    tau = 0.8 / (F * H)
    assert SensorTiming.from_readout_fraction(H, W, 0.8, F).row_time_s == pytest.approx(tau)
    assert SensorTiming.from_readout_ms(H, W, 0.8 / F * 1e3, fps=F).row_time_s == pytest.approx(tau)
    assert SensorTiming.from_blank(H, W, F, 0.2 / F).row_time_s == pytest.approx(tau)
    assert SensorTiming.from_pixel_clock(H, W, W / tau, fps=F).row_time_s == pytest.approx(tau)
    assert SensorTiming.from_readout_fraction(H, W, 0.8, F).readout_fraction == pytest.approx(0.8)


@pytest.mark.parametrize("make", [
    lambda: SensorTiming.from_blank(480, 640, 30.0, 1 / 30.0),          # b*F == 1
    lambda: SensorTiming.from_blank(480, 640, 30.0, 0.05),              # b*F > 1
    lambda: SensorTiming.from_blank(480, 640, 30.0, -0.001),
    lambda: SensorTiming.from_readout_ms(480, 640, math.nan),
    lambda: SensorTiming.from_readout_ms(480, 640, -5.0),
    lambda: SensorTiming.from_readout_ms(480, 640, 0.0),
    lambda: SensorTiming.from_readout_ms(480, 640, 40.0, fps=30.0),     # longer than the frame
    lambda: SensorTiming.from_readout_fraction(480, 640, 1.2, 30.0),
    lambda: SensorTiming.from_readout_fraction(480, 640, 0.5, math.nan),
    lambda: SensorTiming.from_pixel_clock(480, 640, 0.0),
    lambda: SensorTiming(0, 640, 1e-5),
    lambda: SensorTiming(480, 640, 1e-5, area=EffectiveArea(10, 10, 640, 100)),  # area outside
])
def test_impossible_timing_refused(make):
    with pytest.raises(TimingError):
        make()


def test_rescaled_keeps_readout_time():
    t = SensorTiming.from_readout_ms(480, 640, 20.0, fps=30)
    p = t.rescaled(240, 320)
    assert p.readout_s == pytest.approx(t.readout_s)
    assert p.row_time_s == pytest.approx(2 * t.row_time_s)
