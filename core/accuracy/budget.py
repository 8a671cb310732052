"""The error budget (the paper's Table 2) computed from the project's own data.

Every term is a 1-sigma position error in metres (3D unless stated), as a low-high pair over the clip: low at the
clip's median speed / the nearest range / median GNSS sigma, high at its 95th-percentile speed / the farthest
range / 95th-percentile GNSS sigma. Combined = root sum of squares of the lows and of the highs (the terms are
independent). Terms and where their numbers come from:

- GNSS: `sqrt(sigma_h^2 + sigma_v^2)` (sigma_h is the horizontal RMS, as the readers define it) of the trajectory
  epochs inside the clip (or, where the file gives no
  sigmas, the typical values of its fix quality, `ASSUMED_GNSS_SIGMA`, flagged as assumed);
- time sync: `core.timing.frame_times.sync_uncertainty` (frame interval / sqrt 12, the clock sigma of a solved
  rig or a given one, linear-interpolation chord error at the clip's 95th-percentile acceleration) at the clip's
  speeds;
- lever arm: norm of the solved rig camera's 1-sigma `lever_x_m, lever_y_m, lever_z_m` (`extra["std"]`);
- boresight: `sqrt(sigma_yaw^2 + sigma_pitch^2)` (rad) x range;
- camera calibration: `rmse_px / f` x range (the reprojection RMSE as an angular error, as the paper does);
- PnP: 1-sigma of the PnP camera centres (POSES.json `std`), angles x range added;
- rolling shutter: `speed x readout / sqrt(12)` (a row's capture time is uniform over the readout; up to
  `speed x readout` between the first and the last row).
A term without data is listed as "not available" and left out of the sum, never silently zero.

Along the route, the terms that vary with time (GNSS, sync, rolling shutter) are evaluated at every trajectory
epoch inside a clip, the others at the middle range, giving a combined 1-sigma per epoch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.geo.crs import ProjectedCRS
from core.timing.frame_times import sync_uncertainty
from core.trajectory.model import Quality, Trajectory

SQRT12 = math.sqrt(12.0)
DEFAULT_RANGE_M = (5.0, 20.0)
# Typical 1-sigma (horizontal RMS, vertical; m) of each fix quality, for trajectories that give none (GPX, a car's
# own GNSS): RTK/PPK fixed, float, SBAS, DGPS, single, PPP, estimated.
ASSUMED_GNSS_SIGMA = {Quality.FIX: (0.01, 0.02), Quality.FLOAT: (0.2, 0.4), Quality.SBAS: (0.8, 1.5),
                      Quality.DGPS: (0.5, 1.0), Quality.SINGLE: (2.5, 5.0), Quality.PPP: (0.1, 0.2),
                      Quality.ESTIMATED: (5.0, 10.0)}


@dataclass
class BudgetTerm:
    name: str
    low_m: float            # 1-sigma, m (NaN: not available)
    high_m: float
    source: str             # where the numbers come from
    notes: str = ""

    @property
    def available(self) -> bool:
        return math.isfinite(self.low_m) and math.isfinite(self.high_m)


@dataclass
class ClipSpan:
    """A video clip placed in UTC."""

    name: str
    start_utc: float
    end_utc: float
    frame_interval_s: float


@dataclass
class BudgetInputs:
    """What the budget knows about the rig camera and the processing (1-sigma; NaN: unknown)."""

    camera: str = ""
    lever_sigma_m: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))       # x, y, z
    boresight_sigma_deg: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))  # yaw, pitch, roll
    clock_sigma_s: float = math.nan
    clock_source: str = ""
    calibration_rmse_px: float = math.nan
    focal_px: float = math.nan
    pnp_centre_sigma_m: np.ndarray | None = None   # (K,) per solved image, 3D
    pnp_angle_sigma_deg: np.ndarray | None = None  # (K,) per solved image, norm of omega/phi/kappa sigmas
    readout_s: float = math.nan
    range_m: tuple[float, float] = DEFAULT_RANGE_M
    lever_source: str = "rig solve"
    boresight_source: str = "rig solve"


@dataclass
class ClipBudget:
    clip: ClipSpan
    terms: list[BudgetTerm]
    speed_mps: tuple[float, float]     # median, 95th percentile
    epochs: int

    @property
    def combined(self) -> tuple[float, float]:
        used = [t for t in self.terms if t.available]
        return (math.sqrt(sum(t.low_m ** 2 for t in used)), math.sqrt(sum(t.high_m ** 2 for t in used)))


@dataclass
class RouteBudget:
    t_utc: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    clip: list[str]
    speed_mps: np.ndarray
    gnss_m: np.ndarray
    sync_m: np.ndarray
    rolling_m: np.ndarray
    constant_m: float          # lever, boresight, calibration, PnP at the middle range (RSS)
    combined_m: np.ndarray


@dataclass
class Budget:
    clips: list[ClipBudget]
    route: RouteBudget
    inputs: BudgetInputs
    warnings: list[str] = field(default_factory=list)
    observed: dict | None = None    # from an accuracy.json: rmse_3d, range_3d, n


def _speeds(trajectory: Trajectory, crs: ProjectedCRS) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal speed (m/s) and acceleration (m/s^2) at every epoch (central differences, projected CRS)."""
    E, N = (np.asarray(v, dtype=np.float64) for v in crs.to_projected(trajectory.lat, trajectory.lon))
    if len(E) < 3:
        return np.zeros(len(E)), np.zeros(len(E))
    t = trajectory.t_utc
    vE, vN = np.gradient(E, t), np.gradient(N, t)
    return np.hypot(vE, vN), np.hypot(np.gradient(vE, t), np.gradient(vN, t))


