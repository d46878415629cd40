import numpy as np
import pytest

from rsfix import EffectiveArea, RollingShutterModel, SensorTiming, estimate_motion, simulate_rolling_shutter
from rsfix.rs.scaler import Velocity, clamp_velocity, displacement_to_velocity, velocity_limits, velocity_to_displacement

T = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0)


def test_exact_relation_round_trip():
    for d in [(3.0, 0.0), (-7.5, 12.0), (4.0, -14.0)]:
        v = displacement_to_velocity(d, T)
        assert np.allclose(velocity_to_displacement(v.as_array(), T), d)


def test_simulation_follows_exact_not_paper_scaler(texture):
    """With v_y tau large, the displacement the simulator produces is v / (F (1 - v_y tau)), not v / F."""
    v = np.array([90.0, 420.0])  # 14 px/frame down at 30 fps
    f0, f1 = simulate_rolling_shutter(texture, v, T, frames=2)
    measured = estimate_motion(f0, f1).global_px
    exact = velocity_to_displacement(v, T)
    assert np.hypot(*(measured - exact)) < 0.1
    assert np.hypot(*(measured - v / 30.0)) > 0.5
    # 0.1 px/frame of measurement error is 3 px/s at 30 fps
    assert np.allclose(displacement_to_velocity(measured, T).as_array(), v, rtol=0, atol=3.0)
    paper = displacement_to_velocity(measured, T, exact=False).as_array()
    assert np.allclose(paper, measured * 30.0)


def test_needs_fps():
    with pytest.raises(ValueError, match="give fps"):  # the library names the parameter, not the CLI flag
        displacement_to_velocity((1, 1), SensorTiming.from_readout_ms(240, 320, 20.0))


def test_limits_only_with_area():
    assert velocity_limits(T, 119.5) == (-np.inf, np.inf, -np.inf, np.inf)
    v = clamp_velocity(Velocity(1e4, 1e4), T, 119.5)
    assert not v.clamped


@pytest.mark.parametrize("anchor", [0.0, 119.5])
def test_clamp_keeps_corrected_area_inside_sensor(anchor):
    area = EffectiveArea(20, 16, 280, 208)
    t = SensorTiming.from_readout_fraction(240, 320, 1.0, 30.0, area=area)
    for v in [Velocity(5000.0, 3000.0), Velocity(-5000.0, 100.0), Velocity(100.0, -20.0)]:
        c = clamp_velocity(v, t, anchor)
        m = RollingShutterModel(c.vx_px_s, c.vy_px_s, t.row_time_s, anchor)
        corners = np.array([[area.x1, area.y1], [area.x1 + area.width - 1, area.y1],
                            [area.x1, area.y1 + area.height - 1],
                            [area.x1 + area.width - 1, area.y1 + area.height - 1]], float)
        src = m.distort_points(corners)
        assert (src >= -1e-6).all() and (src[:, 0] <= 319 + 1e-6).all() and (src[:, 1] <= 239 + 1e-6).all()
        small = abs(v.vx_px_s) < 1000 and abs(v.vy_px_s) < 1000
        assert c.clamped == (not small)


def test_exact_velocity_is_one_formula_for_all_callers():
    """The global scaler, a pair's own interval and the per-pixel flow use the same relation (and NaN guard)."""
    from rsfix.dense.velocity import velocity_from_flow
    from rsfix.rs.scaler import exact_velocity

    t = SensorTiming.from_readout_fraction(480, 640, 1.0, 30.0)
    d = (12.0, -7.5)
    v = displacement_to_velocity(d, t)
    assert np.allclose(exact_velocity(d, 1 / 30, t.row_time_s), (v.vx_px_s, v.vy_px_s))
    flow = np.broadcast_to(np.float32(d), (3, 3, 2))
    assert np.allclose(velocity_from_flow(flow, 1 / 30, t.row_time_s, later=True), (v.vx_px_s, v.vy_px_s), rtol=1e-5)
    impossible = np.float32([[0.0, -500.0], [1.0, 2.0]])  # dy = -H: the content would outrun the readout
    out = exact_velocity(impossible, 1 / 30, t.row_time_s)
    assert np.isnan(out[0]).all() and np.isfinite(out[1]).all() and out.dtype == np.float32
