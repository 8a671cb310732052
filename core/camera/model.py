"""A calibrated camera: pinhole Brown-Conrady or fisheye Kannala-Brandt, in OpenCV's conventions.

Pixel coordinates are those of the distorted image, origin at the centre of the top-left pixel (OpenCV).
Camera-frame points are OpenCV camera axes (x right, y down, z forward), any unit.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from core import schema
from core.errors import GeorigInputError
from core.fileio import read_json

CALIBRATION_FORMAT = "georig-calibration"
CALIBRATION_VERSION = 1

# The calibration JSON (CONVENTIONS.md): the model itself, then the report blocks `calibrate` writes (free-form).
_REPORT_NUMBER = schema.number(allow_nan=True)
CALIBRATION_SCHEMA = schema.obj({
    "format": schema.string(), "version": schema.integer(1), "model": schema.choice("pinhole", "fisheye"),
    "image_size": schema.array(schema.integer(1, 100000), length=2),
    "K": schema.array(schema.array(schema.number(), length=3), length=3),
    "dist": schema.array(schema.number()),
    "rmse_px": _REPORT_NUMBER, "coverage_percent": _REPORT_NUMBER, "cross_validation_px": _REPORT_NUMBER,
    "projection_uncertainty_px": _REPORT_NUMBER, "health": schema.array(), "verdict": schema.string(),
    "fixed": schema.array(), "std": schema.obj(), "model_reason": schema.string(), "board": schema.obj(),
    "coverage_3x3": schema.array(), "heat_map": schema.array(), "frames": schema.array(),
    "dropped_corners": schema.array(), "source": schema.string(), "spec_sheet": schema.obj(),
    "parameters": schema.array(), "projection_uncertainty": schema.obj(), "coverage": schema.obj(),
    "corner_relocation": schema.obj(),
}, required=("image_size", "K", "dist"))
MODELS = ("pinhole", "fisheye")
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics `K` (3x3, pixels), distortion `dist` ([k1, k2, p1, p2, k3] pinhole, [k1..k4] fisheye)."""

    model: str
    image_size: tuple[int, int]  # (width, height) in pixels
    K: np.ndarray
    dist: np.ndarray

    def __post_init__(self):
        if self.model not in MODELS:
            raise GeorigInputError(f"unknown camera model {self.model!r} (expected pinhole or fisheye)")
        K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        dist = np.asarray(self.dist, dtype=np.float64).ravel()
        expected = 4 if self.model == "fisheye" else 5
        if dist.size < expected:
            dist = np.concatenate([dist, np.zeros(expected - dist.size)])
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist[:expected] if self.model == "fisheye" else dist)
        object.__setattr__(self, "image_size", (int(self.image_size[0]), int(self.image_size[1])))
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist))):
            raise GeorigInputError("K and dist must be finite numbers")
        if not (K[0, 0] > 0 and K[1, 1] > 0 and min(self.image_size) > 0):
            raise GeorigInputError(f"focal lengths (K[0][0] {K[0, 0]:.6g}, K[1][1] {K[1, 1]:.6g}) and the image "
                                   f"size {self.image_size[0]}x{self.image_size[1]} must be positive")

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    # --- projection -------------------------------------------------------------------------------------------
    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) to distorted pixels (N, 2). Points behind the camera give NaN."""
        X = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        out = np.full((X.shape[0], 2), np.nan)
        front = X[:, 2] > 1e-12
        if np.any(front):
            pts = X[front].reshape(-1, 1, 3)
            zero = np.zeros(3)
            if self.model == "fisheye":
                uv, _ = cv2.fisheye.projectPoints(pts, zero, zero, self.K, self.dist)
            else:
                uv, _ = cv2.projectPoints(pts, zero, zero, self.K, self.dist)
            out[front] = uv.reshape(-1, 2)
        return out

    def project_world(self, points_world: np.ndarray, R_camera_world: np.ndarray, C_world: np.ndarray) -> np.ndarray:
        """World points (N, 3) seen by a camera at centre `C_world` with rotation `R_camera_world`: pixels (N, 2)."""
        X = np.asarray(points_world, dtype=np.float64).reshape(-1, 3) - np.asarray(C_world, dtype=np.float64)
        return self.project(X @ np.asarray(R_camera_world).T)

    def normalized(self, pixels: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) to undistorted normalized coordinates (x/z, y/z), (N, 2)."""
        uv = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if uv.shape[0] == 0:
            return np.zeros((0, 2))
        if self.model == "fisheye":
            xy = cv2.fisheye.undistortPoints(uv, self.K, self.dist, criteria=_UNDISTORT_CRITERIA)
        else:
            # OpenCV 5 folded undistortPointsIter into undistortPoints(criteria=).
            xy = cv2.undistortPoints(uv, self.K, self.dist, criteria=_UNDISTORT_CRITERIA)
        return xy.reshape(-1, 2)

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) to unit ray directions in the camera frame (N, 3)."""
        xy = self.normalized(pixels)
        rays = np.column_stack([xy, np.ones(len(xy))])
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def for_image_size(self, width: int, height: int, video: str | Path | None = None) -> "CameraModel":
        """This calibration for frames of `width` x `height` px: itself, or scaled when the aspect ratio matches
        (same lens, resized frames). Another aspect ratio is a `GeorigInputError` naming `video`. Every command
        that puts a calibration on a video (export, budget, the app) asks this one question."""
        if tuple(self.image_size) == (width, height):
            return self
        sx, sy = width / self.image_size[0], height / self.image_size[1]
        if abs(sx / sy - 1.0) > 0.002:
            raise GeorigInputError(f"the calibration is for {self.image_size[0]}x{self.image_size[1]} images, the "
                                   f"video is {width}x{height} (another aspect ratio): calibrate this camera's "
                                   "video", video)
        K = self.K.copy()
        K[0, :] *= sx
        K[1, :] *= sy
        return CameraModel(self.model, (width, height), K, self.dist)

    # --- files ------------------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"model": self.model, "image_size": list(self.image_size), "K": self.K.tolist(),
                "dist": self.dist.tolist()}

    @classmethod
    def from_dict(cls, document: dict, source: str | Path | None = None) -> "CameraModel":
        try:
            return cls(model=document.get("model", "pinhole"), image_size=tuple(document["image_size"]),
                       K=np.asarray(document["K"], dtype=np.float64), dist=np.asarray(document["dist"], float))
        except (KeyError, TypeError, ValueError) as exc:
            raise GeorigInputError(f"not a usable camera calibration ({exc})", source) from None
        except GeorigInputError as exc:
            raise GeorigInputError(exc.message, source) from None

    @classmethod
    def load(cls, path: str | Path) -> "CameraModel":
        """Read the camera model from a calibration JSON (CONVENTIONS.md)."""
        return cls.from_dict(read_json(path, CALIBRATION_FORMAT, CALIBRATION_VERSION, CALIBRATION_SCHEMA), path)
