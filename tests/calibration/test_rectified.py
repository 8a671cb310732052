"""rectified.py: corners located again in the tangent planes of their rays, against the renderer's true corners.

The detector's `cornerSubPix` sees the board's edges curved by the lens and is pulled outwards, the same way in
every view (a bias no number of views averages out); the relocated corners lose that bias. Truth: the session's
rendered views (the renderer's corners, an independent projection of the board), the true lens."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from calibration_truth import BOARD, FISHEYE_TRUTH, PINHOLE_TRUTH, SQUARE_M
from core.calibration import pipeline, relocation
from core.calibration.detect import detect_board
from core.calibration.diagnostics import data_pixels, projection_difference
from core.calibration import calibrate
from core.calibration.rectified import crop_patches, tangent_plane_corners, tangent_plane_corners_of_views
from core.camera.model import CameraModel
from core.synthetic.checkerboard import CheckerboardRenderer, render_calibration_video


def _errors(views, truth):
    """Per corner of every found board: the detector's and the relocated error (px, (N, 2) each) and the unit
    vector from the principal point (the direction of the lens's bias)."""
    detected, relocated, outward = [], [], []
    for image, true in zip(views.images, views.corners_px):
        det = detect_board(image, BOARD)
        if det.corners is None:
            continue
        detected.append(det.corners - true)
        relocated.append(tangent_plane_corners(det.patches, det.corners, truth) - true)
        radial = true - truth.K[:2, 2]
        outward.append(radial / np.linalg.norm(radial, axis=1, keepdims=True))
    return np.vstack(detected), np.vstack(relocated), np.vstack(outward)


@pytest.mark.parametrize("lens", ["fisheye", "pinhole"])
def test_relocation_removes_the_outward_bias_and_halves_the_error(lens, fisheye_views, pinhole_views):
    _, views = fisheye_views if lens == "fisheye" else pinhole_views
    truth = FISHEYE_TRUTH if lens == "fisheye" else PINHOLE_TRUTH
    detected, relocated, outward = _errors(views, truth)
    bias_detected = np.mean(np.sum(detected * outward, axis=1))
    bias_relocated = np.mean(np.sum(relocated * outward, axis=1))
    assert bias_detected > 0.004  # outwards (measured: fisheye +0.021, pinhole +0.006 px)
    assert abs(bias_relocated) < 0.3 * bias_detected
    assert np.sqrt(np.mean(relocated ** 2)) < 0.7 * np.sqrt(np.mean(detected ** 2))


def test_an_ideal_corner_under_no_distortion_stays_where_it_is():
    """No lens distortion, a fronto-parallel board turned 17 degrees: the relocated corners match the truth to
    0.01 px (no bias of the method's own: the polynomial map, the gradients' transform, the weights; the
    detector's cornerSubPix is up to 0.034 px off here). Edges along the pixel rows are avoided: there both are
    off by a few hundredths with the corners' sub-pixel phase."""
    camera = CameraModel("pinhole", (640, 480), np.array([[600.0, 0, 320.3], [0, 600.0, 240.6], [0, 0, 1]]), [0.0] * 5)
    renderer = CheckerboardRenderer(camera, BOARD, SQUARE_M)
    R, t = cv2.Rodrigues(np.array([0.0, 0.0, 0.3]))[0], np.array([-0.11, -0.07, 0.6])
    image = renderer.render(R, t, np.random.default_rng(0), noise_sigma=0.0, blur_sigma=0.7)
    true = renderer.corners_px(R, t)
    det = detect_board(image, BOARD)
    relocated = tangent_plane_corners(det.patches, det.corners, camera)
    assert np.max(np.linalg.norm(relocated - true, axis=1)) < 0.01


def test_the_pipeline_relocates_still_images_and_lands_closer_to_the_truth(fisheye_views, monkeypatch):
    folder, _ = fisheye_views
    relocated = calibrate([folder], BOARD, SQUARE_M, model="fisheye", cross_validate=False)
    document = relocated.to_document()
    assert all(f.get("relocated") for f in document["frames"] if f["used"])
    summary = document["corner_relocation"]
    assert summary["views"] == relocated.n_used and 0.005 < summary["detector_outward_px"] < 0.05
    assert summary["median_move_px"] < 0.1
    monkeypatch.setattr(pipeline, "relocate_corners", lambda *args: (None, {}))  # pipeline's name for it
    detected = calibrate([folder], BOARD, SQUARE_M, model="fisheye", cross_validate=False)
    error = {}
    for name, result in (("relocated", relocated), ("detected", detected)):
        pixels = data_pixels(result.heat, FISHEYE_TRUTH.image_size)
        error[name] = np.sqrt(np.nanmean(projection_difference(result.camera, FISHEYE_TRUTH, pixels) ** 2))
    assert error["relocated"] < 0.8 * error["detected"]
    assert relocated.rmse_px < detected.rmse_px


def test_a_crop_past_the_frame_repeats_its_edge_and_a_corner_there_keeps_a_sane_position():
    gray = np.arange(40 * 60, dtype=np.uint16).reshape(40, 60).astype(np.uint8)
    corners = np.array([[0.4, 0.3], [59.2, 39.1], [30.0, 20.0]])
    patches = crop_patches(gray, corners, np.array([4, 4, 4]))
    side = 2 * (4 + 3) + 1
    assert patches.images.shape == (3, side, side)
    assert patches.images[0, 0, 0] == gray[0, 0] and patches.images[1, -1, -1] == gray[-1, -1]
    assert np.array_equal(patches.images[2], gray[20 - 7:20 + 8, 30 - 7:30 + 8])
    small = patches.trimmed(2)  # cut to what a 2 px half-window needs: the same pixels about the same corner
    assert small.images.shape == (3, 11, 11) and np.array_equal(small.images[2], gray[20 - 5:20 + 6, 30 - 5:30 + 6])
    assert np.array_equal(small.origins[2], (25, 15)) and list(small.half_windows) == [2, 2, 2]
    camera = CameraModel("pinhole", (60, 40), np.array([[50.0, 0, 30.0], [0, 50.0, 20.0], [0, 0, 1]]), [-0.2, 0, 0, 0, 0])
    moved = tangent_plane_corners(patches, corners, camera)  # no board here: nothing to find, nothing breaks
    assert np.all(np.isfinite(moved)) and np.all(np.linalg.norm(moved - corners, axis=1) <= 1.0)


def test_a_corner_whose_window_the_lens_cannot_project_stays_and_the_others_move(fisheye_views):
    """A fisheye corner 88.5 degrees from the axis (its window's tangent plane reaches past 90 degrees, where the
    OpenCV model projects nothing) keeps its position, without holding back the other corners of its window size
    (a NaN in one corner's map had kept every corner of the group where the detector put it)."""
    _, views = fisheye_views
    image, true = views.images[0], views.corners_px[0]
    det = detect_board(image, BOARD)
    corners = det.corners.copy()
    corners[0] = (745.0, 556.0)  # 88.5 degrees off the axis under the true lens
    patches = crop_patches(image, corners, np.full(len(corners), int(det.half_windows.max())))
    moved = tangent_plane_corners(patches, corners, FISHEYE_TRUTH)
    assert np.array_equal(moved[0], corners[0])
    error = {name: np.mean(np.linalg.norm(c[1:] - true[1:], axis=1)) for name, c in (("moved", moved),
                                                                                     ("detected", det.corners))}
    assert error["moved"] < error["detected"]


@pytest.mark.slow
def test_a_fisheye_board_video_is_relocated_and_its_1_sigma_holds(tmp_path, monkeypatch):
    """A fisheye board video: its views' detector bias (shared, outwards) is large against what 100-odd views
    determine, so the views are located again (relocation.video_check). Without that the bench's four 20 s
    clips land 0.069 px (RMS) from the truth and state a quarter of it; relocated 0.013 px, stated as it is
    (`bench/calibrate_video.py --honesty-seeds 4 --lens fisheye [--relocation never]`)."""
    truth = render_calibration_video(tmp_path / "fisheye.mp4", FISHEYE_TRUTH, BOARD, SQUARE_M, duration_s=8.0,
                                     fps=30.0, seed=1)
    relocated = calibrate([truth.path], BOARD, SQUARE_M, model="fisheye")
    check = relocated.relocation["video_check"]
    assert check["relocated"] and check["video_bias_px"] > max(4 * check["limit_px"], check["floor_px"])
    monkeypatch.setattr(relocation, "video_check", lambda *args: {**check, "relocated": False})
    detected = calibrate([truth.path], BOARD, SQUARE_M, model="fisheye")
    assert relocated.relocation["views"] == relocated.n_used and relocated.relocation["detector_outward_px"] > 0.01
    assert detected.relocation["views"] == 0 and not any(d.relocated for d in detected.detections)
    error = {}
    for name, result in (("relocated", relocated), ("detected", detected)):
        pixels = data_pixels(result.heat, FISHEYE_TRUTH.image_size)
        error[name] = np.sqrt(np.nanmean(projection_difference(result.camera, FISHEYE_TRUTH, pixels) ** 2))
    assert error["relocated"] < 0.6 * error["detected"]
    # relocated: honest; as detected, the stated 1-sigma understates the error (at 10 candidates a second 2x and
    # more; at every frame the fold check's inflation narrows the gap)
    assert error["relocated"] / relocated.uncertainty_px < 2.0 and error["detected"] / detected.uncertainty_px > 1.2


@pytest.mark.parametrize("bias_px, sigma_px, relocated, because", [
    (0.030, 0.02, True, None),
    (0.015, 0.02, False, "under 0.020 px"),        # over the quarter-sigma limit, under the floor
    (0.015, None, False, "under 0.020 px"),        # no 1-sigma known: the floor still holds
    (0.030, 0.20, False, "a quarter of the expected 1-sigma (0.050 px)"),
])
def test_video_views_are_relocated_when_the_bias_exceeds_the_floor_and_a_quarter_sigma(monkeypatch, bias_px,
                                                                                        sigma_px, relocated,
                                                                                        because):
    """relocation.video_check: a video's detector bias (the relocation's mean move towards the principal point)
    is acted on only above VIDEO_BIAS_FLOOR_PX (below it relocating compressed frames has not lowered the error)
    and above a quarter of the expected 1-sigma; the report says which held it back."""
    from core.calibration.detect import Detection
    from core.calibration.rectified import CornerPatches

    camera = PINHOLE_TRUTH
    centre = camera.K[:2, 2]
    rng = np.random.default_rng(0)
    views = []
    for k in range(20):
        corners = centre + rng.uniform(-200, 200, (54, 2))
        views.append(Detection(label=f"v{k}", source="clip.mp4", frame_index=k, t_video_s=k / 10, image_size=(640, 480),
                               corners=corners, patches=CornerPatches(np.zeros((54, 21, 21), np.uint8),
                                                                      np.zeros((54, 2), int), np.full(54, 7))))

    def inward(patches, detected, camera):  # the relocation: each corner moved bias_px towards the centre
        radial = detected - camera.K[:2, 2]
        return detected - bias_px * radial / np.linalg.norm(radial, axis=1, keepdims=True)

    monkeypatch.setattr(relocation, "tangent_plane_corners", inward)
    check = relocation.video_check(views, camera, sigma_px)
    assert check["video_bias_px"] == pytest.approx(bias_px, abs=1e-6)
    assert check["relocated"] is relocated and check["floor_px"] == relocation.VIDEO_BIAS_FLOOR_PX
    if because:
        assert because in relocation.why_as_detected(check)
        short = relocation.why_as_detected(check, short=True)  # the app's summary
        assert f"{bias_px:+.3f} px" in short and ("floor" in short) == because.startswith("under 0.020")


def test_many_views_at_once_locate_the_same_corners_as_one_view_at_a_time(fisheye_views):
    """`tangent_plane_corners_of_views` (the relocation of a calibration's views, batched on every core) gives each
    view's corners exactly as `tangent_plane_corners` on that view alone: each crop cut to its own window holds
    the same pixels and gradients."""
    _, views = fisheye_views
    found = [d for d in (detect_board(image, BOARD) for image in views.images) if d.corners is not None]
    assert len(found) >= 20
    alone = [tangent_plane_corners(d.patches, d.corners, FISHEYE_TRUTH) for d in found]
    batched = tangent_plane_corners_of_views([d.patches for d in found], [d.corners for d in found], FISHEYE_TRUTH,
                                             workers=2)
    assert len(batched) == len(found)
    assert all(np.array_equal(a, b) for a, b in zip(alone, batched))
    assert np.mean([np.abs(a - d.corners).mean() for a, d in zip(alone, found)]) > 0.005  # the corners did move
