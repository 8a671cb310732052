"""`propagate_marks`: from one seed mark per point, proposals in the other exported frames of the seed's video.

Points with coordinates (in the GCP file) are predicted from the poses (`core.marks.with_coordinates`); points
without are tracked through the video (`core.marks.tracking`), or, without the video, from exported frame to
exported frame. Frames come from frames.csv (`core.measure.frames`: pose from the export's position and
omega/phi/kappa), images are the exported JPEGs named there, relative to its folder.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from core.camera import CameraModel
from core.errors import GeorigInputError
from core.marks.records import ACCEPTED, NEEDS_REVIEW, REJECTED, ProposedMark
from core.marks.pose_correction import PoseCorrection, fit_pose_correction
from core.marks.template import View
from core.marks.with_coordinates import PointReport, PropagationOptions, propagate_with_coordinates
from core.measure.frames import FramePose, FrameTable
from core.progress import Progress, ensure_progress


@dataclass(frozen=True)
class Seed:
    """The one mark a person placed: point `point_id` at distorted pixel (u, v) of `image`."""

    image: str
    point_id: str
    u: float
    v: float
    line: int | None = None


@dataclass
class PropagationResult:
    marks: list[ProposedMark]
    reports: dict[str, PointReport] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    corrections: dict[str, PoseCorrection] = field(default_factory=dict)   # per video

    def count(self, status: str) -> int:
        return sum(1 for m in self.marks if m.status == status)

    def prediction_error_px(self) -> tuple[float, float]:
        """(median, 90th percentile) of |found - predicted from frames.csv| (px) over the accepted marks of the
        points with coordinates: the prediction's own error (pose, rig, clock), measured."""
        values = [v for r in self.reports.values() for v in r.prediction_offsets_px]
        if not values:
            return math.nan, math.nan
        return float(np.median(values)), float(np.percentile(values, 90))

    def summary(self) -> str:
        points = len({m.point_id for m in self.marks})
        text = (f"{points} point(s): {self.count(ACCEPTED)} accepted, {self.count(NEEDS_REVIEW)} to review, "
                f"{self.count(REJECTED)} rejected marks")
        median, p90 = self.prediction_error_px()
        if math.isfinite(median):
            text += f"; prediction error {median:.1f} px median, {p90:.1f} px p90 (measured)"
        for video, correction in self.corrections.items():
            text += f"; {video or 'video'}: {correction.describe()}"
        return text


IMAGE_CACHE = 160   # decoded exported frames kept (gray; 1.2 MB each at 1280x960): a 20 s clip at 6 fps and more


class FrameImages:
    """Views of the frames of one video in time order, images read on demand (gray) from next to frames.csv."""

    def __init__(self, table: FrameTable, frames: list[FramePose], camera: CameraModel):
        self.table, self.frames, self.camera = table, frames, camera
        self.correction = PoseCorrection()   # applied to every frame's pose (core.marks.pose_correction)
        self._load = lru_cache(maxsize=IMAGE_CACHE)(self._read)

    def _read(self, index: int) -> np.ndarray:
        path = self.table.path.parent / self.frames[index].image
        if not path.is_file():
            raise GeorigInputError("exported image not found (images are read relative to frames.csv)", path)
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise GeorigInputError("cannot read the exported image", path)
        if (image.shape[1], image.shape[0]) != tuple(self.camera.image_size):
            raise GeorigInputError(f"is {image.shape[1]}x{image.shape[0]} but the calibration is "
                                   f"{self.camera.image_size[0]}x{self.camera.image_size[1]}", path)
        return image

    def __call__(self, index: int, header_only: bool = False) -> View:
        frame = self.frames[index]
        image = None if header_only else self._load(index)
        return View(image, self.camera, *self.correction.apply(frame.C_world, frame.R_world_camera))

    @property
    def names(self) -> list[str]:
        return [f.image for f in self.frames]

    @property
    def times(self) -> list[float]:
        return [f.t_utc for f in self.frames]


def find_videos(table: FrameTable, given=()) -> dict[str, Path]:
    """Video name (frames.csv's `video` column) -> clip: the clips `given` (by file name), else a file of that
    name beside frames.csv or one folder up (an export folder inside the survey folder)."""
    videos = {}
    for text in given:
        path = Path(text)
        if not path.is_file():
            raise GeorigInputError("video not found", path)
        videos[path.name] = path
    folder = Path(table.path).resolve().parent
    for name in sorted({f.video for f in table.frames if f.video} - set(videos)):
        for candidate in (folder / name, folder.parent / name):
            if candidate.is_file():
                videos[name] = candidate
                break
    return videos


def seeds_from_marks(marks) -> list[Seed]:
    """Seeds from marks (`core.records.marks.Mark`), in file order."""
    return [Seed(m.image, m.point_id, m.u, m.v, m.line) for m in marks]


def _video_frames(table: FrameTable, seed_frame: FramePose) -> list[FramePose]:
    same = [f for f in table.frames if f.video == seed_frame.video and f.camera == seed_frame.camera]
    return sorted(same, key=lambda f: (f.t_utc if math.isfinite(f.t_utc) else f.frame_index, f.frame_index))


