"""The error model's defaults (`core.measure.errors.ErrorModel`), in a module without imports so that the CLI's
option parsing (`georig --help`) and the workflow options read them for free."""

DEFAULT_SIGMA_MARK_PX = 1.0       # when it cannot be estimated (too few redundant rays)
DEFAULT_SIGMA_ATTITUDE_DEG = 0.0  # 1-sigma of each camera axis where frames.csv states none
DEFAULT_SIGMA_TIME_S = 0.0        # 1-sigma of a frame's time where frames.csv states none
DEFAULT_GNSS_CORRELATION_S = 0.0  # correlation time of the frames' GNSS errors (0: independent)
