"""Motion over time: per-frame velocity from the frame's neighbours in a video.

Each pair of consecutive frames (k, k+1) gives one displacement (measured by
:func:`rsfix.motion.detector.estimate_motion`), turned into a velocity by the exact
scaler with that pair's own frame interval (so variable frame rate is exact).
Frame i is between pairs i-1 and i (its previous and next neighbour):

* robust (default): each adjacent pair is checked against a Theil-Sen line
  (median of pairwise slopes, then median intercept) through the other valid
  pairs within three frames of it; a pair further from that line than
  1 px/frame + 15 %, and than :data:`SPREAD_FACTOR` times the median change
  from one of those other pairs to the next, is dropped as a bad estimate.
  The frame gets the mean of the adjacent pairs that remain, or, if both were
  dropped, the line's value at the frame.  Steady acceleration passes the
  check (the line follows it), and so does a vibrating camera (its estimates
  change a lot from pair to pair, so the tolerance grows with them; see
  ``docs/log/design-notes.md``); one bad estimate among steady ones is caught;
* plain (``smooth=False``): the mean of the valid adjacent pairs.

The first and last frames of the clip, and of each shot, have one adjacent pair; their velocity
is extrapolated along the line through that pair and the next one inward, when that is known.  A pair
across a cut (:mod:`rsfix.video.cuts`) is never measured or used: each shot is corrected from
its own frames, and the robust check looks only at pairs of the same shot.  A flash is no cut: the motion
from the frame before it to the frame after (:class:`~rsfix.video.cuts.Boundary`'s ``bridge``) is every pair's
between them, each with its own displacement at that velocity.  Each pair's motion
prefers the group of windows that agrees with the previous pair of the shot (a moving object
does not take over; :func:`rsfix.motion.consensus.choose_group`).

A frame with no valid pair in its window gets zero velocity and
``valid=False`` (it is left uncorrected).  Convention: ``docs/conventions.md``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..image.pyramid import Pyramid
from ..motion.detector import estimate_motion
from ..options import CorrectedBy, MotionOptions
from ..rs.rotation import FocalEstimate, RotationMotion, vote_at_centre, window_rotation
from ..rs.scaler import exact_velocity
from .cuts import FLASH_FRAMES, Boundary, ShotDetector, bridged_between

__all__ = ["FrameMotion", "MotionTracker", "Replay", "theil_sen_at", "focal_close", "SPREAD_FACTOR", "FOCAL_CHANGE"]

#: A pair's velocity not chosen yet (:meth:`MotionTracker._decide`).
_UNDECIDED = object()
#: A pair is fitted and chosen again when the focal length it was fitted with changes by this share or more ...
FOCAL_CHANGE = 0.01
#: ... while it is one of the last this many pairs (the frames the sub-frame path still holds use them).
KEPT_PAIRS = 16


def focal_close(a, b) -> bool:
    """Two focal lengths (or None) within :data:`FOCAL_CHANGE` of each other."""
    if a is None or b is None or a is _UNDECIDED or b is _UNDECIDED:
        return a is b
    return abs(a - b) < FOCAL_CHANGE * b


#: A pair is an outlier only if it strays from the line by more than this many times the median
#: change from one pair to the next among the other pairs in its window (and by more than
#: 1 px/frame + 15 %).
SPREAD_FACTOR = 3.0


def theil_sen_at(x: np.ndarray, y: np.ndarray, x0: float) -> np.ndarray:
    """Theil-Sen line through points ``(x, y[:, c])`` for each column c, evaluated at ``x0``.

    With one point it is that point's value.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64).reshape(len(x), -1)
    if len(x) < 2:
        return y.mean(axis=0)
    i, j = np.triu_indices(len(x), 1)
    slopes = np.median((y[j] - y[i]) / (x[j] - x[i])[:, None], axis=0)
    intercept = np.median(y - slopes * x[:, None], axis=0)
    return intercept + slopes * x0


