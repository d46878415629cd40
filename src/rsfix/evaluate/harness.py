"""The fresh-case harness: each feature judged on cases drawn at random from wide distributions.

A *feature* is a function ``(rng, content) -> CaseResult`` that draws one case (content, motion, readout,
clip length), runs one stage of rsfix on it against the exact simulator's truth, and returns its measures
and, where it failed, the class of the failure.  Every case has its own seed, so any one reproduces alone
(``python benchmarks/validate.py --feature NAME --case-seed SEED``).  :func:`run` draws cases for each
feature and :func:`summarise` reports each measure's median and bad-tail percentile (the 5th where higher
is better, the 95th where lower is) and the failures by class with their seeds.

The distributions (``docs/evaluation.md``): content cut at random from the shipped photo, generated
textures and any photos given, sharp or blurred; motion of 0 to a quarter of the frame per frame in any
direction, with or without hand-held shake; readout 0.2-1.0 of the frame period; 24-60 frames a second.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import cv2
import numpy as np

from ..errors import NoReliableMotion
from ..gyro.sync import AXIS_MAPPINGS, synchronise
from ..image.dtype import to_rgb8
from ..image.luma import luma_u8
from ..image.sampling import remap_image
from ..lens import focal_from_fov, fov_from_focal
from ..motion.detector import estimate_motion
from ..options import CorrectionSettings, WarpOptions
from ..path.orientation import CameraOrientation
from ..readout.estimate import estimate_readout
from ..sim.demo import sample_image
from ..sim.approaching import ApproachingPlane
from ..sim.gyro import ImuSetup, simulated_log
from ..sim.rotating import RotatingCamera
from ..sim.simulate import MotionPath, render_clip
from ..still import Preview, correct_still
from ..timing import SensorTiming, TimingSpec
from ..video.corrector import Corrector
from .metrics import psnr
from .quality import sharpness_kept, torn_share

__all__ = ["CaseResult", "FEATURES", "MEASURES", "draw_content", "features", "run", "summarise"]

#: The frame size of the harness's cases (the paper's preview size halved; small enough for CI's short mode).
W, H = 320, 240


@dataclass(frozen=True)
class CaseResult:
    """One case: its feature, seed, what was drawn (``case``), the measures, and the failure class or ''."""

    feature: str
    seed: int
    case: dict
    measures: dict = field(default_factory=dict)
    failure: str = ""


#: Each measure and whether higher (True) or lower (False) is better.
MEASURES = {"error_px": False, "gain_db": True, "gain_share": True, "vision_share": True, "gyro_share": True,
            "sharpness_kept": True,
            "torn": False, "readout_error": False, "cut_loss_db": False, "cut_loss_global_db": False,
            "cut_loss_dense_db": False, "flash_vs_unlit_global_db": False, "flash_vs_unlit_dense_db": False,
            **{f"gain_{m}_db": True for m in ("global", "dense", "auto")},
            **{f"sharpness_{m}": True for m in ("global", "dense", "auto")},
            **{f"torn_{m}": False for m in ("global", "dense", "auto")}, "auto_global": True}


def _texture(rng: np.random.Generator, size: int) -> np.ndarray:
    """Multi-scale noise in colour: structure at every scale from a quarter of the image to two pixels, each
    octave as strong as the next (natural images fall off more slowly than 1/f at fine scales once resized)."""
    img = np.zeros((size, size, 3))
    for octave in range(2, int(np.log2(size))):
        n = 2 ** octave
        img += cv2.resize(rng.random((n, n, 3)), (size, size), interpolation=cv2.INTER_CUBIC)
    img = (img - img.min()) / (np.ptp(img) + 1e-9)
    return (img * 255).astype(np.uint8)


def draw_content(rng: np.random.Generator, photos: list[np.ndarray] = ()) -> tuple[np.ndarray, str]:
    """A scene larger than the frame, and what it is: the shipped photo, a generated texture or one of
    ``photos``, scaled 1.5-3 times, blurred in a third of the cases."""
    pool = ["photo", "texture"] + [f"photos[{i}]" for i in range(len(photos))]
    kind = pool[rng.integers(len(pool))]
    if kind == "photo":
        img = sample_image()
    elif kind == "texture":
        img = _texture(rng, 512)
    else:
        img = to_rgb8(photos[int(kind[7:-1])])[..., :3]
    scale = rng.uniform(1.5, 3.0)
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    if rng.random() < 1 / 3:
        sigma = rng.uniform(0.8, 2.0)
        img = cv2.GaussianBlur(img, (0, 0), sigma)
        kind += f" blurred {sigma:.1f}"
    return img, kind


def _motion(rng: np.random.Generator, fps: float, frames: int) -> tuple[MotionPath, dict]:
    """A pan of 0 to a quarter of the frame's width per frame in any direction, with hand-held shake in half
    the cases."""
    step = rng.uniform(0.0, W / 4)
    angle = rng.uniform(0, 2 * np.pi)
    pan = (step * fps * np.cos(angle), step * fps * np.sin(angle))
    drawn = {"pan_px_frame": round(step, 2), "angle_deg": round(float(np.degrees(angle)), 1)}
    if rng.random() < 0.5:
        amps = tuple(float(a) for a in rng.uniform(0.5, 4.0, 2))
        freqs = tuple(float(f) for f in rng.uniform(2.0, 11.0, 2))
        drawn.update(shake_hz=[round(f, 1) for f in freqs], shake_px=[round(a, 1) for a in amps])
        return MotionPath.shake(freqs, amps, frames + 2, fps, pan_px_s=pan, seed=int(rng.integers(1 << 30))), drawn
    return MotionPath.constant(pan), drawn


def _timing(rng: np.random.Generator) -> tuple[SensorTiming, dict]:
    fps = float(rng.choice([24.0, 25.0, 30.0, 50.0, 60.0]))
    fraction = float(rng.uniform(0.2, 1.0))
    return SensorTiming.from_readout_fraction(H, W, fraction, fps), {"fps": fps, "readout": round(fraction, 3)}


def _mask() -> np.ndarray:
    m = np.zeros((H, W), bool)
    m[H // 8:-H // 8, W // 8:-W // 8] = True
    return m


def _centre_displacement(path: MotionPath, timing: SensorTiming) -> np.ndarray:
    """The exact displacement from frame 0 to frame 1 of the content read at frame 0's middle row: it is read
    in frame 1 at the row ``y1 = y0 + p_y(1/F + y1 tau) - p_y(y0 tau)`` (solved by iteration), so a pan of
    velocity v moves ``v / (F (1 - v_y tau))`` (``docs/conventions.md``)."""
    tau, period = timing.row_time_s, 1.0 / timing.fps
    y0 = (H - 1) / 2
    p0 = path.position(y0 * tau)
    y1 = y0
    for _ in range(50):
        y1 = y0 + path.position(period + y1 * tau)[1] - p0[1]
    return path.position(period + y1 * tau) - p0


def motion_pair(rng: np.random.Generator, photos=()) -> CaseResult:
    """The paper's path: a pair's global displacement by template windows, Lucas-Kanade and PMVselect, against
    the exact displacement between the two frames' middle rows."""
    scene, kind = draw_content(rng, photos)
    timing, drawn = _timing(rng)
    path, moved = _motion(rng, timing.fps, 2)
    (rs0, _), (rs1, _) = render_clip(scene, path, timing, 2)
    case = {"content": kind, **drawn, **moved}
    est = estimate_motion(rs0, rs1)
    truth = _centre_displacement(path, timing)
    if est.global_px is None:
        return CaseResult("motion_pair", 0, case, {}, "refused: " + est.reason.split(":")[0])
    err = float(np.hypot(*(np.asarray(est.global_px) - truth)))
    return CaseResult("motion_pair", 0, case, {"error_px": err}, "wrong by more than 1 px" if err > 1.0 else "")


