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
