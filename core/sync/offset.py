"""Clock offset of a Tesla clip against an external GNSS trajectory, from what both measure. No control points.

The offset `time_offset_s` is what must be added to the clip's frame times (from its time source) to get true
UTC (as `RigCamera.time_offset_s`). It is found by matching the car's SEI telemetry, frame by frame, with the
motion that the trajectory implies (`core.sync.kinematics`):

1. Coarse: the car's GPS fixes against the trajectory's positions over the whole search range (unambiguous,
   about a tenth of a second), then the speed profile in a few seconds around that.
2. Fine: a least-squares fit per channel: speed (`v_sei(t) = scale * v_gnss(t + offset)`: the scale takes
   the odometer's tyre-size error), heading (`psi_sei(t) = psi_gnss(t + offset) + bias`, where the car turns),
   and position (`p_sei(t) = p_gnss(t + offset) + bias`). Each channel's 1-sigma comes from its residuals and
   the fit's curvature (`sigma_r^2 (J^T J)^-1`), inflated for the residuals' serial correlation (AR(1):
   `(1 + rho) / (1 - rho)`), so 36 frames a second of smooth errors do not count as 36 independent ones.
3. The answer combines the dynamic channels (speed, heading) by inverse variance, inflated when they disagree.
   The car's GPS positions are not in the combination: they lag by the receiver's unknown latency (a
   consumer GNSS reports a fix some 0.1-0.5 s late) and are held for a second; they give the coarse lock, a
   cross-check, and the answer only when the drive has no dynamics at all.

Verdicts: `constrained` (sigma <= `SIGMA_CONSTRAINED_S`), `weak` (dynamics present but sigma larger) and
`unconstrained`: the drive neither changes speed (RMS along-track acceleration under `MIN_ACCEL_RMS`) nor
turns (RMS yaw rate under `MIN_YAW_RATE_RMS`), as at constant speed on a straight road; then only the car's
GPS (if any) places the clip, to its own lag and noise.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from core.numbers import signed
from core.timing.utc import iso_utc_ms
from core.errors import GeorigInputError
from core.progress import Progress, ensure_progress
from core.sync.kinematics import GnssKinematics
from core.tesla.sei import SeiTrack, read_sei
from core.tesla.telemetry import CAR_GPS_SIGMA_M, fix_mask
from core.trajectory.model import Trajectory

MAX_OFFSET_S = 120.0           # default search range, +-
SIGMA_CONSTRAINED_S = 0.05
MIN_ACCEL_RMS = 0.1            # m/s^2 along track over the clip
MIN_YAW_RATE_RMS = 1.0         # deg/s over the clip
MIN_SPEED_MPS = 0.5            # speed samples below this (near standstill) are not compared
MIN_HEADING_SPEED_MPS = 3.0    # heading of a slow vehicle is noise
STEPPED_FRACTION = 0.5         # a channel repeating its previous value this often is held between updates
COARSE_POSITION_STEP_S = 0.1
COARSE_SPEED_STEP_S = 0.02
COARSE_SPEED_WINDOW_S = 3.0
FINE_WINDOW_S = 1.0            # the fine fit stays within this of the coarse value
POSITION_LAG_ALLOWANCE_S = 1.0   # a car GPS fix is held up to 1 s and reported some tenths of a second late
GEAR_REVERSE = 2
AGREE_SIGMAS = 5.0
GNSS_ERROR_CORRELATION_S = 4.0   # one independent camera GNSS error per this (an AR(1) of time constant 2 s)


@dataclass
class ChannelFit:
    """One channel's own estimate of the offset."""

    name: str                  # "speed", "heading" or "position"
    offset_s: float
    sigma_s: float
    samples: int
    rms: float                 # residual RMS, in `unit`
    unit: str
    stepped: bool              # held between updates: only the frames where it changed were used
    informative: bool          # the drive's dynamics constrain this channel (see module docstring)
    parameters: dict[str, float] = field(default_factory=dict)  # scale, bias_deg, bias_e_m, ...


