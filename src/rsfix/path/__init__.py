"""The camera's image motion as a path over time, finer than the frame (the shared core of the readout
measurement, of jello and of stabilisation): band displacements -> a smooth path -> what it tells (the
readout time); per-frame positions -> a smoothed path (stabilisation)."""

from .bands import BandMotion, measure_bands
from .fit import PathFit, fit_path
from .readout import ReadoutEstimate, estimate_readout
from .smooth import StabilisedPath, stabilise

__all__ = ["BandMotion", "measure_bands", "PathFit", "fit_path", "ReadoutEstimate", "estimate_readout",
           "StabilisedPath", "stabilise"]
