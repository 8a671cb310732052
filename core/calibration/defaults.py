"""The calibration's user-facing defaults, in a module without imports (the CLI's argument parser and the
workflow's options read them without loading OpenCV)."""

# Views kept by diversity selection for the final solve. A 20 s board video gives up to 200 candidates (10 a
# second) and keeps them all. Longer clips: 14 sets of ~565 views (three 20 s bench clips each,
# `python bench/calibrate_video.py --long-sets 14`): the true RMS error over the sets 0.064 px with 200 views,
# 0.030 px with all of them (p95 from the truth, median 0.085 -> 0.035 px, worst 0.203 -> 0.097), the stated 1-sigma
# as honest (true / stated 0.96 and 0.71), the solve 0.3-0.5 s against 0.4-0.9 s; a 60 s clip of 557 boards: p95 0.087
# px with 200, 0.030 px with all, where the naive loop's 1702 views land 0.044 px. Beyond 600 the solve grows by
# ~0.6 ms a view for an error that falls as 1 / sqrt(views).
DEFAULT_MAX_VIEWS = 600
# Video: candidate views per second (the board is tracked through every frame: track.py): every frame of a 30 fps
# camera. Over 43 rendered 20 s clips against the naive loop on every frame (`python bench/calibrate_video.py
# --versus-naive-seeds 43 [--sample-fps 10]`): at 10 a second (~188 views) the p95 from the truth was 0.072 px at
# the median (worst 0.323), further than the naive loop's 0.060 px (worst 0.277) on 24 of the 43 clips; at 30
# (~560 views) 0.048 px (worst 0.159), further on 14 (same frames, another estimator: a clip's error is one draw
# of its focal-length mode), for 0.5-0.7 s more a clip.
DEFAULT_VIDEO_SAMPLE_FPS = 30.0