@dataclass
class SyncResult:
    time_offset_s: float       # add to the clip's frame times to get true UTC (s)
    sigma_s: float             # 1-sigma (s)
    method: str                # channels combined: "speed+heading", "speed", "heading", "position", "none"
    verdict: str               # "constrained", "weak" or "unconstrained"
    video: Path
    coarse_offset_s: float
    speed_scale: float         # SEI speed / GNSS speed (odometer scale), NaN without a speed fit
    frames: int                # frames with SEI telemetry
    channels: list[ChannelFit] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    # For plots (the app): `t_utc` (frame times + offset), `sei_speed_mps`, `gnss_speed_mps` (the trajectory's
    # at those times), `sei_heading_deg`, `gnss_heading_deg`; the car's fixes `fix_t_utc`, `fix_lat`, `fix_lon`.
    profiles: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def message(self) -> str:
        text = (f"{self.video.name}: offset {signed(self.time_offset_s, 3)} s ± {self.sigma_s * 1000:.1f} ms "
                f"({self.method}, {self.verdict})")
        if self.verdict == "unconstrained":
            text += ": the drive has no speed change or turn to time it by"
        return text

    def as_dict(self) -> dict:
        return {"video": str(self.video), "time_offset_s": self.time_offset_s, "sigma_s": self.sigma_s,
                "method": self.method, "verdict": self.verdict, "coarse_offset_s": self.coarse_offset_s,
                "speed_scale": self.speed_scale, "frames": self.frames,
                "channels": [{"name": c.name, "offset_s": c.offset_s, "sigma_s": c.sigma_s, "samples": c.samples,
                              "rms": c.rms, "unit": c.unit, "stepped": c.stepped, "informative": c.informative,
                              **c.parameters} for c in self.channels],
                "warnings": list(self.warnings)}


@dataclass
class _Samples:
    t: np.ndarray              # UTC of the frames (before the offset)
    values: np.ndarray         # (N,) or (N, 2)
    stepped: bool


def _held_value_samples(t: np.ndarray, values: np.ndarray) -> _Samples:
    """All samples, or only those where a held (stepped) value changed, the first one excluded (unknown age)."""
    if len(values) < 3:
        return _Samples(t, values, False)
    flat = values.reshape(len(values), -1)
    repeated = np.all(flat[1:] == flat[:-1], axis=1)
    if repeated.mean() < STEPPED_FRACTION:
        return _Samples(t, values, False)
    changed = np.flatnonzero(~repeated) + 1
    return _Samples(t[changed], values[changed], True)


def _observations(track: SeiTrack, t_frames: np.ndarray, kin: GnssKinematics):
    speed = np.abs(track["vehicle_speed_mps"])
    gear = track["gear_state"]
    ok = track.has_sei & np.isfinite(speed)
    speed_samples = _held_value_samples(t_frames[ok], speed[ok])
    keep = speed_samples.values >= MIN_SPEED_MPS
    speed_samples = _Samples(speed_samples.t[keep], speed_samples.values[keep], speed_samples.stepped)

    heading = track["heading_deg"]
    ok = track.has_sei & np.isfinite(heading) & (speed >= MIN_HEADING_SPEED_MPS) & (gear != GEAR_REVERSE)
    heading_samples = _held_value_samples(t_frames[ok], heading[ok])

    fixes = fix_mask(track)
    lat, lon = track["latitude_deg"][fixes], track["longitude_deg"][fixes]
    fix_samples = _held_value_samples(t_frames[fixes], np.column_stack([lat, lon]))
    local = kin.local_positions(fix_samples.values[:, 0], fix_samples.values[:, 1]) if len(fix_samples.t) \
        else np.zeros((0, 2))
    return speed_samples, heading_samples, _Samples(fix_samples.t, local, fix_samples.stepped)


