"""Sensor timing (rsfix.timing): the ways cameras state it, and the spec a user gives before the frame is known."""

import math

import pytest

from rsfix import EffectiveArea, SensorTiming, TimingError, TimingSpec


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


@pytest.mark.parametrize("kw", [
    {},
    {"fps": 30.0},
    {"readout_ms": 20.0, "readout_fraction": 0.5},
    {"blank_ms": 2.0, "pixel_clock_hz": 1e8},
    {"readout_ms": 20.0, "readout_fraction": 0.5, "blank_ms": 2.0, "pixel_clock_hz": 1e8},
])
def test_timing_spec_needs_exactly_one_way(kw):
    with pytest.raises(TimingError, match="exactly one"):
        TimingSpec(**kw)


def test_timing_spec_resolves_like_the_constructors():
    H, W, F = 480, 640, 25.0
    area = EffectiveArea(16, 12, 608, 456)
    assert TimingSpec(readout_ms=20.0).resolve(H, W) == SensorTiming.from_readout_ms(H, W, 20.0)
    assert TimingSpec(readout_ms=20.0).resolve(H, W, F) == SensorTiming.from_readout_ms(H, W, 20.0, fps=F)
    assert TimingSpec(readout_fraction=0.8, fps=F).resolve(H, W) == SensorTiming.from_readout_fraction(H, W, 0.8, F)
    assert TimingSpec(readout_fraction=0.8).resolve(H, W, F) == SensorTiming.from_readout_fraction(H, W, 0.8, F)
    assert TimingSpec(blank_ms=4.0, fps=F).resolve(H, W) == SensorTiming.from_blank(H, W, F, 0.004)
    assert TimingSpec(pixel_clock_hz=48e6).resolve(H, W, F) == SensorTiming.from_pixel_clock(H, W, 48e6, fps=F)
    assert TimingSpec(readout_ms=20.0, area=area).resolve(H, W, F) == \
        SensorTiming.from_readout_ms(H, W, 20.0, fps=F, area=area)
    # the spec's own frame rate wins over the one the source states
    assert TimingSpec(readout_ms=20.0, fps=30.0).resolve(H, W, F).fps == 30.0
    t = TimingSpec(readout_fraction=0.8).resolve(H, W, F)
    assert t.row_time_s == pytest.approx(0.8 / (F * H)) and t.readout_fraction == pytest.approx(0.8)


@pytest.mark.parametrize("spec", [TimingSpec(readout_fraction=0.8), TimingSpec(blank_ms=4.0)])
def test_timing_spec_fractions_need_the_frame_rate(spec):
    with pytest.raises(TimingError, match="fps"):
        spec.resolve(480, 640)
    assert spec.resolve(480, 640, 25.0).fps == 25.0


def test_timing_spec_values_are_checked_when_resolved():
    for spec in (TimingSpec(readout_ms=-1.0), TimingSpec(readout_fraction=1.5, fps=30.0),
                 TimingSpec(blank_ms=40.0, fps=30.0), TimingSpec(readout_ms=40.0, fps=30.0)):
        with pytest.raises(TimingError):
            spec.resolve(480, 640)
