"""The camera table: readout times, scan direction and fields of view of known cameras and modes.

Built by ``scripts/build_cameras.py`` from the Gyroflow lens-profile collection
(https://github.com/gyroflow/lens_profiles, CC0 1.0, ``rsfix/data/cameras-LICENSE.txt``): one row
per profile with its resolution, frame rate, measured frame readout time (negative: rows read
bottom to top) and the horizontal field of view of its lens model.  A readout of 0, or longer
than the frame period, is not used (the profile still gives a field of view).  Several profiles
of one mode may disagree: :func:`choose_mode` takes the median and reports the spread.
"""

from __future__ import annotations

import csv
import gzip
import io
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from .errors import InputError
from .lens import Lens
from .options import Scan

__all__ = ["CameraProfile", "CameraMode", "profiles", "find", "choose_mode", "describe"]


@dataclass(frozen=True)
class CameraProfile:
    """One lens profile: a camera, lens and setting at one resolution and frame rate.

    ``readout_ms`` is signed (negative: read bottom to top) and None when not measured or not usable.
    """

    brand: str
    model: str
    lens: str
    setting: str
    width: int
    height: int
    fps: float
    readout_ms: float | None
    hfov_deg: float | None
    global_shutter: bool
    lens_model: Lens | None = None

    @property
    def name(self) -> str:
        return " ".join(x for x in (self.brand, self.model, self.lens, self.setting) if x)

    @property
    def readout_direction(self) -> Scan | None:
        return None if self.readout_ms is None else Scan.from_signed_readout(self.readout_ms)

    def to_json(self) -> dict:
        return {"brand": self.brand, "model": self.model, "lens": self.lens, "setting": self.setting,
                "width": self.width, "height": self.height, "fps": self.fps,
                "readout_ms": None if self.readout_ms is None else abs(self.readout_ms),
                "readout_direction": self.readout_direction, "hfov_deg": self.hfov_deg,
                "global_shutter": self.global_shutter}


@dataclass(frozen=True)
class CameraMode:
    """What :func:`choose_mode` found for a clip: the readout, scan and field of view to use, and why."""

    profiles: tuple[CameraProfile, ...]
    readout_ms: float | None
    readout_spread_ms: float
    scan: Scan
    hfov_deg: float | None
    exact: bool
    note: str
    lens_model: Lens | None = None

    @property
    def stabilised(self) -> bool:
        """The mode's lens or setting names in-camera stabilisation (EIS): its rows are no longer the sensor's."""
        return any(_eis(f"{p.lens} {p.setting}") for p in self.profiles)

    @property
    def name(self) -> str:
        p = self.profiles[0]
        lenses = {(q.lens, q.setting) for q in self.profiles}
        who = p.name if len(lenses) == 1 else f"{p.brand} {p.model}"
        return f"{who} {p.width}x{p.height} {p.fps:g} fps"


def _number(text: str) -> float | None:
    return float(text) if text else None


def _eis(text: str) -> bool:
    """A lens or setting name that says in-camera stabilisation is on ("EIS", "EIS on", "SteadyShot Active",
    "HyperSmooth"; not "NO EIS", "EIS off")."""
    pattern = r"(\bno[\s-]*)?\b(eis|hypersmooth|steadyshot|rocksteady)\b(\s*(?:off|on|active)\b)?"
    return any(not neg and (state or "").strip() != "off" for neg, _, state in re.findall(pattern, text.lower()))


def _lens(r: dict, width: int, height: int) -> Lens | None:
    if not r.get("fx"):
        return None
    try:
        return Lens(float(r["fx"]), float(r["fy"]), float(r["cx"]), float(r["cy"]),
                    tuple(float(r[f"k{i}"]) for i in range(1, 5)), width, height)
    except (InputError, ValueError):
        return None


