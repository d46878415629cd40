"""Option vocabularies and settings objects: each stated once, validated once.

Every vocabulary is an enum of words (:class:`Vocabulary`: a member equals, hashes and prints as its
word, so settings take the plain strings and outputs read as before); the questions code asks of a
word are its properties (:attr:`Scan.is_transposed`, :attr:`Trajectory.needs_both_neighbours`, ...).
The CLI's ``choices`` are the tuples of words below; the library takes the frozen settings objects,
which refuse a bad value when they are built (the messages name the parameter) and hold the enum
members.  This module depends on :mod:`rsfix.errors` alone.  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from .errors import InputError

__all__ = ["Vocabulary", "Interpolation", "Border", "Scan", "Anchor", "Model", "Affine", "Scaler", "Quality",
           "Trajectory", "Latency", "Method", "Engine", "Zoom", "StabilizePath", "EncoderPreset", "CorrectedBy",
           "INTERPOLATIONS", "BORDERS", "SCANS", "ANCHORS", "MODELS", "AFFINES", "SCALERS", "QUALITIES",
           "TRAJECTORIES", "RIGID_TRAJECTORIES", "LATENCIES", "METHODS", "ENGINES", "PRESETS", "check_choice",
           "WarpOptions", "LKOptions", "MotionOptions", "CorrectionSettings", "EncodeOptions", "DEFAULT_STRENGTH_S",
           "check_strength", "check_fov", "MIN_GROUP", "MOTION_WIDTH_PX", "VideoInput", "ZOOMS", "STABILIZE_PATHS",
           "DEFAULT_MAX_CROP"]


class Vocabulary(str, Enum):
    """A word of an option vocabulary: equal to its string (``Scan.TOP_TO_BOTTOM == "top-to-bottom"``), hashed,
    printed and shown (``repr``) as it, so settings, messages and JSON read as the plain words do."""

    def __str__(self) -> str:
        return str(self.value)

    def __repr__(self) -> str:
        return repr(self.value)

    @classmethod
    def words(cls) -> tuple[str, ...]:
        """The vocabulary's words, in order (the CLI's ``choices``)."""
        return tuple(m.value for m in cls)


def check_choice(value, choices, name: str):
    """``value`` if it is one of ``choices`` (a tuple of words, or a :class:`Vocabulary`: then its member),
    else an :class:`InputError` naming ``name``."""
    if isinstance(choices, type) and issubclass(choices, Vocabulary):
        try:
            return choices(value)
        except (ValueError, TypeError):
            raise InputError(f"unknown {name} {value!r}: use one of {', '.join(choices.words())}") from None
    if value not in choices:
        raise InputError(f"unknown {name} {value!r}: use one of {', '.join(choices)}")
    return value


class Interpolation(Vocabulary):
    """Sampling of the warp (the paper used nearest; measurements: ``docs/sharpness.md``)."""

    NEAREST, LINEAR, CUBIC = "nearest", "linear", "cubic"
    CUBIC_CLAMPED, LANCZOS = "cubic-clamped", "lanczos"
    CUBIC_PHASE = "cubic-phase"

    @property
    def is_clamped(self) -> bool:
        """The kernel's result is clamped to the range of the 2 x 2 pixels around each point (no overshoot, so no
        halo): ``cubic-clamped`` (bicubic), ``cubic-phase`` (the same, then sharpened by each pixel's sampling phase,
        :mod:`rsfix.image.phase`) and ``lanczos`` (Lanczos, 8 x 8 taps)."""
        return self in (Interpolation.CUBIC_CLAMPED, Interpolation.CUBIC_PHASE, Interpolation.LANCZOS)

    @property
    def is_phase_sharpened(self) -> bool:
        """The warped planes are sharpened by each pixel's sampling phase (:mod:`rsfix.image.phase`)."""
        return self is Interpolation.CUBIC_PHASE


class Border(Vocabulary):
    """What fills pixels whose source lies outside the input."""

    CONSTANT, REPLICATE, REFLECT = "constant", "replicate", "reflect"