def propagate_marks(table: FrameTable, camera: CameraModel, seeds: list[Seed], points_world: dict | None = None,
                    videos: dict[str, Path] | None = None, options: PropagationOptions | None = None,
                    progress: Progress | None = None, seeds_path: Path | None = None) -> PropagationResult:
    """Proposals for every seed (see the module docstring). `points_world`: id -> (E, N, h) in frames.csv's CRS
    (the GCPs and check points); `videos`: video name (frames.csv's `video` column) -> path of the clip.

    Points with coordinates are propagated with the pose correction fitted to their seeds, then again with the one
    fitted to every mark accepted in that first pass when it moves a prediction by more than `REPROPAGATE_PX`
    (`core.marks.pose_correction`)."""
    from core.marks.tracking import TrackSeed, track_points, tracking_work

    options = options or PropagationOptions()
    progress = ensure_progress(progress)
    points_world = points_world or {}
    videos = videos or {}
    result = PropagationResult([])
    groups: dict[tuple[str, str], dict] = {}
    seen: set[str] = set()
    for seed in seeds:
        if seed.point_id in seen:
            raise GeorigInputError(f"point {seed.point_id!r} has more than one seed mark (give one per point)",
                                   seeds_path, line=seed.line)
        seen.add(seed.point_id)
        frame = table.find(seed.image)
        if frame is None:
            raise GeorigInputError(f"image {seed.image!r} is not in {table.path.name}", seeds_path, line=seed.line)
        w, h = camera.image_size
        if not (0 <= seed.u <= w - 1 and 0 <= seed.v <= h - 1):
            raise GeorigInputError(f"seed of {seed.point_id!r} at ({seed.u:.1f}, {seed.v:.1f}) is outside the "
                                   f"{w}x{h} image", seeds_path, line=seed.line)
        key = (frame.video, frame.camera)
        if key not in groups:
            frames = _video_frames(table, frame)
            groups[key] = {"frames": frames, "known": [], "track": []}
        group = groups[key]
        index = group["frames"].index(frame)
        if seed.point_id in points_world:
            group["known"].append((seed, index, np.asarray(points_world[seed.point_id], dtype=np.float64)))
        else:
            group["track"].append(TrackSeed(seed.point_id, index, (seed.u, seed.v)))
    total = sum(2 * len(g["known"]) + (tracking_work(g["frames"], videos.get(key[0])) if g["track"] else 0)
                for key, g in groups.items())
    progress.start(total, "propagating marks")
    for (video_name, _), group in groups.items():
        frames = group["frames"]
        if group["known"]:
            images = FrameImages(table, frames, camera)
            images.correction = fit_pose_correction(
                [(frames[i].C_world, frames[i].R_world_camera, X, np.array([s.u, s.v])) for s, i, X in group["known"]],
                camera)
            marks = _propagate_known(group["known"], images, options, progress)
            accepted = [(frames[images.names.index(m.image)], m) for m in marks if m.accepted]
            X_of = {s.point_id: X for s, _, X in group["known"]}
            refit = fit_pose_correction(
                [(f.C_world, f.R_world_camera, X_of[m.point_id], np.array([m.u, m.v])) for f, m in accepted], camera)
            if _moves_predictions(images.correction, refit, accepted, X_of, camera):
                images.correction = refit
                marks = _propagate_known(group["known"], images, options, progress)
            else:
                images.correction = refit
                progress.advance(len(group["known"]))
            result.corrections[video_name] = images.correction
            result.marks.extend(marks)
            for seed, _, X in group["known"]:
                result.reports[seed.point_id] = _prediction_report(seed.point_id, X, marks, images)
        if group["track"]:
            video = videos.get(video_name)
            if video is None:
                result.warnings.append(f"video {video_name!r} not given: points without coordinates tracked "
                                       "between the exported frames only")
            images = FrameImages(table, frames, camera)
            result.marks.extend(track_points(group["track"], images, frames, video, options, result.reports,
                                             progress))
    order = {seed.point_id: k for k, seed in enumerate(seeds)}
    result.marks.sort(key=lambda m: (order[m.point_id], m.frame_time_s))   # per point in the seeds' order, by time
    return result


REPROPAGATE_PX = 0.5   # a refitted pose correction moving a prediction by more than this is worth a second pass


def _moves_predictions(before: PoseCorrection, after: PoseCorrection, accepted, X_of, camera) -> bool:
    """True if the refitted correction moves the prediction of some accepted mark by more than REPROPAGATE_PX."""
    for frame, mark in accepted:
        X = X_of[mark.point_id][None]
        uv = [camera.project_world(X, R.T, C)[0] for C, R in (before.apply(frame.C_world, frame.R_world_camera),
                                                              after.apply(frame.C_world, frame.R_world_camera))]
        if float(np.hypot(*(uv[0] - uv[1]))) > REPROPAGATE_PX:
            return True
    return False


def _propagate_known(known, images: FrameImages, options, progress) -> list[ProposedMark]:
    marks = []
    for seed, index, X in known:
        point_marks = propagate_with_coordinates(seed.point_id, X, index, (seed.u, seed.v), images, images.names,
                                                    images.times, options, progress)
        marks.extend(point_marks)
        progress.advance()
    return marks


def _prediction_report(point_id: str, X: np.ndarray, marks: list[ProposedMark], images: FrameImages) -> PointReport:
    """|accepted mark - projection through the pose of frames.csv| of one point (px): the prediction's error."""
    report = PointReport(point_id)
    names = images.names
    for mark in marks:
        if mark.point_id != point_id or not mark.accepted:
            continue
        frame = images.frames[names.index(mark.image)]
        predicted = images.camera.project_world(X[None], frame.R_world_camera.T, frame.C_world)[0]
        report.prediction_offsets_px.append(float(np.hypot(mark.u - predicted[0], mark.v - predicted[1])))
    return report