def still_global(rng: np.random.Generator, photos=()) -> CaseResult:
    """A still corrected by the global model from its preview pair: PSNR gained against the truth, sharpness
    kept, blocks torn."""
    scene, kind = draw_content(rng, photos)
    timing, drawn = _timing(rng)
    path, moved = _motion(rng, timing.fps, 2)
    (rs0, _), (rs1, gs1) = render_clip(scene, path, timing, 2)
    case = {"content": kind, **drawn, **moved}
    spec = TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps)
    try:
        out = correct_still(rs1, spec, CorrectionSettings(), preview=Preview(rs0, rs1, is_input=True)).image
    except NoReliableMotion as e:
        return CaseResult("still_global", 0, case, {}, "refused: " + str(e).split(":")[0])
    m = _mask()
    gain = psnr(out, gs1, mask=m) - psnr(rs1, gs1, mask=m)
    measures = {"gain_db": gain, "sharpness_kept": sharpness_kept(out, gs1), "torn": torn_share(out, gs1, rs1)}
    return CaseResult("still_global", 0, case, measures, "worse than uncorrected" if gain < -0.1 else "")


def readout_shaky(rng: np.random.Generator, photos=()) -> CaseResult:
    """The readout measured from a hand-held clip (shake of 2-11 Hz on a slow pan), against the true one."""
    scene, kind = draw_content(rng, photos)
    timing, drawn = _timing(rng)
    frames = int(rng.integers(20, 61))
    amps = tuple(float(a) for a in rng.uniform(1.0, 6.0, 3))
    freqs = tuple(float(f) for f in rng.uniform(2.0, 11.0, 3))
    pan = tuple(float(v) for v in rng.uniform(-150, 150, 2))
    path = MotionPath.shake(freqs, amps, frames, timing.fps, pan_px_s=pan, seed=int(rng.integers(1 << 30)))
    clip = [rs for rs, _ in render_clip(scene, path, timing, frames)]
    case = {"content": kind, **drawn, "frames": frames, "shake_hz": [round(f, 1) for f in freqs],
            "shake_px": [round(a, 1) for a in amps]}
    est = estimate_readout(clip, timing.fps)
    if not est.observable:
        return CaseResult("readout_shaky", 0, case, {}, "not observable")
    err = abs(est.readout_fraction - drawn["readout"])
    return CaseResult("readout_shaky", 0, case, {"readout_error": err}, "off by more than 0.03" if err > 0.03 else "")


