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

    def count(self, status: str) -> int:
        return sum(1 for m in self.marks if m.status == status)

    def prediction_error_px(self) -> tuple[float, float]:
        """(median, 90th percentile) of |found - predicted| over the accepted marks of points with coordinates."""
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
        return text


class FrameImages:
    """Views of the frames of one video in time order, images read on demand (gray) from next to frames.csv."""

    def __init__(self, table: FrameTable, frames: list[FramePose], camera: CameraModel):
        self.table, self.frames, self.camera = table, frames, camera
        self._load = lru_cache(maxsize=64)(self._read)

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
        return View(image, self.camera, frame.C_world, frame.R_world_cv)

    @property
    def names(self) -> list[str]:
        return [f.image for f in self.frames]

    @property
    def times(self) -> list[float]:
        return [f.t_utc for f in self.frames]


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
    (the GCPs and check points); `videos`: video name (frames.csv's `video` column) -> path of the clip."""
    from core.marks.tracking import TrackSeed, track_points

    options = options or PropagationOptions()
    progress = ensure_progress(progress)
    points_world = points_world or {}
    videos = videos or {}
    result = PropagationResult([])
    seen: set[str] = set()
    to_track: dict[tuple[str, str], list] = {}
    progress.start(len(seeds), "propagating marks")
    for seed in seeds:
        if seed.point_id in seen:
            raise GeorigInputError(f"point {seed.point_id!r} has more than one seed mark (give one per point)",
                                   seeds_path, line=seed.line)
        seen.add(seed.point_id)
        frame = table.find(seed.image)
        if frame is None:
            raise GeorigInputError(f"image {seed.image!r} is not in {table.path.name}", seeds_path, line=seed.line)
        frames = _video_frames(table, frame)
        images = FrameImages(table, frames, camera)
        index = frames.index(frame)
        w, h = camera.image_size
        if not (0 <= seed.u <= w - 1 and 0 <= seed.v <= h - 1):
            raise GeorigInputError(f"seed of {seed.point_id!r} at ({seed.u:.1f}, {seed.v:.1f}) is outside the "
                                   f"{w}x{h} image", seeds_path, line=seed.line)
        if seed.point_id in points_world:
            marks, report = propagate_with_coordinates(seed.point_id, np.asarray(points_world[seed.point_id]),
                                                       index, (seed.u, seed.v), images, images.names, images.times,
                                                       options, progress)
        else:
            group = to_track.setdefault((frame.video, frame.camera), [images, frames])
            group.append(TrackSeed(seed.point_id, index, (seed.u, seed.v)))
            continue
        result.marks.extend(marks)
        result.reports[seed.point_id] = report
        progress.advance()
    for (video_name, _), (images, frames, *track_seeds) in to_track.items():
        video = videos.get(video_name)
        if video is None:
            result.warnings.append(f"video {video_name!r} not given: points without coordinates tracked between "
                                   "the exported frames only")
        result.marks.extend(track_points(track_seeds, images, frames, video, options, result.reports, progress))
        for _ in track_seeds:
            progress.advance()
    return result
