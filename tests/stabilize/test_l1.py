"""The L1-optimal path (rsfix.stabilize.l1) and its use per shot (rsfix.stabilize.smooth.l1_positions)."""

import numpy as np
import pytest

from rsfix.stabilize.l1 import l1_path
from rsfix.stabilize.smooth import l1_positions

F = 30.0


def _shake(n: int, seed: int = 1) -> np.ndarray:
    k = np.arange(n)
    rng = np.random.default_rng(seed)
    return 3 * np.sin(2 * np.pi * 2.5 * k / F) + 2 * np.sin(2 * np.pi * 5 * k / F + 1) + rng.normal(0, 0.3, n)


def _objective(s: np.ndarray) -> float:
    return float(10 * np.abs(np.diff(s)).sum() + np.abs(np.diff(s, 2)).sum() + 100 * np.abs(np.diff(s, 3)).sum())


def test_a_still_camera_is_held_still_within_the_margin():
    p = _shake(90)
    r = l1_path(p, 12.0)
    assert r.converged
    assert np.abs(np.diff(r.path)).max() < 1e-6  # one position for the whole shot
    assert np.abs(r.path - p).max() <= 12.0


def test_the_optimum_is_the_programme_s():
    """The objective equals an independent LP solver's on the same problem (HiGHS 1.16, run once offline on
    this seeded path: 1864.53737), and no feasible nudge of the result lowers it."""
    k = np.arange(64)
    p = 100 / F * k + _shake(64)
    r = l1_path(p, 12.0)
    assert r.converged and r.objective == pytest.approx(1864.53737, abs=1e-4)
    assert r.objective == pytest.approx(_objective(r.path), rel=1e-9)
    rng = np.random.default_rng(0)
    for _ in range(50):
        nudged = np.clip(r.path + rng.normal(0, 0.05, len(p)), p - 12, p + 12)
        assert _objective(nudged) >= r.objective - 1e-6


def test_the_margin_is_a_hard_constraint_frame_by_frame():
    k = np.arange(120)
    p = np.cumsum(np.random.default_rng(2).normal(0, 2, 120)) + _shake(120)
    m = 2.0 + 6.0 * (k % 17 == 0) + 3 * np.sin(k / 9.0) ** 2
    m[40:45] = 0.0  # no room at all: these frames stay where they are
    s = l1_path(p, m).path
    assert (np.abs(s - p) <= m).all()
    assert np.array_equal(s[40:45], p[40:45])


def test_a_steady_pan_keeps_a_constant_speed():
    """A 300-frame pan at 100 px/s with 2.5 and 5 Hz shake: the step's spread is tiny (no chatter; the
    iteratively reweighted least squares of design-notes 6.7 gave 3.1 +- 1.7 px/frame here) and the speed
    is the pan's; the extension of the shot keeps the free ends from slowing it (0.26 px without)."""
    k = np.arange(300)
    p = 100 / F * k + _shake(300)
    s = l1_positions(p[:, None], np.full((300, 1), 12.0), F)[:, 0]
    step = np.diff(s)
    assert step.std() < 0.05, step.std()
    assert step.mean() == pytest.approx(100 / F, rel=0.01)
    assert (np.abs(s - p) <= 12.0).all()


def test_cuts_restart_it():
    """Each shot is smoothed alone: a jump at the cut moves nothing, where smoothed across it the jump would
    use the whole margin."""
    k = np.arange(60)
    p = np.column_stack([2.0 * k, -1.0 * k])
    p[30:] += [80.0, -40.0]
    room = np.full(p.shape, 5.0)
    s = l1_positions(p, room, F, shot_starts=[30])
    assert np.allclose(s[:30], l1_positions(p[:30], room[:30], F), atol=1e-9)
    assert np.allclose(s[30:], l1_positions(p[30:], room[30:], F), atol=1e-9)
    assert np.abs(s - p).max() < 1.0  # what remains: a 30-frame pan slowed within the margin (the |D1 S| term)
    joined = l1_positions(p, room, F)
    assert np.abs(joined - p).max() > 4.0