def _shaky_camera(rng: np.random.Generator) -> tuple[RotatingCamera, SensorTiming, ImuSetup, dict]:
    """A hand-held camera with a gyro: turning at up to 15 deg/s with three shake tones of 2-11 Hz (0.2-1 degree,
    so 10-40 deg/s at their peaks), a pinhole of 50-90 degrees, readout 0.5-1.0 at 30 fps; its IMU at 200-1000
    Hz with its axes turned at random, an offset of up to +-0.2 s, bias, noise and jitter."""
    fov = float(rng.uniform(50, 90))
    tones = tuple((float(rng.uniform(2, 11)), tuple(float(a) for a in rng.uniform(0.2, 1.0, 3) * rng.choice([-1, 1], 3)),
                   float(rng.uniform(0, 6))) for _ in range(3))
    cam = RotatingCamera(tuple(float(v) for v in rng.uniform(-15, 15, 3)), focal_from_fov(W, fov), shake=tones)
    fraction = float(rng.uniform(0.5, 1.0))
    axes = AXIS_MAPPINGS[rng.integers(len(AXIS_MAPPINGS))]
    imu = ImuSetup(axes=tuple(map(tuple, axes)), offset_s=float(rng.uniform(-0.2, 0.2)),
                   rate_hz=float(rng.uniform(200, 1000)), noise_rad_s=0.01,
                   bias_rad_s=tuple(float(b) for b in rng.uniform(-0.02, 0.02, 3)), jitter_s=1e-4)
    drawn = {"fov": round(fov, 1), "readout": round(fraction, 3), "gyro_hz": round(imu.rate_hz),
             "shake_hz": [round(t[0], 1) for t in tones]}
    return cam, SensorTiming.from_readout_fraction(H, W, fraction, 30.0), imu, drawn


def _mean_psnr(frames, truths) -> float:
    m = _mask()
    return float(np.mean([psnr(a, b, mask=m) for a, b in zip(frames, truths)]))


def _wide_scene(rng: np.random.Generator, photos) -> tuple[np.ndarray, str]:
    """:func:`draw_content` at least 1200 px on its short side: room for a turn of 30 degrees and shake."""
    scene, kind = draw_content(rng, photos)
    if min(scene.shape[:2]) < 1200:
        k = 1200 / min(scene.shape[:2])
        scene = cv2.resize(scene, None, fx=k, fy=k, interpolation=cv2.INTER_CUBIC)
    return scene, kind


def _turning_clip(scene, cam: RotatingCamera, timing: SensorTiming, frames: int):
    """A turning camera's RS frames, their truths, their mean PSNR and the exact per-pixel correction's gain (dB;
    the same kernel as the default's)."""
    pairs = list(render_clip(scene, cam, timing, frames))
    clip, truth = [p[0] for p in pairs], [p[1] for p in pairs]
    a = (H - 1) / 2
    exact = [remap_image(f, *cam.correction_maps(k / timing.fps, timing, a), interp=WarpOptions().interp)
             for k, f in enumerate(clip)]
    base = _mean_psnr(clip, truth)
    return clip, truth, base, _mean_psnr(exact, truth) - base