class Scan(Vocabulary):
    """Readout directions as the picture is stored; frames are turned so that rows are read top to bottom
    (:mod:`rsfix.rs.scan`)."""

    TOP_TO_BOTTOM = "top-to-bottom"
    BOTTOM_TO_TOP = "bottom-to-top"
    LEFT_TO_RIGHT = "left-to-right"
    RIGHT_TO_LEFT = "right-to-left"

    @property
    def is_transposed(self) -> bool:
        """The readout lines are the stored picture's columns: turned to the scan's orientation, width and
        height swap."""
        return self in (Scan.LEFT_TO_RIGHT, Scan.RIGHT_TO_LEFT)

    @property
    def is_reversed(self) -> bool:
        """The lines are read from the stored picture's bottom or right edge."""
        return self in (Scan.BOTTOM_TO_TOP, Scan.RIGHT_TO_LEFT)

    @classmethod
    def from_signed_readout(cls, readout: float) -> Scan:
        """The direction a signed readout time means (Gyroflow's profiles, the camera table): negative,
        rows read bottom to top; else top to bottom."""
        return cls.BOTTOM_TO_TOP if readout < 0 else cls.TOP_TO_BOTTOM


class Anchor(Vocabulary):
    """Which row's instant the corrected image shows (or a row number)."""

    MIDDLE, TOP = "middle", "top"


class Model(Vocabulary):
    """One velocity per frame (the paper's) or one per pixel from optical flow; ``auto`` measures the flow and
    corrects each frame with one velocity where one fits it, per pixel where depth or moving objects break it
    (:mod:`rsfix.dense.choice`)."""

    GLOBAL, DENSE, AUTO = "global", "dense", "auto"

    @property
    def uses_flow(self) -> bool:
        """The model measures a per-pixel flow (``dense`` and ``auto``: the dense model's machinery)."""
        return self is not Model.GLOBAL


class Affine(Vocabulary):
    """The global model's matrix: exact, or the paper's first-order Eq. 10."""

    EXACT, PAPER = "exact", "paper"


class Scaler(Vocabulary):
    """Displacement to velocity: exact, or the paper's ``v = D F``."""

    EXACT, PAPER = "exact", "paper"


class Quality(Vocabulary):
    """Dense flow quality presets (the settings behind each: :data:`rsfix.dense.settings.QUALITY`)."""

    FAST, BALANCED, BEST = "fast", "balanced", "best"


class Trajectory(Vocabulary):
    """How a pixel moves between its row's instant and the anchor's (:mod:`rsfix.dense.trajectories`).

    ``path``: along the camera's path fitted finer than the frame (:mod:`rsfix.video.jello`); ``auto``: in
    video with the global model, ``path`` for the frames whose motion it explains better, else ``constant``;
    with the dense model, ``accelerating`` for a frame with a neighbour on each side, else ``rigid`` (a still
    corrected with the frame before it, a shot's ends; its capture mode, the preview's flow on another image,
    ``constant``); elsewhere ``constant``.
    """

    AUTO = "auto"
    CONSTANT = "constant"
    RIGID = "rigid"
    ACCELERATING = "accelerating"
    RIGID_ACCELERATING = "rigid+accelerating"
    PATH = "path"

    @property
    def is_rigid(self) -> bool:
        """Fits a rigid camera motion: uses the frame's luma and the field of view (the dense model's)."""
        return self in (Trajectory.RIGID, Trajectory.RIGID_ACCELERATING)

    @property
    def needs_both_neighbours(self) -> bool:
        """Measured from a frame before and one after (video, or a sequence of three or more frames)."""
        return self in (Trajectory.ACCELERATING, Trajectory.PATH)

    @property
    def needs_own_frame(self) -> bool:
        """Needs the corrected frame itself (its luma, or its flows to both sides), not only a velocity field
        measured on other frames: all but ``auto`` and ``constant``."""
        return self not in (Trajectory.AUTO, Trajectory.CONSTANT)

    def works_with(self, model: Model | str) -> bool:
        """Whether ``model`` has this trajectory: the rigid ones are the dense model's, ``path`` the global's."""
        model = Model(model)
        return not ((self.is_rigid and model is Model.GLOBAL) or (self is Trajectory.PATH and model.uses_flow))

    def for_dense_frame(self, both_sides: bool) -> Trajectory:
        """The trajectory the dense model takes for a frame with (``both_sides``) or without a neighbour on each
        side: ``auto`` and ``rigid+accelerating`` take the acceleration where both sides show it, else ``rigid``
        (the dense model's ``auto`` is ``rigid+accelerating``); the others are themselves."""
        if self in (Trajectory.AUTO, Trajectory.RIGID_ACCELERATING):
            return Trajectory.ACCELERATING if both_sides else Trajectory.RIGID
        return self


