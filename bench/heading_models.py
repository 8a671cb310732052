"""Heading and pitch accuracy of the smoothing-spline velocity: smoothing set by the trajectory's stated sigmas
(Georig) against GCV (the same epochs with the sigmas removed: the rule before issue 17), the discrepancy
principle without its guards, the centred chords and the paper's look-ahead bearings, in the same run.

Drives (core.synthetic.drive, 20 s at 11.2 m/s, GNSS at 5 Hz, stated sigmas 4 mm per horizontal axis and 11 mm
up as in the paper's error budget): a smooth 90-degree turn (heading in the turn, heading on the straights
before and after it, pitch) and a 6 % grade (pitch). Noise added here to the exact epochs, per axis:
exact; the paper's PPK precision (3.2 mm horizontal, 9 mm up: sigma_N 3.4, sigma_E 2.9, sigma_U 9.0 mm);
honest (4 / 11 mm, what is stated); optimistic sigmas (3x the stated noise); time-correlated (the honest white
noise plus AR(1) noise of 1 cm / 2 cm with a 2 s time constant). Seeds 3-8; errors against the analytic truth
every 50 ms over the clip; max and RMS over all seeds. Then the time of the velocity fits per 1000 epochs.

    .venv/bin/python bench/heading_models.py [--seeds 6]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import core.georef.splines as splines  # noqa: E402
from core.geo.crs import ProjectedCRS  # noqa: E402
from core.georef.interpolate import TrajectoryInterpolator  # noqa: E402
from core.synthetic.drive import default_rig, make_drive  # noqa: E402

CRS = ProjectedCRS("EPSG:32617")
RIG = default_rig(("front",))
TURN_S = (6.25, 13.75)  # the turn of make_drive's 20 s drive (7.5 s centred), seconds from the clip start
# name: (white horizontal per axis, white up, correlated horizontal per axis, correlated up) in metres
SCENARIOS = {
    "exact epochs": (0.0, 0.0, 0.0, 0.0),
    "paper's PPK noise (3.2/9 mm)": (0.0032, 0.009, 0.0, 0.0),
    "honest (4/11 mm, as stated)": (0.004, 0.011, 0.0, 0.0),
    "optimistic sigmas (3x noise)": (0.012, 0.033, 0.0, 0.0),
    "honest + AR(1) 1/2 cm, 2 s": (0.004, 0.011, 0.01, 0.02),
}
CORRELATION_S = 2.0


def _wrapped(a: np.ndarray) -> np.ndarray:
    return np.abs((a + 180.0) % 360.0 - 180.0)


def _ar1(rng, n: int, sigma: float, dt: float) -> np.ndarray:
    """Stationary AR(1) noise with standard deviation `sigma` and time constant CORRELATION_S."""
    phi = np.exp(-dt / CORRELATION_S)
    out = np.empty(n)
    out[0] = rng.normal(0.0, sigma)
    steps = rng.normal(0.0, sigma * np.sqrt(1.0 - phi ** 2), n)
    for i in range(1, n):
        out[i] = phi * out[i - 1] + steps[i]
    return out


def _noisy_drive(kind: str, scenario: str, seed: int):
    truth = make_drive(kind, duration_s=20, speed_mps=11.2, rig=RIG, seed=seed)
    white_h, white_v, correlated_h, correlated_v = SCENARIOS[scenario]
    rng = np.random.default_rng(100 + seed)
    m = len(truth.gnss_t_utc)
    noise = np.zeros((m, 3))
    for axis, (white, correlated) in enumerate([(white_h, correlated_h)] * 2 + [(white_v, correlated_v)]):
        noise[:, axis] = rng.normal(0.0, white, m) if white > 0 else 0.0
        if correlated > 0:
            noise[:, axis] += _ar1(rng, m, correlated, 0.2)
    truth.gnss_enh = truth.gnss_enh + noise
    return truth


def _without_sigmas(trajectory):
    trajectory.sigma_h = np.full_like(trajectory.sigma_h, np.nan)
    trajectory.sigma_v = np.full_like(trajectory.sigma_v, np.nan)
    return trajectory


def _unguarded(s, z, n):
    return splines._discrepancy_lambda(s, z), splines.RULE_DISCREPANCY


MODELS = ("stated sigmas", "GCV (before)", "discrepancy, no guards", "centred chords", "look-ahead")


def _errors(kind: str, scenario: str, seed: int) -> dict:
    """{model: (heading error, pitch error, in-turn mask)} at 20 Hz over the clip."""
    truth = _noisy_drive(kind, scenario, seed)
    t = truth.video_start_utc + np.arange(0.0, 20.0, 0.05)
    sample = truth.truth_at(t)
    since = t - truth.video_start_utc
    turn = (since > TURN_S[0]) & (since < TURN_S[1])
    out = {}
    for model in MODELS:
        trajectory = truth.trajectory()
        guarded = splines._stated_sigma_lambda
        if model == "GCV (before)":
            trajectory = _without_sigmas(trajectory)
        if model == "discrepancy, no guards":
            splines._stated_sigma_lambda = _unguarded
        try:
            interpolator = TrajectoryInterpolator(trajectory, CRS, heading_model="centred" if model == "centred chords"
                                                  else "spline")
            poses = interpolator.vehicle_poses(t)
        finally:
            splines._stated_sigma_lambda = guarded
        heading = (interpolator.lookahead_heading_grid_deg(t) if model == "look-ahead" else poses.heading_grid_deg)
        out[model] = (_wrapped(heading - sample.heading_grid_deg), np.abs(poses.pitch_deg - sample.pitch_deg), turn)
    return out


def _fit_ms_per_1000_epochs(with_sigmas: bool, repeat: int = 3) -> float:
    """Best CPU time of an interpolator of a 400 s drive (2000 epochs, 5 chunks) and its poses at 5 Hz, per
    1000 epochs: the velocity fits dominate."""
    truth = make_drive("turn", duration_s=400, speed_mps=11.2, rig=RIG, seed=3, noise_h_m=0.0045,
                       noise_v_m=0.009)
    trajectory = truth.trajectory() if with_sigmas else _without_sigmas(truth.trajectory())
    t = truth.video_start_utc + np.arange(0.0, 400.0, 0.2)
    best = np.inf
    for _ in range(repeat):
        start = time.process_time()  # the constructor fits every chunk (headings at the epochs)
        TrajectoryInterpolator(trajectory, CRS).vehicle_poses(t)
        best = min(best, time.process_time() - start)
    return 1000.0 * best / (len(trajectory) / 1000.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=6)
    args = parser.parse_args()
    seeds = range(3, 3 + args.seeds)
    print(f"max / RMS error (deg), {args.seeds} seeds   {'turn heading':>15} {'straight heading':>17} "
          f"{'turn pitch':>15} {'grade pitch':>15}")
    for scenario in SCENARIOS:
        print(scenario)
        runs = [(_errors("turn", scenario, seed), _errors("grade", scenario, seed)) for seed in seeds]
        for model in MODELS:
            heading_turn = np.concatenate([turn[model][0][turn[model][2]] for turn, _ in runs])
            heading_straight = np.concatenate([turn[model][0][~turn[model][2]] for turn, _ in runs])
            pitch_turn = np.concatenate([turn[model][1] for turn, _ in runs])
            pitch_grade = np.concatenate([grade[model][1] for _, grade in runs])
            cells = [f"{e.max():7.3f}/{np.sqrt(np.mean(e ** 2)):6.3f}"
                     for e in (heading_turn, heading_straight, pitch_turn, pitch_grade)]
            pitch = cells[2:] if model not in ("look-ahead",) else ["", ""]
            print(f"  {model:36s} {cells[0]:>15} {cells[1]:>17} {pitch[0]:>15} {pitch[1]:>15}")
    stated, gcv = _fit_ms_per_1000_epochs(True), _fit_ms_per_1000_epochs(False)
    print(f"velocity fits + poses per 1000 epochs (400 s drive, CPU, best of 3): stated sigmas {stated:.0f} ms, "
          f"GCV {gcv:.0f} ms (ratio {stated / gcv:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