def _wrap180(angle_deg):
    return (np.asarray(angle_deg) + 180.0) % 360.0 - 180.0


def _inflation(residuals: np.ndarray) -> float:
    """Variance inflation for serially correlated residuals (AR(1) from the lag-1 autocorrelation)."""
    r = residuals.reshape(len(residuals), -1)
    if len(r) < 4:
        return 1.0
    r = r - r.mean(axis=0)
    denominator = float(np.sum(r * r))
    if denominator <= 0:
        return 1.0
    rho = float(np.clip(np.sum(r[1:] * r[:-1]) / denominator, 0.0, 0.98))
    return (1.0 + rho) / (1.0 - rho)


def _offset_sigma(fit, samples: int, min_inflation: float = 1.0) -> float:
    """1-sigma of the offset (parameter 0) from the residuals, the Jacobian, and their serial correlation
    (at least `min_inflation`: errors known to be correlated over a number of samples)."""
    residuals = fit.fun
    dof = max(residuals.size - fit.x.size, 1)
    variance = float(residuals @ residuals) / dof
    try:
        covariance = np.linalg.inv(fit.jac.T @ fit.jac) * variance
    except np.linalg.LinAlgError:
        return float("inf")
    value = float(covariance[0, 0])
    if not np.isfinite(value) or value < 0:
        return float("inf")
    stacked = residuals.reshape(samples, -1)
    return float(np.sqrt(value * max(_inflation(stacked), min_inflation)))


def _usable(t: np.ndarray, kin: GnssKinematics, center: float) -> np.ndarray:
    """Samples whose times stay inside the trajectory for every offset within the fine window."""
    lo = kin.motion(t + center - FINE_WINDOW_S)["speed"]
    hi = kin.motion(t + center + FINE_WINDOW_S)["speed"]
    mid = kin.motion(t + center)["speed"]
    return np.isfinite(lo) & np.isfinite(hi) & np.isfinite(mid)


def _robust_refit(run, keep: np.ndarray):
    """Fit, drop residuals beyond 4 robust sigma (per sample), fit again."""
    fit = run(keep)
    r = fit.fun.reshape(int(keep.sum()), -1)
    norm = np.sqrt(np.sum(r * r, axis=1))
    scale = 1.4826 * float(np.median(np.abs(norm - np.median(norm)))) + 1e-12
    good = norm <= np.median(norm) + 4.0 * scale
    if good.all() or good.sum() < 10:
        return fit, keep
    refined = keep.copy()
    refined[np.flatnonzero(keep)[~good]] = False
    return run(refined), refined


def _fit_speed(samples: _Samples, kin: GnssKinematics, center: float, frame_interval: float) -> ChannelFit | None:
    keep = _usable(samples.t, kin, center)
    if keep.sum() < 10:
        return None
    t_all, v_all = samples.t, samples.values
    v_gnss = kin.motion(t_all[keep] + center)["speed"]
    scale0 = float(np.sum(v_all[keep] * v_gnss) / np.sum(v_gnss * v_gnss))

    def run(mask):
        t, v = t_all[mask], v_all[mask]

        def residuals(p):
            return v - p[1] * kin.motion(t + p[0])["speed"]

        def jacobian(p):
            m = kin.motion(t + p[0])
            return np.column_stack([-p[1] * m["along_accel"], -m["speed"]])

        return least_squares(residuals, [center, scale0], jac=jacobian, method="trf", x_scale=[0.01, 0.01],
                             bounds=([center - FINE_WINDOW_S, 0.5], [center + FINE_WINDOW_S, 1.5]))

    fit, keep = _robust_refit(run, keep)
    n = int(keep.sum())
    accel = kin.motion(t_all[keep] + fit.x[0])["along_accel"]
    sigma = _offset_sigma(fit, n)
    if samples.stepped:
        sigma = float(np.hypot(sigma, frame_interval / np.sqrt(12.0)))
    return ChannelFit("speed", float(fit.x[0]), sigma, n, float(np.sqrt(np.mean(fit.fun ** 2))), "m/s",
                      samples.stepped, float(np.sqrt(np.mean(accel ** 2))) >= MIN_ACCEL_RMS,
                      {"scale": float(fit.x[1]), "accel_rms_mps2": float(np.sqrt(np.mean(accel ** 2)))})


