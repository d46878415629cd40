"""The lens: OpenCV's fisheye (Kannala-Brandt) model, Gyroflow's default, between the image and a pinhole.

A ray at angle ``theta`` from the optical axis lands at radius ``f theta_d`` from the principal point,
``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``.  The global model's
rotation field (:mod:`rsfix.rs.rotation`) is a pinhole's, so with a lens the windows' motion is
undistorted to the pinhole of the same ``fx, fy, cx, cy`` before the rotation is fitted, and the
correction maps each output pixel through the lens: undistort, move in the pinhole geometry, distort
(:class:`~rsfix.rs.rotation.RotationMotion` with ``lens``).  Conventions: ``docs/conventions.md``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from .errors import InputError
from .options import Scan, check_fov

__all__ = ["Lens", "fisheye_angle", "read_lens", "read_profile_readout"]


def fisheye_angle(r_over_f: float, k) -> float | None:
    """The angle theta (radians) whose distorted radius is ``r / f`` (Newton's method), or None.

    >>> round(fisheye_angle(1.0, (0, 0, 0, 0)), 6)  # equidistant: theta = r / f
    1.0
    """
    theta = min(r_over_f, 1.5)
    for _ in range(60):
        t2 = theta * theta
        poly = 1 + k[0] * t2 + k[1] * t2 ** 2 + k[2] * t2 ** 3 + k[3] * t2 ** 4
        dpoly = 1 + 3 * k[0] * t2 + 5 * k[1] * t2 ** 2 + 7 * k[2] * t2 ** 3 + 9 * k[3] * t2 ** 4
        if dpoly <= 1e-9:
            return None
        step = (theta * poly - r_over_f) / dpoly
        theta -= step
        if abs(step) < 1e-10:
            break
    return theta if 0 < theta < math.pi / 2 + 0.5 and abs(theta * poly - r_over_f) < 1e-6 else None


@dataclass(frozen=True)
class Lens:
    """A fisheye lens calibrated at ``width`` x ``height``: intrinsics in those pixels and ``k = (k1..k4)``."""

    fx: float
    fy: float
    cx: float
    cy: float
    k: tuple[float, float, float, float]
    width: int
    height: int

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise InputError(f"lens: focal lengths ({self.fx}, {self.fy}) and size {self.width}x{self.height} "
                             "must be positive")
        object.__setattr__(self, "k", tuple(float(v) for v in self.k))

    def scaled(self, width: int, height: int) -> "Lens":
        """The same lens for frames of ``width`` x ``height`` (the same picture, resampled)."""
        if (width, height) == (self.width, self.height):
            return self
        sx, sy = width / self.width, height / self.height
        if abs(sx - sy) > 0.01 * max(sx, sy):
            raise InputError(f"the lens was calibrated at {self.width}x{self.height}, the frames are {width}x{height}: "
                             "a different aspect ratio is a different crop; give the profile of this mode")
        return replace(self, fx=self.fx * sx, fy=self.fy * sy, cx=(self.cx + 0.5) * sx - 0.5,
                       cy=(self.cy + 0.5) * sy - 0.5, width=width, height=height)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def hfov_deg(self) -> float | None:
        """Horizontal field of view along the principal point's row (None past 180 degrees)."""
        left, right = fisheye_angle(self.cx / self.fx, self.k), fisheye_angle((self.width - self.cx) / self.fx, self.k)
        return None if left is None or right is None else math.degrees(left + right)

    def undistort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image pixels -> the pinhole's pixels of the same rays (same ``fx, fy, cx, cy``)."""
        pts = np.stack([np.ravel(x), np.ravel(y)], axis=1).astype(np.float64).reshape(-1, 1, 2)
        und = cv2.fisheye.undistortPoints(pts, self.matrix, np.asarray(self.k), P=self.matrix,
                                          criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-9))
        return und[:, 0, 0].reshape(np.shape(x)), und[:, 0, 1].reshape(np.shape(x))

    def distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pinhole's pixels -> image pixels (:meth:`undistort`'s inverse)."""
        a, b = (np.asarray(x, np.float64) - self.cx) / self.fx, (np.asarray(y, np.float64) - self.cy) / self.fy
        r = np.hypot(a, b)
        th = np.arctan(r)
        k1, k2, k3, k4 = self.k
        t2 = th * th
        thd = th * (1 + k1 * t2 + k2 * t2 ** 2 + k3 * t2 ** 3 + k4 * t2 ** 4)
        s = np.where(r > 1e-12, thd / np.maximum(r, 1e-12), 1.0)
        return self.fx * a * s + self.cx, self.fy * b * s + self.cy


def _profile(path) -> dict:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read the lens profile ({e})") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not a JSON lens profile ({e})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}: a lens profile is a JSON object (Gyroflow's format), not a {type(doc).__name__}")
    return doc


#: Gyroflow's ``ReadoutDirection``, in its order (a profile's ``frame_readout_direction`` gives the name or the
#: number), as a :class:`~rsfix.options.Scan`.
_GYROFLOW_DIRECTIONS = (("TopToBottom", Scan.TOP_TO_BOTTOM), ("BottomToTop", Scan.BOTTOM_TO_TOP),
                        ("LeftToRight", Scan.LEFT_TO_RIGHT), ("RightToLeft", Scan.RIGHT_TO_LEFT))
_DIRECTIONS = {**{name.lower(): scan for name, scan in _GYROFLOW_DIRECTIONS},
               **{str(i): scan for i, (_, scan) in enumerate(_GYROFLOW_DIRECTIONS)}}


def read_profile_readout(path) -> tuple[float, Scan] | None:
    """A Gyroflow lens profile's readout time (ms, positive) and scan direction, or None where it has none
    (``frame_readout_time`` 0 or missing: most profiles).  A negative time is read bottom to top, as Gyroflow
    writes it where no direction is given."""
    doc = _profile(path)
    try:
        ms = float(doc.get("frame_readout_time") or 0.0)
    except (TypeError, ValueError):
        raise InputError(f"{path}: frame_readout_time {doc.get('frame_readout_time')!r} is not a number of "
                         "milliseconds") from None
    if ms == 0.0 or not math.isfinite(ms):
        return None
    given = doc.get("frame_readout_direction")
    if given is None or str(given) == "":
        return abs(ms), Scan.from_signed_readout(ms)
    scan = _DIRECTIONS.get(str(given).replace("_", "").replace(" ", "").lower())
    if scan is None:
        raise InputError(f"{path}: frame_readout_direction {given!r}: expected TopToBottom, BottomToTop, "
                         "LeftToRight or RightToLeft")
    return abs(ms), scan


def read_lens(path) -> Lens:
    """A Gyroflow lens profile (JSON): ``calib_dimension`` and ``fisheye_params`` (OpenCV fisheye model)."""
    doc = _profile(path)
    model = doc.get("distortion_model") or "opencv_fisheye"
    if model != "opencv_fisheye":
        raise InputError(f"{path}: lens model {model!r}: only OpenCV's fisheye model (Gyroflow's default) is supported")
    try:
        m = doc["fisheye_params"]["camera_matrix"]
        k = doc["fisheye_params"]["distortion_coeffs"]
        size = doc["calib_dimension"]
        if len(k) < 4:
            raise InputError(f"{path}: distortion_coeffs holds {len(k)} values: the fisheye model has four, k1..k4")
        return Lens(float(m[0][0]), float(m[1][1]), float(m[0][2]), float(m[1][2]), tuple(float(v) for v in k[:4]),
                    int(size["w"]), int(size["h"]))
    except (KeyError, IndexError, TypeError, ValueError):
        raise InputError(f"{path}: a lens profile needs calib_dimension {{w, h}} and fisheye_params with "
                         "camera_matrix and distortion_coeffs (Gyroflow's format)") from None


def focal_from_fov(width_px: float, hfov_deg: float) -> float:
    """Focal length in pixels of a pinhole lens with horizontal field of view ``hfov_deg`` over ``width_px``.

    >>> round(focal_from_fov(640, 90.0), 6)
    320.0
    >>> round(focal_from_fov(1920, 120.0), 1)  # a wide action camera
    554.3
    """
    check_fov(hfov_deg)
    return float(float(width_px) / 2.0 / np.tan(np.radians(hfov_deg) / 2.0))


def fov_from_focal(width_px: float, focal_px: float) -> float:
    """The horizontal field of view (degrees) of a pinhole of ``focal_px`` over ``width_px``
    (:func:`focal_from_fov`'s inverse).

    >>> round(fov_from_focal(640, 320.0), 6)
    90.0
    """
    return float(2.0 * np.degrees(np.arctan(float(width_px) / 2.0 / float(focal_px))))