@lru_cache(maxsize=1)
def profiles() -> tuple[CameraProfile, ...]:
    """Every profile of the shipped table."""
    data = (resources.files("rsfix") / "data" / "cameras.tsv.gz").read_bytes()
    rows = csv.DictReader(io.StringIO(gzip.decompress(data).decode("utf-8")), delimiter="\t")
    out = []
    for r in rows:
        fps = float(r["fps"] or 0)
        ro = _number(r["readout_ms"])
        if ro is not None and (fps <= 0 or abs(ro) > 1000.0 / fps):
            ro = None  # longer than the frame period: wrong
        w, h = int(r["width"] or 0), int(r["height"] or 0)
        out.append(CameraProfile(r["brand"], r["model"], r["lens"], r["setting"], w, h, fps, ro,
                                 _number(r["hfov_deg"]), r["global_shutter"] == "1", _lens(r, w, h)))
    return tuple(out)


def _compact(text: str) -> str:
    """Lower-case letters and digits only ("HERO 9", "hero9" and "Hero-9" are all "hero9")."""
    return re.sub(r"[^a-z0-9]", "", text.lower())


def _in_order(words: list[str], text: str) -> bool:
    at = 0
    for w in words:
        k = text.find(w, at)
        if k < 0:
            return False
        at = k + len(w)
    return True


_ROMAN = {"2": "ii", "3": "iii", "4": "iv", "5": "v", "6": "vi"}


def _alias(query: str) -> str:
    """Model codes that cameras write into their files, as the table names them (Sony ILCE-7SM3 -> a7S III)."""
    def sony(m):
        letters = m.group(2).lower()
        return f"a{m.group(1)}{letters}{_ROMAN.get(m.group(3) or '', '')}"

    return re.sub(r"\bILCE-?(\d+)([A-Z]*?)(?:M(\d))?\b", sony, query, flags=re.IGNORECASE)


def find(query: str = "") -> list[CameraProfile]:
    """Profiles whose brand, model, lens and setting hold the words of ``query`` in order.

    Case, spaces and punctuation inside names do not matter: "gopro hero 9", "GoPro HERO9" and
    "hero9" all find the GoPro HERO9 modes.
    """
    words = [c for c in (_compact(w) for w in _alias(query).split()) if c]
    hits = [p for p in profiles() if _in_order(words, _compact(p.name))]
    # cameras whose own name holds the words first: "iphone 13" is not an iPhone 11 with a 13 mm lens
    if words and any(_compact(p.brand) == words[0] for p in hits):  # "sony": Sony's, not a phone's Sony sensor
        hits = [p for p in hits if _compact(p.brand) == words[0]]
    named = [p for p in hits if _in_order(words, _compact(f"{p.brand} {p.model}"))]
    if named:
        return named
    # else the words that name the camera, then the rest in its lens or setting
    for k in range(len(words) - 1, 0, -1):
        part = [p for p in hits if _in_order(words[:k], _compact(f"{p.brand} {p.model}"))]
        if part:
            return part
    return hits


def describe(query: str) -> str:
    """Why ``query`` matches nothing, with the closest camera names."""
    import difflib

    names = sorted({f"{p.brand} {p.model}" for p in profiles()})
    close = difflib.get_close_matches(query, names, n=5, cutoff=0.3)
    if not close:
        brand = query.split()[:1]
        close = [n for n in names if brand and n.lower().startswith(brand[0].lower())][:8]
    return (f"no camera in the table matches {query!r}" + (f"; closest: {', '.join(close)}" if close else "")
            + " (list them with: rsfix cameras QUERY)")


def _distance(p: CameraProfile, width: int, height: int, fps: float | None) -> float:
    """How far a profile's mode is from the clip's: size, shape (weighted more: a 4:3 clip is not a 16:9
    mode) and frame rate, as log ratios."""
    size = abs(np.log(max(p.width, 1) / width)) + abs(np.log(max(p.height, 1) / height))
    size += 2.0 * abs(np.log((max(p.width, 1) / max(p.height, 1)) / (width / height)))
    rate = 0.0 if fps is None or p.fps <= 0 else abs(np.log(p.fps / fps))
    return size + rate