def _fit_heading(samples: _Samples, kin: GnssKinematics, center: float, frame_interval: float
                 ) -> ChannelFit | None:
    keep = _usable(samples.t, kin, center)
    keep[keep] &= kin.motion(samples.t[keep] + center)["speed"] >= MIN_HEADING_SPEED_MPS
    if keep.sum() < 10:
        return None
    t_all, h_all = samples.t, samples.values
    bias0 = float(np.median(_wrap180(h_all[keep] - kin.motion(t_all[keep] + center)["heading"])))

    def run(mask):
        t, h = t_all[mask], h_all[mask]

        def residuals(p):
            return _wrap180(h - kin.motion(t + p[0])["heading"] - p[1])

        def jacobian(p):
            m = kin.motion(t + p[0])
            return np.column_stack([-m["yaw_rate"], -np.ones_like(t)])

        return least_squares(residuals, [center, bias0], jac=jacobian, method="trf", x_scale=[0.01, 0.1],
                             bounds=([center - FINE_WINDOW_S, -180.0], [center + FINE_WINDOW_S, 180.0]))

    fit, keep = _robust_refit(run, keep)
    n = int(keep.sum())
    yaw = kin.motion(t_all[keep] + fit.x[0])["yaw_rate"]
    sigma = _offset_sigma(fit, n)
    if samples.stepped:
        sigma = float(np.hypot(sigma, frame_interval / np.sqrt(12.0)))
    yaw_rms = float(np.sqrt(np.mean(yaw ** 2)))
    return ChannelFit("heading", float(fit.x[0]), sigma, n, float(np.sqrt(np.mean(fit.fun ** 2))), "deg",
                      samples.stepped, yaw_rms >= MIN_YAW_RATE_RMS,
                      {"bias_deg": float(fit.x[1]), "yaw_rate_rms_dps": yaw_rms})


def _fit_position(samples: _Samples, kin: GnssKinematics, center: float, turning: bool,
                  bias_sigma_m: float = CAR_GPS_SIGMA_M, min_inflation: float = 1.0) -> ChannelFit | None:
    """Offset (and, where the path turns, the car GPS's constant bias) from the fixes. On a straight path a
    bias along it is the same as an offset: then no bias is fitted and the sigma includes
    `bias_sigma_m / speed` for it (the receiver's 1-sigma, the car's `CAR_GPS_SIGMA_M` by default)."""
    keep = _usable(samples.t, kin, center)
    if keep.sum() < 5:
        return None
    t_all, p_all = samples.t, samples.values
    free = 3 if turning else 1

    def run(mask):
        t, p = t_all[mask], p_all[mask]

        def residuals(x):
            bias = x[1:3] if free == 3 else 0.0
            return (p - kin.position(t + x[0]) - bias).ravel()

        def jacobian(x):
            v = kin.velocity(t + x[0])
            jac = np.zeros((2 * len(t), free))
            jac[0::2, 0], jac[1::2, 0] = -v[:, 0], -v[:, 1]
            if free == 3:
                jac[0::2, 1] = -1.0
                jac[1::2, 2] = -1.0
            return jac

        x0 = [center, *np.median(p - kin.position(t + center), axis=0)][:free]
        lo, hi = [center - FINE_WINDOW_S, -1e3, -1e3][:free], [center + FINE_WINDOW_S, 1e3, 1e3][:free]
        return least_squares(residuals, x0, jac=jacobian, method="trf", x_scale=[0.01, 0.1, 0.1][:free],
                             bounds=(lo, hi))

    fit, keep = _robust_refit(run, keep)
    n = int(keep.sum())
    residual = fit.fun.reshape(n, 2)
    sigma = _offset_sigma(fit, n, min_inflation)
    parameters = {"bias_e_m": float(fit.x[1]), "bias_n_m": float(fit.x[2])} if free == 3 else {}
    if free == 1:
        speed = float(np.nanmean(kin.motion(t_all[keep] + fit.x[0])["speed"]))
        sigma = float(np.hypot(sigma, bias_sigma_m / max(speed, 1.0)))
    return ChannelFit("position", float(fit.x[0]), sigma, n,
                      float(np.sqrt(np.mean(np.sum(residual ** 2, axis=1)))), "m", samples.stepped, False,
                      parameters)