class Latency(Vocabulary):
    """Video: how many frames after a frame its correction waits for (:mod:`rsfix.video.corrector`)."""

    FULL, LOW = "full", "low"


class Method(Vocabulary):
    """Motion detectors: windows and LK from a coarse stage, valid by agreement (default); the paper's as
    published; the exhaustive SSD baseline (:mod:`rsfix.motion.detector`)."""

    LK, PAPER, EXHAUSTIVE = "lk", "paper", "exhaustive"


class Engine(Vocabulary):
    """Engines of the exhaustive search."""

    OPENCV, DIRECT = "opencv", "direct"


class Zoom(Vocabulary):
    """Zooms found from the motion (video's first pass): the smallest fixed one for the clip, or one per frame
    that changes slowly (:func:`rsfix.stabilize.framing.dynamic_zoom`); else a number."""

    AUTO, DYNAMIC = "auto", "dynamic"


class StabilizePath(Vocabulary):
    """How stabilisation smooths the camera path: a Gaussian of ``stabilize`` seconds, or the L1-optimal path
    within the crop (:mod:`rsfix.stabilize.l1`: still where it can, constant speed elsewhere)."""

    GAUSSIAN, L1 = "gaussian", "l1"


class EncoderPreset(Vocabulary):
    """x264's and x265's speed presets, fastest first."""

    ULTRAFAST = "ultrafast"
    SUPERFAST = "superfast"
    VERYFAST = "veryfast"
    FASTER = "faster"
    FAST = "fast"
    MEDIUM = "medium"
    SLOW = "slow"
    SLOWER = "slower"
    VERYSLOW = "veryslow"
    PLACEBO = "placebo"


class CorrectedBy(Vocabulary):
    """What corrected a video frame (:attr:`rsfix.video.temporal.FrameMotion.corrected_by`; the motion log's
    ``model`` column): the global model's constant, accelerating, sub-frame path or rotation field; the dense
    model with its constant, accelerating or rigid trajectory; the gyroscope's orientation per row
    (:mod:`rsfix.video.gyro_run`), with the dense model on top
    (:mod:`rsfix.video.fused`); or nothing (left as it is); empty where not
    known."""

    UNKNOWN = ""
    UNCORRECTED = "none"
    CONSTANT = "constant"
    ACCELERATING = "accelerating"
    PATH = "path"
    ROTATION = "rotation"
    DENSE = "dense"
    DENSE_ACCELERATING = "dense-accelerating"
    DENSE_RIGID = "dense-rigid"
    GYRO = "gyro"
    GYRO_DENSE = "gyro+dense"

    @classmethod
    def dense(cls, trajectory: Trajectory | str) -> CorrectedBy:
        """The dense model's label for the trajectory a frame took (:meth:`Trajectory.for_dense_frame`)."""
        return {Trajectory.CONSTANT: cls.DENSE, Trajectory.ACCELERATING: cls.DENSE_ACCELERATING,
                Trajectory.RIGID: cls.DENSE_RIGID}[Trajectory(trajectory)]


#: Each vocabulary's words, in order: the CLI's ``choices`` (``SCANS == Scan.words()``, ...).
INTERPOLATIONS, BORDERS, SCANS, ANCHORS, MODELS, AFFINES, SCALERS, QUALITIES, TRAJECTORIES = (
    v.words() for v in (Interpolation, Border, Scan, Anchor, Model, Affine, Scaler, Quality, Trajectory))
LATENCIES, METHODS, ENGINES, ZOOMS, STABILIZE_PATHS, PRESETS = (
    v.words() for v in (Latency, Method, Engine, Zoom, StabilizePath, EncoderPreset))