def choose_mode(query: str, width: int, height: int, fps: float | None) -> CameraMode:
    """The mode of the camera ``query`` that fits a ``width`` x ``height`` clip at ``fps``.

    Exact resolution and frame rate (within 1 %) first; else the nearest mode, said in ``note``.
    Among the fitting profiles, those with a usable readout decide it (median; spread reported).

    Raises
    ------
    InputError
        No camera matches (the closest names are given), or the matches are different cameras
        (they are listed).
    """
    hits = find(query)
    if not hits:
        raise InputError(describe(query))
    query = _alias(query)
    key = {p: _compact(p.brand + p.model) for p in hits}  # "A7sIII" and "a7SIII" are one camera
    cameras = sorted({k for k in key.values()})
    q = _compact(query)
    exact_name = [k for k in cameras if q == k or any(q == _compact(p.model) for p in hits if key[p] == k)]
    if len(cameras) > 1 and not exact_name:  # "iphone 12 wide": the iPhone 12's Wide lens, not a 12 Pro's
        held = [k for k in cameras if any(_names_lens(p, query) for p in hits if key[p] == k)]
        if len(held) == 1:
            exact_name = held
    if len(cameras) > 1 and exact_name:  # "gopro hero 9" is the HERO9, not the HERO9 Black
        cameras = exact_name[:1]
        hits = [p for p in hits if key[p] == cameras[0]]
    if len(cameras) > 1:
        spelled = {key[p]: f"{p.brand} {p.model}" for p in hits if key[p] in cameras}  # one spelling a camera
        names = sorted(spelled.values())
        raise InputError(f"{query!r} matches {len(cameras)} cameras: {', '.join(names[:12])}"
                         + (" ..." if len(names) > 12 else "") + "; give a fuller name")
    # a lens named whole ("... wide") is that lens, not every lens whose name holds the word ("Ultra Wide")
    rest = [w for w in (_compact(x) for x in query.split()) if w and w not in _compact(hits[0].brand + hits[0].model)]
    named = [p for p in hits if rest and _compact(p.lens) in rest]
    if named and len({p.lens for p in hits}) > 1:
        hits = named
    usable = [p for p in hits if p.readout_ms is not None] or hits
    best = min(_distance(p, width, height, fps) for p in usable)
    mode = [p for p in usable if _distance(p, width, height, fps) <= best + 1e-9]
    exact = best <= 0.02
    p0 = mode[0]
    note = "" if exact else (f"no {width}x{height}" + (f" {fps:g} fps" if fps else "") + f" mode in the table; "
                             f"using the nearest, {p0.width}x{p0.height} {p0.fps:g} fps")
    readouts = [p.readout_ms for p in mode if p.readout_ms is not None]
    ro = float(np.median(np.abs(readouts))) if readouts else None
    spread = float(np.ptp(np.abs(readouts))) if len(readouts) > 1 else 0.0
    scan = Scan.from_signed_readout(float(np.median(readouts)) if readouts else 0.0)
    same = [p for p in hits if (p.width, p.height) == (p0.width, p0.height) and p.lens == p0.lens]
    fovs = [p.hfov_deg for p in same if p.hfov_deg is not None]
    # the lens only where the mode's picture has the clip's shape (another shape is another crop of the lens) and
    # the mode's profiles name one lens (a "Wide" and a "Linear" mode are different pictures)
    shaped = abs(np.log((p0.width / p0.height) / (width / height))) < 0.01
    lenses = [p.lens_model for p in same if p.lens_model is not None] \
        if shaped and len({p.lens for p in mode}) == 1 else []
    if mode[0].global_shutter and ro is None:
        note = (note + "; " if note else "") + "a global-shutter camera: no rolling-shutter distortion to correct"
    return CameraMode(tuple(mode), ro, spread, scan, float(np.median(fovs)) if fovs else None, exact, note,
                      _median_lens(lenses))


def _names_lens(p: CameraProfile, query: str) -> bool:
    """``query`` is the profile's camera name and then whole words of its lens or setting ("iphone 12 wide")."""
    words = [w for w in (_compact(x) for x in query.split()) if w]
    own = {_compact(x) for x in f"{p.lens} {p.setting}".split()}
    for k in range(len(words), 0, -1):
        if "".join(words[:k]) in (_compact(p.model), _compact(p.brand + p.model)):
            return k < len(words) and all(w in own for w in words[k:])
    return False


def _median_lens(lenses: list[Lens]) -> Lens | None:
    """The profile whose field of view is the median of the mode's (its lens, whole: coefficients belong
    together)."""
    if not lenses:
        return None
    fov = [lens.hfov_deg or 0.0 for lens in lenses]
    return lenses[int(np.argsort(fov)[len(fov) // 2])]
