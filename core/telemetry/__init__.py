"""Telemetry that cameras record into their own video files: GoPro GPMF and Google's CAMM (Insta360 and other
360 cameras). Each is read from the file's timed-metadata track by PTS (`mp4track`), parsed (`gpmf`, `camm`),
and turned into a GNSS `Trajectory` on the video's own timeline and clock (`reader`), plus the camera's
orientation where it has one (`attitude`)."""

# Trajectory.format of a camera's own track, per telemetry kind.
GPMF_FORMAT = "gopro-gpmf"
CAMM_FORMAT = "camm"
TELEMETRY_FORMATS = (GPMF_FORMAT, CAMM_FORMAT)
