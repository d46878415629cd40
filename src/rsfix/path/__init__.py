"""The camera's image motion as a path over time, finer than the frame (the shared core of the readout
measurement, and of jello and stabilisation to come): band displacements -> a smooth path -> what it
tells (the readout time)."""

from .bands import BandMotion, measure_bands
from .fit import PathFit, fit_path
from .readout import ReadoutEstimate, estimate_readout

__all__ = ["BandMotion", "measure_bands", "PathFit", "fit_path", "ReadoutEstimate", "estimate_readout"]