def _synced_gyro(rng: np.random.Generator, cam: RotatingCamera, imu: ImuSetup, clip, timing: SensorTiming,
                 readout: float):
    """The clip's IMU log (:func:`rsfix.sim.gyro.simulated_log`) synchronised with it: ``(sync, spec, hfov_deg,
    orientation)``, the timing at the readout the sync found (``readout`` where it found none), the field of view
    of its focal length and the camera's orientation; the last three None where it did not synchronise."""
    frames = len(clip)
    log = simulated_log(cam, -0.5, frames / timing.fps + 0.5, imu, seed=int(rng.integers(1 << 30)))
    sync = synchronise([luma_u8(f) for f in clip], np.arange(frames) / timing.fps, log)
    if not sync.synced:
        return sync, None, None, None
    spec = TimingSpec(readout_fraction=sync.readout_fraction or readout, fps=timing.fps)
    return sync, spec, fov_from_focal(W, sync.focal_px), CameraOrientation.from_gyro(log, sync)


def _unsynced(sync) -> str:
    return "not synchronised: " + sync.reason.split(":")[0]


def gyro_video(rng: np.random.Generator, photos=()) -> CaseResult:
    """A shaking, turning camera's 45 frames corrected along its gyro (axes, offset, bias, focal length and
    readout found by synchronisation): the share of the exact per-pixel correction's PSNR gain, beside vision
    alone's (its readout given, no field of view)."""
    scene, kind = _wide_scene(rng, photos)
    cam, timing, imu, drawn = _shaky_camera(rng)
    frames = 45
    clip, truth, base, full = _turning_clip(scene, cam, timing, frames)
    case = {"content": kind, **drawn, "frames": frames}
    sync, spec, fov, orientation = _synced_gyro(rng, cam, imu, clip, timing, drawn["readout"])
    vision = _images(clip, TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps), CorrectionSettings())
    measures = {"vision_share": (_mean_psnr(vision, truth) - base) / full}
    if orientation is None:
        return CaseResult("gyro_video", 0, case, measures, _unsynced(sync))
    out = _images(clip, spec, CorrectionSettings(hfov_deg=fov), orientation)
    share = (_mean_psnr(out, truth) - base) / full
    measures.update(gain_share=share, gain_db=_mean_psnr(out, truth) - base,
                    sharpness_kept=float(np.median([sharpness_kept(o, g) for o, g in zip(out, truth)])))
    return CaseResult("gyro_video", 0, case, measures, "below 95 % of the exact gain" if share < 0.95 else "")


def gyro_dense_video(rng: np.random.Generator, photos=()) -> CaseResult:
    """The gyro's shaking, turning camera (:func:`gyro_video`'s) also moving past the scene at 0-800 px/s in any
    direction (what a gyro cannot see), 30 frames: the dense model on top of the gyro's rotation (``--model dense``
    with a gyro) as a share of the exact gain, beside the gyro alone's and the dense model's alone."""
    scene, kind = _wide_scene(rng, photos)
    cam, timing, imu, drawn = _shaky_camera(rng)
    speed, angle = float(rng.uniform(0, 800)), float(rng.uniform(0, 2 * np.pi))
    cam = replace(cam, drift_px_s=(speed * np.cos(angle), speed * np.sin(angle)))
    frames = 30
    clip, truth, base, full = _turning_clip(scene, cam, timing, frames)
    case = {"content": kind, **drawn, "drift_px_s": round(speed), "frames": frames}
    sync, spec, fov, orientation = _synced_gyro(rng, cam, imu, clip, timing, drawn["readout"])
    given = TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps)
    dense = _images(clip, given, CorrectionSettings(model="dense"))
    measures = {"vision_share": (_mean_psnr(dense, truth) - base) / full}
    if orientation is None:
        return CaseResult("gyro_dense_video", 0, case, measures, _unsynced(sync))
    gyro = _images(clip, spec, CorrectionSettings(hfov_deg=fov), orientation)
    out = _images(clip, spec, CorrectionSettings(model="dense", hfov_deg=fov), orientation)
    share = (_mean_psnr(out, truth) - base) / full
    alone = (_mean_psnr(gyro, truth) - base) / full
    measures.update(gain_share=share, gyro_share=alone,
                    sharpness_kept=float(np.median([sharpness_kept(o, g) for o, g in zip(out, truth)])))
    return CaseResult("gyro_dense_video", 0, case, measures, "below the gyro alone" if share < alone else "")


