"""Dense (per-pixel) rolling-shutter correction: the scaler and model of the core, per pixel.

Model (``docs/conventions.md`` for axes, units and time).  A scene point seen
at pixel p0 (row r0) in one frame and at p1 (row r1) in the frame ``dt``
later, moving with a locally constant image velocity v, satisfies

    p1 - p0 = v (dt + (r1 - r0) tau).

With the flow u(p1) = p1 - p0 measured at p1, v(p1) = u / (dt + u_y tau)
(for the next frame, u = p2 - p1 and the same formula holds).  At the anchor
instant (row a being read) the point was at ``p1 - v(p1) (r1 - a) tau``, so
the corrected image C satisfies ``C(p1 + s(p1)) = I(p1)`` with the
displacement field ``s(p) = -v(p) (y - a) tau``.

Realisation: an inverse map.  For every output pixel q the source pixel p1
solves ``p1 = q - s(p1)``; a few fixed-point iterations from ``p1 = q``
converge (the iteration contracts by ``|grad s| = tau (y - a) |grad v|``,
small except across motion boundaries), then the image is sampled once.
Gathering keeps every output pixel defined (no holes to fill, unlike
splatting) and interpolates once.  With a constant flow this is exactly the
core's affine model (each iteration is one step of the geometric series of
``1 / (1 - v_y tau)``; the tests check it).

Flow (:mod:`rsfix.flow`): OpenCV's DIS optical flow (Kroeger et al. 2016),
fast on a CPU; ``balanced`` and ``best`` fuse it with DIS after a homography
pre-alignment (:data:`QUALITY`; Farneback measured 2.5 dB worse on the Fastec
pairs).  Reliability: with ``best`` each direction is checked
forward-backward (``|f_ab(p) + f_ba(p + f_ab(p))|``); a pixel whose error
exceeds the tolerance (occlusions, flow failures) gets the smooth velocity of
its reliable surroundings instead (normalised Gaussian convolution), and
where nothing around is reliable, the global velocity.  With two neighbours
(video) the reliable velocities of both are averaged.

Views of the neighbours: the scene point of the corrected pixel q is seen
by the frame at its source p1 (row y1), and by a neighbour ``dt`` away where
that neighbour's own flow (its constant velocity v_k, continued beyond the
frame's edges) takes p1:
``y_n = (y1 + v_y (dt - y1 tau)) / (1 - v_y tau)``,
``x_n = x1 + v_x (dt + (y_n - y1) tau)`` (:func:`neighbour_maps`; with the
mean of two neighbours' velocities instead, a motion that changes between
the pairs misplaced the views by the difference, and blending them cost 10 dB
on a simulated clip).  Two uses (:func:`view_fractions`):

- content that left the frame: where the frame's own source lies outside it
  (the scene there was out of view when those rows were read), the
  neighbour that saw it supplies the pixel; only pixels no neighbour saw
  are filled by the border policy.  Measured on the shared Carla pairs this
  adds 0.5 dB;
- blending (``agreement_levels``, in ``balanced`` and ``best``): elsewhere each
  neighbour's view is averaged in, weighted by how well it agrees with the
  frame's own view.  Two observations of one point halve the noise and the
  interpolation error where the flow is right, and the weight drops where
  they disagree (occlusion, a flow failure).  Measured on the shared pairs:
  +0.15 dB on Carla, +0.03 dB on Fastec; on noisy simulated frames +1.9 dB
  (tests).

Flow near the frame edges, for content that entered between the frames, is
DIS's extrapolation from the inside.

Trajectories: by default a pixel moves with its constant velocity between its
row's instant and the anchor's; ``trajectory="rigid"`` moves it along the path
a static scene takes for a camera moving at constant 3D velocity
(:mod:`rsfix.trajectory`, :func:`rigid_change`); ``trajectory="accelerating"``
(a neighbour before and one after: video) with a velocity that changes linearly
in time, measured from the two flows (:func:`accelerating_velocity`).  Only the own view's map
changes; the neighbours' views stay where their flows put them.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .correct import as_velocity
from .errors import InputError
from .framing import zoom_grid, zoom_maps
from .flow import FlowSettings, dense_flow, dense_flow_both, forward_backward_error
from .model import anchor_row as _anchor_row
from .motion import luma_u8
from .ptransform import mix_images, pixel_grid, remap_image
from .scaler import exact_velocity
from .timing import SensorTiming
from .trajectory import TRAJECTORIES, fit_rigid_motion, focal_from_fov, rigid_velocity

__all__ = ["DenseSettings", "QUALITY", "dense_settings", "dense_flow", "velocity_from_flow", "velocity_field",
           "measure_flows", "flow_velocities", "velocity_from_flows", "check_trajectory", "rigid_change",
           "accelerating_velocity", "dense_source_map", "neighbour_velocities", "neighbour_maps", "DenseMaps",
           "dense_maps", "outside", "view_fractions", "combine_views", "resample_velocity", "correct_dense",
           "correct_dense_from_preview"]


@dataclass(frozen=True)
class DenseSettings:
    """Flow, reliability and synthesis settings behind a ``--quality`` name.

    Attributes
    ----------
    flow : FlowSettings
        How each flow is measured (:mod:`rsfix.flow`).
    check_consistency : bool
        Forward-backward check and fill of unreliable pixels (doubles the flow cost).
    fb_tolerance_px, fb_tolerance_rel : float
        A pixel is unreliable when its forward-backward error exceeds
        ``fb_tolerance_px + fb_tolerance_rel * |flow|``.
    fill_sigma_px : float
        Gaussian sigma of the smooth velocity that replaces unreliable pixels.
    fixed_point_iterations : int
    agreement_levels : float or None
        Combine each corrected pixel with the neighbours' views of the same scene point, each weighted
        ``exp(-(d / agreement_levels)**2)`` against the frame's own view (weight 1), d the luma difference
        in 8-bit levels; None uses a neighbour only where the frame itself did not see the point.
    """

    flow: FlowSettings = FlowSettings()
    check_consistency: bool = False
    fb_tolerance_px: float = 2.0
    fb_tolerance_rel: float = 0.2
    fill_sigma_px: float = 8.0
    fixed_point_iterations: int = 5
    agreement_levels: float | None = None


QUALITY = {
    "fast": DenseSettings(FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_FAST)),
    "balanced": DenseSettings(FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM, prealign=True), agreement_levels=20.0),
    # The forward-backward tolerance is lenient on purpose: on the shared real pairs a strict one
    # (2 px + 20 %) replaced usable flow in fine texture and cost 0.6 dB on Fastec; this one only
    # catches flow that has failed outright (occlusions, content that left the frame).
    "best": DenseSettings(FlowSettings(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM, finest_scale=0, prealign=True),
                          check_consistency=True, fb_tolerance_px=16.0, fb_tolerance_rel=1.0,
                          agreement_levels=20.0),
}


def dense_settings(quality) -> DenseSettings:
    """The :class:`DenseSettings` for a ``--quality`` name (a DenseSettings passes through)."""
    if isinstance(quality, DenseSettings):
        return quality
    try:
        return QUALITY[quality]
    except KeyError:
        raise InputError(f"unknown quality {quality!r}: use one of {', '.join(QUALITY)}") from None


def velocity_from_flow(flow: np.ndarray, dt_s: float, row_time_s: float, *, later: bool) -> np.ndarray:
    """Per-pixel velocity (px/s) from the flow to a neighbour ``dt_s`` earlier (``later=False``) or later.

    NaN where no constant velocity explains the flow (:func:`rsfix.scaler.exact_velocity`).
    """
    return exact_velocity(flow if later else -flow, dt_s, row_time_s).astype(np.float32)


def flow_velocities(flows, row_time_s: float) -> list[np.ndarray]:
    """Each ``(flow, back, dt_s)``'s constant velocity (:func:`velocity_from_flow`), in order."""
    return [velocity_from_flow(f, abs(dt), row_time_s, later=dt > 0) for f, _, dt in flows]


