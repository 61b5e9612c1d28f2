"""Simulated data: sensors, pixels, visible configurations, noise, and the paper's scenario."""