def turning_short(rng: np.random.Generator, photos=()) -> CaseResult:
    """A turning camera's short clip (12-20 frames) corrected by vision alone, the default settings (no field of
    view, its readout given): the share of the exact per-pixel correction's PSNR gain.  Rates up to 30 deg/s on
    each axis, a pinhole of 40-120 degrees, readout 0.2-1.0, 24-60 fps."""
    scene, kind = _wide_scene(rng, photos)
    timing, drawn = _timing(rng)
    fov, frames = float(rng.uniform(40, 120)), int(rng.integers(12, 21))
    rate = tuple(float(r) for r in rng.uniform(-30, 30, 3))
    clip, truth, base, full = _turning_clip(scene, RotatingCamera(rate, focal_from_fov(W, fov)), timing, frames)
    case = {"content": kind, **drawn, "fov": round(fov, 1), "frames": frames, "rate_deg_s": [round(r, 1) for r in rate]}
    out = _images(clip, TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps), CorrectionSettings())
    gain = _mean_psnr(out, truth) - base
    if full < MIN_EXACT_GAIN_DB:  # little to correct: a share of it says nothing
        return CaseResult("turning_short", 0, case, {"gain_db": gain}, "")
    share = gain / full
    return CaseResult("turning_short", 0, case, {"gain_share": share, "gain_db": gain},
                      "below 85 % of the exact gain" if share < 0.85 else "")


#: Below this exact gain (dB) a case's share of it is not stated (a short readout at a high frame rate).
MIN_EXACT_GAIN_DB = 1.0


#: The kinds of cut :func:`cut_video` draws.
CUT_KINDS = ("new scene", "jump", "fade", "flash")


def _shot(scene, rng, timing: SensorTiming, frames: int, offset=None):
    """One shot: a pan of up to a quarter of the frame a frame, with shake in half the cases; its RS and GS frames."""
    path, moved = _motion(rng, timing.fps, frames)
    pairs = list(render_clip(scene, path, timing, frames, offset=offset))
    return [p[0] for p in pairs], [p[1] for p in pairs], moved


def _cut_clip(rng, photos, timing: SensorTiming):
    """Two shots and the cut between them (:data:`CUT_KINDS`): a new scene; a jump to another place of the same
    scene (a third to a whole frame away); a fade through black over 3 frames each side; a flash (one frame of
    the first shot lit up, no cut).  Returns the kind, the content, the RS frames, their truths, where the second
    shot starts (None: a flash), the frames whose loss counts and the flash frame unlit."""
    kind = CUT_KINDS[rng.integers(len(CUT_KINDS))]
    n1, n2 = int(rng.integers(6, 13)), int(rng.integers(6, 13))
    scene, content = draw_content(rng, photos)
    if kind == "flash":
        rs, gs, _ = _shot(scene, rng, timing, n1 + n2)
        unlit, rs[n1] = rs[n1], np.clip(rs[n1].astype(np.float32) * 1.8 + 60, 0, 255).astype(np.uint8)
        return kind, content, rs, gs, None, [n1 - 1, n1 + 1], unlit
    h, w = scene.shape[:2]
    centre = np.array([(w - W) / 2, (h - H) / 2])
    rs1, gs1, _ = _shot(scene, rng, timing, n1, offset=tuple(centre))
    if kind == "jump":
        angle, reach = rng.uniform(0, 2 * np.pi), rng.uniform(1 / 3, 1.0)
        jump = np.array([np.cos(angle) * W, np.sin(angle) * H]) * reach
        rs2, gs2, _ = _shot(scene, rng, timing, n2, offset=tuple(np.clip(centre + jump, 0, [w - W, h - H])))
    else:
        other, content2 = draw_content(rng, photos)
        content += " / " + content2
        rs2, gs2, _ = _shot(other, rng, timing, n2)
    if kind == "fade":
        for j, g in enumerate((0.25, 0.5, 0.75)):
            rs1[n1 - 1 - j], gs1[n1 - 1 - j] = (np.round(f * g).astype(np.uint8) for f in (rs1[n1 - 1 - j], gs1[n1 - 1 - j]))
            rs2[j], gs2[j] = (np.round(f * g).astype(np.uint8) for f in (rs2[j], gs2[j]))
    return kind, content, rs1 + rs2, gs1 + gs2, n1, [n1 - 1, n1], None


