"""PnP over every marked image of a marks file, and the per-point health table of the paper (Figure 3)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.pose.gcps import GcpSet
from core.records.marks import Mark
from core.pose.pnp import POSE_OK, STATUS_OUTLIER, ImagePose, solve_image_pose
from core.progress import Progress, ensure_progress

HEALTH_OK = "OK"
HEALTH_CHECK = "CHECK"       # flagged as a blunder in some of the images that see it
HEALTH_OUTLIER = "OUTLIER"   # flagged in every image that sees it: the survey coordinate is suspect


@dataclass
class PoseSolution:
    """Poses of the images that solved, the images that did not (with why), and the per-point health table."""

    images: list[ImagePose]
    rejected: list[dict] = field(default_factory=list)   # {"image", "reason"}
    points: list[dict] = field(default_factory=list)     # {"id", "observations", "mean_error_px", ...}
    warnings: list[str] = field(default_factory=list)


def point_health(poses: list[ImagePose]) -> list[dict]:
    """Per control point over the solved images: observations, mean and RMS residual (px), outliers, status."""
    residuals: dict[str, list[float]] = {}
    flags: dict[str, int] = {}
    for pose in poses:
        for point in pose.points:
            residuals.setdefault(point.id, []).append(point.residual_px)
            flags[point.id] = flags.get(point.id, 0) + (point.status == STATUS_OUTLIER)
    table = []
    for point_id in sorted(residuals, key=_natural_key):
        values = np.array(residuals[point_id])
        n_flagged = flags[point_id]
        status = HEALTH_OK if n_flagged == 0 else HEALTH_OUTLIER if n_flagged == len(values) else HEALTH_CHECK
        table.append({"id": point_id, "observations": int(len(values)),
                      "mean_error_px": round(float(values.mean()), 4),
                      "rms_error_px": round(float(math.sqrt(np.mean(values ** 2))), 4),
                      "outliers": int(n_flagged), "status": status})
    return table


def _natural_key(text: str):
    import re
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", text)]


def solve_poses(camera: CameraModel, gcps: GcpSet, marks_by_image: dict[str, list[Mark]],
                progress: Progress | None = None, skip_bad: bool = False,
                marks_source: str | Path | None = None) -> PoseSolution:
    """Solve every image of `marks_by_image`.

    An image that cannot be solved (fewer than 4 known points, degenerate geometry) raises its
    `GeorigInputError` naming `marks_source` and the line of the image's first mark, unless `skip_bad`: then
    it is listed in `rejected` with a warning. Images whose pose
    fails the RMSE or chirality check are always listed in `rejected` (with a warning), not raised.
    """
    progress = ensure_progress(progress)
    progress.start(len(marks_by_image), "PnP")
    solution = PoseSolution(images=[])

    def warn(text: str) -> None:
        solution.warnings.append(text)
        progress.warn(text)

    for image, marks in marks_by_image.items():
        try:
            pose = solve_image_pose(camera, gcps.points, marks, image=image)
        except GeorigInputError as exc:
            if not skip_bad:
                first_line = next((m.line for m in marks if getattr(m, "line", None)), None)
                raise GeorigInputError(exc.message, exc.path or marks_source, exc.line or first_line,
                                       exc.frame) from None
            solution.rejected.append({"image": image, "reason": exc.message})
            warn(f"{exc.message}; image skipped")
            progress.advance()
            continue
        for text in pose.warnings:
            warn(text)
        if pose.status == POSE_OK:
            solution.images.append(pose)
        else:
            solution.rejected.append({"image": image, "reason": pose.message})
            warn(f"image {image}: pose rejected: {pose.message}")
        progress.advance()
    solution.points = point_health(solution.images)
    return solution
