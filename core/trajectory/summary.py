"""What a trajectory holds, for people and for JSON: epochs, rate, UTC span, time scale, quality histogram,
gaps, speed; and the clean CSV of its epochs (`write_trajectory_csv`).

Speeds are horizontal, from consecutive epochs projected into the UTM zone of the trajectory (metres), over
intervals that are not gaps.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from core.checks import check_positive
from core.fileio import atomic_write_text
from core.geo.crs import ProjectedCRS
from core.timing.utc import iso_utc_ms
from core.trajectory.model import Quality, Trajectory

DEFAULT_MAX_GAP_S = 1.0
MISSED_EPOCHS_FACTOR = 1.5   # an interval this many times the file's usual interval has lost an epoch or more
CSV_COLUMNS = ("utc", "lat", "lon", "height_m", "q", "sigma_h_m", "sigma_v_m")



@dataclass
class Gap:
    start_utc: str
    end_utc: str
    duration_s: float


@dataclass
class TrajectorySummary:
    source: str
    format: str
    time_scale: str
    epochs: int
    start_utc: str
    end_utc: str
    duration_s: float
    rate_hz: float | None              # 1 / median interval
    quality: dict[str, int]            # epochs per quality name, best first
    max_gap_s: float
    gaps: list[Gap]
    speed_mps: dict[str, float] | None  # mean, median, p95, max (horizontal)
    sigma_h_m_median: float | None
    sigma_v_m_median: float | None
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)

    def text(self) -> str:
        """A human summary, several lines."""
        rate = f"{self.rate_hz:.3g} Hz" if self.rate_hz else "n/a"
        lines = [
            f"source      {self.source} ({self.format}, times {self.time_scale} in the file, shown in UTC)",
            f"epochs      {self.epochs} at {rate}",
            f"span        {self.start_utc} .. {self.end_utc} ({self.duration_s:.1f} s)",
            "quality     " + ", ".join(f"{name} {count}" for name, count in self.quality.items()),
        ]
        if self.sigma_h_m_median is not None:
            lines.append(f"sigma       median {self.sigma_h_m_median:.3f} m horizontal, "
                         f"{self.sigma_v_m_median:.3f} m vertical (1-sigma)" if self.sigma_v_m_median is not None
                         else f"sigma       median {self.sigma_h_m_median:.3f} m horizontal (1-sigma)")
        else:
            lines.append("sigma       unknown (the file gives no accuracies)")
        if self.speed_mps is not None:
            s = self.speed_mps
            lines.append(f"speed       mean {s['mean']:.2f} m/s, median {s['median']:.2f}, p95 {s['p95']:.2f}, "
                         f"max {s['max']:.2f}")
        lines.append(f"gaps        {len(self.gaps)} longer than {self.max_gap_s:g} s")
        for gap in self.gaps[:20]:
            lines.append(f"            {gap.start_utc} .. {gap.end_utc} ({gap.duration_s:.2f} s)")
        if len(self.gaps) > 20:
            lines.append(f"            ... and {len(self.gaps) - 20} more")
        return "\n".join(lines)


def gap_threshold_s(t_utc: np.ndarray, max_gap_s: float = DEFAULT_MAX_GAP_S) -> float:
    """The longest interval (s) between two epochs that is not a gap: `max_gap_s`, or for a file sampled more
    slowly (a 0.2 Hz GPX logger) 1.5 times its median interval, so that only lost epochs count as gaps."""
    dt = np.diff(np.asarray(t_utc, dtype=np.float64))
    dt = dt[dt > 0]
    if not dt.size:
        return float(max_gap_s)
    return float(max(max_gap_s, MISSED_EPOCHS_FACTOR * float(np.median(dt))))


def _median_or_none(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else None


def horizontal_speeds(trajectory: Trajectory) -> np.ndarray:
    """(N-1,) horizontal speed (m/s) between consecutive epochs, in the UTM zone of the trajectory."""
    if len(trajectory) < 2:
        return np.zeros(0)
    crs = ProjectedCRS.for_points(trajectory.lat, trajectory.lon)
    east, north = crs.to_projected(trajectory.lat, trajectory.lon)
    scale = np.asarray(crs.scale_factor(trajectory.lat[:-1], trajectory.lon[:-1]), dtype=np.float64)
    distance = np.hypot(np.diff(east), np.diff(north)) / scale  # grid to ground distance
    return distance / np.diff(trajectory.t_utc)


def summarize(trajectory: Trajectory, max_gap_s: float = DEFAULT_MAX_GAP_S) -> TrajectorySummary:
    max_gap_s = check_positive(max_gap_s, "--max-gap")
    t = trajectory.t_utc
    dt = np.diff(t)
    gap_index = np.flatnonzero(dt > max_gap_s)
    gaps = [Gap(iso_utc_ms(t[i]), iso_utc_ms(t[i + 1]), round(float(dt[i]), 3)) for i in gap_index]
    counts = {Quality(int(q)).name.lower(): int(np.sum(trajectory.quality == q))
              for q in sorted(set(trajectory.quality.tolist())) if q in {int(v) for v in Quality}}
    speed = None
    if len(trajectory) >= 2:
        speeds = horizontal_speeds(trajectory)[dt <= max_gap_s]
        if speeds.size:
            speed = {"mean": float(np.mean(speeds)), "median": float(np.median(speeds)),
                     "p95": float(np.percentile(speeds, 95)), "max": float(np.max(speeds))}
    return TrajectorySummary(
        source=str(trajectory.source) if trajectory.source is not None else "",
        format=trajectory.format, time_scale=trajectory.time_scale, epochs=len(trajectory),
        start_utc=iso_utc_ms(t[0]), end_utc=iso_utc_ms(t[-1]), duration_s=round(float(t[-1] - t[0]), 3),
        rate_hz=round(float(1.0 / np.median(dt)), 6) if dt.size and np.median(dt) > 0 else None,
        quality=counts, max_gap_s=float(max_gap_s), gaps=gaps, speed_mps=speed,
        sigma_h_m_median=_median_or_none(trajectory.sigma_h), sigma_v_m_median=_median_or_none(trajectory.sigma_v),
        warnings=list(trajectory.warnings))


def _number(value: float, digits: int) -> str:
    return f"{value:.{digits}f}" if np.isfinite(value) else ""


def write_trajectory_csv(trajectory: Trajectory, path: str | Path) -> Path:
    """The parsed epochs as CSV: `utc, lat, lon, height_m, q, sigma_h_m, sigma_v_m` (utc ISO 8601 with ms and
    Z; lat/lon WGS84 degrees to 1e-9; ellipsoidal height and sigmas in m to 0.1 mm; unknown sigmas empty)."""
    lines = [",".join(CSV_COLUMNS)]
    for i in range(len(trajectory)):
        lines.append(",".join((iso_utc_ms(trajectory.t_utc[i]), f"{trajectory.lat[i]:.9f}",
                               f"{trajectory.lon[i]:.9f}", f"{trajectory.height[i]:.4f}",
                               str(int(trajectory.quality[i])), _number(trajectory.sigma_h[i], 4),
                               _number(trajectory.sigma_v[i], 4))))
    return atomic_write_text(path, "\n".join(lines) + "\n")
