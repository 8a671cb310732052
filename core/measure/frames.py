"""The exported frames (`frames.csv`) as camera poses with their 1-sigma uncertainties.

Columns are read by name (CONVENTIONS.md, "Export"): the camera centre is `easting, northing, height_m` in the
CRS named by `crs`, the attitude is Pix4D omega/phi/kappa in that CRS (`R_world_cv_from_opk`), the GNSS 1-sigma
is `sigma_h_m` / `sigma_v_m`. The optional columns `sigma_attitude_deg` (1-sigma of each camera axis, per
frame) and `sigma_time_s` (1-sigma of the clock offset of the frame's video) are used when present; otherwise
the defaults of `core.measure.errors.ErrorModel` apply and the reader records that it used them.

The camera velocity (m/s, world) of each frame is estimated from the neighbouring frames of the same video
(central differences of the camera centre over UTC); a time-sync error moves a frame along that vector.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.geo.rotations import R_world_cv_from_opk
from core.timing.utc import parse_iso_utc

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
    R_world_cv: np.ndarray    # (3, 3) OpenCV camera axes to world E, N, U
    sigma_h_m: float          # GNSS horizontal 1-sigma (each of E and N), m
    sigma_v_m: float          # GNSS vertical 1-sigma, m
    sigma_attitude_deg: float  # NaN: not in the file (the error model's default applies)
    sigma_time_s: float       # NaN: not in the file
    velocity_world: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m/s, E, N, U
    line: int = 0             # 1-based line in frames.csv
    frame_index: int = -1     # the frame's index in its video (-1 if the column is absent)
    # A pose solved on its own (PnP): the 6x6 covariance of (C_world (m), small rotation theta in camera axes
    # (rad), `R_world_cv' = R_world_cv @ Exp(theta)`). When set it replaces the GNSS / attitude / sync / rig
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


def _float(row: dict, name: str, path: Path, line: int, default: float | None = None) -> float:
    text = (row.get(name) or "").strip()
    if text == "":
        if default is not None:
            return default
        raise GeorigInputError(f"column {name!r} is empty", path, line=line)
    try:
        return float(text)
    except ValueError:
        raise GeorigInputError(f"column {name!r} is not a number: {text!r}", path, line=line) from None


def _utc(text: str, path: Path, line: int) -> float:
    """The ISO `utc` column (NaN when empty)."""
    return parse_iso_utc(text, path, line) if (text or "").strip() else math.nan


def _frame_time(row: dict, path: Path, line: int) -> float:
    """UTC POSIX seconds: the export's `utc_s` (microseconds) when present, else the ISO `utc` (milliseconds)."""
    if (row.get("utc_s") or "").strip():
        return _float(row, "utc_s", path, line)
    return _utc(row.get("utc", ""), path, line)


def read_frames_csv(path: str | Path) -> FrameTable:
    """Read `frames.csv` (opened read-only). One CRS for the whole file; bad rows name their line."""
    path = Path(path)
    try:
        handle = path.open("r", encoding="utf-8", newline="")
    except FileNotFoundError:
        raise GeorigInputError("file not found", path) from None
    with handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        reader.fieldnames = header
        missing = [name for name in REQUIRED_COLUMNS if name not in header]
        if missing:
            raise GeorigInputError(f"frames.csv lacks the column(s) {', '.join(missing)}", path, line=1)
        frames: list[FramePose] = []
        crs_names: set[str] = set()
        for line, row in enumerate(reader, start=2):
            image = (row.get("image") or "").strip()
            if not image:
                raise GeorigInputError("empty image name", path, line=line)
            crs_names.add((row.get("crs") or "").strip())
            C = np.array([_float(row, "easting", path, line), _float(row, "northing", path, line),
                          _float(row, "height_m", path, line)])
            R = R_world_cv_from_opk(_float(row, "omega_deg", path, line), _float(row, "phi_deg", path, line),
                                    _float(row, "kappa_deg", path, line))
            sigma_h = _float(row, "sigma_h_m", path, line, default=math.nan)
            sigma_v = _float(row, "sigma_v_m", path, line, default=math.nan)
            if not (np.isfinite(sigma_h) and np.isfinite(sigma_v)) or sigma_h < 0 or sigma_v < 0:
                raise GeorigInputError("sigma_h_m / sigma_v_m must be non-negative numbers", path, line=line)
            frames.append(FramePose(
                image=image, camera=(row.get("camera") or "").strip(), video=(row.get("video") or "").strip(),
                t_utc=_frame_time(row, path, line), C_world=C, R_world_cv=R, sigma_h_m=sigma_h,
                sigma_v_m=sigma_v,
                sigma_attitude_deg=_float(row, "sigma_attitude_deg", path, line, default=math.nan),
                sigma_time_s=_float(row, "sigma_time_s", path, line, default=math.nan), line=line,
                frame_index=int(_float(row, "frame_index", path, line, default=-1.0))))
    if not frames:
        raise GeorigInputError("frames.csv has no frames", path)
    crs_names.discard("")
    if len(crs_names) != 1:
        raise GeorigInputError(f"frames.csv must use one CRS (found {sorted(crs_names) or 'none'})", path)
    _estimate_velocities(frames)
    by_image: dict[str, FramePose] = {}
    for frame in frames:
        if frame.image in by_image:
            raise GeorigInputError(f"image {frame.image!r} appears twice", path, line=frame.line)
        by_image[frame.image] = frame
    by_name: dict[str, list[FramePose]] = {}
    for frame in frames:
        by_name.setdefault(Path(frame.image).name, []).append(frame)
    for name, hits in by_name.items():
        if name not in by_image and len(hits) == 1:  # a bare file name finds a frame only when it is unique
            by_image[name] = hits[0]
    return FrameTable(path=path, crs=crs_names.pop(), frames=frames, by_image=by_image)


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