def velocity_field(frame: np.ndarray, neighbours, row_time_s: float, *, quality="balanced",
                   global_velocity=None) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (H, W, 2) of ``frame``'s content from its neighbours, and the reliable-pixel mask.

    Parameters
    ----------
    frame : ndarray
        The frame to correct.
    neighbours : sequence of (image, dt_s)
        Neighbouring frames; ``dt_s < 0`` for an earlier frame, ``> 0`` for a later one.
    row_time_s : float
    quality : str or DenseSettings
    global_velocity : (vx, vy), optional
        Used where no pixel nearby is reliable (default: the median of the reliable field).
    """
    s = dense_settings(quality)
    return velocity_from_flows(measure_flows(frame, neighbours, s), row_time_s, quality=s,
                               global_velocity=global_velocity)


def measure_flows(frame: np.ndarray, neighbours, quality="balanced") -> list:
    """The ``(flow, back, dt_s)`` of each ``(image, dt_s)`` neighbour (:func:`velocity_from_flows`)."""
    s = dense_settings(quality)
    h, w = frame.shape[:2]
    flows = []
    for img, dt in neighbours:
        if img.shape[:2] != (h, w):
            raise InputError(f"neighbour frame {img.shape[1]}x{img.shape[0]} differs from the frame {w}x{h}")
        if s.check_consistency:
            flows.append((*dense_flow_both(frame, img, s.flow), dt))
        else:
            flows.append((dense_flow(frame, img, s.flow), None, dt))
    return flows


def check_trajectory(trajectory: str, *, model: str = "dense", hfov_deg: float | None = None,
                     both_sides: bool = True) -> str:
    """``trajectory`` if it is one of :data:`rsfix.trajectory.TRAJECTORIES` and fits the other options.

    Raises :class:`InputError` for an unknown name, ``rigid`` with the global ``model``,
    ``accelerating`` without a neighbour on ``both_sides`` of the frame (a still, an eval pair; in
    video it works with both models), a field of view without ``rigid``, or an impossible field of
    view.
    """
    if trajectory not in TRAJECTORIES:
        raise InputError(f"unknown trajectory {trajectory!r}: use one of {', '.join(TRAJECTORIES)}")
    if trajectory == "rigid" and model == "global":
        raise InputError("--trajectory rigid is part of the dense model: add --model dense")
    if trajectory == "accelerating" and not both_sides:
        raise InputError("--trajectory accelerating measures how the motion changes from the frame before to "
                         "the frame after: it works on video; for a still or a pair use constant or rigid")
    if hfov_deg is not None:
        if trajectory != "rigid":
            raise InputError("--fov is used by --trajectory rigid only: add --model dense --trajectory rigid")
        focal_from_fov(1.0, hfov_deg)  # refuses an impossible field of view
    return trajectory


def rigid_change(flows, velocity: np.ndarray, reliable: np.ndarray, row_time_s: float, anchor_row: float,
                 luma: np.ndarray, focal_px: float | None = None, *, constants=None) -> np.ndarray:
    """The rigid-scene trajectories' effective velocity (:mod:`rsfix.trajectory`) for the own view's map.

    ``velocity`` and ``reliable`` are :func:`velocity_from_flows`' result for ``flows``.  The
    rigid motion is fitted once to ``velocity`` (:func:`rsfix.trajectory.fit_rigid_motion`);
    for each neighbour the change from its constant velocity is taken where that is reliable;
    the changes are averaged over the neighbours and added to ``velocity`` (no change where
    nothing was reliable: the filled velocity is already a guess).  ``focal_px``: the lens's
    focal length in pixels, if known (:func:`rsfix.trajectory.fit_rigid_motion`).  ``constants``:
    :func:`flow_velocities` of ``flows``, if the caller has them.
    """
    if constants is None:
        constants = flow_velocities(flows, row_time_s)
    h, w = velocity.shape[:2]
    gx, gy = pixel_grid(h, w)
    # one fit per frame, on its velocity where reliable and seen by every neighbour (no match elsewhere)
    seen = reliable.copy()
    for f, _, _ in flows:
        seen &= ~outside(gx + f[..., 0], gy + f[..., 1])
    motion = fit_rigid_motion(np.where(seen[..., None], velocity, np.nan), luma, flows[0][2], focal_px=focal_px)
    change = np.zeros(velocity.shape, np.float32)
    count = np.zeros((h, w), np.float32)
    for (f, _, dt), v in zip(flows, constants):
        ok = reliable & np.isfinite(v).all(axis=2)
        d = rigid_velocity(f, dt, row_time_s, anchor_row, motion, constant=v) - v
        change += np.where(ok[..., None], d, 0)
        count += ok
    return (velocity + change / np.maximum(count, 1)[..., None]).astype(np.float32)


def velocity_from_flows(flows, row_time_s: float, *, quality="balanced", global_velocity=None,
                        constants=None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`velocity_field` from flows already measured (video measures each pair's once, for both frames).

    Parameters
    ----------
    flows : sequence of (flow, back, dt_s)
        For each neighbour ``dt_s`` away: the flow from the frame to it, and the flow back (None without
        the forward-backward check).
    row_time_s : float
    quality, global_velocity
        As for :func:`velocity_field`.
    constants : list of ndarray, optional
        :func:`flow_velocities` of ``flows``, if the caller has them.
    """
    v, reliable, _ = _velocity_from_flows(flows, row_time_s, dense_settings(quality), global_velocity,
                                          flow_velocities(flows, row_time_s) if constants is None else constants)
    return v, reliable