def _coarse_offset(speed: _Samples, fixes: _Samples, kin: GnssKinematics, t_frames: np.ndarray,
                   max_offset_s: float) -> float:
    """Position over the whole range (when the car had fixes), then speed in a few seconds around it."""
    span0, span1 = kin.span
    clip0, clip1 = float(np.min(t_frames)), float(np.max(t_frames))
    length = max(clip1 - clip0, 1e-3)
    lo = max(-max_offset_s, span0 - clip1 + 0.5 * length)   # at least half the clip inside the trajectory
    hi = min(max_offset_s, span1 - clip0 - 0.5 * length)
    if hi < lo:
        raise GeorigInputError(
            f"the trajectory ({iso_utc_ms(span0)} to {iso_utc_ms(span1)}) does not overlap the clip ({iso_utc_ms(clip0)} to "
            f"{iso_utc_ms(clip1)}) within ±{max_offset_s:.0f} s: check the trajectory, the time source and --tz")
    grid_t = np.arange(span0, span1, 0.02)
    center = 0.5 * (lo + hi)
    window = (lo, hi)
    if len(fixes.t) >= 3:
        grid_pos = kin.position(grid_t)
        candidates = np.arange(lo, hi + 1e-9, COARSE_POSITION_STEP_S)
        costs = np.array([_position_cost(fixes, grid_t, grid_pos, d) for d in candidates])
        if np.isfinite(costs).any():
            best = int(np.nanargmin(costs))
            center = float(candidates[best])
            window = (max(lo, center - COARSE_SPEED_WINDOW_S), min(hi, center + COARSE_SPEED_WINDOW_S))
    accel = kin.motion(t_frames + center)["along_accel"]
    accel_rms = float(np.sqrt(np.nanmean(accel ** 2))) if np.isfinite(accel).any() else 0.0
    if len(speed.t) >= 10 and (accel_rms >= MIN_ACCEL_RMS or len(fixes.t) < 3):
        grid_speed = kin.motion(grid_t)["speed"]
        candidates = np.arange(window[0], window[1] + 1e-9, COARSE_SPEED_STEP_S)
        costs = np.array([_speed_cost(speed, grid_t, grid_speed, d) for d in candidates])
        if np.isfinite(costs).any():
            center = float(candidates[int(np.nanargmin(costs))])
    return center


def _position_cost(fixes: _Samples, grid_t, grid_pos, offset: float) -> float:
    t = fixes.t + offset
    east = np.interp(t, grid_t, grid_pos[:, 0], left=np.nan, right=np.nan)
    north = np.interp(t, grid_t, grid_pos[:, 1], left=np.nan, right=np.nan)
    distance = np.hypot(fixes.values[:, 0] - east, fixes.values[:, 1] - north)
    ok = np.isfinite(distance)
    return float(np.median(distance[ok])) if ok.sum() >= max(3, 0.5 * len(t)) else np.nan


def _speed_cost(speed: _Samples, grid_t, grid_speed, offset: float) -> float:
    model = np.interp(speed.t + offset, grid_t, grid_speed, left=np.nan, right=np.nan)
    ok = np.isfinite(model)
    if ok.sum() < max(10, 0.5 * len(model)):
        return np.nan
    v, m = speed.values[ok], model[ok]
    scale = float(np.sum(v * m) / max(np.sum(m * m), 1e-12))
    return float(np.sqrt(np.mean((v - scale * m) ** 2)))



