"""GNSS trajectories: the epoch model and the readers of every format Georig accepts.

`read_trajectory(path, gnss_time=None, min_quality=None, progress=None)` reads any of them (format from the
content; a video's own track: `core.trajectory_input.read_trajectory`); `summary.summarize` describes one; `writers` writes synthetic `.pos` and NMEA files.
"""
from core.trajectory.model import Quality, Trajectory
from core.trajectory.reader import read_trajectory

__all__ = ["Quality", "Trajectory", "read_trajectory"]