def _gnss_sigma_3d(trajectory: Trajectory) -> tuple[np.ndarray, bool]:
    """Per-epoch 3D GNSS sigma; True if any epoch needed an assumed value (no sigma in the file)."""
    sigma_h, sigma_v = trajectory.sigma_h.copy(), trajectory.sigma_v.copy()
    missing = ~(np.isfinite(sigma_h) & np.isfinite(sigma_v))
    valid = {int(q) for q in Quality}
    for index in np.flatnonzero(missing):
        q = int(trajectory.quality[index])
        h, v = ASSUMED_GNSS_SIGMA[Quality(q) if q in valid else Quality.ESTIMATED]
        sigma_h[index] = h if not np.isfinite(sigma_h[index]) else sigma_h[index]
        sigma_v[index] = v if not np.isfinite(sigma_v[index]) else sigma_v[index]
    return np.sqrt(sigma_h ** 2 + sigma_v ** 2), bool(missing.any())


def _angle_term(name, sigma_deg_pair, rng, source, notes) -> BudgetTerm:
    if not np.all(np.isfinite(sigma_deg_pair)):
        return BudgetTerm(name, math.nan, math.nan, "not available", notes)
    sigma = math.radians(math.hypot(*sigma_deg_pair))
    return BudgetTerm(name, sigma * rng[0], sigma * rng[1], source, notes)


def _constant_terms(inputs: BudgetInputs, rng: tuple[float, float]) -> list[BudgetTerm]:
    terms = []
    lever = np.asarray(inputs.lever_sigma_m, float)
    if np.all(np.isfinite(lever)):
        value = float(np.linalg.norm(lever))
        terms.append(BudgetTerm("Lever arm", value, value, inputs.lever_source,
                                f"x/y/z 1-sigma {lever[0] * 100:.1f}/{lever[1] * 100:.1f}/{lever[2] * 100:.1f} cm"))
    else:
        terms.append(BudgetTerm("Lever arm", math.nan, math.nan, "not available",
                                "no lever-arm 1-sigma: solve the rig (georig rig solve) or give --lever-sigma-m"))
    bore = np.asarray(inputs.boresight_sigma_deg, float)
    terms.append(_angle_term("Boresight", bore[:2], rng, inputs.boresight_source,
                             f"yaw/pitch/roll 1-sigma {bore[0]:.3f}/{bore[1]:.3f}/{bore[2]:.3f} deg x "
                             f"{rng[0]:g}-{rng[1]:g} m range" if np.all(np.isfinite(bore)) else
                             "no boresight 1-sigma: solve the rig or give --boresight-sigma-deg"))
    if math.isfinite(inputs.calibration_rmse_px) and math.isfinite(inputs.focal_px) and inputs.focal_px > 0:
        angle = inputs.calibration_rmse_px / inputs.focal_px
        terms.append(BudgetTerm("Camera calibration", angle * rng[0], angle * rng[1], "calibration",
                                f"{inputs.calibration_rmse_px:.2f} px RMSE, f = {inputs.focal_px:.0f} px, at "
                                f"{rng[0]:g}-{rng[1]:g} m range"))
    else:
        terms.append(BudgetTerm("Camera calibration", math.nan, math.nan, "not available",
                                "no calibration RMSE (give --calib)"))
    if inputs.pnp_centre_sigma_m is not None and len(inputs.pnp_centre_sigma_m):
        centre = np.asarray(inputs.pnp_centre_sigma_m, float)
        angle = np.radians(np.asarray(inputs.pnp_angle_sigma_deg, float))
        low = math.hypot(float(np.median(centre)), float(np.median(angle)) * rng[0])
        high = math.hypot(float(np.percentile(centre, 95)), float(np.percentile(angle, 95)) * rng[1])
        terms.append(BudgetTerm("PnP localization", low, high, "poses",
                                f"{len(centre)} solved images: centre 1-sigma median {100 * np.median(centre):.1f} cm,"
                                f" attitude {np.degrees(np.median(angle)):.3f} deg x range"))
    else:
        terms.append(BudgetTerm("PnP localization", math.nan, math.nan, "not available",
                                "no PnP poses given (--poses POSES.json)"))
    return terms


def _epochs_used(t_utc: np.ndarray, start_utc: float, end_utc: float) -> np.ndarray:
    """Mask of the epochs a clip's frames are interpolated from: those during the clip and the one on each side
    (a clip shorter than the GNSS interval, even a single frame, still lies between two epochs)."""
    mask = np.zeros(len(t_utc), dtype=bool)
    if len(t_utc) == 0 or end_utc < t_utc[0] or start_utc > t_utc[-1]:
        return mask
    first = max(int(np.searchsorted(t_utc, start_utc, side="right")) - 1, 0)
    last = min(int(np.searchsorted(t_utc, end_utc, side="left")), len(t_utc) - 1)
    mask[first:last + 1] = True
    return mask


