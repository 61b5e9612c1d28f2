"""Fitting: the calibration problem, solvers, identifiability and uncertainty."""
