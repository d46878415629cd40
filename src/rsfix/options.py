"""Option vocabularies and settings objects: each stated once, validated once.

The CLI's ``choices`` come from the tuples below; the library takes the frozen
settings objects, which refuse a bad value when they are built (the messages name
the parameter).  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

from .errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from .dense.settings import DenseSettings
    from .lens import Lens

__all__ = ["INTERPOLATIONS", "BORDERS", "SCANS", "ANCHORS", "MODELS", "AFFINES", "SCALERS", "QUALITIES",
           "TRAJECTORIES", "RIGID_TRAJECTORIES", "LATENCIES", "METHODS", "ENGINES", "check_choice", "WarpOptions",
           "LKOptions", "MotionOptions", "CorrectionSettings", "EncodeOptions", "DEFAULT_STRENGTH_S", "check_strength",
           "MOTION_WIDTH_PX", "VideoInput", "ZOOMS", "STABILIZE_PATHS", "DEFAULT_MAX_CROP"]

Interpolation = Literal["nearest", "linear", "cubic"]
Border = Literal["constant", "replicate", "reflect"]

#: Sampling of the warp (the paper used nearest).
INTERPOLATIONS = ("nearest", "linear", "cubic")
#: What fills pixels whose source lies outside the input.
BORDERS = ("constant", "replicate", "reflect")
#: Readout directions as the picture is stored; frames are turned so that rows are read top to bottom.
SCANS = ("top-to-bottom", "bottom-to-top", "left-to-right", "right-to-left")
#: Which row's instant the corrected image shows (or a row number).
ANCHORS = ("middle", "top")
#: One velocity per frame (the paper's) or one per pixel from optical flow.
MODELS = ("global", "dense")
#: The global model's matrix: exact, or the paper's first-order Eq. 10.
AFFINES = ("exact", "paper")
#: Displacement to velocity: exact, or the paper's ``v = D F``.
SCALERS = ("exact", "paper")
#: Dense flow quality presets (:data:`rsfix.dense.settings.QUALITY`).
QUALITIES = ("fast", "balanced", "best")
#: How a pixel moves between its row's instant and the anchor's (:mod:`rsfix.dense.trajectories`; ``path``:
#: along the camera's path fitted finer than the frame, :mod:`rsfix.video.jello`; ``auto``: in video with the
#: global model, ``path`` for the frames whose motion it explains better, else ``constant``; elsewhere
#: ``constant``).
TRAJECTORIES = ("auto", "constant", "rigid", "accelerating", "rigid+accelerating", "path")
#: The dense model's trajectories that fit a rigid camera motion (they use the frame's luma and the field of view).
RIGID_TRAJECTORIES = ("rigid", "rigid+accelerating")
#: Video: how many frames after a frame its correction waits for (:mod:`rsfix.video.corrector`).
LATENCIES = ("full", "low")
#: Motion detectors: windows and LK from a coarse stage, valid by agreement (default); the paper's as
#: published; the exhaustive SSD baseline (:mod:`rsfix.motion.detector`).
METHODS = ("lk", "paper", "exhaustive")
#: Engines of the exhaustive search.
ENGINES = ("opencv", "direct")
#: Zooms found from the motion (video's first pass): the smallest fixed one for the clip, or one per frame that
#: changes slowly (:func:`rsfix.stabilize.framing.dynamic_zoom`); else a number.
ZOOMS = ("auto", "dynamic")
#: How stabilisation smooths the camera path: a Gaussian of ``stabilize`` seconds, or the L1-optimal path within
#: the crop (:mod:`rsfix.stabilize.l1`: still where it can, constant speed elsewhere).
STABILIZE_PATHS = ("gaussian", "l1")


#: The largest zoom (a zoom of 4 keeps a sixteenth of the frame).
MAX_ZOOM = 4.0
#: The largest window grid per side.
MAX_GRID = 12


def check_choice(value, choices: tuple, name: str) -> str:
    """``value`` if it is one of ``choices``, else an :class:`InputError` naming ``name``."""
    if value not in choices:
        raise InputError(f"unknown {name} {value!r}: use one of {', '.join(choices)}")
    return value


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
    """How the corrected image is sampled: ``interp`` in :data:`INTERPOLATIONS`, ``border`` in :data:`BORDERS`."""

    interp: Interpolation = "linear"
    border: Border = "replicate"

    def __post_init__(self) -> None:
        check_choice(self.interp, INTERPOLATIONS, "interpolation")
        check_choice(self.border, BORDERS, "border")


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
        Minimum smallest eigenvalue of the mean structure tensor, in (grey levels per pixel)^2 (0..255 scale).
    max_residual : float
        Maximum mean absolute residual divided by the template's mean absolute deviation.
    """

    max_iterations: int = 40
    epsilon_px: float = 0.003
    min_texture: float = 1.0
    max_residual: float = 0.5


