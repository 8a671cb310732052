"""The control-point panel's state without Qt: the camera, the GCPs, and each image's pose from its marks.

Poses are solved by `core.pose.pnp.solve_image_pose` from the marks of *control* points; an edit re-solves only
the images whose marks it changed (a few ms each), so the residuals the user sees are always those of the marks
on screen. Marks of *check* points never enter a pose: their residual is the independent reprojection error.
Pixels are distorted image coordinates; metres are at the GCP's distance from the camera.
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
    check_ids: set[str] = field(default_factory=set)
    check_residuals: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # image -> id -> (du, dv) px
    _solved_marks: dict[str, tuple] = field(default_factory=dict)   # image -> the marks its pose was solved from

    @classmethod
    def from_project(cls, project: Project) -> "ControlPointBook":
        """Load the calibration and GCPs the project names; problems are kept as messages, not raised."""
        cp = project.control_points
        book = cls(check_ids=set(cp.check_ids))
        if cp.calibration is not None:
            try:
                book.camera = CameraModel.load(cp.calibration)
            except GeorigInputError as exc:
                book.load_errors.append(exc.one_line())
        if cp.gcps is not None:
            try:
                book.gcps = read_gcps(cp.gcps, cp.crs or None, cp.gcp_datum or None)
                check_gcp_crs(book.gcps, project)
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
        """Re-solve one image from its current marks of control points."""
        state = self.images.setdefault(image, ImageState(image, None))
        all_marks = project.marks_in(image)
        self._solved_marks[image] = tuple(all_marks)
        marks = [m for m in all_marks if m.point_id not in self.check_ids]
        state.pose, state.problem = None, ""
        self.check_residuals.pop(image, None)
        if self.camera is None or self.gcps is None:
            state.problem = "needs a calibration and a GCP file"
        elif len(marks) < 4:
            state.problem = f"{len(marks)} of at least 4 marks of control points"
        else:
            try:
                state.pose = solve_image_pose(self.camera, self.gcps.points,
                                              [(m.point_id, m.u, m.v) for m in marks], image=image)
            except GeorigInputError as exc:
                state.problem = exc.message
            else:
                if state.pose.status != POSE_OK:
                    state.problem = state.pose.message
                self._check_residuals(image, [m for m in all_marks if m.point_id in self.check_ids])
        return state

    def _check_residuals(self, image: str, marks) -> None:
        state = self.images[image]
        known = [m for m in marks if m.point_id in self.gcps.points]
        if state.pose is None or not known:
            return
        X = self.gcps.array([m.point_id for m in known])
        uv = self.camera.project_world(X, state.pose.R_camera_world, state.pose.position)
        self.check_residuals[image] = {m.point_id: np.array([m.u, m.v]) - p for m, p in zip(known, uv)}

    def solve_all(self, project: Project) -> None:
        for name in self.images:
            self.solve(project, name)

    def solve_changed(self, project: Project) -> list[str]:
        """Re-solve only the images whose marks differ from those their pose was solved from (an edit, an
        undo); returns their names."""
        changed = []
        for name in list(self.images) + [m.image for m in project.control_points.marks if m.image not in self.images]:
            if tuple(project.marks_in(name)) != self._solved_marks.get(name, ()):
                self.solve(project, name)
                changed.append(name)
        return changed

    def residual_m(self, image: str, gcp_id: str, residual_px: float | None) -> float | None:
        """A pixel residual as metres across the line of sight at the GCP's distance (px x range / f)."""
        state = self.images.get(image)
        if residual_px is None or state is None or state.pose is None or self.gcps is None or \
                gcp_id not in self.gcps.points or not np.isfinite(residual_px):
            return None
        distance = float(np.linalg.norm(self.gcps.points[gcp_id] - state.pose.position))
        return float(residual_px) * distance / float(np.sqrt(self.camera.fx * self.camera.fy))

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


