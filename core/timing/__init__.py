"""Time: GPS/UTC scales, video frame times (the paper Eq. 5 and alternatives), clock offsets."""

# Where a clip's start time comes from (CONVENTIONS.md "Time"): the file's modification time as the end of
# recording (the paper's Eq. 5), a TeslaCam file name (local time), the container's creation_time, typed in,
# or the GNSS time in the camera's own telemetry (GoPro GPMF, CAMM); `auto` is the telemetry where the clip has
# GNSS time in it, else the mtime. Here, in the package's light __init__, so the CLI's option parsing and the
# project file need no heavy import.
TIME_SOURCES = ("auto", "mtime", "filename", "container", "manual", "telemetry")
DEFAULT_TIME_SOURCE = "auto"   # the CLI's `export --time-source` and a project's export setup