def _velocity_from_flows(flows, row_time_s: float, s: DenseSettings, global_velocity, constants):
    """:func:`velocity_from_flows`, and each flow's usable-pixel mask (checked and finite)."""
    h, w = flows[0][0].shape[:2]
    usable = []
    acc = np.zeros((h, w, 2), np.float32)
    weight = np.zeros((h, w), np.float32)
    for (f, f_back, dt), v in zip(flows, constants):
        checked = s.check_consistency and f_back is not None
        if checked:
            err = forward_backward_error(f, f_back)
            ok = (err <= s.fb_tolerance_px + s.fb_tolerance_rel * np.hypot(f[..., 0], f[..., 1])).astype(np.float32)
        else:
            ok = np.ones((h, w), np.float32)
        finite = np.isfinite(v).all(axis=2)  # a flow no velocity explains is not evidence
        if finite.all() and not checked:
            acc += v
        else:
            ok *= finite
            acc += np.where(ok[..., None] > 0, v, 0)
        weight += ok
        usable.append(ok > 0)
    reliable = weight > 0
    v = acc / np.maximum(weight, 1)[..., None]
    if not reliable.all():
        if reliable.any():
            g = np.median(v[reliable], axis=0) if global_velocity is None else np.asarray(global_velocity, np.float32)
            sigma = s.fill_sigma_px
            wr = reliable.astype(np.float32)
            num = cv2.GaussianBlur(v * wr[..., None], (0, 0), sigma)
            den = cv2.GaussianBlur(wr, (0, 0), sigma)[..., None]
            fill = np.where(den > 1e-3, num / np.maximum(den, 1e-3), g)
        else:
            fill = np.broadcast_to(np.asarray(global_velocity if global_velocity is not None else (0.0, 0.0),
                                              np.float32), v.shape)
        v = np.where(reliable[..., None], v, fill).astype(np.float32)
    return v, reliable, usable