#: Frames wider than this have their motion measured on a halved copy (:class:`MotionOptions`).
MOTION_WIDTH_PX = 1024


@dataclass(frozen=True)
class MotionOptions:
    """How motion between two frames is measured (:func:`rsfix.motion.detector.estimate_motion`).

    Parameters
    ----------
    method : one of :data:`METHODS`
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

    method: Literal["lk", "paper", "exhaustive"] = "lk"
    grid: tuple[int, int] = (4, 4)
    template: tuple[int, int] | None = None
    search: tuple[int, int] | None = None
    lk: LKOptions = field(default_factory=LKOptions)
    max_width: int | None = MOTION_WIDTH_PX

    def __post_init__(self) -> None:
        check_choice(self.method, METHODS, "method")
        object.__setattr__(self, "grid", _pair(self.grid, "grid", optional=False))
        if max(self.grid) > MAX_GRID:
            raise InputError(f"grid {self.grid[0]}x{self.grid[1]}: at most {MAX_GRID}x{MAX_GRID} windows "
                             "(the paper: 4x4)")
        from .motion.consensus import MIN_GROUP  # here: the motion package imports this module

        if self.method == "lk" and self.grid[0] * self.grid[1] < MIN_GROUP:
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
    model : one of :data:`MODELS`
    anchor : one of :data:`ANCHORS`, or a row number
    warp : WarpOptions
    zoom : float, "auto" or "dynamic"
        Fixed zoom about the centre (>= 1) to hide undefined borders; ``"auto"`` (global model) finds the
        smallest that does; ``"dynamic"`` (video) one per frame, smoothed in time, never below what hides that
        frame's borders.
    scan : one of :data:`SCANS`
    affine, scaler : one of :data:`AFFINES`, :data:`SCALERS`
        The paper's first-order matrix and ``v = D F`` (stills only).
    quality : one of :data:`QUALITIES`, or a :class:`rsfix.dense.settings.DenseSettings`
    trajectory : one of :data:`TRAJECTORIES`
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
    stabilize_path : one of :data:`STABILIZE_PATHS`
        ``"l1"``: the L1-optimal path within the crop instead of the Gaussian (``stabilize`` then only turns
        stabilisation on).
    max_crop : float
        The L1 path's crop with ``zoom`` auto or dynamic, a share of the width and of the height (0.1: the
        output keeps 90 % of each, zoom <= 1 / 0.9); with a fixed zoom, the zoom's.
    lens : rsfix.lens.Lens, optional
        The lens (fisheye model): the global model measures and corrects in its pinhole's geometry
        (:mod:`rsfix.lens`) and writes the lens's geometry back ...
    undistort : bool
        ... or, with ``undistort``, the pinhole's (rectilinear) picture.
    latency : one of :data:`LATENCIES`
        Video: ``full`` (default) waits for the frames after each frame that the robust check and the
        sub-frame path look at; ``low`` gives each frame out once its next neighbour is known (live
        sources; :mod:`rsfix.video.corrector`).
    """

    model: Literal["global", "dense"] = "global"
    anchor: str | float = "middle"
    warp: WarpOptions = field(default_factory=WarpOptions)
    zoom: float | str = 1.0
    scan: str = "top-to-bottom"
    affine: Literal["exact", "paper"] = "exact"
    scaler: Literal["exact", "paper"] = "exact"
    quality: str | DenseSettings = "balanced"
    trajectory: str = "auto"
    hfov_deg: float | None = None
    motion: MotionOptions = field(default_factory=MotionOptions)
    smooth: bool = True
    stabilize: float | None = None
    stabilize_path: str = "gaussian"
    max_crop: float = DEFAULT_MAX_CROP
    lens: Lens | None = None
    undistort: bool = False
    latency: str = "full"

    def __post_init__(self) -> None:
        check_choice(self.model, MODELS, "model")
        if isinstance(self.anchor, str):
            check_choice(self.anchor, ANCHORS, "anchor")
        elif not isinstance(self.anchor, (int, float)) or not math.isfinite(self.anchor):
            raise InputError(f"anchor {self.anchor!r}: use one of {', '.join(ANCHORS)} or a finite row number")
        check_choice(self.scan, SCANS, "scan direction")
        check_choice(self.affine, AFFINES, "affine")
        check_choice(self.scaler, SCALERS, "scaler")
        if isinstance(self.quality, str):
            check_choice(self.quality, QUALITIES, "quality")
        check_choice(self.trajectory, TRAJECTORIES, "trajectory")
        check_choice(self.latency, LATENCIES, "latency")
        if self.latency == "low" and self.trajectory == "path":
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
        if self.trajectory in RIGID_TRAJECTORIES and self.model == "global":
            raise InputError(f"{{trajectory}} {self.trajectory!r} is part of the dense model: {{set}} {{model=dense}}",
                             param="model")
        if self.trajectory == "path" and self.model == "dense":
            raise InputError("{trajectory} 'path' works with the global model (the dense model's is not built yet): "
                             "{set} {model=global}", param="model")
        if self.undistort and self.lens is None:
            raise InputError("undistort needs the lens: give its profile (--lens FILE or a camera from the table)")
        if self.lens is not None and (self.model != "global" or self.scan != SCANS[0] or self.affine != "exact"):
            raise InputError("a lens works with the global model's exact model on rows read top to bottom "
                             "(the dense model and other scan directions do not model the lens yet)")
        if self.hfov_deg is not None:
            if self.model == "dense" and self.trajectory not in RIGID_TRAJECTORIES:
                raise InputError("{hfov_deg} is used by the global model's rotation and by the dense model's "
                                 "trajectories 'rigid' and 'rigid+accelerating': {set} "
                                 "{trajectory=rigid+accelerating} (or rigid), or {model=global}", param="hfov_deg")
            check_fov(self.hfov_deg)

    def _check_stabilize(self) -> None:
        if self.stabilize is not None:
            object.__setattr__(self, "stabilize", check_strength(self.stabilize))
        check_choice(self.stabilize_path, STABILIZE_PATHS, "stabilize path")
        try:
            crop = float(self.max_crop)
        except (TypeError, ValueError):
            crop = float("nan")
        if not math.isfinite(crop) or not 0.0 < crop <= 1 - 1 / MAX_ZOOM:
            raise InputError(f"max crop {self.max_crop!r}: give the share of the width and height the L1 path may "
                             f"crop, more than 0 and at most {1 - 1 / MAX_ZOOM:g} (default {DEFAULT_MAX_CROP:g}: 10 %)")
        object.__setattr__(self, "max_crop", crop)
        if self.stabilize_path == "l1" and self.stabilize is None:
            raise InputError("stabilize path 'l1' is a way to stabilise: set stabilize too")
        if self.stabilize_path == "l1" and self.zoom == 1.0:
            raise InputError("stabilize path 'l1' moves each frame within the crop, and zoom 1 leaves none: give zoom "
                             "'auto', 'dynamic' or a factor > 1")

    @property
    def crop_zoom(self) -> float:
        """The zoom whose crop the L1 path may use: the fixed zoom, else ``1 / (1 - max_crop)``."""
        return float(self.zoom) if self.zoom not in ZOOMS else 1.0 / (1.0 - self.max_crop)

    @property
    def exact_scaler(self) -> bool:
        return self.scaler == "exact"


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
            check_choice(self.preset, PRESETS, "preset")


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


#: x264's and x265's speed presets, fastest first.
PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow", "placebo")
