"""The `georig-poses` JSON file (CONVENTIONS.md): per image the camera centre, omega/phi/kappa, residuals."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from core import schema
from core.errors import GeorigInputError
from core.fileio import atomic_write_json, read_json
from core.geo.rotations import R_world_camera_from_opk
from core.pose.batch import PoseSolution

POSES_FORMAT = "georig-poses"
POSES_VERSION = 1

_MAYBE = schema.number(allow_nan=True)
POSE_IMAGE_SCHEMA = schema.obj({
    "image": schema.string(nullable=False), "position": schema.array(schema.number(), length=3),
    "omega_deg": schema.number(), "phi_deg": schema.number(), "kappa_deg": schema.number(),
    "R_world_camera": schema.array(schema.array(schema.number(), length=3), length=3), "rmse_px": _MAYBE,
    "sigma_px": _MAYBE, "std": schema.obj(), "status": schema.string(), "message": schema.string(),
    "points": schema.array(),
}, required=("image", "position", "omega_deg", "phi_deg", "kappa_deg"))
POSES_SCHEMA = schema.obj({
    "format": schema.string(), "version": schema.integer(1), "crs": schema.string(), "calibration": schema.string(),
    "images": schema.array(POSE_IMAGE_SCHEMA), "points": schema.ANY, "rejected": schema.array(),
    "warnings": schema.array(),
}, required=("images",))


def poses_document(solution: PoseSolution, crs: str | None, calibration: str | None = None) -> dict:
    return {"format": POSES_FORMAT, "version": POSES_VERSION, "crs": crs, "calibration": calibration,
            "images": [pose.to_dict() for pose in solution.images], "points": solution.points,
            "rejected": solution.rejected, "warnings": solution.warnings}


def write_poses(path: str | Path, solution: PoseSolution, crs: str | None, calibration: str | None = None) -> Path:
    """Write POSES.json atomically."""
    return atomic_write_json(path, poses_document(solution, crs, calibration))


def read_poses(path: str | Path) -> dict:
    """Read POSES.json; every image entry gains `R_world_camera` (3x3 array) from its omega/phi/kappa.

    Raises `GeorigInputError` naming the file and the image when an entry lacks a position or angles.
    """
    document = read_json(path, POSES_FORMAT, POSES_VERSION, POSES_SCHEMA)
    images = document.get("images")
    if not isinstance(images, list):
        raise GeorigInputError("a poses file needs an 'images' list", path)
    for index, entry in enumerate(images):
        try:
            position = np.asarray(entry["position"], dtype=np.float64)
            angles = [float(entry[k]) for k in ("omega_deg", "phi_deg", "kappa_deg")]
            if position.shape != (3,):
                raise ValueError("position must be [E, N, H]")
        except (KeyError, TypeError, ValueError) as exc:
            name = entry.get("image", "?") if isinstance(entry, dict) else "?"
            raise GeorigInputError(f"image entry {index + 1} ({name}) is not usable: {exc}", path) from None
        entry["position"] = position
        entry["R_world_camera"] = R_world_camera_from_opk(*angles)
    return document
