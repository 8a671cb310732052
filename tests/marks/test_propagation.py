"""Mark propagation on the rendered drive: found fraction, pixel error and false marks against the truth,
with and without the targets' coordinates, and the points measured from the propagated marks."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from core.marks.propagate import propagate_marks
from core.marks.records import ACCEPTED
from core.measure import ErrorModel, measure_points
from core.records.marks import Mark
from core.synthetic.targets import score_marks, true_pixel


@pytest.fixture(scope="session")
def with_coordinates(exported):
    return propagate_marks(exported.table, exported.camera, exported.seeds, exported.points_world)


@pytest.fixture(scope="session")
def tracked(exported):
    return propagate_marks(exported.table, exported.camera, exported.seeds, None,
                           {exported.drive.video.name: exported.drive.video})


def _check_done_when(exported, result):
    score = score_marks(exported.drive, exported.frame_index_of, result.marks)
    print(score.line())
    assert score.visible_pairs >= 25
    assert score.found_fraction >= 0.90, score.line()
    assert score.within(0.6) >= 0.90, score.line()
    assert score.false_fraction <= 0.02, (score.line(), score.false_marks)
    return score


def test_with_coordinates_finds_the_targets(exported, with_coordinates):
    _check_done_when(exported, with_coordinates)


def test_tracking_through_the_video_finds_the_targets(exported, tracked):
    _check_done_when(exported, tracked)
    assert not tracked.warnings


def test_every_mark_has_a_score_and_a_status(with_coordinates, tracked):
    for result in (with_coordinates, tracked):
        for mark in result.marks:
            assert mark.status in ("accepted", "needs_review", "rejected")
            assert 0.0 <= mark.score <= 1.0 or mark.status == "rejected"
            if mark.status != "accepted":
                assert mark.reason
            else:
                assert mark.sigma_px > 0


def test_no_accepted_mark_on_a_hidden_target(exported, with_coordinates, tracked):
    """Behind a parked van the target is not marked; the track through the video ends there with a reason."""
    occluded = {(image, tid) for image, index in exported.frame_index_of.items()
                for tid, (_, _, why) in exported.drive.truth_marks(index).items() if why == "occluded"}
    assert len(occluded) >= 3
    for result in (with_coordinates, tracked):
        accepted = {(m.image, m.point_id) for m in result.marks if m.status == ACCEPTED}
        assert not accepted & occluded
    hidden_ids = {tid for _, tid in occluded}
    ended = [text for tid in hidden_ids for text in tracked.reports[tid].ended]
    assert ended, "the tracks of hidden targets end with a reason"
    rejected = [m for m in with_coordinates.marks if (m.image, m.point_id) in occluded]
    assert rejected and all(m.status != ACCEPTED and m.reason for m in rejected)


def test_the_twin_target_is_not_confused(exported, with_coordinates, tracked):
    """Two identical targets 0.3 m apart: no accepted mark of one lands on the other."""
    for result in (with_coordinates, tracked):
        for mark in result.marks:
            if mark.status != ACCEPTED or mark.point_id not in ("G01", "T01"):
                continue
            other = "T01" if mark.point_id == "G01" else "G01"
            uv_other = exported.drive.truth_marks(exported.frame_index_of[mark.image])[other][0]
            if np.all(np.isfinite(uv_other)):
                assert np.hypot(mark.u - uv_other[0], mark.v - uv_other[1]) > 1.5


def test_the_prediction_error_is_measured(exported_late_clock):
    """With a clock 40 ms late every pose is 40 cm along the track: the prediction misses by pixels, the
    propagation says by how much (against the truth) and still finds the targets."""
    result = propagate_marks(exported_late_clock.table, exported_late_clock.camera, exported_late_clock.seeds,
                             exported_late_clock.points_world)
    _check_done_when(exported_late_clock, result)
    drive = exported_late_clock.drive
    true_offsets = []
    for mark in result.marks:
        if mark.status != ACCEPTED:
            continue
        frame = exported_late_clock.table.find(mark.image)
        X = exported_late_clock.points_world[mark.point_id]
        predicted = true_pixel(drive.camera, X, frame.C_world, frame.R_world_camera)
        true_uv = drive.truth_marks(frame.frame_index)[mark.point_id][0]
        true_offsets.append(np.hypot(*(true_uv - predicted)))
    median_true = float(np.median(true_offsets))
    median_reported, _ = result.prediction_error_px()
    assert median_true > 2.0                       # the clock error is visible
    assert abs(median_reported - median_true) <= 0.15 * median_true + 0.2
    # and it is recognised for what it is: the camera 40 cm (40 ms at 10 m/s) ahead along its optical axis
    (correction,) = result.corrections.values()
    assert abs(correction.dt_cam[2] - (-0.40)) < 0.03 and abs(correction.dt_cam[0]) < 0.05


def _measured(exported, result):
    marks = [Mark(m.image, m.point_id, m.u, m.v, None, m.sigma_px) for m in result.marks if m.status == ACCEPTED]
    points = measure_points(marks, exported.table, exported.camera, ErrorModel(sigma_mark_px=1.0))
    truth = exported.points_world
    errors, nees = [], []
    for point in points:
        assert point.has_position, point.notes
        e = point.X - truth[point.point_id]
        errors.append(float(np.linalg.norm(e)))
        nees.append(float(e @ np.linalg.solve(point.cov, e)))
    return np.array(errors), np.array(nees)


@pytest.mark.parametrize("mode", ["with_coordinates", "tracked"])
def test_points_measured_from_propagated_marks(exported, mode, request):
    """Within 2.5 cm (median) and as far off as their covariance says (NEES, 3 dof)."""
    errors, nees = _measured(exported, request.getfixturevalue(mode))
    print(f"{mode}: median {100 * np.median(errors):.2f} cm, NEES mean {nees.mean():.2f} (3 if honest)")
    assert len(errors) >= 6
    assert np.median(errors) <= 0.025
    assert 0.5 <= nees.mean() <= 6.0
    assert np.sum(nees > chi2.ppf(0.99, 3)) <= 1


def test_without_the_video_tracks_between_exported_frames(exported):
    result = propagate_marks(exported.table, exported.camera, exported.seeds, None, {})
    assert result.warnings and "not given" in result.warnings[0]
    score = score_marks(exported.drive, exported.frame_index_of, result.marks)
    print(score.line())
    assert score.false_fraction <= 0.02, score.false_marks
    review = [m for m in result.marks if m.status == "needs_review"]
    assert review and all(m.reason for m in review)


def test_tracks_end_with_reasons(tracked):
    """Every track ends somewhere and says why (left the image, too small, lost, occluded...)."""
    ended = [text for report in tracked.reports.values() for text in report.ended]
    assert len(ended) >= len(tracked.reports)
    assert any("left the image" in text for text in ended)
    assert all(": " in text for text in ended)


def test_blurred_frames_are_not_marked_wrongly(exported, tmp_path):
    """Frames smeared by motion blur (a 15 px streak): a mark there is on the target or not accepted."""
    import shutil

    import cv2

    from core.measure.frames import read_frame_table

    folder = tmp_path / "blurred"
    shutil.copytree(exported.frames_csv.parent, folder)
    kernel = np.zeros((15, 15), np.float32)
    kernel[7, :] = 1.0 / 15.0
    blurred = [f.image for f in exported.table.frames[::3]]
    for name in blurred:
        image = cv2.imread(str(folder / name))
        cv2.imwrite(str(folder / name), cv2.filter2D(image, -1, kernel), [cv2.IMWRITE_JPEG_QUALITY, 95])
    table = read_frame_table(folder / "frames.csv")
    result = propagate_marks(table, exported.camera, [s for s in exported.seeds if s.image not in blurred],
                             exported.points_world)
    score = score_marks(exported.drive, exported.frame_index_of, result.marks)
    assert score.false_fraction <= 0.02, score.false_marks
    in_blurred = [m for m in result.marks if m.image in blurred]
    assert in_blurred and any(m.status != ACCEPTED for m in in_blurred)
