"""The control-point panel's state without Qt: the camera, the GCPs, and each image's pose from its marks.

Poses are solved by `core.pose.pnp.solve_image_pose` whenever an image's marks change (a few ms), so the
residuals the user sees are always those of the marks on screen. Pixels are distorted image coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.pose.batch import point_health
from core.pose.gcps import GcpSet, read_gcps
from core.pose.pnp import POSE_OK, ImagePose, solve_image_pose
from core.project import Mark, Project


HINT_RANGE_M = 50.0  # farther GCPs are a few pixels wide: no hint for them


@dataclass
class ImageState:
    """One image: its pose if the marks support one, else why not."""

    name: str
    path: Path | None
    pose: ImagePose | None = None
    problem: str = ""


@dataclass
class ControlPointBook:
    camera: CameraModel | None = None
    gcps: GcpSet | None = None
    images: dict[str, ImageState] = field(default_factory=dict)
    load_errors: list[str] = field(default_factory=list)

    @classmethod
    def from_project(cls, project: Project) -> "ControlPointBook":
        """Load the calibration and GCPs the project names; problems are kept as messages, not raised."""
        cp = project.control_points
        book = cls()
        if cp.calibration is not None:
            try:
                book.camera = CameraModel.load(cp.calibration)
            except GeorigInputError as exc:
                book.load_errors.append(exc.one_line())
        if cp.gcps is not None:
            try:
                book.gcps = read_gcps(cp.gcps, cp.crs or None)
            except GeorigInputError as exc:
                book.load_errors.append(exc.one_line())
        for path in cp.images:
            book.images[path.name] = ImageState(path.name, path)
        for mark in cp.marks:
            book.images.setdefault(mark.image, ImageState(mark.image, None))
        book.solve_all(project)
        return book

    @property
    def names(self) -> list[str]:
        return list(self.images)

    def gcp_ids(self) -> list[str]:
        return list(self.gcps.points) if self.gcps is not None else []

    def solve(self, project: Project, image: str) -> ImageState:
        """Re-solve one image from its current marks."""
        state = self.images.setdefault(image, ImageState(image, None))
        marks = project.marks_in(image)
        state.pose, state.problem = None, ""
        if self.camera is None or self.gcps is None:
            state.problem = "needs a calibration and a GCP file"
        elif len(marks) < 4:
            state.problem = f"{len(marks)} of at least 4 marks"
        else:
            try:
                state.pose = solve_image_pose(self.camera, self.gcps.points,
                                              [(m.point_id, m.u, m.v) for m in marks], image=image)
            except GeorigInputError as exc:
                state.problem = exc.message
            else:
                if state.pose.status != POSE_OK:
                    state.problem = state.pose.message
        return state

    def solve_all(self, project: Project) -> None:
        for name in self.images:
            self.solve(project, name)

    def solved_poses(self) -> list[ImagePose]:
        return [s.pose for s in self.images.values() if s.pose is not None and s.pose.status == POSE_OK]

    def health(self) -> list[dict]:
        """The paper's Fig. 3 table: per point observations, mean and RMS error (px), status."""
        return point_health(self.solved_poses())

    def predicted_pixels(self, image: str, max_range_m: float = HINT_RANGE_M) -> dict[str, np.ndarray]:
        """Where each GCP nearer than `max_range_m` projects in `image` under its pose (a hint for placing the
        next mark), for those inside the image."""
        state = self.images.get(image)
        if state is None or state.pose is None or self.camera is None or self.gcps is None:
            return {}
        ids = self.gcp_ids()
        X = self.gcps.array(ids)
        uv = self.camera.project_world(X, state.pose.R_camera_world, state.pose.position)
        distance = np.linalg.norm(X - state.pose.position, axis=1)
        w, h = self.camera.image_size
        return {i: p for i, p, d in zip(ids, uv, distance)
                if d < max_range_m and np.all(np.isfinite(p)) and -0.5 <= p[0] < w - 0.5 and -0.5 <= p[1] < h - 0.5}


def marks_from_csv(path: Path) -> list[Mark]:
    """Read a marks CSV (`image,id,u,v`) into project marks."""
    from core.records.marks import read_marks

    return read_marks(path)