#: The dense model's trajectories that fit a rigid camera motion (:attr:`Trajectory.is_rigid`).
RIGID_TRAJECTORIES = tuple(t.value for t in Trajectory if t.is_rigid)


#: The largest zoom (a zoom of 4 keeps a sixteenth of the frame).
MAX_ZOOM = 4.0
#: The largest window grid per side.
MAX_GRID = 12
#: The fewest windows that make a motion (three more than the two any similarity field fits): method ``lk``
#: counts a motion where this many agree (:mod:`rsfix.motion.consensus`), so its grid needs at least as many.
MIN_GROUP = 5


def _pair(value, name: str, *, optional: bool = True):
    """``value`` as a pair of positive whole numbers (None passes when ``optional``)."""
    if value is None and optional:
        return None
    try:
        a, b = value
        if int(a) != a or int(b) != b or a < 1 or b < 1:
            raise ValueError
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a pair of positive whole numbers, got {value!r}") from None
    return int(a), int(b)


@dataclass(frozen=True)
class WarpOptions:
    """How the corrected image is sampled: ``interp`` an :class:`Interpolation`, ``border`` a :class:`Border`
    (or their words)."""

    interp: Interpolation = Interpolation.CUBIC_PHASE
    border: Border = Border.REPLICATE

    def __post_init__(self) -> None:
        object.__setattr__(self, "interp", check_choice(self.interp, Interpolation, "interpolation"))
        object.__setattr__(self, "border", check_choice(self.border, Border, "border"))


@dataclass(frozen=True)
class LKOptions:
    """Tuning of the Lucas-Kanade tracker and of its validity test (:mod:`rsfix.motion.lk`).

    Parameters
    ----------
    max_iterations : int
        LK iterations per pyramid level.
    epsilon_px : float
        Stop iterating when the update is smaller than this.
    min_texture : float
        Smallest eigenvalue of the mean structure tensor, in (grey levels per pixel)^2 (0..255 scale), that makes a
        window textured whatever its match.
    max_residual : float
        Maximum mean absolute residual divided by the template's mean absolute deviation.
    precision_px : float
        A window below ``min_texture`` is still textured when the precision its texture and its own matching
        error allow, ``sigma / sqrt(N lambda_min)`` (N pixels; sigma from the match, at least
        :data:`rsfix.motion.lk.NOISE_FLOOR`), is within this many pixels: smooth content that matches
        exactly (a blurred photo) is tracked; a flat or noisy window is not.
    """

    max_iterations: int = 40
    epsilon_px: float = 0.003
    min_texture: float = 1.0
    max_residual: float = 0.5
    precision_px: float = 0.3


#: Frames wider than this have their motion measured on a halved copy (:class:`MotionOptions`).
MOTION_WIDTH_PX = 1024


@dataclass(frozen=True)
class MotionOptions:
    """How motion between two frames is measured (:func:`rsfix.motion.detector.estimate_motion`).

    Parameters
    ----------
    method : Method
    grid : (columns, rows)
        Window grid (the paper: 4 x 4).
    template, search : (w, h), optional
        Template (m x n) and search window (U x V); default the paper's sizes scaled with the image.
        For ``"exhaustive"`` ``template`` is the centred template's size.
    lk : LKOptions
    max_width : int, optional
        ``"lk"`` with the default window sizes: frames wider than this are measured on a halved
        copy (Gaussian pyramid) at most this wide (but not below 120 rows), and the result is scaled back
        (the paper's preview mode; 1080p: 2.2x faster, median error 0.028 px instead of 0.022 px).  None: at
        full resolution.
    """

    method: Method = Method.LK
    grid: tuple[int, int] = (4, 4)
    template: tuple[int, int] | None = None
    search: tuple[int, int] | None = None
    lk: LKOptions = field(default_factory=LKOptions)
    max_width: int | None = MOTION_WIDTH_PX

    def __post_init__(self) -> None:
        object.__setattr__(self, "method", check_choice(self.method, Method, "method"))
        object.__setattr__(self, "grid", _pair(self.grid, "grid", optional=False))
        if max(self.grid) > MAX_GRID:
            raise InputError(f"grid {self.grid[0]}x{self.grid[1]}: at most {MAX_GRID}x{MAX_GRID} windows "
                             "(the paper: 4x4)")
        if self.method is Method.LK and self.grid[0] * self.grid[1] < MIN_GROUP:
            raise InputError(f"grid {self.grid[0]}x{self.grid[1]} gives {self.grid[0] * self.grid[1]} windows: method "
                             f"'lk' counts motion only where {MIN_GROUP} agree; give at least {MIN_GROUP} (e.g. 3x2) "
                             "or method 'paper'")
        object.__setattr__(self, "template", _pair(self.template, "template"))
        object.__setattr__(self, "search", _pair(self.search, "search"))
        if self.max_width is not None and (isinstance(self.max_width, bool) or int(self.max_width) != self.max_width
                                           or self.max_width < 64):
            raise InputError(f"motion width {self.max_width!r}: give a whole number of pixels >= 64, or None for "
                             "full resolution")


