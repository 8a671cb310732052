"""GCPs used as check points in the PnP: leave-one-out.

For each control point g, every image that marks g is re-solved by PnP (`core.pose.pnp.solve_image_pose`) from
its other control points only; g is then measured by intersecting its marks' rays from those poses
(`core.measure.intersect.intersect_rays`, each frame carrying its own PnP 6x6 covariance) and compared with its
surveyed coordinates. A control point that the other points cannot confirm stands out as a large residual, which
the in-sample PnP residuals (in pixels, pulled towards zero by the point itself) hide.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from core.accuracy.checkpoints import CheckPoint
from core.camera import CameraModel
from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.geo.rotations import R_world_camera_from_opk, opk_from_R_world_camera
from core.measure.errors import ErrorModel
from core.measure.frames import FramePose
from core.measure.intersect import intersect_rays
from core.measure.points_csv import MeasuredPoint
from core.measure.rays import RayObservation
from core.pose.pnp import MIN_POINTS, POSE_OK, solve_image_pose
from core.progress import Progress, ensure_progress


def pose_cov6_from_pnp(covariance_enh_opk: np.ndarray, R_world_camera: np.ndarray) -> np.ndarray:
    """PnP covariance of (E, N, H (m), omega, phi, kappa (deg)) to (C (m), theta in camera axes (rad))."""
    opk = np.array(opk_from_R_world_camera(R_world_camera))
    R0 = R_world_camera_from_opk(*opk)
    M = np.zeros((3, 3))
    step = 1e-4  # deg
    for k in range(3):
        plus, minus = opk.copy(), opk.copy()
        plus[k] += step
        minus[k] -= step
        Omega = R0.T @ (R_world_camera_from_opk(*plus) - R_world_camera_from_opk(*minus)) / (2 * math.radians(step))
        M[:, k] = [Omega[2, 1], Omega[0, 2], Omega[1, 0]]
    M *= math.pi / 180.0  # per degree of omega/phi/kappa
    T = np.eye(6)
    T[3:, 3:] = M
    return T @ np.asarray(covariance_enh_opk, dtype=np.float64) @ T.T


def pnp_leave_one_out(camera: CameraModel, gcps: Mapping[str, np.ndarray], marks_by_image: Mapping[str, list],
                      crs: str | None, sigma_mark_px: float | None = None, progress: Progress | None = None
                      ) -> tuple[list[MeasuredPoint], dict[str, CheckPoint]]:
    """Each GCP measured from poses solved without it; returns (measured points, the GCPs as check points).

    `marks_by_image`: image -> `Mark`s (`core.records.marks`). `sigma_mark_px`: the mark
    noise of the intersection (default: the median a-posteriori noise of the PnP solutions).
    """
    progress = ensure_progress(progress)
    ids = [g for g in gcps if any(m.point_id == g for marks in marks_by_image.values() for m in marks)]
    if not ids:
        raise GeorigInputError("no control point is marked in any image")
    progress.start(len(ids), "leave-one-out PnP")
    solved: dict[str, list[tuple[FramePose, tuple[float, float], float]]] = {}
    for g in ids:
        others = {k: v for k, v in gcps.items() if k != g}
        entries = []
        for image, marks in marks_by_image.items():
            mark = next((m for m in marks if m.point_id == g), None)
            rest = [m for m in marks if m.point_id != g and m.point_id in others]
            if mark is None or len(rest) < MIN_POINTS:
                continue
            try:
                pose = solve_image_pose(camera, others, rest, image)
            except GeorigInputError as exc:
                progress.warn(f"{g} left out: {image} cannot be solved ({exc})")
                continue
            if pose.status != POSE_OK:
                progress.warn(f"{g} left out: {image}: {pose.message}")
                continue
            frame = FramePose(image, "pnp", image, math.nan, np.asarray(pose.position, float), pose.R_world_camera,
                              0.0, 0.0, math.nan, math.nan,
                              pose_cov6=pose_cov6_from_pnp(pose.covariance, pose.R_world_camera))
            entries.append((frame, (mark.u, mark.v), pose.sigma_px))
        solved[g] = entries
        progress.advance()
    sigmas = [s for entries in solved.values() for _, _, s in entries if math.isfinite(s)]
    mark_sigma = sigma_mark_px if sigma_mark_px is not None else (float(np.median(sigmas)) if sigmas else 1.0)
    model = ErrorModel(sigma_mark_px=mark_sigma)
    transform = ProjectedCRS(crs) if crs else None
    measured = []
    for g in ids:
        entries = solved[g]
        nan3, nan33 = np.full(3, np.nan), np.full((3, 3), np.nan)
        if len(entries) < 2:
            measured.append(MeasuredPoint(g, nan3, nan33, crs or "", len(entries), math.nan, "FAILED", "pnp-loo",
                                          notes=f"solvable without it in {len(entries)} image(s); needs 2"))
            continue
        observations = [RayObservation.from_mark(g, frame, camera, uv) for frame, uv, _ in entries]
        result = intersect_rays(observations, model)
        if not result.ok:
            measured.append(MeasuredPoint(g, nan3, nan33, crs or "", len(observations), math.nan, "FAILED", "pnp-loo",
                                          notes=result.failure))
            continue
        point = MeasuredPoint(g, result.X, result.cov, crs or "", len(result.used), result.angle_spread_deg, "OK",
                              "pnp-loo", result.chi2, result.dof, [o.frame.image for o in result.rejected],
                              assumptions=f"sigma_mark_px={mark_sigma:.3g}")
        if transform is not None:
            point.lat, point.lon = (float(v) for v in transform.to_geographic(result.X[0], result.X[1]))
        measured.append(point)
    truth = {g: CheckPoint(g, np.asarray(gcps[g], float), 0.0, 0.0, 0) for g in ids}
    return measured, truth


def rig_leave_one_out(rig, trajectory, frames_csv, gcps, marks_by_image: Mapping[str, list], crs: str | None = None,
                      camera: str | None = None, fix_lever: bool = False, sigma_mark_px: float | None = None,
                      progress: Progress | None = None) -> tuple[list[MeasuredPoint], dict[str, CheckPoint]]:
    """GCPs as check points in the rig solve: for each control point g, the rig is solved without g
    (`core.pose.rig_solve.solve_rig`), the frames that mark g are placed with that rig on the trajectory, and g is
    measured by intersecting its rays; the GCP file gives the truth.

    `gcps`: a `core.pose.gcps.GcpSet`; `frames_csv`: the export's frames.csv (path). The frames carry the GNSS
    sigmas of the trajectory and the solved rig's lever-arm, boresight and clock 1-sigma (common per camera); the
    mark noise is the solve's a-posteriori `sigma0_px` unless `sigma_mark_px` is given.
    """
    from core.georef.interpolate import TrajectoryInterpolator
    from core.measure.errors import camera_errors_from_rig
    from core.records.frames_csv import index_by_image, match_image, read_frames_csv
    from core.pose.gcps import GcpSet
    from core.pose.rig_solve import FRAMES_NEEDED, solve_rig

    progress = ensure_progress(progress)
    frames = index_by_image(read_frames_csv(frames_csv, required=FRAMES_NEEDED))
    name = crs or gcps.crs
    if not name:
        raise GeorigInputError("the rig leave-one-out needs the CRS of the control points (--crs)", gcps.source)
    projection = ProjectedCRS(name)
    interpolator = TrajectoryInterpolator(trajectory, projection, max_gap_s=1.0)
    ids = [g for g in gcps.points if any(m.point_id == g for marks in marks_by_image.values() for m in marks)]
    if not ids:
        raise GeorigInputError("no control point is marked in any image")
    progress.start(len(ids), "leave-one-out rig solve")
    groups: dict[str, list[tuple[FramePose, tuple[float, float], CameraModel]]] = {}
    models: dict[str, ErrorModel] = {}
    for g in ids:
        others = GcpSet({k: v for k, v in gcps.points.items() if k != g}, gcps.crs, gcps.source,
                        gcps.geographic_input)
        marks_without = {image: [m for m in marks if m.point_id != g] for image, marks in marks_by_image.items()}
        solution = solve_rig(rig, trajectory, frames, others, marks_without, crs=projection, camera=camera,
                             fix_lever=fix_lever)
        common = camera_errors_from_rig(solution.rig)
        sigma0 = [float(c.residuals.get("sigma0_px", math.nan)) for c in solution.cameras.values()]
        sigma0 = [v for v in sigma0 if math.isfinite(v) and v > 0]
        models[g] = ErrorModel(sigma_mark_px=float(np.median(sigma0)) if sigma0 else 1.0, cameras=common)
        entries = []
        for image, marks in marks_by_image.items():
            mark = next((m for m in marks if m.point_id == g), None)
            record = match_image(image, frames)
            if mark is None or record is None or record.camera not in solution.cameras:
                continue
            solved = solution.cameras[record.camera]
            rig_camera = solution.rig.camera(record.camera)
            poses = interpolator.vehicle_poses([record.utc_s + solved.time_offset_change_s])
            if not bool(poses.valid[0]):
                continue
            R_world_vehicle = poses.R_world_vehicle[0]
            frame = FramePose(image, record.camera, record.camera, record.utc_s, poses.position[0] +
                              R_world_vehicle @ np.asarray(rig_camera.lever_arm_m, float),
                              R_world_vehicle @ rig_camera.R_vehicle_camera,
                              float(poses.sigma_h[0]) if math.isfinite(poses.sigma_h[0]) else 0.0,
                              float(poses.sigma_v[0]) if math.isfinite(poses.sigma_v[0]) else 0.0,
                              math.nan, math.nan)
            entries.append((frame, (mark.u, mark.v), rig_camera.camera_model()))
        groups[g] = entries
        progress.advance()
    measured = []
    for g in ids:
        entries = groups[g]
        nan3, nan33 = np.full(3, np.nan), np.full((3, 3), np.nan)
        if len(entries) < 2:
            measured.append(MeasuredPoint(g, nan3, nan33, name, len(entries), math.nan, "FAILED", "rig-loo",
                                          notes=f"in {len(entries)} placed frame(s); needs 2"))
            continue
        observations = [RayObservation.from_mark(g, frame, model, uv) for frame, uv, model in entries]
        model = models[g]
        if sigma_mark_px is not None:
            model.sigma_mark_px = sigma_mark_px
        result = intersect_rays(observations, model)
        if not result.ok:
            measured.append(MeasuredPoint(g, nan3, nan33, name, len(observations), math.nan, "FAILED", "rig-loo",
                                          notes=result.failure))
            continue
        point = MeasuredPoint(g, result.X, result.cov, name, len(result.used), result.angle_spread_deg, "OK",
                              "rig-loo", result.chi2, result.dof, [o.frame.image for o in result.rejected],
                              assumptions=f"sigma_mark_px={model.sigma_mark_px:.3g}")
        point.lat, point.lon = (float(v) for v in projection.to_geographic(result.X[0], result.X[1]))
        measured.append(point)
    truth = {g: CheckPoint(g, np.asarray(gcps.points[g], float), 0.0, 0.0, 0) for g in ids}
    return measured, truth
