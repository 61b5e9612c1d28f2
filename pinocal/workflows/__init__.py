"""The user workflows behind the CLI: simulate, calibrate, demo."""
