"""File kinds by suffix: the one list of what Georig reads as an image (what OpenCV decodes: calibration
frames, frames to click) and which of those are JPEGs (the stills an export copies and tags without
re-encoding). Videos: `core.video.reader.VIDEO_SUFFIXES`."""
from __future__ import annotations

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".tif", ".tiff", ".bmp", ".pgm", ".ppm", ".webp")
JPEG_SUFFIXES = (".jpg", ".jpeg")
