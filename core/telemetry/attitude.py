"""The camera's own orientation (GPMF CORI/GRAV, CAMM angle_axis) as a per-sample attitude prior, reported
against the trajectory's heading: a camera on a bracket is not the car.

- CAMM type 0 (angle_axis, rad) is read as the rotation vector of `R_world_camera`: camera axes as OpenCV (x
  right, y down, z optical axis), world as local East, North, Up. The CAMM spec leaves the world frame to the
  writer; a camera whose world is rotated about the vertical shows up as a yaw offset, which is what the
  report measures. Against the vehicle attitude from the trajectory at the same instant (heading from its
  velocity, pitch from its climb; roll 0) every sample gives a boresight (`R_vehicle_camera`, angles as
  `core.geo.rotations`): their circular median is the mount's boresight, usable when the rig has none, and
  their scatter says whether the camera is rigid on the vehicle.
- GPMF CORI is the camera's orientation relative to the start of the recording (quaternion w, x, y, z, taken
  as rotating the camera's axes at time t into its axes at the start) and GRAV the direction of gravity in the
  camera's axes. Without an absolute yaw they give the camera's heading *change* (rotation about gravity,
  clockwise from above positive), compared with the trajectory's heading change over the same interval; no
  absolute boresight (GoPro does not document CORI's axes against the lens).
Angles in degrees; times on the video timeline (s) and, for the comparison, UTC through the telemetry clock.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.geo.rotations import R_world_vehicle_from_attitude, boresight_from_R_vehicle_camera
from core.numbers import signed
from core.telemetry.reader import CameraTelemetry
from core.trajectory.model import Trajectory

RIGID_SCATTER_DEG = 3.0   # a camera whose boresight scatters less than this (1-sigma) is rigid on the vehicle
MIN_SPEED_MPS = 2.0       # the trajectory's heading below this speed is noise


@dataclass
class AttitudePrior:
    t_video_s: np.ndarray
    source: str                        # "CAMM angle_axis" or "GPMF CORI/GRAV"
    R_world_camera: np.ndarray | None      # (N, 3, 3) absolute (CAMM), else None
    yaw_change_deg: np.ndarray         # (N,) camera heading change since the first sample, clockwise from above


@dataclass
class AttitudeReport:
    source: str
    samples: int                       # samples compared (vehicle moving, inside the trajectory)
    yaw_change_rms_deg: float          # camera heading change - trajectory heading change, RMS about its median
    boresight_deg: dict[str, float] | None  # median mount boresight (CAMM only)
    boresight_scatter_deg: dict[str, float] | None
    rigid: bool

    def text(self) -> str:
        lines = [f"attitude    {self.source}: {self.samples} samples against the trajectory's heading; heading "
                 f"change differs by {self.yaw_change_rms_deg:.2f} deg RMS "
                 f"({'rigid on the vehicle' if self.rigid else 'NOT rigid on the vehicle: a loose or hand-held camera'})"]
        if self.boresight_deg is not None:
            b, s = self.boresight_deg, self.boresight_scatter_deg
            lines.append(f"boresight   yaw {signed(b['yaw'], 2)} ({s['yaw']:.2f}), pitch {signed(b['pitch'], 2)} ({s['pitch']:.2f}), "
                         f"roll {signed(b['roll'], 2)} ({s['roll']:.2f}) deg (1-sigma scatter), usable as the rig's")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _wrap180(deg):
    return (np.asarray(deg) + 180.0) % 360.0 - 180.0


def _yaw_change_about(R_ref_camera: np.ndarray, down_ref: np.ndarray) -> np.ndarray:
    """Signed rotation (deg, right-handed about `down_ref`: clockwise from above) of the camera's most
    horizontal axis between the first rotation and each of `R_ref_camera` (N, 3, 3)."""
    down = down_ref / np.linalg.norm(down_ref)
    axis = np.eye(3)[int(np.argmin(np.abs(R_ref_camera[0].T @ down)))]
    forward = R_ref_camera @ axis
    forward = forward - np.outer(forward @ down, down)
    first = forward[0] / np.linalg.norm(forward[0])
    side = np.cross(down, first)
    angle = np.degrees(np.arctan2(forward @ side, forward @ first))
    return np.degrees(np.unwrap(np.radians(angle)))


def attitude_prior(telemetry: CameraTelemetry) -> AttitudePrior | None:
    """The orientation samples of a camera's telemetry, or None when it has none."""
    from scipy.spatial.transform import Rotation

    imu = telemetry.imu
    if "angle_axis" in imu:
        t, rotvec = imu["angle_axis"]
        R = Rotation.from_rotvec(rotvec).as_matrix()
        # heading change of the optical axis: down in ENU is -Up
        return AttitudePrior(t, "CAMM angle_axis", R, _yaw_change_about(R, np.array([0.0, 0.0, -1.0])))
    if "CORI" in imu:
        t, q = imu["CORI"]
        R = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()   # scipy wants x, y, z, w
        if "GRAV" in imu:
            down_camera = np.median(imu["GRAV"][1][:10], axis=0)
        else:
            down_camera = np.array([0.0, 0.0, 1.0])
        return AttitudePrior(t, "GPMF CORI/GRAV", None, _yaw_change_about(R, R[0] @ down_camera))
    return None


