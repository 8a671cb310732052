"""The calibration's user-facing defaults, in a module without imports (the CLI's argument parser and the
workflow's options read them without loading OpenCV)."""

# Views kept by diversity selection for the final solve. Measured on 7 rendered 20 s board videos
# (bench/calibrate_video.py --seed N): 200 views land within 0.04-0.15 px (95th percentile) of the true projection,
# 140 views up to 0.29 px, the 95 of a 5-per-second sampling up to 0.24 px.
DEFAULT_MAX_VIEWS = 200
# Video: candidate views per second (the board is tracked through every frame: track.py).
DEFAULT_VIDEO_SAMPLE_FPS = 10.0