#: ``--stabilize`` without a value: the Gaussian's standard deviation in seconds.
DEFAULT_STRENGTH_S = 0.5
#: The L1 path's largest crop (a share of the width and of the height) with ``zoom`` auto or dynamic.
DEFAULT_MAX_CROP = 0.1


def check_strength(strength_s: float) -> float:
    """``strength_s`` as a float, or InputError naming the range."""
    try:
        s = float(strength_s)
    except (TypeError, ValueError):
        s = float("nan")
    if not math.isfinite(s) or not 0.0 < s <= 10.0:
        raise InputError(f"stabilize strength {strength_s!r}: give the smoothing in seconds, more than 0 and at "
                         f"most 10 (default {DEFAULT_STRENGTH_S:g}: larger holds the view steadier and crops more)")
    return s


@dataclass(frozen=True)
class CorrectionSettings:
    """Everything that says how to correct, for stills and video alike.

    Parameters
    ----------
    model : Model or str
    anchor : Anchor or str, or a row number
    warp : WarpOptions
    zoom : float, "auto" or "dynamic"
        Fixed zoom about the centre (>= 1) to hide undefined borders; ``"auto"`` (global model) finds the
        smallest that does; ``"dynamic"`` (video) one per frame, smoothed in time, never below what hides that
        frame's borders (:class:`Zoom`; kept as given: a word or a number).
    scan : Scan or str
    affine, scaler : Affine or str, Scaler or str
        The paper's first-order matrix and ``v = D F`` (stills only).
    quality : Quality or str, or a :class:`rsfix.dense.settings.DenseSettings`
    trajectory : Trajectory or str
        ``rigid`` is part of the dense model; ``auto`` (default) chooses per frame in video
        (:func:`rsfix.video.jello.path_explains`), ``constant`` elsewhere.
    hfov_deg : float, optional
        The lens's horizontal field of view (over the stored width): the global model's rotation field
        (:mod:`rsfix.rs.rotation`) and the dense model's ``trajectory="rigid"``.
    motion : MotionOptions
    smooth : bool
        Video: check each frame's motion against its neighbours' (:mod:`rsfix.video.temporal`).
    stabilize : float, optional
        Video: also stabilise, smoothing the camera's path by a Gaussian of this many seconds
        (:mod:`rsfix.stabilize.smooth`), in the same warp.
    stabilize_path : StabilizePath or str
        ``"l1"``: the L1-optimal path within the crop instead of the Gaussian (``stabilize`` then only turns
        stabilisation on).
    horizon_lock : bool
        Video along a gyro with an accelerometer: each output frame turned about its centre so that the horizon is
        level (the accelerometer's gravity fixes the roll; :meth:`rsfix.path.orientation.CameraOrientation.levelled`).
    max_crop : float
        The stabilisation's crop with ``zoom`` auto (and the L1 path's with dynamic), a share of the width and of
        the height (0.1: the output keeps 90 % of each, zoom <= 1 / 0.9): the L1 path keeps within it, the
        Gaussian's strength is lowered until its zoom does; with a fixed zoom, the zoom's.
    lens : rsfix.lens.Lens, optional
        The lens (fisheye model): the global model measures and corrects in its pinhole's geometry
        (:mod:`rsfix.lens`) and writes the lens's geometry back ...
    undistort : bool
        ... or, with ``undistort``, the pinhole's (rectilinear) picture.
    latency : Latency or str
        Video: ``full`` (default) waits for the frames after each frame that the robust check and the
        sub-frame path look at; ``low`` gives each frame out once its next neighbour is known (live
        sources; :mod:`rsfix.video.corrector`).

    Each vocabulary takes its member or its word (``scan="bottom-to-top"``); the object holds the member.
    ``quality`` and ``lens`` are typed ``object`` here: their classes live in :mod:`rsfix.dense.settings` and
    :mod:`rsfix.lens`, which import this module.
    """

    model: Model = Model.GLOBAL
    anchor: Anchor | float = Anchor.MIDDLE
    warp: WarpOptions = field(default_factory=WarpOptions)
    zoom: float | str = 1.0
    scan: Scan = Scan.TOP_TO_BOTTOM
    affine: Affine = Affine.EXACT
    scaler: Scaler = Scaler.EXACT
    quality: Quality | object = Quality.BALANCED
    trajectory: Trajectory = Trajectory.AUTO
    hfov_deg: float | None = None
    motion: MotionOptions = field(default_factory=MotionOptions)
    smooth: bool = True
    stabilize: float | None = None
    stabilize_path: StabilizePath = StabilizePath.GAUSSIAN
    max_crop: float = DEFAULT_MAX_CROP
    horizon_lock: bool = False
    lens: object | None = None
    undistort: bool = False
    latency: Latency = Latency.FULL

    def __post_init__(self) -> None:
        self._check_words()
        if self.latency is Latency.LOW and self.trajectory is Trajectory.PATH:
            raise InputError("trajectory 'path' fits each frame's path from the frames after it: not with latency "
                             "'low' (use trajectory 'auto', which is 'constant' there, or 'accelerating')")
        if self.zoom not in ZOOMS:
            try:
                z = float(self.zoom)
            except (TypeError, ValueError):
                z = float("nan")
            if not math.isfinite(z) or not 1.0 <= z <= MAX_ZOOM:
                raise InputError(f"zoom {self.zoom!r} must be 'auto', 'dynamic' or a number from 1 to {MAX_ZOOM:g}")
            object.__setattr__(self, "zoom", z)
        self._check_stabilize()
        if self.trajectory.is_rigid and self.model is Model.GLOBAL:
            raise InputError(f"{{trajectory}} {self.trajectory!r} is part of the dense model: {{set}} {{model=dense}}",
                             param="model")
        if self.trajectory is Trajectory.PATH and self.model.uses_flow:
            raise InputError("{trajectory} 'path' works with the global model (the dense model's is not built yet): "
                             "{set} {model=global}", param="model")
        if self.undistort and self.lens is None:
            raise InputError("undistort needs the lens: give its profile (--lens FILE or a camera from the table)")
        if self.lens is not None and (self.model is not Model.GLOBAL or self.scan is not Scan.TOP_TO_BOTTOM
                                      or self.affine is not Affine.EXACT):
            raise InputError("a lens works with the global model's exact model on rows read top to bottom "
                             "(the dense model and other scan directions do not model the lens yet)")
        if self.hfov_deg is not None:  # the global model's rotation, the dense model's rigid trajectories and gyro
            check_fov(self.hfov_deg)

    def check_fov_used(self) -> None:
        """Refuse a field of view that nothing would use: the dense model without a gyro (a still, a pair) uses it
        in its rigid trajectories only."""
        if self.hfov_deg is not None and self.model.uses_flow and not self.trajectory.is_rigid:
            raise InputError("{hfov_deg} is used by the global model's rotation, by the dense model's trajectories "
                             "'rigid' and 'rigid+accelerating', and along a video's gyro: {set} "
                             "{trajectory=rigid+accelerating} (or rigid), or {model=global}", param="hfov_deg")

    def _word(self, name: str, vocabulary: type[Vocabulary], said: str) -> None:
        """Field ``name`` as its :class:`Vocabulary` member, or InputError naming it ``said``."""
        object.__setattr__(self, name, check_choice(getattr(self, name), vocabulary, said))

    def _check_words(self) -> None:
        self._word("model", Model, "model")
        if isinstance(self.anchor, str):
            self._word("anchor", Anchor, "anchor")
        elif not isinstance(self.anchor, (int, float)) or not math.isfinite(self.anchor):
            raise InputError(f"anchor {self.anchor!r}: use one of {', '.join(ANCHORS)} or a finite row number")
        self._word("scan", Scan, "scan direction")
        self._word("affine", Affine, "affine")
        self._word("scaler", Scaler, "scaler")
        if isinstance(self.quality, str):
            self._word("quality", Quality, "quality")
        self._word("trajectory", Trajectory, "trajectory")
        self._word("latency", Latency, "latency")

    def _check_stabilize(self) -> None:
        if self.stabilize is not None:
            object.__setattr__(self, "stabilize", check_strength(self.stabilize))
        self._word("stabilize_path", StabilizePath, "stabilize path")
        try:
            crop = float(self.max_crop)
        except (TypeError, ValueError):
            crop = float("nan")
        if not math.isfinite(crop) or not 0.0 < crop <= 1 - 1 / MAX_ZOOM:
            raise InputError(f"max crop {self.max_crop!r}: give the share of the width and height the L1 path may "
                             f"crop, more than 0 and at most {1 - 1 / MAX_ZOOM:g} (default {DEFAULT_MAX_CROP:g}: 10 %)")
        object.__setattr__(self, "max_crop", crop)
        if self.stabilize_path is StabilizePath.L1 and self.stabilize is None:
            raise InputError("stabilize path 'l1' is a way to stabilise: set stabilize too")
        if self.stabilize_path is StabilizePath.L1 and self.zoom == 1.0:
            raise InputError("stabilize path 'l1' moves each frame within the crop, and zoom 1 leaves none: give zoom "
                             "'auto', 'dynamic' or a factor > 1")

    @property
    def crop_zoom(self) -> float:
        """The zoom whose crop the L1 path may use: the fixed zoom, else ``1 / (1 - max_crop)``."""
        return float(self.zoom) if self.zoom not in ZOOMS else 1.0 / (1.0 - self.max_crop)

    @property
    def exact_scaler(self) -> bool:
        return self.scaler is Scaler.EXACT


