"""Where a clip's readout time comes from: the chain a user expects, each step saying what it used.

1. ``given``: the user's timing (``readout_ms``, ``readout_fraction``, ``blank_ms``, ``pixel_clock``), or the
   readout of the lens profile they gave (Gyroflow's ``frame_readout_time``);
2. ``metadata``: the file's own statement (GoPro ``SROT``);
3. ``camera-table``: the camera table's mode for the camera named (``camera``, or the file's make and model),
   used where its profiles agree on the readout (within :data:`TABLE_AGREEMENT`); modes whose profiles
   disagree (a Linear and a Wide mode of one size) are passed over with a note naming them;
4. ``gyro``: the gyroscope synchronised with the footage (:mod:`rsfix.gyro.sync`), where the clip has one
   and the readout is observable from it;
5. ``footage``: measured from the clip's motion (:func:`rsfix.readout.measure.measure_readout`);
6. ``assumed``: :data:`ASSUMED_FRACTION` of the frame period, announced (``docs/assumed-readout.md``).

``prefer_footage`` (``--readout auto``) measures first and falls back on the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum
from typing import Callable

from ..cameras import CameraMode, choose_mode
from ..errors import InputError, RsfixError
from ..timing import EffectiveArea, TimingSpec

__all__ = ["ReadoutSource", "ReadoutChoice", "ASSUMED_FRACTION", "TABLE_AGREEMENT", "choose_readout"]

#: The readout assumed, as a fraction of the frame period, where nothing states or measures it: the largest that
#: made no fresh clip worse than uncorrected for true readouts of 0.2-1.0 (``benchmarks/assumed_readout.py``).
ASSUMED_FRACTION = 0.4
#: A camera-table mode is used when its profiles' readouts spread by at most this share of their median.
TABLE_AGREEMENT = 0.10


class ReadoutSource(str, Enum):
    """Where the readout came from (``readout_source`` in ``--json``)."""

    GIVEN = "given"
    METADATA = "metadata"
    CAMERA_TABLE = "camera-table"
    GYRO = "gyro"
    FOOTAGE = "footage"
    ASSUMED = "assumed"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class ReadoutChoice:
    """The timing to use, where it came from (``source``, ``detail``), what the camera table adds (scan, field of
    view, lens, stabilisation named by the mode), and what was said on the way (``notes``, ``warnings``)."""

    spec: TimingSpec
    source: ReadoutSource
    detail: str
    scan: str | None = None
    hfov_deg: float | None = None
    lens: object = None
    stabilised: bool | None = None
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    def describe(self) -> str:
        """``source: detail`` for reports (``given`` alone for the user's own readout)."""
        return str(self.source) if self.detail == "as given" else f"{self.source}: {self.detail}"

    def said(self, notes=(), warnings=()) -> "ReadoutChoice":
        """The same choice with more said before it."""
        return replace(self, notes=tuple(notes) + self.notes, warnings=tuple(warnings) + self.warnings)


@dataclass(frozen=True)
class ReadoutRequest:
    """What the chain can draw on: the user's timing (``given``), the lens profile's readout (``(ms, scan,
    path)``), the file's statement (``file_camera``: :class:`rsfix.media.telemetry.FileCamera`), the camera named
    by the user (``camera``) or the file (``metadata_camera``), the clip's size and rate, and a footage measurement
    (``measure``: a callable returning ``(ReadoutEstimate, fps)``, None for a still)."""

    width: int
    height: int
    fps: float | None
    given: TimingSpec | None = None
    profile: tuple | None = None
    file_camera: object = None
    camera: str = ""
    metadata_camera: str = ""
    measure: Callable | None = None
    prefer_footage: bool = False
    area: EffectiveArea | None = None
    user_fps: float | None = None
    gyro_sync: object = None  # rsfix.gyro.sync.GyroSync, where the clip has a gyro


def _mode(query: str, r: ReadoutRequest) -> tuple[CameraMode | None, str]:
    """The camera table's mode for ``query``, or None and why it is not used.

    Raises
    ------
    RsfixError
        The table has no such camera, or several (from :func:`rsfix.cameras.choose_mode`).
    """
    mode = choose_mode(query, r.width, r.height, r.fps)
    if mode.readout_ms is None:
        return None, f"the camera table has no readout time for {mode.name}" + (f" ({mode.note})" if mode.note else "")
    if mode.readout_spread_ms > TABLE_AGREEMENT * mode.readout_ms:
        options = sorted({f"{p.lens or 'no lens named'} {abs(p.readout_ms):g} ms" for p in mode.profiles
                          if p.readout_ms is not None})
        return None, (f"the camera table's profiles for {mode.name} disagree on the readout ({', '.join(options)}): "
                      "name the lens (rsfix cameras NAME lists them) or give the readout")
    return mode, ""


def _with_mode(choice: ReadoutChoice, mode: CameraMode | None, how: str) -> ReadoutChoice:
    """The mode's scan, field of view, lens and stabilisation added, and said."""
    if mode is None:
        return choice
    other = not mode.exact
    text = (f"camera table ({how}): {mode.name}" + (f", field of view {mode.hfov_deg:.1f} deg" if mode.hfov_deg else "")
            + (", its fisheye lens" if mode.lens_model is not None else "") + (f" ({mode.note})" if mode.note else ""))
    warnings = (f"{mode.note}: each mode reads its rows at its own rate, so that readout may not be this clip's; give "
                "--readout-ms if you know it",) if other and choice.source is ReadoutSource.CAMERA_TABLE else ()
    return replace(choice, scan=str(mode.scan) if mode.readout_ms is not None else None, hfov_deg=mode.hfov_deg,
                   lens=mode.lens_model, stabilised=mode.stabilised, notes=choice.notes + (text,),
                   warnings=choice.warnings + warnings)


def _table_for(query: str, r: ReadoutRequest) -> CameraMode | None:
    """The mode of a named camera for its scan, field of view and lens (whatever its readout), or None.

    Raises
    ------
    InputError
        The user named a camera (``r.camera``) the table does not have, or several.
    """
    try:
        return choose_mode(query, r.width, r.height, r.fps) if query else None
    except RsfixError as e:
        if query == r.camera:
            raise InputError(str(e), param="camera") from None
        return None


def _footage(r: ReadoutRequest) -> tuple[ReadoutChoice | None, str]:
    if r.measure is None:
        return None, "a still has no footage to measure the readout from"
    est, rate = r.measure()
    if not est.observable:
        return None, f"the readout cannot be measured from this footage: {est.reason}"
    ms = est.readout_fraction / rate * 1e3
    detail = (f"measured from {est.frames_used} frames: {est.readout_fraction:.2f} of the frame period "
              f"(+- {est.uncertainty_fraction:.2f}), {ms:.2f} ms")
    spec = TimingSpec(readout_fraction=est.readout_fraction, fps=r.user_fps, area=r.area)
    return ReadoutChoice(spec, ReadoutSource.FOOTAGE, detail, notes=(f"readout {detail}",)), ""


def _gyro(r: ReadoutRequest) -> tuple[ReadoutChoice | None, str]:
    """Step 4: the readout the gyro's synchronisation with the footage found, or None and why not."""
    s = r.gyro_sync
    if s is None:
        return None, ""
    if not s.synced:
        return None, "the gyro gave no readout: it was not synchronised with the footage"
    if s.readout_fraction is None:
        return None, "the gyro is synchronised, but the readout is not observable from it (the turns are too steady)"
    if s.readout_fraction <= 0:  # the least the sync's grid reaches: a readout no timing takes
        return None, (f"the gyro and footage find no rolling shutter left in the frames ({s.readout_fraction:.3f} of the "
                      f"frame period, +- {s.readout_sigma:.3f}): no readout to correct with")
    detail = (f"gyro and footage: {s.readout_fraction:.3f} of the frame period (+- {s.readout_sigma:.3f}), offset "
              f"{s.offset_s * 1e3:.1f} ms, match R^2 {s.match:.3f}")
    spec = TimingSpec(readout_fraction=s.readout_fraction, fps=r.user_fps, area=r.area)
    return ReadoutChoice(spec, ReadoutSource.GYRO, detail, notes=(f"readout from the {detail}",)), ""


def _assumed(r: ReadoutRequest, tried: list[str]) -> ReadoutChoice:
    if r.fps is None and r.user_fps is None:
        raise InputError("the sensor's readout time is needed: give the readout (readout_ms, readout_fraction, "
                         "blank_ms or pixel_clock) or the camera (camera); "
                         + ("; ".join(tried) if tried else "nothing else states it"), param="readout_ms")
    detail = f"{ASSUMED_FRACTION:g} of the frame period (nothing stated or measured it)"
    warning = (f"the readout time is assumed: {detail}; a clip corrected with it keeps some of its skew (an "
               f"assumption must under-correct to be safe): give --readout-ms or --readout-fraction if you know it, "
               f"or --camera NAME if the camera table has it (rsfix cameras NAME)")
    spec = TimingSpec(readout_fraction=ASSUMED_FRACTION, fps=r.user_fps, area=r.area)
    return ReadoutChoice(spec, ReadoutSource.ASSUMED, detail, notes=tuple(tried), warnings=(warning,))


def _stated(r: ReadoutRequest) -> ReadoutChoice | None:
    """Steps 1-2: the user's timing, the lens profile's, the file's."""
    query = r.camera or r.metadata_camera
    how = "camera" if r.camera else "the file's metadata"
    if r.given is not None:
        return _with_mode(ReadoutChoice(r.given, ReadoutSource.GIVEN, "as given"), _table_for(r.camera, r), how)
    if r.profile is not None and r.profile[0] is not None:
        ms, scan, path = r.profile
        return ReadoutChoice(TimingSpec(readout_ms=ms, fps=r.user_fps, area=r.area), ReadoutSource.GIVEN,
                             f"lens profile {path}: {ms:g} ms", scan=scan, notes=(f"lens profile {path}: readout "
                                                                                   f"{ms:g} ms, {scan}",))
    fc = r.file_camera
    if fc is not None and fc.readout_ms is not None and not r.camera:
        spec = TimingSpec(readout_ms=fc.readout_ms, fps=r.user_fps, area=r.area)
        choice = ReadoutChoice(spec, ReadoutSource.METADATA, f"GoPro SROT {fc.readout_ms:g} ms",
                               notes=(f"the file's metadata (GoPro SROT): readout {fc.readout_ms:g} ms",))
        return _with_mode(choice, _table_for(query, r), how)
    return None


def _from_table(r: ReadoutRequest, tried: list[str]) -> tuple[ReadoutChoice | None, CameraMode | None]:
    """Step 3: the camera table's readout for the camera named (or None, the reason in ``tried``), and the mode
    whose scan, field of view and lens still serve the steps after it."""
    query = r.camera or r.metadata_camera
    if not query:
        return None, None
    how = "camera" if r.camera else "the file's metadata"
    try:
        mode, why = _mode(query, r)
    except RsfixError as e:
        if r.camera:  # the user's name for a camera the table does not have: theirs to fix
            raise InputError(str(e), param="camera") from None
        tried.append(f"the file names the camera {query!r}, but {e}")
        return None, None
    if mode is None:
        tried.append(why)
        return None, _table_for(query, r)
    spec = TimingSpec(readout_ms=mode.readout_ms, fps=r.user_fps, area=r.area)
    spread = f", spread {mode.readout_spread_ms:.2f} ms" if mode.readout_spread_ms else ""
    choice = ReadoutChoice(spec, ReadoutSource.CAMERA_TABLE, f"{mode.name}: {mode.readout_ms:g} ms{spread}")
    return _with_mode(choice.said(tried), mode, how), mode


def choose_readout(r: ReadoutRequest) -> ReadoutChoice:
    """The first step of the chain that gives a readout (module docstring), with what the steps before it said.

    Raises
    ------
    InputError
        Only where nothing gives a readout and the frame rate is unknown (a still without ``fps``), or the
        ``camera`` the user named is not in the table.
    """
    tried: list[str] = []
    how = "camera" if r.camera else "the file's metadata"
    if r.prefer_footage:
        found, why = _footage(r)
        if found is not None:
            return _with_mode(found, _table_for(r.camera or r.metadata_camera, r), how)
        tried.append(why)
    stated = _stated(r)
    if stated is not None:
        return stated.said(tried)
    if r.profile is not None:
        tried.append(f"the lens profile {r.profile[2]} has no frame_readout_time")
    table, mode = _from_table(r, tried)
    if table is not None:
        return table
    found, why = _gyro(r)
    if why:
        tried.append(why)
    if found is not None:
        return _with_mode(found.said(tried), mode, how)
    if not r.prefer_footage:
        found, why = _footage(r)
        if found is None:
            tried.append(why)
    found = found.said(tried) if found is not None else _assumed(r, tried)
    return _with_mode(found, mode, how)
