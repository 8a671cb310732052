"""Rotation matrices and the angle conventions of CONVENTIONS.md.

A rotation `R_a_b` maps vectors expressed in frame b to frame a: `v_a = R_a_b @ v_b`. Angles are in degrees.

Frames used here:
- world: the projected CRS, axes E, N, Up (grid north);
- vehicle: ISO 8855, x forward, y left, z up;
- cv: the OpenCV camera, x right, y down, z forward;
- patb: the Pix4D camera, x right, y up, z backward;
- ned: North, East, Down with true north (for the XMP `Camera:` angles).
"""
from __future__ import annotations

import math

import numpy as np


def Rx(deg: float) -> np.ndarray:
    """Right-handed rotation about x by `deg` degrees."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(deg: float) -> np.ndarray:
    """Right-handed rotation about y by `deg` degrees."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(deg: float) -> np.ndarray:
    """Right-handed rotation about z by `deg` degrees."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# A camera looking straight ahead, OpenCV axes: camera x = -y_vehicle, camera y = -z_vehicle, camera z = x_vehicle.
R_VEHICLE_CV_AHEAD = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# OpenCV camera axes to Pix4D PATB axes (and back: the matrix is its own inverse).
R_CV_PATB = np.diag([1.0, -1.0, -1.0])
# ENU to NED (its own inverse).
R_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# OpenCV camera axes to the camera axes behind the XMP Camera:Yaw/Pitch/Roll: x = image up, y = image right,
# z = optical axis (so that a nadir camera with the image top to the north is yaw = pitch = roll = 0).
R_XMPCAM_CV = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])

_GIMBAL_LOCK_COS = 1e-9


def R_vehicle_camera_from_boresight(yaw_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """Boresight angles (CONVENTIONS.md) to `R_vehicle_camera` (OpenCV camera axes).

    yaw turns the optical axis to the right, pitch tilts it up, roll turns the camera clockwise seen from behind.
    """
    return Rz(-yaw_deg) @ Ry(-pitch_deg) @ Rx(roll_deg) @ R_VEHICLE_CV_AHEAD


def boresight_from_R_vehicle_camera(R_vehicle_camera: np.ndarray) -> dict[str, float]:
    """Inverse of `R_vehicle_camera_from_boresight`: {"yaw", "pitch", "roll"} in degrees."""
    M = np.asarray(R_vehicle_camera) @ R_VEHICLE_CV_AHEAD.T  # = Rz(-yaw) Ry(-pitch) Rx(roll)
    # M = Rz(a) Ry(b) Rx(c) with a = -yaw, b = -pitch, c = roll.
    a, b, c = _zyx_angles(M)
    return {"yaw": _wrap180(-a), "pitch": -b, "roll": _wrap180(c)}


def R_world_vehicle_from_attitude(heading_grid_deg: float, pitch_deg: float = 0.0,
                                  roll_deg: float = 0.0) -> np.ndarray:
    """Vehicle attitude to `R_world_vehicle` in a projected CRS.

    `heading_grid_deg` is the grid azimuth of the vehicle's x axis (clockwise from grid north); pitch is nose up,
    roll is ISO 8855 (right side down positive). With pitch = roll = 0 this is the paper's Eq. 7 with
    theta = 90 deg - heading.
    """
    return Rz(90.0 - heading_grid_deg) @ Ry(-pitch_deg) @ Rx(roll_deg)


def _zyx_angles(M: np.ndarray) -> tuple[float, float, float]:
    """(a, b, c) in degrees with M = Rz(a) @ Ry(b) @ Rx(c); at gimbal lock c = 0."""
    sb = -float(M[2, 0])
    b = math.degrees(math.asin(max(-1.0, min(1.0, sb))))
    cb = math.hypot(M[0, 0], M[1, 0])
    if cb > _GIMBAL_LOCK_COS:
        a = math.degrees(math.atan2(M[1, 0], M[0, 0]))
        c = math.degrees(math.atan2(M[2, 1], M[2, 2]))
    else:  # b = +/-90: only a - c (or a + c) is defined; put it all in a.
        a = math.degrees(math.atan2(-M[0, 1], M[1, 1]))
        c = 0.0
    return a, b, c


def _wrap180(deg: float) -> float:
    wrapped = (deg + 180.0) % 360.0 - 180.0
    return 180.0 if wrapped == -180.0 and deg > 0 else wrapped


def wrap360(deg):
    """Angle(s) in [0, 360)."""
    out = np.mod(deg, 360.0)
    return out if np.ndim(out) else float(out)


def opk_from_R_world_camera(R_world_camera: np.ndarray) -> tuple[float, float, float]:
    """omega, phi, kappa (degrees, Pix4D) of a camera, from `R_world_camera` in the projected CRS.

    `R_world_patb = R_world_camera @ diag(1, -1, -1) = Rx(omega) @ Ry(phi) @ Rz(kappa)`.
    """
    R = np.asarray(R_world_camera) @ R_CV_PATB
    phi = math.degrees(math.asin(max(-1.0, min(1.0, float(R[0, 2])))))
    omega = math.degrees(math.atan2(-R[1, 2], R[2, 2]))
    kappa = math.degrees(math.atan2(-R[0, 1], R[0, 0]))
    return omega, phi, kappa


def R_world_camera_from_opk(omega_deg: float, phi_deg: float, kappa_deg: float) -> np.ndarray:
    """Inverse of `opk_from_R_world_camera`."""
    return Rx(omega_deg) @ Ry(phi_deg) @ Rz(kappa_deg) @ R_CV_PATB


def R_enu_true_from_grid(meridian_convergence_deg: float) -> np.ndarray:
    """Rotation from the projected CRS's grid ENU axes to true (geographic) ENU axes at a point.

    grid azimuth = true azimuth - gamma, so a vector's true azimuth is its grid azimuth + gamma: a clockwise turn
    by gamma, i.e. Rz(-gamma).
    """
    return Rz(-meridian_convergence_deg)


def ypr_from_R_world_camera(R_world_camera: np.ndarray, meridian_convergence_deg: float) -> tuple[float, float, float]:
    """XMP `Camera:Yaw/Pitch/Roll` (degrees) from `R_world_camera` in the projected CRS.

    `C = Rz(yaw) Ry(pitch) Rx(roll)` maps the XMP camera axes to NED with true north: a nadir camera with the
    image top to the north is 0/0/0, a level camera looking along heading psi is psi/90/0. Yaw is in [0, 360).
    """
    R_ned_cv = R_NED_ENU @ R_enu_true_from_grid(meridian_convergence_deg) @ np.asarray(R_world_camera)
    C = R_ned_cv @ R_XMPCAM_CV.T
    yaw, pitch, roll = _zyx_angles(C)
    return float(wrap360(yaw)), pitch, _wrap180(roll)


def optical_axis_azimuth_true(R_world_camera: np.ndarray, meridian_convergence_deg: float) -> float:
    """True azimuth (degrees, [0, 360)) of a camera's optical axis projected on the horizontal: GPSImgDirection."""
    axis_world = np.asarray(R_world_camera)[:, 2]
    grid_azimuth = math.degrees(math.atan2(axis_world[0], axis_world[1]))
    return float(wrap360(grid_azimuth + meridian_convergence_deg))


def angle_between_rotations_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (degrees) of the rotation that takes R_b to R_a.

    Uses ||R_a - R_b||_F = 2 sqrt(2) sin(angle / 2), which stays accurate for tiny angles (acos of the trace
    does not).
    """
    chord = np.linalg.norm(np.asarray(R_a) - np.asarray(R_b)) / (2.0 * math.sqrt(2.0))
    return math.degrees(2.0 * math.asin(min(1.0, chord)))
