"""The calibration's user-facing defaults, in a module without imports (the CLI's argument parser and the
workflow's options read them without loading OpenCV)."""

# Views kept by diversity selection for the final solve.
DEFAULT_MAX_VIEWS = 300
# Video: candidate views per second, and how often the board is searched for (tracked in between: track.py).
DEFAULT_VIDEO_SAMPLE_FPS = 15.0
VIDEO_SEARCH_INTERVAL_S = 0.5