@dataclass
class HeadingSeries:
    """The camera's heading change beside the trajectory's heading at the samples where the vehicle moves.

    `camera_heading_deg` is the camera's heading change plus the median offset to the track (the start's yaw is
    unknown: a constant), so the two curves coincide where the camera turns with the vehicle."""
    t_utc: np.ndarray                  # UTC of the compared samples (the clip's clock)
    index: np.ndarray                  # their indices into the prior's samples
    track_heading_deg: np.ndarray      # trajectory heading, unwrapped, degrees clockwise from true north
    camera_heading_deg: np.ndarray     # camera heading change aligned at the median offset, degrees
    poses: object                      # `VehiclePoses` at every prior sample


def heading_series(prior: AttitudePrior, start_utc: float, trajectory: Trajectory) -> HeadingSeries | None:
    """The prior's heading change against `trajectory`'s heading (`start_utc`: UTC of t_video = 0 on the
    clip's clock). None when the vehicle moves at fewer than 3 samples inside the trajectory."""
    from core.georef.interpolate import TrajectoryInterpolator

    t_utc = start_utc + prior.t_video_s
    poses = TrajectoryInterpolator(trajectory).vehicle_poses(t_utc)
    moving = poses.valid & (poses.speed_mps >= MIN_SPEED_MPS) & ~poses.heading_held
    if moving.sum() < 3:
        return None
    index = np.flatnonzero(moving)
    heading = np.degrees(np.unwrap(np.radians(poses.heading_true_deg[index])))
    camera = prior.yaw_change_deg[index]
    offset = float(np.median(_wrap180(camera - heading)))
    return HeadingSeries(t_utc[index], index, heading, heading + _wrap180(camera - heading - offset), poses)


def compare_with_trajectory(prior: AttitudePrior, start_utc: float, trajectory: Trajectory) -> AttitudeReport | None:
    """The prior against the vehicle attitude that `trajectory` gives at the same instants (`start_utc`: the
    clip's clock, UTC of t_video = 0). None when the vehicle never moves inside the trajectory."""
    series = heading_series(prior, start_utc, trajectory)
    if series is None:
        return None
    poses, index = series.poses, series.index
    difference = series.camera_heading_deg - series.track_heading_deg
    rms = float(np.sqrt(np.mean(difference ** 2)))
    boresight = scatter = None
    if prior.R_world_camera is not None:
        angles = np.array([[b["yaw"], b["pitch"], b["roll"]] for b in (
            boresight_from_R_vehicle_camera(
                R_world_vehicle_from_attitude(float(poses.heading_true_deg[k]), float(poses.pitch_deg[k])).T
                @ prior.R_world_camera[k]) for k in index)])
        centre = np.degrees(np.angle(np.mean(np.exp(1j * np.radians(angles)), axis=0)))
        spread = _wrap180(angles - centre)
        centre = centre + np.median(spread, axis=0)
        spread = _wrap180(angles - centre)
        boresight = dict(zip(("yaw", "pitch", "roll"), (float(v) for v in centre)))
        scatter = dict(zip(("yaw", "pitch", "roll"), (float(v) for v in 1.4826 * np.median(np.abs(spread), axis=0))))
        rigid = max(scatter.values()) < RIGID_SCATTER_DEG and rms < RIGID_SCATTER_DEG
    else:
        rigid = rms < RIGID_SCATTER_DEG
    return AttitudeReport(prior.source, len(index), rms, boresight, scatter, rigid)


def boresight_from_telemetry(path, start_utc: float, trajectory: Trajectory) -> tuple[dict[str, float], AttitudeReport]:
    """The mount boresight of a clip's camera from its own absolute orientation (CAMM angle_axis) against
    `trajectory` (`start_utc`: UTC of t_video = 0 on the clip's clock). `GeorigInputError` when the clip has
    no absolute orientation, the vehicle does not move, or the camera is not rigid on the vehicle."""
    from core.errors import GeorigInputError
    from core.telemetry.reader import read_camera_telemetry

    prior = attitude_prior(read_camera_telemetry(path))
    if prior is None or prior.R_world_camera is None:
        what = prior.source + " (relative only)" if prior is not None else "none"
        raise GeorigInputError(f"--boresight-from-telemetry needs the camera's absolute orientation (CAMM "
                               f"angle_axis); this clip's is {what}", path)
    report = compare_with_trajectory(prior, start_utc, trajectory)
    if report is None or report.boresight_deg is None:
        raise GeorigInputError("--boresight-from-telemetry: the vehicle does not move inside the trajectory "
                               "during the clip", path)
    if not report.rigid:
        raise GeorigInputError(f"--boresight-from-telemetry: the camera is not rigid on the vehicle (boresight "
                               f"scatter {max(report.boresight_scatter_deg.values()):.1f} deg)", path)
    return report.boresight_deg, report
