"""The calibration panel's work without Qt: calibrate or re-open a saved calibration, re-solve with the user's
exclusions, thumbnails of the candidate frames, the selected frame with its corners, the undistortion preview.

A saved calibration JSON keeps every frame's corners (`frames[].corners`), so re-opening it
(`core.calibration.pipeline.reopen_calibration`) rebuilds the detections and re-solves without detecting again.
Pixels: OpenCV, origin at the centre of the top-left pixel.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from core.calibration.detect import Detection
from core.calibration.pipeline import CalibrationResult
from core.calibration.preview import draw_detection, grid_overlay, undistorted
from core.calibration.sources import read_frame_gray
from core.camera.model import CameraModel
from core.fileio.guards import Output, check_outputs
from core.progress import Progress, ensure_progress

THUMBNAIL_WIDTH = 112


@dataclass
class Thumbnail:
    label: str
    image: np.ndarray  # small BGR uint8


def run_calibration(sources: list[Path], board_size: tuple[int, int], square_m: float, model: str,
                    excluded: set[str], progress: Progress | None = None) -> CalibrationResult:
    """Detect and solve from the sources (the workflow behind `georig calibrate`, writing nothing: the user
    saves when they choose), then apply the user's exclusions."""
    from core.workflows.calibrate import CalibrateOptions, run_calibrate

    options = CalibrateOptions(sources=tuple(str(s) for s in sources), output=None, board=tuple(board_size),
                               square=square_m, model=model)
    result = run_calibrate(options, progress).calibration
    labels = {v.label for v in result.views}
    return result.resolve(excluded=excluded & labels) if excluded & labels else result


def resolve(result: CalibrationResult, excluded: set[str], progress: Progress | None = None) -> CalibrationResult:
    """The job behind a click on the error chart: the same detections, another set of excluded views."""
    ensure_progress(progress).start(None, "re-solving the calibration")
    return result.resolve(excluded=excluded & {v.label for v in result.views})


def save_calibration(result: CalibrationResult, path: Path) -> Path:
    """Write the calibration JSON (CONVENTIONS.md) atomically (`core.calibration.formats`); never over one of
    its board images or videos."""
    from core.calibration.formats import write_calibration_json

    check_outputs([d.source for d in result.detections], [Output(Path(path), label="the calibration")])
    return write_calibration_json(path, result.to_document())


def make_thumbnails(detections: list[Detection], progress: Progress | None = None) -> list[Thumbnail]:
    """Small colour copies of every candidate frame, videos decoded once per file (only the frames needed)."""
    from core.video.reader import iter_frames

    progress = ensure_progress(progress)
    progress.start(len(detections), "thumbnails")
    by_source: dict[str, list[Detection]] = {}
    for det in detections:
        by_source.setdefault(det.source, []).append(det)
    images: dict[str, np.ndarray] = {}
    for source, dets in by_source.items():
        if dets[0].frame_index is None:
            for det in dets:
                image = cv2.imread(det.source, cv2.IMREAD_COLOR)
                if image is not None:
                    images[det.label] = _small(image)
                progress.advance()
        else:
            wanted = {d.frame_index: d.label for d in dets}
            for frame in iter_frames(Path(source), keep=sorted(wanted)):
                images[wanted[frame.index]] = _small(frame.image)
                progress.advance()
    return [Thumbnail(d.label, images[d.label]) for d in detections if d.label in images]


def _small(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    scale = THUMBNAIL_WIDTH / w
    return cv2.resize(image, (THUMBNAIL_WIDTH, max(1, round(h * scale))), interpolation=cv2.INTER_AREA)


def frame_with_corners(detection: Detection, board_size: tuple[int, int]) -> np.ndarray | None:
    """The frame in colour with its corners drawn in colour-coded rows (`core.calibration.preview`)."""
    gray = read_frame_gray(detection.source, detection.frame_index)
    if gray is None:
        return None
    if detection.corners is None:
        return cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    return draw_detection(gray, detection.corners, board_size)


def undistortion_preview(camera: CameraModel, image: np.ndarray, balance: float = 0.0) -> np.ndarray:
    """The image undistorted by `camera` (`core.calibration.preview.undistorted`, alpha / balance `balance`)."""
    return undistorted(image, camera, balance)[0]


def draw_straight_grid(image: np.ndarray, step_fraction: float = 0.1) -> np.ndarray:
    """A copy with a grid of straight lines, to judge whether the board's edges come out straight."""
    h, w = image.shape[:2]
    return grid_overlay(image, max(8, int(min(w, h) * step_fraction)))
