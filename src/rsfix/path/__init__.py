"""The camera's path over time, finer than the frame: image motion of bands of rows (bands) -> a smooth
path for any row's instant (fit).  Its users: the readout measurement (:mod:`rsfix.readout`), jello
(:mod:`rsfix.video.jello`) and stabilisation (:mod:`rsfix.stabilize`)."""

from .bands import BandMotion, measure_bands
from .fit import PathFit, fit_path

__all__ = ["BandMotion", "measure_bands", "PathFit", "fit_path"]
