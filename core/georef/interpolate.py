"""Vehicle poses at arbitrary UTC times from a GNSS trajectory: position, heading, pitch, speed, accuracy.

Everything is computed in the projected CRS (E, N, ellipsoidal h; metres), a local metric frame, never in
degrees. Positions are interpolated by a cubic spline through the epochs (default) or linearly between them
(the paper; `method`).

Heading, pitch and speed come from the antenna's velocity. Three models, `heading_model`:

- `"spline"` (default): the velocity of a smoothing spline fitted to the epochs (`core.georef.splines`). Where
  the trajectory states every epoch's sigmas (RTKLIB .pos sdn/sde/sdu, NMEA GST, a CSV's sigma columns) the
  epochs are weighted by 1/sigma^2 (per horizontal axis sigma_h / sqrt(2), sigma_h being the horizontal RMS)
  and the smoothing matches the weighted residuals to the stated noise (the discrepancy principle, guarded
  against optimistic and pessimistic sigmas: see `core.georef.splines`); without sigmas it is chosen by
  generalised cross-validation. It follows the track through turns (0.001 deg on an exact 5 Hz track in a
  90-degree turn at 11.2 m/s; with the paper's PPK noise, 3.2 mm per axis, 9 mm up, stated 4 and 11 mm, 0.10 deg
  worst in the turn with the stated sigmas against 0.15 deg by GCV; bench/heading_models.py). Below
  `SPLINE_HEADING_MIN_SPEED_MPS`, where noise dominates the direction, the centred chords below take over.
- `"centred"`: the paper's 3-point moving average of the epochs, then the circular mean of the bearings of
  chords **centred on t**, from p(t - w) to p(t + w) for w in `heading_windows_s` (0.1, 0.2, 0.3 s): no lag,
  but chords still cut corners (0.21 deg in the same turn).
- the paper's own look-ahead bearings, p(t) to p(t + 0.2/0.4/0.6 s), kept as `lookahead_heading_grid_deg` so
  tests and reports can measure its lag in turns (4.7 deg in that turn); never used for export.

Bearings in the projected CRS are grid azimuths; `heading_true_deg = heading_grid_deg + gamma` (CONVENTIONS.md).
`R_world_vehicle` uses the grid azimuth, so a lever arm rotated by it lands in the projected CRS.
Below `min_speed_mps` the bearing is noise: the last good heading (and pitch) is held.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from core.checks import check_positive
from core.errors import GeorigInputError
from core.geo.crs import ProjectedCRS
from core.geo.rotations import R_world_vehicle_from_attitude
from core.georef.splines import NaturalCubicSpline, smoothing_spline
from core.trajectory.model import Trajectory

METHODS = ("linear", "spline")
# Positions between epochs: a cubic spline through the epochs follows a curved path; linear interpolation (the
# paper's) cuts the chord, by a * dt^2 / 8 for a lateral acceleration a (2.4 cm in the demo's 90-degree turn at
# 11.2 m/s and 5 Hz, against 0.7 cm for the spline). Export, rig solve and check points use the same default.
DEFAULT_METHOD = "spline"
HEADING_MODELS = ("spline", "centred")
# Below this speed the spline's velocity direction is dominated by noise (it scales as sigma / speed); the
# centred chords, which smooth over +/-0.3 s, take over there.
SPLINE_HEADING_MIN_SPEED_MPS = 3.0
PAPER_LOOKAHEAD_S = (0.2, 0.4, 0.6)
REASON_OUTSIDE = "outside the trajectory"
REASON_GAP = "in a trajectory gap"
REASON_NO_HEADING = "no heading (the vehicle never moved)"


@dataclass
class VehiclePoses:
    """Vehicle poses at N times. Positions are the antenna in the projected CRS `crs` (E, N, ellipsoidal h, m)."""

    t_utc: np.ndarray             # (N,) POSIX seconds, UTC
    position: np.ndarray          # (N, 3) antenna E, N, h (m)
    R_world_vehicle: np.ndarray   # (N, 3, 3) vehicle (x fwd, y left, z up) to world (E, N, U of the CRS)
    heading_true_deg: np.ndarray  # (N,) clockwise from true north, [0, 360)
    heading_grid_deg: np.ndarray  # (N,) clockwise from grid north, [0, 360)
    pitch_deg: np.ndarray         # (N,) nose up positive
    speed_mps: np.ndarray         # (N,) horizontal speed
    sigma_h: np.ndarray           # (N,) m, 1-sigma horizontal (NaN unknown)
    sigma_v: np.ndarray           # (N,) m, 1-sigma vertical (NaN unknown)
    quality: np.ndarray           # (N,) int, the worse `Quality` of the two bracketing epochs
    valid: np.ndarray             # (N,) bool
    meridian_convergence_deg: np.ndarray  # (N,) gamma at the antenna: grid = true - gamma
    reason: list[str]             # (N,) "" where valid, else why not
    crs: ProjectedCRS
    heading_held: np.ndarray      # (N,) bool: speed below the minimum, heading held from the last good one

    def __len__(self) -> int:
        return int(self.t_utc.shape[0])

    @property
    def lat_lon(self) -> tuple[np.ndarray, np.ndarray]:
        return self.crs.to_geographic(self.position[:, 0], self.position[:, 1])


def _circular_mean_deg(directions_e: np.ndarray, directions_n: np.ndarray) -> np.ndarray:
    """Grid azimuth (deg, [0, 360)) of the sum of unit vectors along the given (E, N) directions, per row."""
    norm = np.hypot(directions_e, directions_n)
    with np.errstate(invalid="ignore", divide="ignore"):
        ue = np.where(norm > 0, directions_e / norm, 0.0).sum(axis=-1)
        un = np.where(norm > 0, directions_n / norm, 0.0).sum(axis=-1)
    return np.mod(np.degrees(np.arctan2(ue, un)), 360.0)


def _require_metres(crs: ProjectedCRS) -> None:
    """Lever arms, speeds and accuracies are metres: a CRS in feet (many US state planes) is refused."""
    units = {axis.unit_name for axis in crs.crs.axis_info[:2]}
    if units != {"metre"}:
        raise GeorigInputError(f"CRS {crs.name} is in {', '.join(sorted(units))}; Georig computes in metres: use a "
                               "metric CRS (the UTM zone, or the state plane's metre variant)")


class TrajectoryInterpolator:
    """Interpolate a `Trajectory` at arbitrary UTC times (see the module docstring for the heading model).

    `max_gap_s`: times between two epochs further apart than this are invalid (never interpolated across).
    `min_speed_mps`: below this horizontal speed the heading and pitch are held from the last good epoch.
    """

    def __init__(self, trajectory: Trajectory, crs: ProjectedCRS | None = None, method: str = DEFAULT_METHOD,
                 max_gap_s: float = 1.0, heading_windows_s=(0.1, 0.2, 0.3), min_speed_mps: float = 0.5,
                 heading_model: str = "spline"):
        if method not in METHODS:
            raise GeorigInputError(f"unknown interpolation {method!r} (one of {', '.join(METHODS)})")
        if heading_model not in HEADING_MODELS:
            raise GeorigInputError(f"unknown heading model {heading_model!r} (one of {', '.join(HEADING_MODELS)})")
        self.heading_model = heading_model
        if len(trajectory) < 2:
            raise GeorigInputError("the trajectory needs at least two epochs", trajectory.source)
        t = trajectory.t_utc
        if not np.all(np.diff(t) > 0):
            raise GeorigInputError("trajectory times are not strictly increasing", trajectory.source)
        self.trajectory = trajectory
        self.crs = crs if crs is not None else ProjectedCRS.for_points(trajectory.lat, trajectory.lon)
        _require_metres(self.crs)
        self.method = method
        self.max_gap_s = check_positive(max_gap_s, "--max-gap")  # nan would interpolate across every gap
        # The windows are meant for receivers at 5 Hz or faster; a slower one stretches them in proportion
        # (1 Hz: 0.5, 1.0, 1.5 s), so that the chords still span a few epochs instead of one segment.
        stretch = max(1.0, float(np.median(np.diff(t))) / 0.2)
        self.heading_windows_s = tuple(float(w) * stretch for w in heading_windows_s)
        self.min_speed_mps = float(min_speed_mps)
        e, n = self.crs.to_projected(trajectory.lat, trajectory.lon)
        self._t = t
        self._enh = np.column_stack([np.asarray(e, float), np.asarray(n, float), trajectory.height])
        # Continuous segments: a new one starts after every gap longer than max_gap_s.
        breaks = np.flatnonzero(np.diff(t) > self.max_gap_s) + 1
        self._segment_starts = np.concatenate([[0], breaks])
        self._segment_ends = np.concatenate([breaks, [len(t)]])  # exclusive
        self._segment_of_epoch = np.repeat(np.arange(len(self._segment_starts)),
                                           self._segment_ends - self._segment_starts)
        self._smoothed = self._smooth_3point(self._enh)
        self._position_fn = self._build_interpolants(self._enh)
        self._smoothed_fn = self._build_interpolants(self._smoothed)
        self._velocity = _SmoothedVelocity(t, self._enh, trajectory.sigma_h, trajectory.sigma_v,
                                           self._segment_starts, self._segment_ends)
        # Heading at the epochs (used to hold a good heading through stops).
        self._epoch_heading, self._epoch_pitch, self._epoch_speed = self._centred_attitude(t)

    # --- building blocks ----------------------------------------------------------------------------------------
    def _smooth_3point(self, enh: np.ndarray) -> np.ndarray:
        """The paper's 3-point moving average, within each segment (end epochs unchanged)."""
        out = enh.copy()
        for s, e in zip(self._segment_starts, self._segment_ends):
            if e - s >= 3:
                out[s + 1:e - 1] = (enh[s:e - 2] + enh[s + 1:e - 1] + enh[s + 2:e]) / 3.0
        return out

    def _build_interpolants(self, values: np.ndarray):
        """Per segment, a function of time giving (M, 3) positions."""
        functions = []
        for s, e in zip(self._segment_starts, self._segment_ends):
            ts, vs = self._t[s:e], values[s:e]
            if self.method == "spline" and e - s >= 4:
                functions.append(NaturalCubicSpline(ts, vs))
            else:
                functions.append(_LinearTrack(ts, vs))
        return functions

    def _segment_for_times(self, t_utc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(segment index, valid reason code) per time: code 0 valid, 1 outside the span, 2 in a gap."""
        t = self._t
        idx = np.clip(np.searchsorted(t, t_utc, side="right") - 1, 0, len(t) - 1)
        code = np.zeros(t_utc.shape, dtype=np.int8)
        code[(t_utc < t[0]) | (t_utc > t[-1]) | ~np.isfinite(t_utc)] = 1
        nxt = np.minimum(idx + 1, len(t) - 1)
        in_gap = (code == 0) & (t_utc > t[idx]) & (t[nxt] - t[idx] > self.max_gap_s)
        code[in_gap] = 2
        return self._segment_of_epoch[idx], code

    def _evaluate(self, functions, t_utc: np.ndarray, segment: np.ndarray) -> np.ndarray:
        out = np.full((t_utc.shape[0], 3), np.nan)
        for k in np.unique(segment):
            rows = segment == k
            out[rows] = functions[k](t_utc[rows])
        return out

    def _clamped_window(self, t_utc: np.ndarray, segment: np.ndarray, before_s: float, after_s: float):
        lo = self._t[self._segment_starts[segment]]
        hi = self._t[self._segment_ends[segment] - 1]
        return np.clip(t_utc - before_s, lo, hi), np.clip(t_utc + after_s, lo, hi)

    def _chords(self, t_utc: np.ndarray, segment: np.ndarray, spans) -> np.ndarray:
        """(N, W, 3) displacement of the smoothed track over each (before, after) span, clamped to the segment."""
        chords = np.zeros((t_utc.shape[0], len(spans), 3))
        for j, (before, after) in enumerate(spans):
            t0, t1 = self._clamped_window(t_utc, segment, before, after)
            chords[:, j] = (self._evaluate(self._smoothed_fn, t1, segment)
                            - self._evaluate(self._smoothed_fn, t0, segment))
        return chords

    def _centred_attitude(self, t_utc: np.ndarray):
        """Grid heading, pitch (deg) and horizontal speed (m/s) by `heading_model`, without holding.

        The spline model falls back to centred chords in segments too short for a smoothing spline."""
        segment, _ = self._segment_for_times(np.clip(t_utc, self._t[0], self._t[-1]))
        heading, pitch, speed = self._chord_attitude(t_utc, segment)
        if self.heading_model == "spline":
            velocity = self._velocity(t_utc, segment)
            horizontal = np.hypot(velocity[:, 0], velocity[:, 1])
            with np.errstate(invalid="ignore"):
                ok = np.all(np.isfinite(velocity), axis=1) & (horizontal >= SPLINE_HEADING_MIN_SPEED_MPS)
            heading[ok] = np.mod(np.degrees(np.arctan2(velocity[ok, 0], velocity[ok, 1])), 360.0)
            pitch[ok] = np.degrees(np.arctan2(velocity[ok, 2], horizontal[ok]))
            speed[ok] = horizontal[ok]
        return heading, pitch, speed

    def _chord_attitude(self, t_utc: np.ndarray, segment: np.ndarray):
        """Grid heading, pitch (deg) and horizontal speed (m/s) from chords centred on each time."""
        spans = [(w, w) for w in self.heading_windows_s]
        chords = self._chords(t_utc, segment, spans)
        heading = _circular_mean_deg(chords[..., 0], chords[..., 1])
        horizontal = np.hypot(chords[..., 0], chords[..., 1])
        pitch = np.degrees(np.arctan2(chords[..., 2].sum(axis=1), horizontal.sum(axis=1)))
        t0, t1 = self._clamped_window(t_utc, segment, self.heading_windows_s[0], self.heading_windows_s[0])
        with np.errstate(invalid="ignore", divide="ignore"):
            speed = np.where(t1 > t0, horizontal[:, 0] / (t1 - t0), 0.0)
        return heading, pitch, speed

    # --- public -------------------------------------------------------------------------------------------------
    def vehicle_poses(self, t_utc) -> VehiclePoses:
        """Vehicle poses at the given UTC times (POSIX seconds). Times outside the span or in gaps are invalid."""
        t_utc = np.atleast_1d(np.asarray(t_utc, dtype=np.float64))
        segment, code = self._segment_for_times(t_utc)
        t_eval = np.clip(t_utc, self._t[0], self._t[-1])
        position = self._evaluate(self._position_fn, t_eval, segment)
        heading, pitch, speed = self._centred_attitude(t_eval)
        held = speed < self.min_speed_mps
        no_heading = np.zeros(t_utc.shape, dtype=bool)
        if np.any(held):
            heading, pitch, no_heading = self._hold(t_eval, heading, pitch, held)
        code[(code == 0) & no_heading] = 3
        valid = code == 0
        lat, lon = self.crs.to_geographic(position[:, 0], position[:, 1])
        gamma = np.asarray(self.crs.meridian_convergence_deg(lat, lon), float)
        gamma = np.broadcast_to(gamma, t_utc.shape).copy()
        position[code == 1] = np.nan  # outside the span: no position; in a gap: the straight line, but invalid
        heading_true = np.mod(heading + gamma, 360.0)
        R = np.full((len(t_utc), 3, 3), np.nan)
        for k in np.flatnonzero(np.isfinite(heading) & np.isfinite(pitch)):
            R[k] = R_world_vehicle_from_attitude(heading[k], pitch[k])
        sigma_h, sigma_v, quality = self._epoch_attributes(t_eval)
        reasons = ["", REASON_OUTSIDE, REASON_GAP, REASON_NO_HEADING]
        return VehiclePoses(t_utc=t_utc, position=position, R_world_vehicle=R, heading_true_deg=heading_true,
                            heading_grid_deg=heading, pitch_deg=pitch, speed_mps=speed, sigma_h=sigma_h,
                            sigma_v=sigma_v, quality=quality, valid=valid, meridian_convergence_deg=gamma,
                            reason=[reasons[c] for c in code], crs=self.crs, heading_held=held & ~no_heading)

    def _hold(self, t_eval, heading, pitch, held):
        """Replace heading/pitch where `held` by those of the last epoch at speed (else the next one)."""
        good = self._epoch_speed >= self.min_speed_mps
        heading, pitch = heading.copy(), pitch.copy()
        no_heading = np.zeros(t_eval.shape, dtype=bool)
        if not np.any(good):
            heading[held], pitch[held] = np.nan, np.nan
            no_heading[held] = True
            return heading, pitch, no_heading
        good_idx = np.flatnonzero(good)
        good_t = self._t[good_idx]
        k = np.searchsorted(good_t, t_eval[held], side="right") - 1
        k = np.where(k < 0, 0, k)  # before the first good epoch: use the first good one
        heading[held] = self._epoch_heading[good_idx[k]]
        pitch[held] = self._epoch_pitch[good_idx[k]]
        return heading, pitch, no_heading

    def _epoch_attributes(self, t_eval):
        """sigma_h, sigma_v linearly interpolated; quality the worse (larger Q) of the bracketing epochs."""
        tr = self.trajectory
        sigma_h = np.interp(t_eval, self._t, tr.sigma_h)
        sigma_v = np.interp(t_eval, self._t, tr.sigma_v)
        idx = np.clip(np.searchsorted(self._t, t_eval, side="right") - 1, 0, len(self._t) - 1)
        nxt = np.minimum(idx + 1, len(self._t) - 1)
        at_epoch = t_eval == self._t[idx]
        quality = np.where(at_epoch, tr.quality[idx], np.maximum(tr.quality[idx], tr.quality[nxt]))
        return sigma_h, sigma_v, quality

    def velocity_smoothing_rules(self) -> list[str]:
        """How the spline heading model's smoothing was set, per axis (E, N, up) of every chunk fitted so far:
        `core.georef.splines.RULE_*` ("discrepancy" where the stated sigmas set it, "gcv" where there are none)."""
        return self._velocity.rules()

    def lookahead_heading_grid_deg(self, t_utc, lookahead_s=PAPER_LOOKAHEAD_S) -> np.ndarray:
        """The paper's heading: circular mean of bearings from p(t) to p(t + dt), dt in 200/400/600 ms.

        Kept to measure its bias against the centred windows; not used for export.
        """
        t_utc = np.atleast_1d(np.asarray(t_utc, dtype=np.float64))
        t_eval = np.clip(t_utc, self._t[0], self._t[-1])
        segment, _ = self._segment_for_times(t_eval)
        chords = self._chords(t_eval, segment, [(0.0, dt) for dt in lookahead_s])
        return _circular_mean_deg(chords[..., 0], chords[..., 1])


class _SmoothedVelocity:
    """Antenna velocity (dE/dt, dN/dt, dh/dt in m/s) from smoothing splines fitted over chunks of each segment.

    `core.georef.splines.smoothing_spline` sets the smoothing: from the stated sigmas where every epoch of a
    chunk has them (1-sigma per axis: sigma_h / sqrt(2) for east and north, sigma_v up), else by generalised
    cross-validation with epochs weighted by their relative 1/sigma^2 (equal where unknown). Its cost grows with
    the number of epochs, so a segment is fitted in chunks of `CHUNK` epochs with `OVERLAP` epochs on each side,
    lazily, only where times are asked for. Segments shorter than `MIN_EPOCHS` give NaN (the caller falls back
    to chords). `rules()` lists the smoothing rules the fits so far used.
    """

    CHUNK = 400
    OVERLAP = 40
    MIN_EPOCHS = 5

    def __init__(self, t, enh, sigma_h, sigma_v, segment_starts, segment_ends):
        self._t, self._enh = t, enh
        self._weights = np.column_stack([_inverse_variance(sigma_h)] * 2 + [_inverse_variance(sigma_v)])
        horizontal_axis = np.asarray(sigma_h, dtype=np.float64) / np.sqrt(2.0)
        self._sigma = np.column_stack([horizontal_axis, horizontal_axis, np.asarray(sigma_v, dtype=np.float64)])
        self._starts, self._ends = segment_starts, segment_ends
        self._fits: dict[tuple[int, int], tuple] = {}

    def __call__(self, t_query: np.ndarray, segment: np.ndarray) -> np.ndarray:
        out = np.full((t_query.shape[0], 3), np.nan)
        for k in np.unique(segment):
            s, e = int(self._starts[k]), int(self._ends[k])
            if e - s < self.MIN_EPOCHS:
                continue
            rows = np.flatnonzero(segment == k)
            epoch = np.clip(np.searchsorted(self._t[s:e], t_query[rows]) - 1, 0, e - s - 1)
            chunk = epoch // self.CHUNK
            for c in np.unique(chunk):
                t0, horizontal, vertical = self._fit(k, int(c))
                members = rows[chunk == c]
                tau = t_query[members] - t0
                out[members, :2] = horizontal(tau, nu=1)
                out[members, 2] = vertical(tau, nu=1)
        return out

    def rules(self) -> list[str]:
        """The smoothing rule of every axis (E, N, up) of every chunk fitted so far, in the order fitted."""
        return [rule for _, horizontal, vertical in self._fits.values()
                for rule in (*horizontal.rules, *vertical.rules)]

    def _fit(self, segment: int, chunk: int):
        key = (segment, chunk)
        if key not in self._fits:
            s, e = int(self._starts[segment]), int(self._ends[segment])
            lo = max(s, s + chunk * self.CHUNK - self.OVERLAP)
            hi = min(e, s + (chunk + 1) * self.CHUNK + self.OVERLAP)
            if hi - lo < self.MIN_EPOCHS:
                lo = max(s, hi - self.MIN_EPOCHS)
            t0 = self._t[lo]
            tau = self._t[lo:hi] - t0
            values = self._enh[lo:hi] - self._enh[lo]
            weights, sigma = self._weights[lo:hi], self._sigma[lo:hi]
            # Heights whose sigmas are a constant c times the horizontal ones: h / c has the horizontal sigmas,
            # and the fit of h / c is the fit of h divided by c (lam scales by c^2; the GCV and discrepancy
            # criteria do not change), so the three axes share one eigendecomposition.
            ratio = sigma[:, 2] / sigma[:, 0]
            if np.all(np.isfinite(ratio)) and np.allclose(ratio, ratio[0], rtol=1e-9) and ratio[0] > 0:
                c = float(ratio[0])
                both = smoothing_spline(tau, values * [1.0, 1.0, 1.0 / c], weights[:, 0], sigma[:, 0])
                horizontal, vertical = _Columns(both, [0, 1]), _Columns(both, [2], c)
            elif np.array_equal(weights[:, 0], weights[:, 2]) and not np.any(np.isfinite(sigma)):
                both = smoothing_spline(tau, values, weights[:, 0])
                horizontal, vertical = _Columns(both, [0, 1]), _Columns(both, [2])
            else:
                horizontal = smoothing_spline(tau, values[:, :2], weights[:, 0], sigma[:, 0])
                vertical = smoothing_spline(tau, values[:, 2], weights[:, 2], sigma[:, 2])
            self._fits[key] = (t0, horizontal, vertical)
        return self._fits[key]


class _Columns:
    """Columns `columns` of a smoothing spline fitted to several, times `scale`: called and `rules` like one."""

    def __init__(self, spline, columns: list[int], scale: float = 1.0):
        self._spline, self._columns, self._scale = spline, columns, scale
        self.rules = [spline.rules[k] for k in columns]

    def __call__(self, t_query, nu: int = 0) -> np.ndarray:
        out = self._scale * self._spline(t_query, nu)[:, self._columns]
        return out[:, 0] if len(self._columns) == 1 else out


def _inverse_variance(sigma: np.ndarray) -> np.ndarray:
    """Weights 1/sigma^2 normalised to mean 1; 1 where sigma is unknown or not positive."""
    sigma = np.asarray(sigma, dtype=np.float64)
    ok = np.isfinite(sigma) & (sigma > 0)
    if not np.any(ok):
        return np.ones(sigma.shape)
    weights = np.ones(sigma.shape)
    weights[ok] = 1.0 / sigma[ok] ** 2
    weights[ok] /= np.mean(weights[ok])
    weights[~ok] = 1.0
    return weights


class _LinearTrack:
    """Piecewise-linear interpolation of (M, 3) values over increasing times."""

    def __init__(self, t: np.ndarray, values: np.ndarray):
        self.t, self.values = t, values

    def __call__(self, t_query: np.ndarray) -> np.ndarray:
        if len(self.t) == 1:
            return np.repeat(self.values[:1], len(t_query), axis=0)
        return np.column_stack([np.interp(t_query, self.t, self.values[:, k]) for k in range(3)])
