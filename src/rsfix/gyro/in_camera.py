"""The orientations a camera's in-camera stabilisation recorded, one per frame: what the frames' turn is made of.

A GoPro with HyperSmooth on warps every frame after it was read to the view of a *virtual* camera, and records, per
frame (GPMF, read by telemetry-parser), the camera's orientation ``CORI`` and the image's relative to it ``IORI``.
As telemetry-parser gives them (``(w, x, y, z)``, scaled by 32767) they are in the camera axes of
``docs/conventions.md`` (x right, y down, z forward) once conjugated: ``R(conj CORI_k)`` is the camera's orientation
at frame k (its body rate is the embedded gyro's: 0.03-0.07 mrad rms a frame on the shared GoPro MAX clip at the
sync's offset), and the frames are views of the virtual camera

    V_k = R(conj CORI_k) S_k,     S_k = R(conj IORI_k),

(``benchmarks/gopro_in_camera.py``: the frame-to-frame shift follows V's turn with R^2 0.98, CORI's alone 0.46).
``S_k`` maps a ray in the virtual camera's axes to the camera's.  The picture's turn between two instants ``a`` and
``e`` is then the camera's (the gyro's) turn ``G`` with IORI's change taken off:

    V(a)^T V(e) = S(a)^T G S(e) = (S(a)^T G S(a)) (S(a)^T S(e)),

to first order in the small turns the axial vector ``S(a)^T g + s(a, e)`` (:meth:`InCameraOrientation.image_turns`),
``g`` the gyro's turn and ``s`` IORI's own (the second-order term, ``g x s / 2``, is 1e-5 rad a frame there).
``S`` is placed at the frames' times (frame k's ``S_k`` when its first row is read) and interpolated between them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..path.orientation import quat_to_matrix

__all__ = ["InCameraOrientation", "recorded_orientation", "compose_turns"]

#: A recorded image orientation within this of the camera's (rad, 0.06 degrees) in every frame turns nothing.
TURNS_IMAGE_RAD = 1e-3
#: The conjugate of a quaternion (w, x, y, z) is this times it.
_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def _unit(q) -> np.ndarray:
    q = np.asarray(q, np.float64).reshape(-1, 4)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@dataclass(frozen=True)
class InCameraOrientation:
    """The image's orientation relative to the camera's, one per frame of the file (module docstring).

    Attributes
    ----------
    image_quat : ndarray of shape (N, 4)
        ``S_k`` as unit quaternions (w, x, y, z) in the camera axes: frame k's virtual camera is the camera's
        orientation times ``S_k`` (GoPro: ``conj IORI_k``).
    camera_quat : ndarray of shape (N, 4) or None
        The camera's own orientation the camera recorded (GoPro: ``conj CORI_k``), where it did.
    source : str
        Where they came from, for messages.
    """

    image_quat: np.ndarray
    camera_quat: np.ndarray | None = None
    source: str = "the camera's recorded stabilisation"

    def __post_init__(self) -> None:
        object.__setattr__(self, "image_quat", _unit(self.image_quat))
        if self.camera_quat is not None:
            object.__setattr__(self, "camera_quat", _unit(self.camera_quat))

    @property
    def frames(self) -> int:
        return len(self.image_quat)

    @property
    def turns_image(self) -> bool:
        """The recorded stabilisation turns the image at all (by over :data:`TURNS_IMAGE_RAD` in some frame): one that
        is off records the identity."""
        return bool(np.max(2 * np.arccos(np.clip(np.abs(self.image_quat[:, 0]), 0.0, 1.0))) > TURNS_IMAGE_RAD)

    def from_frame(self, start: int) -> "InCameraOrientation":
        """The same orientations from frame ``start`` on (for a window of the clip that starts there)."""
        cam = None if self.camera_quat is None else self.camera_quat[start:]
        return InCameraOrientation(self.image_quat[start:], cam, self.source)

    def image_rotations(self, frames) -> np.ndarray:
        """``S`` (n, 3, 3) of frames ``frames`` (indices, clipped to those recorded)."""
        k = np.clip(np.ravel(np.asarray(frames, np.int64)), 0, self.frames - 1)
        return quat_to_matrix(self.image_quat[k])

    def image_change(self, times_s, first_s, second_s) -> tuple[np.ndarray, np.ndarray]:
        """``(S_j, s_jk)``: the image's orientation relative to the camera in frame ``j`` (n, 3, 3) and its own turn
        from there to frame ``k``'s (n, 3; rad, the small-angle axial vector of ``S_j^T S_k``), for the frames that
        start at ``first_s`` and ``second_s`` (video clock; ``times_s``: when each frame's first row is read, frame
        k of these orientations the k-th).  Each frame's warp holds for all its rows: a per-frame warp of a frame
        whose rows were read one after another keeps its rolling shutter, which the sync then finds."""
        times = np.asarray(times_s, np.float64)
        index = np.arange(len(times), dtype=np.float64)
        sa = self.image_rotations(np.rint(np.interp(first_s, times, index)))
        se = self.image_rotations(np.rint(np.interp(second_s, times, index)))
        m = np.einsum("nji,njk->nik", sa, se)
        return sa, np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], -1) / 2

    def image_turns(self, theta: np.ndarray, times_s, first_s, second_s) -> np.ndarray:
        """The picture's turn (rad, the virtual camera's axes) from the frame that starts at ``first_s`` to the one
        at ``second_s`` (video clock, (n,)) where the camera turned by ``theta`` (..., n, 3; camera axes) between
        the instants its rows were read: ``S_j^T theta + s_jk`` (:meth:`image_change`)."""
        return compose_turns(theta, *self.image_change(times_s, first_s, second_s))


def compose_turns(theta: np.ndarray, image: np.ndarray, own: np.ndarray) -> np.ndarray:
    """``S^T theta + s``: the camera's turns ``theta`` (..., n, 3) seen in the virtual camera's axes ``S`` (n, 3, 3),
    plus the image's own turn ``s`` (n, 3) (:meth:`InCameraOrientation.image_change`)."""
    return np.matmul(theta[..., None, :], image)[..., 0, :] + own


def recorded_orientation(video: str | os.PathLike) -> InCameraOrientation | None:
    """The per-frame orientations a camera's in-camera stabilisation recorded in ``video`` (GoPro ``CORI`` and
    ``IORI``, through telemetry-parser), or None where it recorded none (or telemetry-parser is missing or cannot
    read the file: the sync then goes on with the raw gyro alone)."""
    try:
        import telemetry_parser
    except ImportError:
        return None
    path = os.fsdecode(video)
    rows: dict[str, list] = {"CameraOrientation": [], "ImageOrientation": []}
    try:
        path.encode("utf-8")
        for block in telemetry_parser.Parser(path).telemetry():
            for group, out in rows.items():
                data = (block.get(group) or {}).get("Data") if isinstance(block, dict) else None
                if data:
                    out.extend([q["w"], q["x"], q["y"], q["z"]] for q in data)
    except BaseException as e:  # its Rust panics derive from BaseException; "Unsupported file format" is an OSError
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        return None
    image, camera = rows["ImageOrientation"], rows["CameraOrientation"]
    if len(image) < 2:
        return None
    cam = _unit(camera) * _CONJ if len(camera) == len(image) else None
    return InCameraOrientation(_unit(image) * _CONJ, cam, "GoPro CORI/IORI")