def compute_budget(trajectory: Trajectory, clips: list[ClipSpan], inputs: BudgetInputs) -> Budget:
    """The budget of each clip and along the route (module docstring)."""
    crs = ProjectedCRS.for_points(trajectory.lat, trajectory.lon)
    speed, accel = _speeds(trajectory, crs)
    gnss3d, assumed = _gnss_sigma_3d(trajectory)
    rng = inputs.range_m
    constant = _constant_terms(inputs, rng)
    mid = 0.5 * (rng[0] + rng[1])
    constant_mid = math.sqrt(sum(((t.low_m + t.high_m) / 2.0) ** 2 for t in _constant_terms(inputs, (mid, mid))
                                 if t.available))
    warnings = []
    if assumed:
        warnings.append("the trajectory gives no accuracy for some epochs: GNSS sigmas assumed from the fix quality")
    clock = inputs.clock_sigma_s if math.isfinite(inputs.clock_sigma_s) else 0.0
    clip_budgets = []
    route_rows = []
    gnss_interval_all = float(np.median(np.diff(trajectory.t_utc))) if len(trajectory) > 1 else math.nan
    for clip in clips:
        inside = _epochs_used(trajectory.t_utc, clip.start_utc, clip.end_utc)
        if inside.sum() < 2:
            warnings.append(f"{clip.name}: fewer than two trajectory epochs during the clip: no budget")
            continue
        t_in = trajectory.t_utc[inside]
        gnss_interval = float(np.median(np.diff(t_in))) if inside.sum() > 1 else gnss_interval_all
        s_low, s_high = float(np.median(speed[inside])), float(np.percentile(speed[inside], 95))
        g = gnss3d[inside]
        terms = [BudgetTerm("GNSS", float(np.median(g)), float(np.percentile(g, 95)),
                            "assumed from fix quality" if assumed else "trajectory",
                            f"median/95th pct of sqrt(sh^2 + sv^2) over {inside.sum()} epochs; "
                            f"Q=1 share {100 * np.mean(trajectory.quality[inside] == Quality.FIX):.0f} %")]
        a_clip = float(np.percentile(accel[inside], 95))
        sync_low = sync_uncertainty(clip.frame_interval_s, gnss_interval, s_low, clock, a_clip)
        sync_high = sync_uncertainty(clip.frame_interval_s, gnss_interval, s_high, clock, a_clip)
        terms.append(BudgetTerm(
            "Time synchronization", sync_low.position_sigma_m, sync_high.position_sigma_m,
            inputs.clock_source or "clock unknown: not included (measure it: georig sync, rig solve)",
            f"frames every {1000 * clip.frame_interval_s:.0f} ms, GNSS every {1000 * gnss_interval:.0f} ms, "
            f"clock 1-sigma {1000 * clock:.0f} ms -> {1000 * sync_low.time_sigma_s:.0f} ms at "
            f"{s_low:.1f}-{s_high:.1f} m/s; interpolation chord {100 * sync_low.interpolation_error_m:.1f} cm at "
            f"{a_clip:.2f} m/s^2 (95th pct acceleration)"))
        terms += constant
        if math.isfinite(inputs.readout_s):
            terms.append(BudgetTerm("Rolling shutter", s_low * inputs.readout_s / SQRT12,
                                    s_high * inputs.readout_s / SQRT12, "given readout",
                                    f"readout {1000 * inputs.readout_s:.1f} ms: up to "
                                    f"{100 * s_high * inputs.readout_s:.1f} cm between first and last row"))
        else:
            terms.append(BudgetTerm("Rolling shutter", math.nan, math.nan, "not available",
                                    "readout time unknown (give --readout-ms)"))
        clip_budgets.append(ClipBudget(clip, terms, (s_low, s_high), int(inside.sum())))
        for index in np.flatnonzero(inside):
            sync = sync_uncertainty(clip.frame_interval_s, gnss_interval, float(speed[index]), clock, a_clip)
            rolling = float(speed[index]) * inputs.readout_s / SQRT12 if math.isfinite(inputs.readout_s) else 0.0
            route_rows.append((index, clip.name, sync.position_sigma_m, rolling))
    idx = np.array([r[0] for r in route_rows], dtype=int)
    sync_m = np.array([r[2] for r in route_rows])
    rolling_m = np.array([r[3] for r in route_rows])
    gnss_m = gnss3d[idx] if len(idx) else np.zeros(0)
    route = RouteBudget(trajectory.t_utc[idx], trajectory.lat[idx], trajectory.lon[idx], [r[1] for r in route_rows],
                        speed[idx], gnss_m, sync_m, rolling_m, constant_mid,
                        np.sqrt(gnss_m ** 2 + sync_m ** 2 + rolling_m ** 2 + constant_mid ** 2))
    return Budget(clip_budgets, route, inputs, warnings)