def cut_video(rng: np.random.Generator, photos=()) -> CaseResult:
    """A clip of two shots (:func:`_cut_clip`) corrected whole, by the global and the dense model, against each shot
    corrected alone: the largest PSNR the frames beside the cut lose (dB), and whether the cut was found.  A flash's
    shots are the frames before it and after it (the lit frame in neither); beside a flash the loss against the
    same clip without its flash is measured too (``flash_vs_unlit``: stricter, that clip's frames have two clean
    sides)."""
    timing, drawn = _timing(rng)
    kind, content, rs, gs, start, watch, unlit = _cut_clip(rng, photos, timing)
    case = {"content": content, "kind": kind, **drawn, "frames": len(rs), "cut_at": start}
    spec = TimingSpec(readout_fraction=drawn["readout"], fps=timing.fps)
    m, loss, strict, found = _mask(), {}, {}, True

    def gain(ref, got, ks) -> float:  # the most PSNR frames ks of ``got`` lose against ``ref``'s
        return max(psnr(ref[k].image, gs[k], mask=m) - psnr(got[k].image, gs[k], mask=m) for k in ks)

    for model in ("global", "dense"):
        settings = CorrectionSettings(model=model)
        frames = list(range(len(rs)))
        whole = _corrected_runs(rs, frames, spec, settings)
        if start is not None:
            found = found and whole[start].motion.shot_start
            a, b = start, start
        else:
            a, b = watch[0] + 1, watch[1]  # the lit frame in neither shot
            clean = list(rs)
            clean[a] = unlit
            strict[model] = gain(_corrected_runs(clean, frames, spec, settings), whole, watch)
        alone = dict(enumerate(_corrected_runs(rs[:a], frames[:a], spec, settings)))
        alone.update({b + j: o for j, o in enumerate(_corrected_runs(rs[b:], frames[b:], spec, settings))})
        loss[model] = gain(alone, whole, watch)
    measures = {"cut_loss_db": max(loss.values()), "cut_loss_global_db": loss["global"],
                "cut_loss_dense_db": loss["dense"]}
    if strict:
        measures.update({"flash_vs_unlit_global_db": strict["global"], "flash_vs_unlit_dense_db": strict["dense"]})
    failure = "" if found else "cut not found"
    failure = failure or ("frames beside the cut lose more than 0.5 dB" if measures["cut_loss_db"] > 0.5 else "")
    return CaseResult("cut_video", 0, case, measures, failure)


def _object(rng: np.random.Generator, scene: np.ndarray, photos) -> tuple[np.ndarray, np.ndarray, dict]:
    """An object on an empty canvas of ``scene``'s size and its mask (float32 0..1), centred where the frame's
    window is: a rectangle of a quarter to a half of the frame's sides, cut from other content."""
    content, kind = draw_content(rng, photos)
    ow, oh = int(W * rng.uniform(0.25, 0.5)), int(H * rng.uniform(0.25, 0.5))
    cx, cy = scene.shape[1] // 2 + int(rng.uniform(-0.2, 0.2) * W), scene.shape[0] // 2 + int(rng.uniform(-0.2, 0.2) * H)
    canvas, mask = np.zeros_like(scene), np.zeros(scene.shape[:2], np.float32)
    y0, x0 = cy - oh // 2, cx - ow // 2
    canvas[y0:y0 + oh, x0:x0 + ow] = content[:oh, :ow, :3]
    mask[y0:y0 + oh, x0:x0 + ow] = 1.0
    return canvas, mask, {"object": kind, "object_px": [ow, oh]}


def _object_pair(rng: np.random.Generator, photos, moving: bool):
    """A pair of frames of a camera's pan (with shake in half the cases) and, if ``moving``, an object in front
    moving its own way (0.03-0.15 of the frame's width per frame faster or slower than the scene, any direction):
    ``(rs0, rs1, gs1, timing, case)``."""
    scene, kind = draw_content(rng, photos)
    timing, drawn = _timing(rng)
    path, moved = _motion(rng, timing.fps, 2)
    (rs0, _), (rs1, gs1) = render_clip(scene, path, timing, 2)
    case = {"content": kind, **drawn, **moved}
    if not moving:
        return rs0, rs1, gs1, timing, case
    canvas, mask, about = _object(rng, scene, photos)
    speed, angle = rng.uniform(0.03, 0.15) * W * timing.fps, rng.uniform(0, 2 * np.pi)
    own = np.array([np.cos(angle), np.sin(angle)]) * speed
    opath = MotionPath(path.times_s, path.positions_px + np.outer(path.times_s, own))
    layers = [[np.asarray(x, np.float32) for x in pair] for pair in render_clip(canvas, opath, timing, 2)]
    masks = [[x[..., None] for x in pair] for pair in render_clip(mask, opath, timing, 2, interp="linear")]
    frames = [rs0, rs1, gs1]
    parts = [(layers[0][0], masks[0][0]), (layers[1][0], masks[1][0]), (layers[1][1], masks[1][1])]
    rs0, rs1, gs1 = (np.clip(f * (1 - m) + o * m + 0.5, 0, 255).astype(np.uint8) for f, (o, m) in zip(frames, parts))
    return rs0, rs1, gs1, timing, {**case, **about, "object_px_s": [round(float(v)) for v in own]}


