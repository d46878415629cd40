"""Framing and stabilisation: the zoom that hides undefined borders, the camera's path smoothed (Gaussian or
the L1-optimal path) and the shift and turn that follow it within the crop."""
