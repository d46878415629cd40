"""Template-window layout: a G x G grid of m x n templates around the image centre.

Each template has a U x V search window centred on it, kept inside the frame.
Defaults follow the paper (m = n = 10, U = V = 80 at 320 x 240) and scale with
the image width.  Rectangles are ``(x, y, w, h)`` in pixels, x right, y down
(``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ..errors import InputError

__all__ = ["WindowLayout", "default_sizes", "layout_windows"]

#: The paper's reference resolution and sizes.
PAPER_SIZE = (320, 240)
PAPER_TEMPLATE = (10, 10)
PAPER_SEARCH = (80, 80)


def default_sizes(width: int, height: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Template (m, n) and search (U, V) sizes for a width x height image.

    The paper's 10 x 10 template and 80 x 80 search window at 320 x 240,
    scaled by ``min(width / 320, height / 240)`` (never below the paper's sizes
    for the template, so small images keep enough texture per window).
    """
    s = min(width / PAPER_SIZE[0], height / PAPER_SIZE[1])
    m = max(PAPER_TEMPLATE[0], int(round(PAPER_TEMPLATE[0] * s)))
    n = max(PAPER_TEMPLATE[1], int(round(PAPER_TEMPLATE[1] * s)))
    u = max(m + 2, int(round(PAPER_SEARCH[0] * s)))
    v = max(n + 2, int(round(PAPER_SEARCH[1] * s)))
    return (m, n), (u, v)


@dataclass(frozen=True)
class WindowLayout:
    """Where the template and search windows are.

    Attributes
    ----------
    templates : ndarray of shape (K, 4), int
        ``(x, y, w, h)`` of each template window in the previous frame.
    searches : ndarray of shape (K, 4), int
        ``(x, y, w, h)`` of each search window (inside the frame).
    centres : ndarray of shape (K, 2), float
        Centre ``(cx, cy)`` of each template, in pixel coordinates.
    """

    templates: np.ndarray
    searches: np.ndarray
    centres: np.ndarray

    @property
    def count(self) -> int:
        return len(self.templates)

    def shifted(self, dx: int, dy: int) -> "WindowLayout":
        """The same layout in coordinates shifted by (dx, dy) (for working on a crop); cached."""
        cache = self.__dict__.setdefault("_shifted", {})
        if (dx, dy) not in cache:
            d = np.array([dx, dy, 0, 0])
            cache[(dx, dy)] = WindowLayout(self.templates + d, self.searches + d, self.centres + d[:2])
        return cache[(dx, dy)]

    @cached_property
    def bounds(self) -> tuple[int, int, int, int]:
        """``(x0, y0, x1, y1)``: the bounding box of all search windows."""
        s = self.searches
        return (int(s[:, 0].min()), int(s[:, 1].min()), int((s[:, 0] + s[:, 2]).max()),
                int((s[:, 1] + s[:, 3]).max()))

    @cached_property
    def reach(self) -> np.ndarray:
        """Largest displacement each template may move and stay in its search window: (left, right, up, down)."""
        t, s = self.templates, self.searches
        left = t[:, 0] - s[:, 0]
        right = (s[:, 0] + s[:, 2]) - (t[:, 0] + t[:, 2])
        up = t[:, 1] - s[:, 1]
        down = (s[:, 1] + s[:, 3]) - (t[:, 1] + t[:, 3])
        return np.stack([left, right, up, down], axis=1)


def layout_windows(width: int, height: int, *, grid: tuple[int, int] = (4, 4),
                   template: tuple[int, int] | None = None,
                   search: tuple[int, int] | None = None) -> WindowLayout:
    """Place ``grid[0] x grid[1]`` template windows uniformly around the image centre.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    grid : (int, int)
        Columns and rows of the grid (the paper: 4 x 4 = 16).
    template : (m, n), optional
        Template width and height; default from :func:`default_sizes`.
    search : (U, V), optional
        Search-window width and height; default from :func:`default_sizes`.

    Returns
    -------
    WindowLayout

    Notes
    -----
    Search-window centres are spaced ``min(U, (width - U) / (gx - 1))`` apart
    horizontally (likewise vertically), centred on the image centre, so the
    windows tile the centre without overlap when the image is large enough and
    are pushed together (overlapping) when it is not.  Every search window
    lies inside the frame; every template lies inside its search window.

    Raises
    ------
    InputError
        If the image is smaller than one search window or the template does
        not fit in the search window.
    """
    return _layout(int(width), int(height), tuple(grid), None if template is None else tuple(template),
                   None if search is None else tuple(search))


@lru_cache(maxsize=64)
def _layout(width: int, height: int, grid: tuple[int, int], template: tuple[int, int] | None,
            search: tuple[int, int] | None) -> WindowLayout:
    gx, gy = grid
    if gx < 1 or gy < 1:
        raise InputError(f"grid {gx}x{gy} must have at least one column and one row")
    dt, ds = default_sizes(width, height)
    m, n = template if template is not None else dt
    u, v = search if search is not None else ds
    if search is None and template is not None:
        u, v = max(u, m + 2), max(v, n + 2)
    if m < 3 or n < 3:
        raise InputError(f"template {m}x{n} is too small: use at least 3x3")
    if u < m or v < n:
        raise InputError(f"search window {u}x{v} is smaller than the template {m}x{n}: make it larger")
    if u > width or v > height:
        raise InputError(
            f"image {width}x{height} is smaller than one {u}x{v} search window: "
            "use a larger image or a smaller search window"
        )
    sx = min(float(u), (width - u) / (gx - 1)) if gx > 1 else 0.0
    sy = min(float(v), (height - v) / (gy - 1)) if gy > 1 else 0.0
    cx0 = (width - u) / 2.0 - sx * (gx - 1) / 2.0
    cy0 = (height - v) / 2.0 - sy * (gy - 1) / 2.0
    searches, templates, centres = [], [], []
    for j in range(gy):
        for i in range(gx):
            x = int(round(cx0 + i * sx))
            y = int(round(cy0 + j * sy))
            x = min(max(x, 0), width - u)
            y = min(max(y, 0), height - v)
            tx = x + (u - m) // 2
            ty = y + (v - n) // 2
            searches.append((x, y, u, v))
            templates.append((tx, ty, m, n))
            centres.append((tx + (m - 1) / 2.0, ty + (n - 1) / 2.0))
    arrays = [np.array(templates, dtype=int), np.array(searches, dtype=int), np.array(centres, dtype=np.float64)]
    for a in arrays:
        a.setflags(write=False)  # cached and shared between calls
    return WindowLayout(*arrays)