def _displacement(v: np.ndarray, dt_s: float, row_time_s: float) -> tuple[float, float]:
    """The displacement between two frames ``dt_s`` apart of content moving at ``v`` (px/s): the exact scaler's
    inverse, ``d = v (dt + d_y tau)``."""
    dy = float(v[1]) * dt_s / (1.0 - float(v[1]) * row_time_s)
    return float(v[0]) * (dt_s + dy * row_time_s), dy


@dataclass(frozen=True)
class FrameMotion:
    """Motion assigned to one frame.

    Attributes
    ----------
    index : int
    time_s : float
    displacement_px : (dx, dy) or None
        Measured displacement from this frame to the next (None: not measured, dropped as an outlier,
        or the last frame).
    velocity_px_s : (vx, vy)
        Velocity used to correct the frame.
    valid : bool
    pairs_used : int
        Valid pair velocities that went into ``velocity_px_s``.
    acceleration_px_s2 : (ax, ay)
        How fast the velocity changes at the frame (px/s per second): from the pair before it to the
        pair after it, when both were used; (0, 0) otherwise.
    velocity_offset_s : float
        The instant, after ``time_s``, at which ``velocity_px_s`` holds (with an acceleration, the
        velocity at time t is ``velocity_px_s + acceleration_px_s2 (t - time_s - velocity_offset_s)``).
    shot_start : bool
        A cut lies between the previous frame and this one.
    band_spread_px, path_residual_px : float or None
        Where the sub-frame path was fitted (``trajectory`` ``path`` or ``auto``): the RMS disagreement
        of the bands of the frame's window with one motion per pair, and the RMS residual of the fitted
        path (px): how much the path explains.
    band_shift_px : tuple of (dx, dy) or None
        Where the path was fitted: how far it moved the content between the anchor's instant and the
        read instant of each band's centre row (:data:`rsfix.path.bands.BANDS` bands, top first), px.
    corrected_by : CorrectedBy
        What corrected the frame: ``constant``, ``accelerating``, ``path``, ``rotation``, ``dense`` (its
        constant trajectory), ``dense-accelerating``, ``dense-rigid``, or ``none`` (left as it is); empty where
        not known (:meth:`to_json` and the motion log: ``model``).
    camera_px, smoothed_px : (x, y) or None
        With stabilisation: the content's measured and smoothed position at the frame's anchor
        instant (:mod:`rsfix.stabilize.smooth`); the frame was shifted by their difference.
    roll_rad_s : float
        The camera's roll rate (:mod:`rsfix.rs.rotation`): the mean of the adjacent pairs' whose velocity
        was used, fitted to their windows; ``velocity_px_s`` is the velocity at the frame's centre.
    focal_px : float or None
        The lens's focal length the rotation field uses (given, or estimated from the pans so far:
        :class:`~rsfix.rs.rotation.FocalEstimate`); None: uniform pan and tilt.
    camera_roll_rad, smoothed_roll_rad : float or None
        With stabilisation of a rolling camera: the content's measured and smoothed roll angle at the
        anchor instant; the frame was turned by their difference.
    zoom : float or None
        With a dynamic zoom (:func:`rsfix.stabilize.framing.dynamic_zoom`): the frame's own.
    flow_unreliable : float or None
        The dense model (and ``auto``): the share of the frame's pixels whose flow failed the checks and was filled
        from reliable surroundings (None: no flow measured).
    """

    index: int
    time_s: float
    displacement_px: tuple[float, float] | None
    velocity_px_s: tuple[float, float]
    valid: bool
    pairs_used: int
    acceleration_px_s2: tuple[float, float] = (0.0, 0.0)
    velocity_offset_s: float = 0.0
    shot_start: bool = False
    band_spread_px: float | None = None
    path_residual_px: float | None = None
    band_shift_px: tuple[tuple[float, float], ...] | None = None
    corrected_by: CorrectedBy = CorrectedBy.UNKNOWN
    camera_px: tuple[float, float] | None = None
    smoothed_px: tuple[float, float] | None = None
    roll_rad_s: float = 0.0
    focal_px: float | None = None
    camera_roll_rad: float | None = None
    smoothed_roll_rad: float | None = None
    zoom: float | None = None
    flow_unreliable: float | None = None

    @property
    def model(self) -> CorrectedBy:
        """Deprecated: the old name of :attr:`corrected_by`."""
        warnings.warn("FrameMotion.model is now FrameMotion.corrected_by", DeprecationWarning, stacklevel=2)
        return self.corrected_by

    def to_json(self) -> dict:
        d = self.displacement_px
        v, a = (self.velocity_px_s, self.acceleration_px_s2) if self.valid else ((None, None), (None, None))
        return {"frame": self.index, "time_s": self.time_s, "dx_px": None if d is None else d[0],
                "dy_px": None if d is None else d[1], "vx_px_s": v[0], "vy_px_s": v[1], "ax_px_s2": a[0],
                "ay_px_s2": a[1], "valid": self.valid, "pairs_used": self.pairs_used,
                "shot_start": self.shot_start, "band_spread_px": self.band_spread_px,
                "path_residual_px": self.path_residual_px, "model": self.corrected_by,
                "band_shift_px": None if self.band_shift_px is None else [list(b) for b in self.band_shift_px],
                "camera_x_px": None if self.camera_px is None else self.camera_px[0],
                "camera_y_px": None if self.camera_px is None else self.camera_px[1],
                "smoothed_x_px": None if self.smoothed_px is None else self.smoothed_px[0],
                "smoothed_y_px": None if self.smoothed_px is None else self.smoothed_px[1],
                "roll_deg_s": float(np.degrees(self.roll_rad_s)), "focal_px": self.focal_px,
                "camera_roll_deg": None if self.camera_roll_rad is None else float(np.degrees(self.camera_roll_rad)),
                "smoothed_roll_deg": None if self.smoothed_roll_rad is None else
                float(np.degrees(self.smoothed_roll_rad)), "zoom": self.zoom,
                "flow_unreliable": None if self.flow_unreliable is None else round(self.flow_unreliable, 4)}


