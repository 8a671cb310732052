"""The calibration's user-facing defaults, in a module without imports (the CLI's argument parser and the
workflow's options read them without loading OpenCV)."""

# Views kept by diversity selection for the final solve: a 20 s clip's ~560 views are all kept. Long recordings:
# 14 sets of ~565 views (three 20 s bench clips each, 10 candidates a second; `python bench/calibrate_video.py
# --long-sets 14`): the true RMS error over the sets 0.064 px with 200 views, 0.029 px with all of them (p95 from
# the truth, median 0.085 -> 0.037 px, worst 0.203 -> 0.092), the stated 1-sigma honest or conservative (true /
# stated 0.96 and 0.62), the solve 0.3-0.5 s against 0.4-0.9 s. A 60 s clip (`--seconds 60`): p95 0.013 px with
# 600 views of its 1,500 candidates, where the naive loop's 1,702 views land 0.044 px.
DEFAULT_MAX_VIEWS = 600
# Video: candidate views per second (the board is tracked through every frame: track.py): every frame of a 30 fps
# camera. Over 43 rendered 20 s clips against the naive loop on every frame (`python bench/calibrate_video.py
# --versus-naive-seeds 43 [--sample-fps 10]`): at 10 a second (~188 views) the p95 from the truth was 0.072 px at
# the median (worst 0.323), further than the naive loop's 0.060 px (worst 0.277) on 24 of the 43 clips; at 30
# (~560 views) 0.048 px (worst 0.159), further on 14 (same frames, another estimator: a clip's error is one draw
# of its focal-length mode), for 0.4 s more a clip (whole process, fastest of 5: 1.62 -> 2.05 s, 4.2x -> 2.9x the
# naive loop; `python bench/calibrate_video.py --repeat 5 [--sample-fps 10]`).
DEFAULT_VIDEO_SAMPLE_FPS = 30.0