def _consistent_with_speed(fits: list[ChannelFit], warnings: list[str], video: Path) -> list[ChannelFit]:
    """The speed fit (the primary channel) and the others that agree with it within `AGREE_SIGMAS` sigma.

    A heading the car holds between GPS updates without repeating it exactly (noise on every frame) looks
    continuous but lags: it is dropped here rather than averaged in."""
    speed = next((f for f in fits if f.name == "speed"), None)
    if speed is None:
        return fits
    kept = [speed]
    for fit in fits:
        if fit is speed:
            continue
        if abs(fit.offset_s - speed.offset_s) <= AGREE_SIGMAS * float(np.hypot(fit.sigma_s, speed.sigma_s)):
            kept.append(fit)
        else:
            warnings.append(f"{video}: the {fit.name} fit ({signed(fit.offset_s, 3)} s ± {fit.sigma_s * 1000:.0f} ms) "
                            f"disagrees with the speed fit ({signed(speed.offset_s, 3)} s ± {speed.sigma_s * 1000:.0f} "
                            f"ms) and is left out (a lagging or held {fit.name} in the telemetry?)")
    return kept


def _combine(fits: list[ChannelFit]) -> tuple[float, float]:
    """Inverse-variance mean of the fits, its sigma inflated by sqrt(chi2/dof) when they disagree."""
    offsets = np.array([f.offset_s for f in fits])
    weights = 1.0 / np.array([f.sigma_s for f in fits]) ** 2
    mean = float(np.sum(weights * offsets) / np.sum(weights))
    sigma = float(np.sqrt(1.0 / np.sum(weights)))
    if len(fits) > 1:
        chi2 = float(np.sum(weights * (offsets - mean) ** 2)) / (len(fits) - 1)
        sigma *= max(1.0, np.sqrt(chi2))
    return mean, sigma


def estimate_clip_offset(video_path: str | Path, frame_times_utc, trajectory: Trajectory,
                         progress: Progress | None = None, max_offset_s: float = MAX_OFFSET_S) -> SyncResult:
    """`clip_offset` of the clip at `video_path` (its SEI read here: a thin wrapper for callers without it)."""
    video_path = Path(video_path)
    return clip_offset(read_sei(video_path, ensure_progress(progress)), frame_times_utc, trajectory, video_path,
                       max_offset_s)


