"""Camera poses from vehicle poses and a rig camera: lever arm, boresight, and the angles SfM software reads.

`C_world = antenna + R_world_vehicle @ lever_arm_m` and `R_world_camera = R_world_vehicle @ R_vehicle_camera`, both
in the projected CRS (grid azimuth), so the rotation and the offset it rotates live in the same frame
(CONVENTIONS.md). omega/phi/kappa are Pix4D's, in the projected CRS; yaw/pitch/roll are the XMP `Camera:` angles
(NED, true north); `img_direction_true_deg` is EXIF GPSImgDirection (true azimuth of the optical axis).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.geo.rotations import opk_from_R_world_camera, optical_axis_azimuth_true, ypr_from_R_world_camera
from core.georef.interpolate import VehiclePoses
from core.rig import RigCamera


@dataclass
class CameraPoses:
    """Poses of one rig camera at N times. Angles in degrees, positions in metres (CRS `vehicle.crs`)."""

    camera: str
    t_utc: np.ndarray            # (N,) UTC POSIX seconds
    C_world: np.ndarray          # (N, 3) camera projection centre E, N, ellipsoidal h
    R_world_camera: np.ndarray       # (N, 3, 3) OpenCV camera axes to world (E, N, U of the CRS)
    lat: np.ndarray              # (N,) camera centre, WGS84 degrees
    lon: np.ndarray              # (N,)
    height: np.ndarray           # (N,) m, ellipsoidal
    omega_deg: np.ndarray        # (N,) Pix4D omega/phi/kappa in the projected CRS
    phi_deg: np.ndarray
    kappa_deg: np.ndarray
    yaw_deg: np.ndarray          # (N,) XMP Camera:Yaw/Pitch/Roll (NED, true north)
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    img_direction_true_deg: np.ndarray  # (N,) GPSImgDirection, true north, [0, 360)
    vehicle: VehiclePoses

    @property
    def valid(self) -> np.ndarray:
        return self.vehicle.valid

    def __len__(self) -> int:
        return int(self.t_utc.shape[0])


def camera_poses(vehicle: VehiclePoses, rig_camera: RigCamera) -> CameraPoses:
    """Poses of `rig_camera` at the vehicle's times; invalid vehicle poses give NaN angles and positions."""
    n = len(vehicle)
    lever = np.asarray(rig_camera.lever_arm_m, dtype=np.float64)
    R_vehicle_camera = rig_camera.R_vehicle_camera
    C_world = vehicle.position + np.einsum("nij,j->ni", vehicle.R_world_vehicle, lever)
    R_world_camera = np.einsum("nij,jk->nik", vehicle.R_world_vehicle, R_vehicle_camera)
    angles = np.full((n, 7), np.nan)
    for i in range(n):
        gamma = float(vehicle.meridian_convergence_deg[i])
        if not (np.all(np.isfinite(R_world_camera[i])) and np.isfinite(gamma)):
            continue
        angles[i, 0:3] = opk_from_R_world_camera(R_world_camera[i])
        angles[i, 3:6] = ypr_from_R_world_camera(R_world_camera[i], gamma)
        angles[i, 6] = optical_axis_azimuth_true(R_world_camera[i], gamma)
    lat, lon = vehicle.crs.to_geographic(C_world[:, 0], C_world[:, 1])
    return CameraPoses(camera=rig_camera.name, t_utc=vehicle.t_utc, C_world=C_world, R_world_camera=R_world_camera,
                       lat=np.asarray(lat, float), lon=np.asarray(lon, float), height=C_world[:, 2].copy(),
                       omega_deg=angles[:, 0], phi_deg=angles[:, 1], kappa_deg=angles[:, 2], yaw_deg=angles[:, 3],
                       pitch_deg=angles[:, 4], roll_deg=angles[:, 5], img_direction_true_deg=angles[:, 6],
                       vehicle=vehicle)
