"""The calibration panel's work without Qt: calibrate or re-open a saved calibration, re-solve with the user's
exclusions, thumbnails of the candidate frames, the selected frame with its corners, the undistortion preview.

A saved calibration JSON keeps every frame's corners (`frames[].corners`), so re-opening it rebuilds the
detections and re-solves without detecting again. Pixels: OpenCV, origin at the centre of the top-left pixel.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from core.calibration.detect import Detection
from core.calibration.pipeline import CalibrationResult, calibrate, solve_views
from core.calibration.sources import read_frame_gray
from core.camera.model import CALIBRATION_FORMAT, CALIBRATION_VERSION, CameraModel
from core.errors import GeorigInputError
from core.fileio import atomic_write_json, read_json
from core.progress import Progress, ensure_progress

THUMBNAIL_WIDTH = 112


@dataclass
class Thumbnail:
    label: str
    image: np.ndarray  # small BGR uint8


def detections_from_document(document: dict, path: Path) -> tuple[list[Detection], tuple[int, int], float]:
    """Rebuild the detections, board size and square (m) saved in a calibration JSON written by Georig."""
    try:
        board = document["board"]
        board_size = (int(board["cols"]), int(board["rows"]))
        square_m = float(board["square_m"])
        width, height = (int(v) for v in document["image_size"])
        detections = []
        for entry in document["frames"]:
            corners = entry.get("corners")
            detections.append(Detection(
                label=str(entry.get("label") or entry["source"]), source=str(entry["source"]),
                frame_index=entry.get("frame_index"), t_video_s=entry.get("t_video_s"),
                image_size=(width, height),
                corners=None if corners is None else np.asarray(corners, dtype=np.float64).reshape(-1, 2),
                reason=str(entry.get("reason", "")) if corners is None else "",
                edge_width_px=float(entry.get("edge_width_px", float("nan")))))
    except (KeyError, TypeError, ValueError) as exc:
        raise GeorigInputError(f"calibration without the per-frame corners needed to re-solve ({exc}); "
                               "calibrate again from the board images", path) from None
    if not detections:
        raise GeorigInputError("calibration lists no frames; calibrate again from the board images", path)
    return detections, board_size, square_m


def _resolve_source(source: str, calibration_path: Path) -> str:
    """A saved source path, made absolute against the calibration's folder when relative."""
    path = Path(source)
    return str(path if path.is_absolute() else (calibration_path.parent / path).resolve())


def reopen_calibration(path: Path, excluded: set[str], model: str | None = None,
                       progress: Progress | None = None) -> CalibrationResult:
    """Re-solve a saved calibration from its stored corners, with the user's exclusions."""
    progress = ensure_progress(progress)
    progress.start(None, "re-solving the calibration")
    document = read_json(path, CALIBRATION_FORMAT, CALIBRATION_VERSION)
    detections, board_size, square_m = detections_from_document(document, path)
    for det in detections:
        det.source = _resolve_source(det.source, path)
    labels = {d.label for d in detections}
    return solve_views(detections, board_size, square_m, model or document.get("model", "pinhole"),
                       excluded=excluded & labels)


def run_calibration(sources: list[Path], board_size: tuple[int, int], square_m: float, model: str,
                    excluded: set[str], progress: Progress | None = None) -> CalibrationResult:
    """Detect and solve from the sources, then apply the user's exclusions."""
    result = calibrate([str(s) for s in sources], board_size, square_m, model, progress=progress)
    labels = {v.label for v in result.views}
    return result.resolve(excluded=excluded & labels) if excluded & labels else result


def resolve(result: CalibrationResult, excluded: set[str], progress: Progress | None = None) -> CalibrationResult:
    """The job behind a click on the error chart: the same detections, another set of excluded views."""
    ensure_progress(progress).start(None, "re-solving the calibration")
    return result.resolve(excluded=excluded & {v.label for v in result.views})


def save_calibration(result: CalibrationResult, path: Path) -> Path:
    """Write the calibration JSON (CONVENTIONS.md) atomically."""
    return atomic_write_json(path, result.to_document())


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
    """The frame in colour with its corners drawn in colour-coded rows (OpenCV's drawing, the paper's Fig. 2a)."""
    gray = read_frame_gray(detection.source, detection.frame_index)
    if gray is None:
        return None
    image = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    if detection.corners is not None:
        corners = detection.corners.reshape(-1, 1, 2).astype(np.float32)
        cv2.drawChessboardCorners(image, board_size, corners, True)
    return image


def undistortion_preview(camera: CameraModel, image: np.ndarray, balance: float = 0.0) -> np.ndarray:
    """The image undistorted by `camera`, keeping the same K where possible (pinhole: alpha = `balance`;
    fisheye: `balance` of cv2.fisheye). Done here with OpenCV directly: core.calibration has no preview yet."""
    w, h = camera.image_size
    if camera.model == "fisheye":
        new_K = cv2.fisheye.estimateNewCameraMatrixForUndistortRectify(camera.K, camera.dist, (w, h), np.eye(3),
                                                                       balance=balance)
        map1, map2 = cv2.fisheye.initUndistortRectifyMap(camera.K, camera.dist, np.eye(3), new_K, (w, h),
                                                         cv2.CV_16SC2)
    else:
        new_K, _ = cv2.getOptimalNewCameraMatrix(camera.K, camera.dist, (w, h), balance, (w, h))
        map1, map2 = cv2.initUndistortRectifyMap(camera.K, camera.dist, None, new_K, (w, h), cv2.CV_16SC2)
    return cv2.remap(image, map1, map2, cv2.INTER_LINEAR)


def draw_straight_grid(image: np.ndarray, step_fraction: float = 0.1) -> np.ndarray:
    """A copy with a grid of straight lines, to judge whether the board's edges come out straight."""
    out = image.copy()
    h, w = out.shape[:2]
    step = max(8, int(min(w, h) * step_fraction))
    colour = (0, 200, 255)
    for x in range(step // 2, w, step):
        cv2.line(out, (x, 0), (x, h - 1), colour, 1, cv2.LINE_AA)
    for y in range(step // 2, h, step):
        cv2.line(out, (0, y), (w - 1, y), colour, 1, cv2.LINE_AA)
    return out
