"""Simulated data: sensors, visible configurations, noise, and the paper's scenario."""