def accelerating_velocity(flows, velocity: np.ndarray, row_time_s: float, anchor_row: float, *,
                          constants=None, usable=None) -> np.ndarray:
    """The effective velocity for the own view's map when each pixel's velocity changes linearly in time.

    A flow's constant velocity (:func:`velocity_from_flow`) is the pixel's mean velocity over the
    interval between its two sightings: for the flow to the frame ``dt_b`` earlier,
    ``L_b = |dt_b| + d_y tau`` long (``d`` the displacement from the earlier sighting) and ending at
    the pixel's row instant ``t1``; for the one ``dt_f`` later, ``L_f`` long and starting at ``t1``.
    With a velocity linear in time these are its values at ``t1 - L_b / 2`` and ``t1 + L_f / 2``,
    and the mean over the interval the correction spans, from ``t1`` to the anchor's instant
    ``ta``, is its value at ``(t1 + ta) / 2``:
    ``v = v_b + (v_f - v_b) ((ta - t1) / 2 + L_b / 2) / ((L_b + L_f) / 2)``.
    Exact for a uniformly accelerating motion; with constant motion it is the constant velocity.
    Where the nearest earlier and the nearest later flow are not both usable (``usable``: a mask
    per flow, default all; and finite), and for a frame without neighbours on both sides,
    ``velocity`` is kept.

    Parameters
    ----------
    flows : sequence of (flow, back, dt_s)
    velocity : ndarray of shape (H, W, 2)
        The frame's constant-velocity field (:func:`velocity_from_flows`).
    row_time_s, anchor_row : float
    constants, usable : list of ndarray, optional
        :func:`flow_velocities` of ``flows`` and a usable-pixel mask per flow.
    """
    constants = flow_velocities(flows, row_time_s) if constants is None else constants
    earlier = [k for k, (_, _, dt) in enumerate(flows) if dt < 0]
    later = [k for k, (_, _, dt) in enumerate(flows) if dt > 0]
    if not earlier or not later:
        return velocity
    b = max(earlier, key=lambda k: flows[k][2])
    f = min(later, key=lambda k: flows[k][2])
    (fb, _, dtb), (ff, _, dtf) = flows[b], flows[f]
    vb, vf = constants[b], constants[f]
    h, w = velocity.shape[:2]
    tau = float(row_time_s)
    y = pixel_grid(h, w)[1]
    lb = abs(dtb) - fb[..., 1] * tau  # the displacement from the earlier sighting is -fb
    lf = abs(dtf) + ff[..., 1] * tau
    frac = ((anchor_row - y) * tau / 2 + lb / 2) / np.maximum((lb + lf) / 2, 1e-12)
    out = vb + (vf - vb) * frac[..., None]
    ok = np.isfinite(out).all(axis=2)
    if usable is not None:
        ok &= usable[b] & usable[f]
    return np.where(ok[..., None], out, velocity).astype(np.float32)


