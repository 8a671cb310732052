"""The exported frames (`frames.csv`, read by `core.records.frames_csv`) as camera poses with their 1-sigma uncertainties.

Columns are read by name (CONVENTIONS.md, "Export"): the camera centre is `easting, northing, height_m` in the
CRS named by `crs`, the attitude is Pix4D omega/phi/kappa in that CRS (`R_world_camera_from_opk`), the GNSS 1-sigma
is `sigma_h_m` / `sigma_v_m`. The optional columns `sigma_attitude_deg` (1-sigma of each camera axis, per
frame) and `sigma_time_s` (1-sigma of the clock offset of the frame's video) are used when present; otherwise
the defaults of `core.measure.errors.ErrorModel` apply and the reader records that it used them.

The camera velocity (m/s, world) of each frame is estimated from the neighbouring frames of the same video
(central differences of the camera centre over UTC); a time-sync error moves a frame along that vector.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.geo.rotations import R_world_camera_from_opk
from core.records.frames_csv import FrameRecord, read_frames_csv

REQUIRED_COLUMNS = ("image", "easting", "northing", "height_m", "crs", "omega_deg", "phi_deg", "kappa_deg",
                    "sigma_h_m", "sigma_v_m")


@dataclass
class FramePose:
    """One exported frame: where its camera was and how well that is known."""

    image: str                # as written in frames.csv (a file name, maybe with folders)
    camera: str               # rig camera name ("" if the column is absent)
    video: str                # source video ("" if absent): frames of one video share a clock offset
    t_utc: float              # POSIX seconds, NaN if the `utc` column is absent
    C_world: np.ndarray       # (3,) camera centre E, N, h (m) in `crs`
    R_world_camera: np.ndarray    # (3, 3) OpenCV camera axes to world E, N, U
    sigma_h_m: float          # GNSS horizontal 1-sigma (each of E and N), m
    sigma_v_m: float          # GNSS vertical 1-sigma, m
    sigma_attitude_deg: float  # NaN: not in the file (the error model's default applies)
    sigma_time_s: float       # NaN: not in the file
    velocity_world: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m/s, E, N, U
    line: int = 0             # 1-based line in frames.csv
    frame_index: int = -1     # the frame's index in its video (-1 if the column is absent)
    # A pose solved on its own (PnP): the 6x6 covariance of (C_world (m), small rotation theta in camera axes
    # (rad), `R_world_camera' = R_world_camera @ Exp(theta)`). When set it replaces the GNSS / attitude / sync / rig
    # error model for this frame, and the frame shares no error with any other.
    pose_cov6: np.ndarray | None = None


@dataclass
class FrameTable:
    path: Path
    crs: str
    frames: list[FramePose]
    by_image: dict[str, FramePose]

    def find(self, image: str) -> FramePose | None:
        """The frame named `image`: exact match first, else by file name without folders (if unique)."""
        hit = self.by_image.get(image)
        if hit is None:
            hit = self.by_image.get(Path(image).name)
        return hit


def frame_table(records: list[FrameRecord], path: Path) -> FrameTable:
    """The frames of a frames.csv (`core.records.frames_csv` rows) as camera poses with their sigmas."""
    frames: list[FramePose] = []
    crs_names: set[str] = set()
    for row in records:
        crs_names.add(row.crs)
        sigma_h, sigma_v = row.sigma_h_m, row.sigma_v_m
        if not (np.isfinite(sigma_h) and np.isfinite(sigma_v)) or sigma_h < 0 or sigma_v < 0:
            raise GeorigInputError("sigma_h_m / sigma_v_m must be non-negative numbers", path, line=row.line)
        frames.append(FramePose(
            image=row.image, camera=row.camera, video=row.video, t_utc=row.utc_s,
            C_world=np.array([row.easting, row.northing, row.height_m]),
            R_world_camera=R_world_camera_from_opk(row.omega_deg, row.phi_deg, row.kappa_deg), sigma_h_m=sigma_h,
            sigma_v_m=sigma_v, sigma_attitude_deg=row.sigma_attitude_deg, sigma_time_s=row.sigma_time_s,
            line=row.line, frame_index=row.frame_index))
    crs_names.discard("")
    if len(crs_names) != 1:
        raise GeorigInputError(f"frames.csv must use one CRS (found {sorted(crs_names) or 'none'})", path)
    _estimate_velocities(frames)
    by_image = {frame.image: frame for frame in frames}
    by_name: dict[str, list[FramePose]] = {}
    for frame in frames:
        by_name.setdefault(Path(frame.image).name, []).append(frame)
    for name, hits in by_name.items():
        if name not in by_image and len(hits) == 1:  # a bare file name finds a frame only when it is unique
            by_image[name] = hits[0]
    return FrameTable(path=path, crs=crs_names.pop(), frames=frames, by_image=by_image)


def read_frame_table(path: str | Path) -> FrameTable:
    """Read `frames.csv` (`core.records.frames_csv`) as a `FrameTable`. Bad rows name their line."""
    path = Path(path)
    return frame_table(read_frames_csv(path, required=REQUIRED_COLUMNS), path)


def _estimate_velocities(frames: list[FramePose]) -> None:
    """Camera velocity per frame from the frames of the same (video, camera), by central differences."""
    groups: dict[tuple[str, str], list[FramePose]] = {}
    for frame in frames:
        if np.isfinite(frame.t_utc):
            groups.setdefault((frame.video, frame.camera), []).append(frame)
    for members in groups.values():
        members.sort(key=lambda f: f.t_utc)
        if len(members) < 2:
            continue
        t = np.array([f.t_utc for f in members])
        C = np.array([f.C_world for f in members])
        for index, frame in enumerate(members):
            lo, hi = max(index - 1, 0), min(index + 1, len(members) - 1)
            dt = t[hi] - t[lo]
            if dt > 0:
                frame.velocity_world = (C[hi] - C[lo]) / dt
