"""Every key name of the project file, in one place (Meshroom style), so readers and writers cannot drift."""
from __future__ import annotations


class K:
    """JSON keys of `*.georig.json`. Sections first, then the keys inside each section."""

    FORMAT = "format"
    VERSION = "version"
    NAME = "name"

    CALIBRATION = "calibration"
    CONTROL_POINTS = "control_points"
    TRAJECTORY = "trajectory"
    RIG = "rig"
    EXPORT = "export"

    # calibration
    SOURCES = "sources"
    BOARD_COLS = "board_cols"
    BOARD_ROWS = "board_rows"
    SQUARE_M = "square_m"
    MODEL = "model"
    EXCLUDED_VIEWS = "excluded_views"
    RESULT = "result"
    CALIBRATED_CAMERA = "camera"

    # control points
    CALIBRATION_FILE = "calibration"
    GCPS = "gcps"
    CRS = "crs"
    IMAGES = "images"
    MARKS = "marks"
    MARK_IMAGE = "image"
    MARK_ID = "id"
    MARK_U = "u"
    MARK_V = "v"
    CHECK_IDS = "check_ids"
    GCP_DATUM = "gcp_datum"

    # trajectory
    PATH = "path"
    GNSS_TIME = "gnss_time"

    # export
    VIDEOS = "videos"
    CAMERA = "camera"
    TIME_SOURCE = "time_source"
    TIME_OFFSET_S = "time_offset_s"
    TIME_OFFSET_AUTO = "time_offset_auto"
    TIME_ZONE = "time_zone"
    STILL_INTERVAL_S = "still_interval_s"
    FPS = "fps"
    START = "start"
    END = "end"
    UNDISTORT = "undistort"
    SIDECARS = "sidecars"
    JPEG_QUALITY = "jpeg_quality"
    OUTPUT_DIR = "output_dir"
    OVERWRITE = "overwrite"
    SCHEDULER = "scheduler"