def dense_source_map(velocity: np.ndarray, row_time_s: float, anchor_row: float, *,
                     iterations: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """``(map_x, map_y)``: for each corrected pixel q, the input pixel p1 solving ``p1 = q - s(p1)``."""
    h, w = velocity.shape[:2]
    gx, gy = pixel_grid(h, w)
    vel = np.ascontiguousarray(velocity, dtype=np.float32)
    tau, a = np.float32(row_time_s), np.float32(anchor_row)
    px, py = gx.copy(), gy.copy()
    for _ in range(iterations):
        # s(p) = -v(p) (p_y - a) tau: the velocity is sampled at p (the border replicated), the row factor is
        # exact, so beyond the frame's edge rows the map continues the model instead of freezing
        v = cv2.remap(vel, px, py, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        k = (py - a) * tau
        px, py = gx + v[..., 0] * k, gy + v[..., 1] * k
    return px, py


def resample_velocity(velocity: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A velocity field measured on one grid, expressed on a ``size = (width, height)`` grid (capture mode)."""
    h, w = velocity.shape[:2]
    W, H = size
    out = cv2.resize(velocity, (W, H), interpolation=cv2.INTER_LINEAR)
    return (out * np.array([W / w, H / h], np.float32)).astype(np.float32)


def outside(map_x: np.ndarray, map_y: np.ndarray) -> np.ndarray:
    """Pixels whose source lies outside the frame the map samples."""
    h, w = map_x.shape
    return (map_x < -0.5) | (map_x > w - 0.5) | (map_y < -0.5) | (map_y > h - 0.5)


def neighbour_velocities(constants, velocity: np.ndarray) -> list[np.ndarray]:
    """Each neighbour's own constant velocity (:func:`flow_velocities`), ``velocity`` where that is not finite.

    With two neighbours the frame's velocity is their mean; when the motion changes between
    the pairs, only each neighbour's own velocity puts its view of a point where its flow saw it.
    """
    return [np.where(np.isfinite(vk), vk, velocity).astype(np.float32) for vk in constants]


def neighbour_maps(velocity, map_x: np.ndarray, map_y: np.ndarray, dts,
                   row_time_s: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each neighbour ``dt`` in ``dts``, where each corrected pixel's scene point appears in it.

    ``velocity`` is a constant-velocity field on the input grid, or one per
    neighbour (:func:`neighbour_velocities`), and ``(map_x, map_y)`` the corrected
    image's source map (:func:`dense_source_map`).  The point is at the source p1
    (row y1) in the frame, and at the time of its row in the neighbour it has
    moved on with the velocity at p1:
    ``y_n = (y1 + v_y (dt - y1 tau)) / (1 - v_y tau)``,
    ``x_n = x1 + v_x (dt + (y_n - y1) tau)``, which is the flow the velocity came
    from, continued beyond the frame's edges (where the source is outside the
    frame, the velocity of the nearest edge pixel).  This holds whatever
    trajectory the own map used (:func:`rigid_change`).
    """
    h, w = map_x.shape
    fields = velocity if isinstance(velocity, (list, tuple)) else [velocity] * len(dts)
    tau = float(row_time_s)
    sx, sy = np.clip(map_x, 0, w - 1), np.clip(map_y, 0, h - 1)
    out = []
    for field, dt in zip(fields, dts):
        v = cv2.remap(field, sx, sy, cv2.INTER_LINEAR)
        vx, vy = v[..., 0], v[..., 1]
        yn = (map_y + vy * (dt - map_y * tau)) / (1.0 - vy * tau)
        xn = map_x + vx * (dt + (yn - map_y) * tau)
        out.append((xn.astype(np.float32), yn.astype(np.float32)))
    return out


@dataclass(frozen=True)
class DenseMaps:
    """One frame's dense correction before any sampling (:func:`dense_maps`).

    Attributes
    ----------
    velocity : ndarray of shape (H, W, 2)
        The constant-velocity field (px/s; :func:`velocity_from_flows`).
    reliable : ndarray of shape (H, W), bool
        Pixels whose velocity was measured rather than filled.
    own : (map_x, map_y)
        The corrected image's source map in the frame (:func:`dense_source_map`).
    neighbours : tuple of (map_x, map_y)
        For each neighbour, in the flows' order, where the corrected pixels' scene points appear in it
        (:func:`neighbour_maps`).
    """

    velocity: np.ndarray
    reliable: np.ndarray
    own: tuple[np.ndarray, np.ndarray]
    neighbours: tuple[tuple[np.ndarray, np.ndarray], ...]


def dense_maps(flows, row_time_s: float, anchor_row: float, *, quality="balanced", trajectory: str = "constant",
               luma: np.ndarray | None = None, focal_px: float | None = None, global_velocity=None) -> DenseMaps:
    """From a frame's measured flows (:func:`measure_flows`) to the maps that correct it.

    The velocity field, the own view's source map (through :func:`rigid_change` with
    ``trajectory="rigid"``, which needs the frame's 8-bit ``luma``, or :func:`accelerating_velocity`
    with ``"accelerating"``) and each neighbour's map, placed
    with that neighbour's own velocity.  Stills (:func:`correct_dense`) and video
    (:func:`rsfix.video.correct_video`) both go through here.
    """
    s = dense_settings(quality)
    check_trajectory(trajectory)
    constants = flow_velocities(flows, row_time_s)
    v, reliable, usable = _velocity_from_flows(flows, row_time_s, s, global_velocity, constants)
    if trajectory == "rigid":
        if luma is None:
            raise ValueError("trajectory='rigid' needs the frame's luma")
        v_own = rigid_change(flows, v, reliable, row_time_s, anchor_row, luma, focal_px, constants=constants)
    elif trajectory == "accelerating":
        v_own = accelerating_velocity(flows, v, row_time_s, anchor_row, constants=constants, usable=usable)
    else:
        v_own = v
    mx, my = dense_source_map(v_own, row_time_s, anchor_row, iterations=s.fixed_point_iterations)
    maps = neighbour_maps(neighbour_velocities(constants, v), mx, my, [dt for _, _, dt in flows], row_time_s)
    return DenseMaps(v, reliable, (mx, my), tuple(maps))


def view_fractions(own_luma: np.ndarray, own_map, views, agreement_levels: float | None) -> list[np.ndarray]:
    """How much of each neighbour's view goes into each corrected pixel.

    The frame's own view has weight 1 where its source is inside the frame
    (0 outside: that content had left the frame).  Neighbour k's view has
    weight 0 where its source is outside, 1 where the frame's own view is
    missing, and elsewhere ``exp(-(d / agreement_levels)**2)`` with d the
    luma difference of the two views in 8-bit levels (0 with
    ``agreement_levels=None``: neighbours only fill what the frame missed).
    The result is the weighted mean of the views; where no view saw the
    point, the own view (border policy).

    Parameters
    ----------
    own_luma : ndarray (H, W)
        Luma of the frame's own corrected view.
    own_map : (map_x, map_y)
    views : sequence of (luma, (map_x, map_y))
        Each neighbour's view of the corrected pixels and its map.
    agreement_levels : float or None

    Returns
    -------
    list of ndarray (H, W) float32
        Fraction k: mix neighbour k's view into the running result with it
        (:func:`rsfix.ptransform.mix_images`), in order.
    """
    own_in = ~outside(*own_map)
    total = own_in.astype(np.float32)
    fractions = []
    for luma, nmap in views:
        wk = (~outside(*nmap)).astype(np.float32)
        if agreement_levels is None:
            wk[own_in] = 0.0
        else:
            d = (luma.astype(np.float32) - own_luma.astype(np.float32)) / np.float32(agreement_levels)
            wk *= np.where(own_in, np.exp(-d * d), np.float32(1.0))
        total += wk
        fractions.append(np.divide(wk, total, out=np.zeros_like(wk), where=total > 0))
    return fractions


class _Image:
    """An array with the frame interface :func:`view_fractions`' callers use (``luma``, ``mix``)."""

    def __init__(self, image: np.ndarray):
        self.image = image

    @property
    def luma(self) -> np.ndarray:
        return luma_u8(self.image)

    def mix(self, fraction: np.ndarray, other: "_Image") -> "_Image":
        return _Image(mix_images(self.image, other.image, fraction))


def combine_views(own, own_map, neighbours, maps, agreement_levels: float | None, sample):
    """The corrected frame from its own view and its neighbours' (:func:`view_fractions`).

    ``own`` is the sampled own view; ``neighbours`` the neighbour frames and
    ``maps`` their maps; ``sample(frame, map_x, map_y)`` samples a frame.
    Frames need ``luma`` and ``mix(fraction, other)``.  A neighbour that
    contributes nothing is not sampled (when ``agreement_levels`` is None).
    """
    views = []
    own_in = ~outside(*own_map)
    for frame, nmap in zip(neighbours, maps):
        if agreement_levels is None and (own_in | outside(*nmap)).all():
            continue
        views.append((sample(frame, *nmap), nmap))
    out = own
    for (view, _), frac in zip(views, view_fractions(own.luma, own_map, [(v.luma, m) for v, m in views],
                                                     agreement_levels)):
        if frac.any():
            out = out.mix(frac, view)
    return out


def correct_dense(image: np.ndarray, neighbours, row_time_s: float, *, anchor_row: float, quality="balanced",
                  interp: str = "linear", border: str = "replicate", global_velocity=None,
                  trajectory: str = "constant", zoom: float = 1.0, focal_px: float | None = None) -> np.ndarray:
    """Correct ``image`` with a per-pixel velocity measured against its neighbours.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C)
    neighbours : sequence of (image, dt_s)
        See :func:`velocity_field`; the eval pairs give one earlier frame, video gives both.
    row_time_s, anchor_row : float
        tau and the anchor row a.
    quality : {"fast", "balanced", "best"} or DenseSettings
    interp, border : str
        As for :func:`rsfix.ptransform.warp_affine`.
    trajectory : {"constant", "rigid", "accelerating"}
        How a pixel moves between its row's instant and the anchor's: with its constant velocity,
        along a rigid-scene trajectory (:mod:`rsfix.trajectory`, :func:`rigid_change`), or with a
        velocity changing linearly in time (:func:`accelerating_velocity`; needs a neighbour
        before and one after).
    zoom : float
        Zoom about the centre (>= 1) applied to the result (:mod:`rsfix.framing`).
    focal_px : float, optional
        With ``trajectory="rigid"``: the lens's focal length in pixels, if known
        (:func:`rsfix.trajectory.focal_from_fov`).

    Returns
    -------
    ndarray
        Same shape and dtype as ``image``.
    """
    s = dense_settings(quality)
    check_trajectory(trajectory, both_sides=min(dt for _, dt in neighbours) < 0 < max(dt for _, dt in neighbours))
    flows = measure_flows(image, neighbours, s)
    dm = dense_maps(flows, row_time_s, anchor_row, quality=s, trajectory=trajectory,
                    luma=luma_u8(image) if trajectory == "rigid" else None, focal_px=focal_px,
                    global_velocity=global_velocity)
    (mx, my), maps = dm.own, list(dm.neighbours)
    if zoom != 1.0:
        h, w = image.shape[:2]
        (mx, my), *maps = zoom_maps([(mx, my)] + maps, zoom_grid(zoom, w, h))

    def sample(frame, x, y):
        return _Image(remap_image(frame.image, x, y, interp=interp, border=border))

    own = sample(_Image(image), mx, my)
    return combine_views(own, (mx, my), [_Image(n) for n, _ in neighbours], maps, s.agreement_levels,
                         sample).image


def correct_dense_from_preview(image: np.ndarray, prev: np.ndarray, curr: np.ndarray, preview_timing: SensorTiming,
                               timing: SensorTiming, *, anchor="middle", quality="balanced", interp: str = "linear",
                               border: str = "replicate", global_velocity=None, zoom: float = 1.0,
                               trajectory: str = "constant", focal_px: float | None = None) -> np.ndarray:
    """Capture mode with the dense model: the preview's velocity field, resampled to ``image``'s grid.

    When ``image`` is ``curr`` itself (same pixels and timing: a frame corrected with the one
    before it), this is :func:`correct_dense` with ``prev`` as the neighbour, so its view fills
    what the frame's own rows did not see and is blended in, and ``trajectory`` may be ``rigid``.

    Parameters
    ----------
    image : ndarray
        The capture to correct, with ``timing``.
    prev, curr : ndarray
        Two consecutive preview frames with ``preview_timing`` (``fps`` required).
    global_velocity : Velocity or (vx, vy), optional
        In the capture grid; used where no flow is reliable.
    zoom : float
        Zoom about the centre (>= 1) applied to the result (:mod:`rsfix.framing`).
    trajectory : {"constant", "rigid"}
        ``rigid`` only when ``image`` is ``curr`` (the trajectories are fitted to the flow of the
        frame being corrected); ``accelerating`` needs a frame after ``curr`` too: use video.
    focal_px : float, optional
        See :func:`correct_dense`.
    """
    if preview_timing.fps is None:
        raise InputError("the preview frame rate is needed: give fps in the preview timing")
    check_trajectory(trajectory, both_sides=False)
    g = None
    if global_velocity is not None:
        gv = as_velocity(global_velocity)
        g = (gv.vx_px_s, gv.vy_px_s)
    a = _anchor_row(timing, anchor)
    same = (image.shape == curr.shape and np.isclose(preview_timing.row_time_s, timing.row_time_s)
            and np.array_equal(image, curr))
    if same:
        return correct_dense(image, [(prev, -1.0 / preview_timing.fps)], timing.row_time_s, anchor_row=a,
                             quality=quality, interp=interp, border=border, global_velocity=g, trajectory=trajectory,
                             zoom=zoom, focal_px=focal_px)
    if trajectory != "constant":
        raise InputError("--trajectory rigid needs the frame the flow is measured on: give the frame being "
                         "corrected as the second preview frame (--preview PREV INPUT), or use a video")
    sx, sy = preview_timing.cols / timing.cols, preview_timing.rows / timing.rows
    if g is not None:
        g = (g[0] * sx, g[1] * sy)
    v, _ = velocity_field(curr, [(prev, -1.0 / preview_timing.fps)], preview_timing.row_time_s, quality=quality,
                          global_velocity=g)
    v = resample_velocity(v, (timing.cols, timing.rows))
    mx, my = dense_source_map(v, timing.row_time_s, a, iterations=dense_settings(quality).fixed_point_iterations)
    if zoom != 1.0:
        (mx, my), = zoom_maps([(mx, my)], zoom_grid(zoom, timing.cols, timing.rows))
    return remap_image(image, mx, my, interp=interp, border=border)
