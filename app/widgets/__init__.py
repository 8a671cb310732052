"""Reusable Qt widgets the panels are built from (image view, sync plot, job bar, calibration views)."""