def check_gcp_crs(gcps: GcpSet, project: Project) -> None:
    """Say at once when the CRS picked for the GCPs cannot be theirs: points far from the survey's trajectory in
    it (`core.pose.rig_solve`'s rule; a GCP file read in the wrong CRS loaded silently, and only the rig solve said
    so, much later). A geographic or unknown CRS for an easting/northing file is refused by `read_gcps`."""
    from core.geo.crs import ProjectedCRS
    from core.pose.rig_solve import check_gcps_near_trajectory
    from core.trajectory_input import read_trajectory

    if gcps.crs is None:
        return
    crs = ProjectedCRS(gcps.crs)   # read_gcps has refused an unknown or geographic one
    if project.trajectory.path is None:
        return
    try:
        trajectory = read_trajectory(project.trajectory.path, gnss_time=project.trajectory.gnss_time)
    except GeorigInputError:
        return   # the trajectory's own problem is shown where it is read
    try:
        check_gcps_near_trajectory(gcps, trajectory, crs)
    except GeorigInputError as exc:
        raise GeorigInputError(exc.message.replace("wrong --crs", "wrong CRS picked for the file"),
                               gcps.source) from None


def marks_from_csv(path: Path) -> list[Mark]:
    """Read a marks CSV (`image,id,u,v`) into project marks."""
    from core.records.marks import read_marks

    return read_marks(path)


def choose_frames(export_dir: Path, mode: str, count: int, calibration: Path | None, gcps: Path | None,
                  crs: str, gcp_datum: str = "", progress=None) -> list[Path]:
    """Frames of an export to click: every `count`-th (`mode` "every"), or those where at least `count` GCPs
    should be in view by the exported poses (`mode` "gcps", needs the calibration and the GCP file)."""
    from core.measure.frames import read_frame_table
    from core.pose.frame_choice import every_nth, frames_seeing_gcps

    table = read_frame_table(export_dir / "frames.csv")
    if mode == "every":
        names = every_nth(table, count)
    else:
        if calibration is None or gcps is None:
            raise GeorigInputError("choosing frames by the GCPs in view needs the calibration and the GCP file")
        names = frames_seeing_gcps(table, CameraModel.load(calibration), read_gcps(gcps, crs or table.crs or None, gcp_datum or None), min_points=count)
    if not names:
        raise GeorigInputError("no frame of this export qualifies: lower the number", export_dir / "frames.csv")
    return [export_dir / name for name in names]


@dataclass
class StripFrame:
    """A frame that should see the selected GCP: its name, the predicted pixel, a crop around it (BGR)."""

    image: str
    uv: np.ndarray
    crop: np.ndarray | None


STRIP_CROP_PX = 96      # half size of the crop around the predicted position
STRIP_MAX_FRAMES = 24


def gcp_strip(images: list[Path], calibration: Path, gcps: Path, crs: str, gcp_datum: str, gcp_id: str,
              progress=None) -> list[StripFrame]:
    """The project's frames (of an export, with frames.csv beside them) where GCP `gcp_id` should appear by
    the exported poses, each with a crop of the frame around the predicted position (a cross drawn on it)."""
    import cv2

    from core.measure.frames import FramePose, FrameTable, read_frame_table
    from core.pose.frame_choice import frames_seeing

    folders = sorted({p.parent for p in images if (p.parent / "frames.csv").is_file()})
    if not folders:
        return []
    camera = CameraModel.load(calibration)
    wanted = {p.name: p for p in images}
    strip: list[StripFrame] = []
    for folder in folders:
        table = read_frame_table(folder / "frames.csv")
        points = read_gcps(gcps, crs or table.crs or None, gcp_datum or None)
        if gcp_id not in points.points:
            return []
        ours: list[FramePose] = [f for f in table.frames if Path(f.image).name in wanted]
        subset = FrameTable(path=table.path, crs=table.crs, frames=ours, by_image={f.image: f for f in ours})
        for image, uv in frames_seeing(subset, camera, points, gcp_id)[:STRIP_MAX_FRAMES]:
            pixels = cv2.imread(str(folder / image), cv2.IMREAD_COLOR)
            crop = None
            if pixels is not None:
                u, v = int(round(uv[0])), int(round(uv[1]))
                r = STRIP_CROP_PX
                padded = cv2.copyMakeBorder(pixels, r, r, r, r, cv2.BORDER_CONSTANT, value=(40, 40, 40))
                crop = padded[v:v + 2 * r, u:u + 2 * r].copy()
                cv2.drawMarker(crop, (r, r), (0, 210, 255), cv2.MARKER_CROSS, 18, 1, cv2.LINE_AA)
            strip.append(StripFrame(Path(image).name, uv, crop))
    return strip
