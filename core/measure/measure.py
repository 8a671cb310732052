"""Measure points from georeferenced frames: marks + frames.csv + calibration(s) -> `MeasuredPoint`s.

Two or more marks of a point: `intersect_rays` (weighted, robust to one bad mark). One mark: the ray meets a
horizontal plane (`plane_height_m`) or a plane fitted to nearby known points (`ground_points`), status
SINGLE_RAY. Marks in images that frames.csv does not list are an input error naming the marks file line.
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.stats import chi2

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.measure.errors import ErrorModel
from core.measure.frames import FrameTable
from core.measure.intersect import REJECT_PROBABILITY, intersect_rays
from core.measure.mark_sigma import estimate_mark_sigma
from core.records.marks import Mark
from core.measure.plane import horizontal_plane, intersect_ground, intersect_plane
from core.measure.points_csv import MeasuredPoint
from core.measure.rays import RayObservation
from core.progress import Progress, ensure_progress

DEFAULT_MIN_ANGLE_DEG = 5.0


def _camera_for(frame_camera: str, cameras: dict[str, CameraModel] | CameraModel) -> CameraModel:
    if isinstance(cameras, CameraModel):
        return cameras
    if frame_camera in cameras:
        return cameras[frame_camera]
    if len(cameras) == 1:
        return next(iter(cameras.values()))
    raise GeorigInputError(f"no calibration for camera {frame_camera!r} (have: {', '.join(cameras)})")


def _check_image_size(frames: FrameTable, image: str, camera: CameraModel) -> None:
    """The exported JPEG next to frames.csv (when it is there) must have the calibration's size: marks are pixels.

    One image per camera is decoded (OpenCV, already a dependency), so the cost is a few milliseconds.
    """
    import cv2

    path = frames.path.parent / image
    if not path.is_file():
        return
    picture = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if picture is None:
        raise GeorigInputError("cannot read the exported image", path)
    size = (picture.shape[1], picture.shape[0])
    if size != tuple(camera.image_size):
        raise GeorigInputError(f"is {size[0]}x{size[1]} but the calibration is {camera.image_size[0]}x"
                               f"{camera.image_size[1]}: give the calibration of the exported frames", path)


def observations_from_marks(marks: list[Mark], frames: FrameTable, cameras, marks_path: Path | None = None
                            ) -> dict[str, list[RayObservation]]:
    """Group the marks by point id as observed rays (in the order of the marks file)."""
    grouped: dict[str, list[RayObservation]] = {}
    checked: set[str] = set()
    for mark in marks:
        frame = frames.find(mark.image)
        if frame is None:
            raise GeorigInputError(f"image {mark.image!r} is not in {frames.path.name}", marks_path, line=mark.line)
        camera = _camera_for(frame.camera, cameras)
        if frame.camera not in checked:
            _check_image_size(frames, frame.image, camera)
            checked.add(frame.camera)
        grouped.setdefault(mark.point_id, []).append(
            RayObservation.from_mark(mark.point_id, frame, camera, (mark.u, mark.v), mark.line, marks_path,
                                     mark.sigma_px))
    return grouped


def measure_points(marks: list[Mark], frames: FrameTable, cameras: dict[str, CameraModel] | CameraModel,
                   model: ErrorModel | None = None, plane_height_m: float | None = None,
                   plane_sigma_m: float = 0.0, ground_points: np.ndarray | None = None,
                   ground_sigma_m: float = 0.0, min_angle_deg: float = DEFAULT_MIN_ANGLE_DEG,
                   marks_path: Path | None = None, progress: Progress | None = None,
                   estimate_mark_noise: bool = False) -> list[MeasuredPoint]:
    """One `MeasuredPoint` per point id in `marks`, in the order of first appearance.

    `estimate_mark_noise`: replace the model's `sigma_mark_px` by the estimate of `core.measure.mark_sigma`.
    """
    progress = ensure_progress(progress)
    model = model or ErrorModel()
    grouped = observations_from_marks(marks, frames, cameras, marks_path)
    crs = ProjectedCRS(frames.crs)
    how = "given"
    if estimate_mark_noise:
        sigma, how = estimate_mark_sigma(grouped, model)
        model = replace(model, sigma_mark_px=sigma)
    assumptions = f"{model.describe()} ({how})"
    progress.start(len(grouped), "measuring points")
    points = []
    for point_id, observations in grouped.items():
        point = _measure_one(point_id, observations, model, frames.crs, plane_height_m, plane_sigma_m,
                             ground_points, ground_sigma_m, min_angle_deg)
        point.assumptions = assumptions
        if point.has_position:
            point.lat, point.lon = (float(v) for v in crs.to_geographic(point.X[0], point.X[1]))
        else:
            progress.warn(f"point {point_id}: {point.notes}")
        points.append(point)
        progress.advance()
    return points


def _measure_one(point_id, observations, model, crs, plane_height_m, plane_sigma_m, ground_points,
                 ground_sigma_m, min_angle_deg) -> MeasuredPoint:
    nan3, nan33 = np.full(3, np.nan), np.full((3, 3), np.nan)
    if len(observations) == 1:
        obs = observations[0]
        if ground_points is not None and len(ground_points):
            X, cov, plane = intersect_ground(obs, ground_points, model, ground_sigma_m)
            method, note = "ground", f"single ray, plane {plane.source}"
        elif plane_height_m is not None:
            X, cov = intersect_plane(obs, horizontal_plane(plane_height_m, plane_sigma_m), model)
            method, note = "plane", f"single ray, horizontal plane h={plane_height_m:g} m"
        else:
            return MeasuredPoint(point_id, nan3, nan33, crs, 1, math.nan, "FAILED", "rays",
                                 notes="one mark only: give a plane height or ground points, or mark it again")
        if not np.all(np.isfinite(X)):
            return MeasuredPoint(point_id, nan3, nan33, crs, 1, math.nan, "FAILED", method,
                                 notes=f"the ray of {obs.frame.image} does not meet the plane in front of the camera")
        return MeasuredPoint(point_id, X, cov, crs, 1, 0.0, "SINGLE_RAY", method, notes=note)
    result = intersect_rays(observations, model)
    rejected = [o.frame.image for o in result.rejected]
    if not result.ok:
        return MeasuredPoint(point_id, nan3, nan33, crs, len(observations), math.nan, "FAILED", "rays",
                             rejected_images=rejected, notes=result.failure)
    status, notes = "OK", []
    if rejected:
        notes.append(f"rejected {len(rejected)} inconsistent mark(s)")
    if result.dof > 0 and result.chi2 > chi2.ppf(REJECT_PROBABILITY, result.dof):
        status = "INCONSISTENT"
        notes.append(f"rays disagree: chi2 {result.chi2:.1f} with {result.dof} dof")
    if result.angle_spread_deg < min_angle_deg:
        status = "NARROW_ANGLE" if status == "OK" else status
        notes.append(f"viewing angles span {result.angle_spread_deg:.1f} deg < {min_angle_deg:g} deg: weak "
                     "along the line of sight; mark it in frames further apart")
    return MeasuredPoint(point_id, result.X, result.cov, crs, len(result.used), result.angle_spread_deg, status,
                         "rays", result.chi2, result.dof, rejected, "; ".join(notes))