class MotionTracker:
    """Feed frames in order; get each frame's :class:`FrameMotion` once its neighbours are known.

    Parameters
    ----------
    row_time_s : float
        tau of the (scan-oriented) frames.
    smooth : bool
        Check each estimate against its neighbours (default) or use them as they are.
    motion : MotionOptions
        How each pair's motion is measured (:func:`rsfix.motion.detector.estimate_motion`).
    focal_px : float, optional
        The lens's focal length, for the roll's fit (:func:`rsfix.rs.rotation.fit_rotation`).
    lens : rsfix.lens.Lens, optional
        The lens at the frames' size: the windows' motion is fitted in its pinhole's geometry.
    lookahead : int, optional
        Pairs after a frame's own that it waits for (default: the robust check's reach, 3; 0: a frame's
        motion is final once its next neighbour is pushed, checked against the pairs before it only).
    """

    def __init__(self, row_time_s: float, *, smooth: bool = True, motion: MotionOptions = MotionOptions(),
                 focal_px: float | None = None, lens=None, lookahead: int | None = None):
        self.tau = float(row_time_s)
        self.smooth = smooth
        self.reach = 3 if smooth else 0  # pairs each side used to check an estimate
        self.lookahead = self.reach if lookahead is None else max(0, min(int(lookahead), self.reach))
        self.motion = motion
        self.times: list[float] = []
        self.pair_v: list[np.ndarray] = []      # per pair: velocity or NaN
        self.pair_d: list[tuple | None] = []
        self.pair_dt: list[float] = []
        self.pair_roll: list[float] = []        # per pair: the roll fitted to its windows (NaN: none)
        self.pair_vote: list[np.ndarray] = []   # per pair: the windows' vote as a velocity (px/s)
        self.pair_turn: list[tuple | None] = []  # per pair: (velocity at the centre, roll) of its windows' fit
        self._decided: list = []                # per pair: the focal length its velocity was chosen with
        self._fitted: list = []                 # per pair: the focal length its windows were fitted with
        self._ests: dict[int, tuple] = {}       # the last KEPT_PAIRS pairs' (MotionEstimate, interval) to fit again
        self.lens = lens
        self.focal_px = focal_px if lens is None else lens.fx
        self.focal: FocalEstimate | None = None  # from the pairs, without focal_px (made at the first frame)
        self.shot: list[int] = []               # per frame: its shot's number
        self.shots = ShotDetector()
        self._prev = None
        self._recent: dict[int, Pyramid] = {}  # the last frames' lumas, by index: a flash is bridged from them
        self.bridged: set[int] = set()  # the pairs a flash's bridge stands for
        self._next_out = 0
        self._centre_row = 0.0  # the motion windows' centre row (the frame's middle)

    def _pair(self, a: np.ndarray, b: np.ndarray, dt: float, cut: bool) -> None:
        self.pair_dt.append(dt)
        prefer = self.pair_d[-1] if self.pair_d and not cut else None
        est = None if cut else estimate_motion(a, b, self.motion, prefer=prefer)
        self._size = (a.shape[1], a.shape[0])
        j = len(self.pair_v)
        if est is None or est.global_px is None or dt <= 0:
            self.pair_vote.append(np.array([np.nan, np.nan]))
            self.pair_d.append(None)
        else:
            dx, dy = (float(v) for v in est.global_px)
            self.pair_vote.append(exact_velocity((dx, dy), dt, self.tau))  # NaN when impossible: the pair is dropped
            self.pair_d.append((dx, dy))
            self._ests[j] = (est, dt)
            self._ests.pop(j - KEPT_PAIRS, None)
        self.pair_turn.append(None)
        self._fitted.append(_UNDECIDED)
        self.pair_v.append(self.pair_vote[-1])
        self.pair_roll.append(np.nan)
        self._decided.append(_UNDECIDED)
        if self.focal_px is None and j in self._ests:  # the growth terms free: what the pair tells of the lens
            got = window_rotation(est, dt, self.tau, self._size, None, self.lens)
            self.focal.add(None if got is None else got[0], dt)
            self._fitted[j], self.pair_turn[j] = None, self._turn(j, got)
            if got is not None and got[0].growth_fitted:
                self._ests.pop(j)  # its own growth fitted: as good as a fit with the focal length (one fit a pair)
        self._decide(j, self._focal())

    def _turn(self, j: int, got) -> tuple | None:
        """Pair j's (velocity at the centre, roll) from its windows' fit ``got`` (:func:`window_rotation`), or None."""
        v = self.pair_vote[j]
        if got is None or not np.isfinite(v).all():
            return None
        return v + got[1], got[0].rotation[2]  # the vote holds where the field does over the voters

    def _focal(self) -> float | None:
        """The focal length the rotation field uses now: given, or estimated from the pairs so far."""
        return self.focal_px or (None if self.focal is None else self.focal.focal_px)

    def _decide(self, j: int, focal: float | None) -> None:
        """Pair j's velocity and roll with ``focal``: its windows' rotation field with that focal length (the velocity
        at the centre; windows too few for a fit: the vote moved to the centre by the pinhole's growth) where the field
        matters (:meth:`RotationMotion.matters`), else the windows' vote (the translation model's).  Chosen again
        when the focal length changes by :data:`FOCAL_CHANGE` or more (a short clip's is known a few pairs in: the
        pairs before it are then fitted with it, as the field that corrects their frames sees them; the free fit of a
        wide lens's few agreeing windows took its growth for a shear, and its vote, at the voters, for the centre's)."""
        if focal_close(self._decided[j], focal):
            return
        self._decided[j] = focal
        if j in self._ests and not focal_close(self._fitted[j], focal):
            est, dt = self._ests[j]
            got = window_rotation(est, dt, self.tau, self._size, focal, self.lens)
            self._fitted[j], self.pair_turn[j] = focal, self._turn(j, got)
            if self.pair_turn[j] is None and focal is not None and self.lens is None \
                    and np.isfinite(self.pair_vote[j]).all():
                self.pair_turn[j] = (vote_at_centre(est, self.pair_vote[j], self._size, focal), np.nan)
        self.pair_v[j], self.pair_roll[j] = self.pair_vote[j], np.nan
        if self.pair_turn[j] is not None:
            centred, roll = self.pair_turn[j]
            m = RotationMotion(tuple(centred), float(np.nan_to_num(roll)), focal, self.tau, self._centre_row,
                               ((self._size[0] - 1) / 2.0, self._centre_row))
            if m.matters(*self._size):
                self.pair_v[j], self.pair_roll[j] = centred, roll

    def _bridge(self, frames: int, luma, time_s: float) -> None:
        """The frame pushed ends a flash (:class:`~rsfix.video.cuts.Boundary`): the motion from the frame
        ``frames`` before it to it stands for every pair between (each its own displacement at that velocity);
        they are one shot."""
        i = len(self.times)  # the frame pushed; the frame before the flash is i - frames
        start = i - frames
        before = self._recent.get(start)
        if before is None:
            return
        d0 = self.pair_d[start - 1] if start >= 1 else None
        prefer = None if d0 is None else (d0[0] * frames, d0[1] * frames)
        dt = time_s - self.times[start]
        est = estimate_motion(before, luma, self.motion, prefer=prefer)
        vote = np.array([np.nan, np.nan]) if est.global_px is None or dt <= 0 else \
            exact_velocity(tuple(float(v) for v in est.global_px), dt, self.tau)
        focal = self._focal()
        got = None if not np.isfinite(vote).all() else window_rotation(est, dt, self.tau, self._size, focal, self.lens)
        self.bridged.update(range(start, i))
        for j in range(start, i):  # each pair as its own measure would be, fitted with the focal length known now
            self.shot[j + 1] = self.shot[start]
            self.pair_vote[j] = vote
            self._ests.pop(j, None)
            self.pair_turn[j], self._fitted[j], self._decided[j] = self._turn(j, got), focal, _UNDECIDED
            self._decide(j, focal)
            v = self.pair_v[j]
            self.pair_d[j] = _displacement(v, self.pair_dt[j], self.tau) if np.isfinite(v).all() else None

    def push(self, time_s: float, luma: np.ndarray, *, cut: bool | Boundary | None = None) -> list[FrameMotion]:
        """Add the next frame; return the frames whose motion became final.  ``cut``: what lies between it and the
        frame before (a cut, or a :class:`~rsfix.video.cuts.Boundary`), if the caller's
        :class:`~rsfix.video.cuts.ShotDetector` knows (else the tracker's own)."""
        luma = luma if isinstance(luma, Pyramid) else Pyramid(luma)  # reduced copies made once per frame
        self._centre_row = (luma.shape[0] - 1) / 2.0
        if self.focal is None:
            self.focal = FocalEstimate(luma.shape[1])
        edge = self.shots.step(luma) if cut is None else cut if isinstance(cut, Boundary) else Boundary(bool(cut))
        self.shot.append(self.shot[-1] + edge.cut if self.shot else 0)
        if self._prev is not None:
            self._pair(self._prev, luma, time_s - self.times[-1], edge.cut or edge.bridge > 0)
        if edge.bridge:
            self._bridge(edge.bridge, luma, time_s)
        i = len(self.times)
        self._recent = {j: p for j, p in self._recent.items() if j >= i - FLASH_FRAMES}
        self._recent[i] = luma
        self.times.append(float(time_s))
        self._prev = luma
        return self._ready(final=False)

    def finish(self) -> list[FrameMotion]:
        """The remaining frames, at the end of the stream."""
        self._prev = None
        return self._ready(final=True)

    def _finite(self, j: int, n_pairs: int, shot: int | None = None, side: int | None = None) -> bool:
        """Pair j exists, was measured, (with ``shot``) lies in that shot and (with ``side``, a pair or
        :meth:`_side` of a frame) on the same side of every flash."""
        return (0 <= j < n_pairs and bool(np.isfinite(self.pair_v[j]).all())
                and (shot is None or self.shot[j] == shot)
                and (side is None or not bridged_between(self.bridged, j, side)))

    def _side(self, i: int) -> int | None:
        """Frame i's own pair for :meth:`_finite`'s ``side`` (the motion through a lit frame is not seen: a frame
        beside a flash is measured from its own side's pairs, as a shot's end); None for a lit frame (both its
        pairs bridged: the bridge is all there is)."""
        if i - 1 in self.bridged and i in self.bridged:
            return None
        return i - 1 if i in self.bridged else i

    def roll(self, j: int) -> float:
        """Pair j's roll rate where a neighbouring pair of its shot shows one too (a camera's roll lasts; one
        pair alone was a false one in a strong translation vibration), else NaN."""
        r = self.pair_roll[j] if 0 <= j < len(self.pair_roll) else np.nan
        near = [k for k in (j - 1, j + 1) if 0 <= k < len(self.pair_roll) and self.shot[k] == self.shot[j]]
        return float(r) if np.isfinite(r) and any(np.isfinite(self.pair_roll[k]) for k in near) else float("nan")

    def _line(self, pairs: list[int], at: float) -> np.ndarray:
        v = np.array([self.pair_v[k] for k in pairs])
        return theil_sen_at(np.array(pairs) + 0.5, v, at)  # pair j lies between frames j and j + 1

    def _centre_time(self, j: int) -> float:
        """The instant pair j's velocity holds: the middle of the interval between its two sightings of
        the windows' centre row (the exact scaler's interval)."""
        dy = self.pair_d[j][1]
        return self.times[j] + self._centre_row * self.tau + 0.5 * (self.pair_dt[j] + dy * self.tau)

    def _acceleration(self, i: int, used: list[int]) -> tuple[tuple[float, float], float]:
        """(acceleration, velocity offset) of frame i from the pairs before and after it, if both were used."""
        if used != [i - 1, i]:
            return (0.0, 0.0), self._centre_row * self.tau
        cb, cf = self._centre_time(i - 1), self._centre_time(i)
        acc = (self.pair_v[i] - self.pair_v[i - 1]) / (cf - cb)
        return (float(acc[0]), float(acc[1])), 0.5 * (cb + cf) - self.times[i]

    def _outlier(self, j: int, n_pairs: int, shot: int) -> bool:
        """Pair j strays from the line through the other pairs of its shot (and side of a flash) within ``reach``
        (robust mode)."""
        side = None if j in self.bridged else j
        others = [k for k in range(j - self.reach, j + self.reach + 1)
                  if k != j and self._finite(k, n_pairs, shot, side)]
        if not self.smooth or len(others) < 2:
            return False
        ref = self._line(others, j + 0.5)
        dt = self.pair_dt[j]
        # how much the others change from pair to pair: a vibrating camera's estimates all do, and are not outliers
        steps = [np.hypot(*(self.pair_v[k1] - self.pair_v[k0])) * dt for k0, k1 in zip(others, others[1:])]
        tolerance = max(1.0 + 0.15 * np.hypot(*ref) * dt, SPREAD_FACTOR * float(np.median(steps)))
        return bool(np.hypot(*(self.pair_v[j] - ref)) * dt > tolerance)

    def _velocity(self, i: int, n_pairs: int) -> tuple[tuple[float, float], bool, int, list[int]]:
        shot, side = self.shot[i], self._side(i)
        keep = [j for j in (i - 1, i) if self._finite(j, n_pairs, shot, side) and not self._outlier(j, n_pairs, shot)]
        beside = side is not None  # beside a flash (not lit): the frame is its side's shot's end
        first = i == 0 or self.shot[i - 1] != shot or (beside and i - 1 in self.bridged)
        last = i == n_pairs or (i + 1 < len(self.shot) and self.shot[i + 1] != shot) or (beside and i in self.bridged)
        if len(keep) == 1 and (first or last):
            # first or last frame of the clip or shot: extrapolate the line through its pair and the next inward
            j = keep[0]
            k = j + 1 if j == i else j - 1
            if self._finite(k, n_pairs, shot, side):
                v = self._line([j, k], float(i))
                return (float(v[0]), float(v[1])), True, 1, []
        if keep:
            v = np.mean([self.pair_v[j] for j in keep], axis=0)
            return (float(v[0]), float(v[1])), True, len(keep), keep
        near = [k for k in range(i - 1 - self.reach, i + self.reach + 1) if self._finite(k, n_pairs, shot, side)]
        if self.smooth and near:
            v = self._line(near, float(i))
            return (float(v[0]), float(v[1])), True, 0, []
        return (0.0, 0.0), False, 0, []

    def _ready(self, final: bool) -> list[FrameMotion]:
        out = []
        n_frames = len(self.times)
        n_pairs = len(self.pair_v)
        self._decide_from(self._next_out)
        while self._next_out < n_frames:
            i = self._next_out
            # frame i needs pairs up to i + lookahead (to check pair i against its neighbours)
            if not final and i + self.lookahead + 1 > n_pairs:
                break
            out.append(self._frame_motion(i, n_pairs))
            self._next_out += 1
        return out

    def _decide_from(self, i: int) -> None:
        """Every pair frame ``i`` and those after it may use (with their outlier checks) chosen with the focal length
        known now (:meth:`_decide`)."""
        focal = self._focal()
        for j in range(max(0, i - 2 - self.reach), len(self.pair_v)):
            self._decide(j, focal)

    def _frame_motion(self, i: int, n_pairs: int) -> FrameMotion:
        """Frame i's motion from the pairs so far (``n_pairs`` of them)."""
        vel, valid, used, pairs = self._velocity(i, n_pairs)
        acc, offset = self._acceleration(i, pairs)
        # a pair dropped as an outlier is not reported as the frame's displacement
        d = self.pair_d[i] if i < n_pairs and not self._outlier(i, n_pairs, self.shot[i]) else None
        rolls = [self.roll(j) for j in (pairs or [j for j in (i - 1, i) if self._finite(j, n_pairs)])] \
            if valid else []
        rolls = [r for r in rolls if np.isfinite(r)]
        return FrameMotion(i, self.times[i], d, vel, valid, used, acc, offset,
                           i > 0 and self.shot[i] != self.shot[i - 1],
                           roll_rad_s=float(np.mean(rolls)) if rolls else 0.0, focal_px=self._focal())

    def refined(self, m: FrameMotion) -> FrameMotion:
        """Frame ``m.index``'s motion again, with the focal length known now (a caller that holds frames longer
        than the tracker, as the sub-frame path does, corrects its first frames with what the pairs after them
        told of the lens); the same where nothing changed it."""
        if self.focal_px is not None or m.focal_px == self._focal() or m.index >= len(self.times):
            return m
        self._decide_from(m.index)
        return self._frame_motion(m.index, len(self.pair_v))


class Replay:
    """A :class:`MotionTracker`'s interface over motions measured before (a first pass over the clip): each
    frame pushed returns its own motion at once (its luma is not looked at).  ``source`` names the clip
    in the error when the second pass holds more frames than the first."""

    def __init__(self, motions, source: str = "the clip") -> None:
        self.motions = list(motions)
        self.source = source
        self.pair_d: list[tuple | None] = []
        self._n = 0

    def push(self, time_s: float, luma: np.ndarray, *, cut=None) -> list[FrameMotion]:
        if self._n >= len(self.motions):
            raise InputError(f"{self.source}: changed while being read (more frames on the second pass)")
        if self._n > 0:
            self.pair_d.append(self.motions[self._n - 1].displacement_px)
        self._n += 1
        return [self.motions[self._n - 1]]

    def finish(self) -> list[FrameMotion]:
        return []