def _models_on_pair(rs0, rs1, gs1, timing: SensorTiming, trajectory: str = "auto") -> dict:
    """The global model (the default), the dense model and ``auto`` (``balanced``, with ``trajectory``) on a pair:
    each one's PSNR gain over the uncorrected frame, sharpness kept against the truth and torn share; whether auto
    chose one velocity."""
    spec, m, out = TimingSpec(readout_fraction=timing.readout_fraction, fps=timing.fps), _mask(), {}
    for model in ("global", "dense", "auto"):
        settings = CorrectionSettings(model=model, trajectory="auto" if model == "global" else trajectory)
        try:
            r = correct_still(rs1, spec, settings, preview=Preview(rs0, rs1, is_input=True))
            img = r.image
        except NoReliableMotion:
            r, img = None, rs1  # left as it is, as rsfix eval does
        out[f"gain_{model}_db"] = psnr(img, gs1, mask=m) - psnr(rs1, gs1, mask=m)
        out[f"sharpness_{model}"] = sharpness_kept(img, gs1)
        out[f"torn_{model}"] = torn_share(img, gs1, rs1)
        if model == "auto":
            out["auto_global"] = float(r.flow.model == "global")
    return out


def _approach_pair(rng: np.random.Generator, photos):
    """A pair of a camera moving forward (and sideways) through a scene with depth, as from a vehicle or a drone
    (:class:`rsfix.sim.approaching.ApproachingPlane`): a far plane (depth 1) growing by 0.5-3 % of its size a frame,
    sideways motion of up to a twelfth of the frame's width a frame at that depth, and a near rectangle (a quarter
    to a half of the frame's sides, depth 0.3-0.7, so it moves and grows 1.4-3.3 times as fast) in front:
    ``(rs0, rs1, gs1, timing, case)``."""
    scene, kind = draw_content(rng, photos)
    timing, drawn = _timing(rng)
    fps = timing.fps
    grow, side, angle = rng.uniform(0.005, 0.03), rng.uniform(0.0, W / 12), rng.uniform(0, 2 * np.pi)
    lateral = (side * fps * np.cos(angle), side * fps * np.sin(angle))
    depth = rng.uniform(0.3, 0.7)
    far, near = (ApproachingPlane(d, lateral, grow * fps) for d in (1.0, depth))
    canvas, mask, about = _object(rng, scene, photos)
    frames = [np.asarray(x, np.float32) for pair in render_clip(scene, far, timing, 2) for x in pair]
    layer = [np.asarray(x, np.float32) for pair in render_clip(canvas, near, timing, 2) for x in pair]
    masks = [x[..., None] for pair in render_clip(mask, near, timing, 2, interp="linear") for x in pair]
    rs0, _, rs1, gs1 = (np.clip(f * (1 - m) + o * m + 0.5, 0, 255).astype(np.uint8)
                        for f, o, m in zip(frames, layer, masks))
    case = {"content": kind, **drawn, "grow_frame": round(grow, 4), "side_px_frame": round(side, 2),
            "angle_deg": round(float(np.degrees(angle)), 1), "near_depth": round(depth, 3), **about}
    return rs0, rs1, gs1, timing, case


def _pair_feature(name: str, moving: bool | None, trajectory: str = "auto"):
    def feature(rng: np.random.Generator, photos=()) -> CaseResult:
        rs0, rs1, gs1, timing, case = (_approach_pair(rng, photos) if moving is None else
                                       _object_pair(rng, photos, moving))
        measures = _models_on_pair(rs0, rs1, gs1, timing, trajectory)
        best = max(measures["gain_global_db"], measures["gain_dense_db"])
        failure = "worse than uncorrected" if measures["gain_auto_db"] < -0.1 else (
            "auto 1 dB below the better model" if measures["gain_auto_db"] < best - 1.0 else "")
        return CaseResult(name, 0, case, measures, failure)

    feature.__name__ = name
    what = {True: "A pair with an object moving its own way in front of a panning camera",
            False: "A pair of a panning (and shaking) camera, nothing moving its own way",
            None: "A pair of a camera moving forward and sideways past a near object (depth)"}[moving]
    feature.__doc__ = (what +
                       ": the global model, the dense model and auto, each one's gain, sharpness kept and torn share.")
    return feature