def clip_offset(track: SeiTrack, frame_times_utc, trajectory: Trajectory, video_path: str | Path = "",
                max_offset_s: float = MAX_OFFSET_S) -> SyncResult:
    """The clock offset of a Tesla clip (seconds to add to `frame_times_utc`) against `trajectory`.

    `track`: the clip's SEI telemetry (`core.tesla.sei.read_sei`, decoded once by the caller);
    `frame_times_utc`: (N,) UTC POSIX seconds of every frame in presentation order, from the clip's chosen
    time source (`core.timing.frame_times.frame_times_utc`). `trajectory`: an external GNSS trajectory (PPK,
    RTK, ...). `video_path` names the clip in messages. Searches ±`max_offset_s`. Raises `GeorigInputError`
    for a trajectory that does not overlap the clip.
    """
    video_path = Path(video_path)
    t_frames = np.asarray(frame_times_utc, dtype=np.float64)
    if t_frames.shape != (len(track),):
        raise GeorigInputError(f"{t_frames.size} frame times given for {len(track)} frames", video_path)
    warnings = list(track.warnings)
    margin = max_offset_s + FINE_WINDOW_S + 5.0
    kin = GnssKinematics(trajectory, float(t_frames.min()) - margin, float(t_frames.max()) + margin)
    speed, heading, fixes = _observations(track, t_frames, kin)
    if not np.nanmax(np.abs(track["vehicle_speed_mps"])) >= MIN_SPEED_MPS:
        warnings.append(f"{video_path}: the car did not move (speed under {MIN_SPEED_MPS} m/s on every frame): "
                        f"nothing to time the clip by")
    coarse = _coarse_offset(speed, fixes, kin, t_frames, max_offset_s)
    frame_interval = float(np.median(np.diff(track.t_video_s))) if len(track) > 1 else 0.0
    fits = [f for f in (_fit_speed(speed, kin, coarse, frame_interval),
                        _fit_heading(heading, kin, coarse, frame_interval)) if f is not None]
    turning = any(f.name == "heading" and f.informative for f in fits)
    position = _fit_position(fixes, kin, coarse, turning) if len(fixes.t) >= 5 else None
    dynamic = [f for f in fits if f.informative and np.isfinite(f.sigma_s)]
    dynamic = _consistent_with_speed(dynamic, warnings, video_path)
    if dynamic:
        offset, sigma = _combine(dynamic)
        method = "+".join(f.name for f in dynamic)
        verdict = "constrained" if sigma <= SIGMA_CONSTRAINED_S else "weak"
    elif position is not None and np.isfinite(position.sigma_s):
        offset, sigma = position.offset_s, float(np.hypot(position.sigma_s, POSITION_LAG_ALLOWANCE_S))
        method, verdict = "position", "unconstrained"
    else:  # nothing places the clip: keep its time source, with the search range as the uncertainty
        offset, sigma, method, verdict = 0.0, max_offset_s / np.sqrt(3.0), "none", "unconstrained"
    if position is not None:
        fits.append(position)
        if method != "position":
            allowed = 3.0 * float(np.hypot(position.sigma_s, sigma)) + POSITION_LAG_ALLOWANCE_S
            if abs(position.offset_s - offset) > allowed:
                warnings.append(f"{video_path}: the car's GPS positions put the offset at "
                                f"{signed(position.offset_s, 2)} s, the speed/heading fit at {signed(offset, 3)} s: "
                                f"is the trajectory from this drive (or does the car's GPS lag that much)?")
    speed_fit = next((f for f in fits if f.name == "speed"), None)
    scale = speed_fit.parameters["scale"] if speed_fit is not None else float("nan")
    if speed_fit is not None and abs(scale - 1.0) > 0.1:
        warnings.append(f"{video_path}: the car's speed is {scale:.2f} x the trajectory's: is the trajectory "
                        f"from this drive?")
    if any(abs(f.offset_s - coarse) >= FINE_WINDOW_S * 0.999 for f in fits if f in dynamic):
        warnings.append(f"{video_path}: a fine fit ran to the edge of its ±{FINE_WINDOW_S:.0f} s window")
    return SyncResult(time_offset_s=float(offset), sigma_s=float(sigma), method=method, verdict=verdict,
                      video=video_path, coarse_offset_s=float(coarse), speed_scale=float(scale),
                      frames=int(track.has_sei.sum()), channels=fits, warnings=warnings,
                      profiles=_profiles(track, t_frames, kin, offset))


def _profiles(track: SeiTrack, t_frames: np.ndarray, kin: GnssKinematics, offset: float) -> dict[str, np.ndarray]:
    """What a plot of the fit needs: per frame with SEI, its corrected UTC, the car's and the GNSS speed."""
    frames = track.has_sei
    t = t_frames[frames] + offset
    fixes = fix_mask(track)
    return {"t_utc": t, "sei_speed_mps": np.abs(track["vehicle_speed_mps"][frames]),
            "gnss_speed_mps": kin.motion(t)["speed"], "sei_heading_deg": track["heading_deg"][frames],
            "gnss_heading_deg": kin.motion(t)["heading"], "fix_t_utc": t_frames[fixes] + offset,
            "fix_lat": track["latitude_deg"][fixes], "fix_lon": track["longitude_deg"][fixes]}


