"""Motion detection, the paper's blocks: template windows -> Lucas-Kanade -> PMVselect (and the exhaustive baseline)."""

from .detector import MotionEstimate, estimate_motion
from .exhaustive import exhaustive_search
from .lk import WindowTracks, track_windows
from .pmvselect import pmv_select
from .windows import WindowLayout, default_sizes, layout_windows

__all__ = ["MotionEstimate", "estimate_motion", "exhaustive_search", "WindowTracks", "track_windows", "pmv_select",
           "WindowLayout", "default_sizes", "layout_windows"]