#: The pair features and what each draws (:func:`_pair_feature`'s ``moving``: an object moving its own way, a pan
#: alone, a camera moving forward past depth).
_PAIR_KINDS = {"object_pair": True, "pan_pair": False, "approach_pair": None}
object_pair, pan_pair, approach_pair = (_pair_feature(n, moving) for n, moving in _PAIR_KINDS.items())


def _corrected_runs(clip, frames, spec: TimingSpec, settings: CorrectionSettings, velocity=None) -> list:
    """The corrected frames of ``clip`` (:class:`~rsfix.video.corrector.Corrected`), frame j at the time of frame
    ``frames[j]``; ``velocity``: the known motion (a gyro's orientation)."""
    c = Corrector(spec, settings, velocity=velocity)
    return [o for k, f in zip(frames, clip) for o in c.push(f, k / spec.fps)] + c.finish()


def _images(clip, spec: TimingSpec, settings: CorrectionSettings, velocity=None) -> list[np.ndarray]:
    """The corrected pictures of ``clip``, frame k at ``k / fps``."""
    return [o.image for o in _corrected_runs(clip, range(len(clip)), spec, settings, velocity)]


#: The features, by name.
FEATURES: dict[str, Callable[..., CaseResult]] = {
    "motion_pair": motion_pair, "still_global": still_global, "readout_shaky": readout_shaky,
    "gyro_video": gyro_video, "gyro_dense_video": gyro_dense_video, "cut_video": cut_video,
    "turning_short": turning_short, "object_pair": object_pair, "pan_pair": pan_pair,
    "approach_pair": approach_pair}


def features(dense_trajectory: str = "auto") -> dict[str, Callable[..., CaseResult]]:
    """:data:`FEATURES`, the pair features' dense model and ``auto`` with ``dense_trajectory`` (``constant``:
    the default before issue #36's fourth session; the same cases, to compare)."""
    if dense_trajectory == "auto":
        return FEATURES
    return {**FEATURES, **{n: _pair_feature(n, moving, dense_trajectory) for n, moving in _PAIR_KINDS.items()}}


def run_case(feature: str, seed: int, photos=(), table: dict | None = None) -> CaseResult:
    """One case of ``feature`` (of ``table``, default :data:`FEATURES`) drawn with ``seed``: the same seed gives
    the same case and result."""
    r = (FEATURES if table is None else table)[feature](np.random.default_rng(seed), photos)
    return CaseResult(feature, seed, r.case, r.measures, r.failure)


def run(features, cases: int, seed: int, photos=(), progress: Callable[[CaseResult], None] | None = None,
        table: dict | None = None) -> list[CaseResult]:
    """``cases`` cases of each of ``features`` (of ``table``, default :data:`FEATURES`), case k of feature j seeded
    ``seed + 1000 j + k`` (a case that raises is a failure, ``crashed: ...``)."""
    out = []
    for j, name in enumerate(features):
        for k in range(cases):
            try:
                r = run_case(name, seed + 1000 * j + k, photos, table)
            except Exception as e:  # a crash is a failure class of its own, with the seed that reproduces it
                r = CaseResult(name, seed + 1000 * j + k, {}, {}, f"crashed: {type(e).__name__}: {e}")
            out.append(r)
            if progress is not None:
                progress(r)
    return out


def summarise(results: list[CaseResult]) -> dict:
    """Per feature: the cases, each measure's median and bad-tail percentile, and the failures by class with
    their seeds."""
    doc = {}
    for name in dict.fromkeys(r.feature for r in results):
        rs = [r for r in results if r.feature == name]
        stats = {}
        for m, higher in MEASURES.items():
            v = np.array([r.measures[m] for r in rs if m in r.measures], np.float64)
            if len(v):
                tail = "p5" if higher else "p95"
                stats[m] = {"median": float(np.median(v)), tail: float(np.percentile(v, 5 if higher else 95))}
        failures: dict[str, list[int]] = {}
        for r in rs:
            if r.failure:
                failures.setdefault(r.failure, []).append(r.seed)
        doc[name] = {"cases": len(rs), "measures": stats, "failures": failures,
                     "failed_share": sum(map(len, failures.values())) / len(rs)}
    return doc