def estimate_gnss_offset(video_path: str | Path, sample_times_utc, lat, lon, speed_mps, trajectory: Trajectory,
                         receiver_sigma_m: float = CAR_GPS_SIGMA_M, max_offset_s: float = MAX_OFFSET_S
                         ) -> SyncResult:
    """The clock offset of a clip that carries its own GNSS (a camera's GPMF or CAMM track) against a precise
    `trajectory`: seconds to add to the clip's times so that its GNSS samples meet the trajectory.

    `sample_times_utc`: (N,) UTC of the camera's GNSS samples on the clip's clock (the frames' time source
    plus each sample's PTS), `lat`/`lon` their fixes, `speed_mps` their ground speed (NaN where none). The
    camera's fixes are timed by the clip's own PTS, so (unlike a car's CAN-bus speed and held GPS) its
    positions are a primary channel: fitted with a constant bias where the path turns, else without one and
    with `receiver_sigma_m / speed` in the sigma (a bias along a straight path is an offset). A consumer
    receiver's errors are correlated over seconds (multipath, its own filter): the position sigma counts at
    most one independent sample per `GNSS_ERROR_CORRELATION_S`, however fast the samples come. Its speed
    (Doppler) is fitted as in `estimate_clip_offset` and combined where the drive changes speed. Verdicts as
    `estimate_clip_offset`; the receiver's own latency is in the answer, as it is in the frames' positions.
    """
    video_path = Path(video_path)
    t = np.asarray(sample_times_utc, dtype=np.float64)
    margin = max_offset_s + FINE_WINDOW_S + 5.0
    kin = GnssKinematics(trajectory, float(t.min()) - margin, float(t.max()) + margin)
    fixes = _Samples(t, kin.local_positions(lat, lon), False)
    speed = np.abs(np.asarray(speed_mps, dtype=np.float64))
    moving = np.isfinite(speed) & (speed >= MIN_SPEED_MPS)
    speed_samples = _Samples(t[moving], speed[moving], False)
    warnings: list[str] = []
    coarse = _coarse_offset(speed_samples, fixes, kin, t, max_offset_s)
    interval = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    yaw = kin.motion(t + coarse)["yaw_rate"]
    turning = bool(np.isfinite(yaw).any() and np.sqrt(np.nanmean(yaw ** 2)) >= MIN_YAW_RATE_RMS)
    inflation = max(1.0, GNSS_ERROR_CORRELATION_S / interval) if interval > 0 else 1.0
    position = _fit_position(fixes, kin, coarse, turning, receiver_sigma_m, inflation) if len(t) >= 5 else None
    fits = [f for f in (_fit_speed(speed_samples, kin, coarse, interval), position) if f is not None]
    if position is not None:
        position.informative = True
    used = [f for f in fits if f.informative and np.isfinite(f.sigma_s)]
    if used:
        offset, sigma = _combine(used)
        method = "+".join(f.name for f in used)
        verdict = "constrained" if sigma <= SIGMA_CONSTRAINED_S else "weak"
    else:
        offset, sigma, method, verdict = 0.0, max_offset_s / np.sqrt(3.0), "none", "unconstrained"
        warnings.append(f"{video_path}: the camera's GNSS does not overlap the trajectory enough to time the clip")
    speed_fit = next((f for f in fits if f.name == "speed"), None)
    scale = speed_fit.parameters["scale"] if speed_fit is not None else float("nan")
    return SyncResult(time_offset_s=float(offset), sigma_s=float(sigma), method=method, verdict=verdict,
                      video=video_path, coarse_offset_s=float(coarse), speed_scale=float(scale), frames=len(t),
                      channels=fits, warnings=warnings,
                      profiles={"t_utc": t + offset, "sei_speed_mps": speed, "gnss_speed_mps":
                                kin.motion(t + offset)["speed"], "fix_t_utc": t + offset,
                                "fix_lat": np.asarray(lat), "fix_lon": np.asarray(lon)})
