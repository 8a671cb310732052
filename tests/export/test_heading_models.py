"""Heading models against an analytic drive: the smoothing-spline velocity, the centred chords, the paper's look-ahead.

Drive: 11.2 m/s through a smooth 90-degree turn, GNSS at 5 Hz (core.synthetic.drive).
"""
import numpy as np
import pytest

from core.georef.interpolate import TrajectoryInterpolator
from core.synthetic.drive import make_drive


def _heading_errors(noise_m: float, heading_model: str, seed: int = 3):
    truth = make_drive("turn", duration_s=20, speed_mps=11.2, seed=seed,
                       noise_h_m=noise_m, noise_v_m=2 * noise_m)
    t = truth.video_start_utc + np.arange(0.0, 20.0, 0.05)
    sample = truth.truth_at(t)
    interpolator = TrajectoryInterpolator(truth.trajectory(), truth.crs, heading_model=heading_model)
    poses = interpolator.vehicle_poses(t)
    heading = np.abs((poses.heading_grid_deg - sample.heading_grid_deg + 180) % 360 - 180)
    pitch = np.abs(poses.pitch_deg - sample.pitch_deg)
    lookahead = interpolator.lookahead_heading_grid_deg(t)
    lookahead_err = np.abs((lookahead - sample.heading_grid_deg + 180) % 360 - 180)
    return heading, pitch, lookahead_err


def test_spline_heading_follows_an_exact_turn():
    heading, pitch, lookahead = _heading_errors(0.0, "spline")
    assert heading.max() < 0.01
    assert pitch.max() < 0.01
    assert lookahead.max() > 4.0  # the paper's look-ahead lags by ~4.7 deg in the same turn


def test_centred_chords_cut_the_corner_less_than_lookahead():
    heading, _, lookahead = _heading_errors(0.0, "centred")
    assert 0.05 < heading.max() < 0.4
    assert heading.max() < lookahead.max() / 10


@pytest.mark.parametrize("seed", [3, 4])
def test_spline_heading_with_5mm_noise(seed):
    heading, _, _ = _heading_errors(0.005, "spline", seed)
    assert heading.max() < 0.2
    assert np.sqrt(np.mean(heading ** 2)) < 0.06


def _spline_errors(noise_h_m: float, noise_v_m: float, seed: int, with_sigmas: bool):
    """Heading and pitch errors of the spline model, and the smoothing rules its fits used."""
    # the drive states 5.7 mm horizontal RMS (4 mm per axis) and 11 mm up
    truth = make_drive("turn", duration_s=20, speed_mps=11.2, seed=seed, noise_h_m=noise_h_m, noise_v_m=noise_v_m)
    trajectory = truth.trajectory()
    if not with_sigmas:
        trajectory.sigma_h[:] = np.nan
        trajectory.sigma_v[:] = np.nan
    t = truth.video_start_utc + np.arange(0.0, 20.0, 0.05)
    sample = truth.truth_at(t)
    interpolator = TrajectoryInterpolator(trajectory, truth.crs)
    poses = interpolator.vehicle_poses(t)
    heading = np.abs((poses.heading_grid_deg - sample.heading_grid_deg + 180) % 360 - 180)
    return heading, np.abs(poses.pitch_deg - sample.pitch_deg), set(interpolator.velocity_smoothing_rules())


@pytest.mark.parametrize("seed", [3, 4])
def test_stated_sigmas_set_the_smoothing_with_the_papers_ppk_noise(seed):
    """The paper's PPK precision (3.2 mm per horizontal axis, 9 mm up) under its stated 4 / 11 mm: the stated
    sigmas set the smoothing, within the 5 mm test's bounds and no worse than GCV on the same epochs."""
    heading, pitch, rules = _spline_errors(0.0045, 0.009, seed, with_sigmas=True)
    heading_gcv, pitch_gcv, rules_gcv = _spline_errors(0.0045, 0.009, seed, with_sigmas=False)
    assert rules == {"discrepancy"} and rules_gcv == {"gcv"}
    assert heading.max() < 0.2 and np.sqrt(np.mean(heading ** 2)) < 0.06
    assert pitch.max() < 0.05
    assert np.sqrt(np.mean(heading ** 2)) <= 1.05 * np.sqrt(np.mean(heading_gcv ** 2))
    assert pitch.max() <= pitch_gcv.max()


def test_without_sigmas_gcv_sets_the_smoothing():
    heading, pitch, rules = _spline_errors(0.005, 0.01, 3, with_sigmas=False)
    assert rules == {"gcv"}
    assert heading.max() < 0.2 and np.sqrt(np.mean(heading ** 2)) < 0.06
    assert pitch.max() < 0.05


def test_optimistic_sigmas_fall_back_to_the_datas_own_noise():
    """Noise 3x the stated sigmas: matching them would nearly interpolate the noise (1.6 deg in the turn,
    bench/heading_models.py); the guard keeps GCV's smoothing."""
    heading, pitch, rules = _spline_errors(3 * 0.0057, 3 * 0.011, 3, with_sigmas=True)
    assert rules == {"gcv: noisier than stated"}
    assert heading.max() < 0.5
    assert pitch.max() < 0.15


def test_exact_epochs_under_stated_sigmas_are_not_smoothed_to_them():
    heading, _, rules = _spline_errors(0.0, 0.0, 3, with_sigmas=True)
    assert rules == {"gcv: stated sigmas pessimistic"}
    assert heading.max() < 0.01