def check_fov(hfov_deg: float) -> float:
    """``hfov_deg`` if it is a horizontal field of view a lens can have (1 to 179 degrees)."""
    if not 1.0 <= float(hfov_deg) <= 179.0:
        raise InputError(f"field of view {hfov_deg:g} degrees: give the lens's horizontal field of view, "
                         "between 1 and 179 degrees")
    return float(hfov_deg)


@dataclass(frozen=True)
class EncodeOptions:
    """Video encoder settings; ``codec`` None: the input's family (H.264, HEVC, ProRes, DNxHR, FFV1, VP9,
    AV1) where the encoder and the container allow, else libx264; ``crf`` and ``preset`` apply to libx264
    and libx265."""

    codec: str | None = None
    crf: float | None = 18
    preset: str | None = "medium"

    def __post_init__(self) -> None:
        if self.crf is not None and (not isinstance(self.crf, (int, float)) or not math.isfinite(self.crf)
                                     or not 0 <= self.crf <= 51):
            raise InputError(f"crf {self.crf!r}: x264 and x265 take 0 (lossless) to 51 (worst); 18 is visually "
                             "lossless, 23 their default")
        if self.preset is not None:
            check_choice(self.preset, PRESETS, "preset")  # kept as given: the encoder's own word


@dataclass(frozen=True)
class VideoInput:
    """A video input beyond a plain file: ``input_format`` for anything FFmpeg opens with that format (a
    device such as ``v4l2`` with ``/dev/video0``, a ``lavfi`` filter graph such as
    ``testsrc2=size=640x480:rate=30``: a live source, read once), and ``max_frames`` to stop after that
    many frames (any input)."""

    spec: str
    input_format: str | None = None
    max_frames: int | None = None

    def __post_init__(self) -> None:
        if self.max_frames is not None and (isinstance(self.max_frames, bool) or int(self.max_frames) != self.max_frames
                                            or self.max_frames < 1):
            raise InputError(f"frames {self.max_frames!r}: give a whole number of frames >= 1")

    def __str__(self) -> str:
        return self.spec

