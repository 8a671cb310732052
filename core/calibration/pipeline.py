"""`calibrate_frames(...)`: detection, diversity selection, solve and diagnostics, for the CLI and the GUI alike.

The computation takes frames, not files: `calibrate_frames(frames, ...)` detects the board in every
`(description, gray image)` it is given (both cores), checks what was found, then calls `solve_views`, which
takes detections and which the GUI can call again cheaply (no detection) after excluding or restoring views:
`result.resolve(excluded={"left03.jpg"})`. Reading the user's images, folders and videos is the thin wrapper
`core.calibration.sources.calibrate` (what `core.workflows.calibrate` calls).

What a `CalibrationResult` keeps for the GUI:
- `detections`: every candidate frame's `Detection` (label, source, frame_index, t_video_s, corners (M, 2) or
  None, reason, edge width), in input order;
- `views`: one `ViewRecord` per detection, same order: `status` ("used" | "rejected" (detection failed, or
  blurred relative to the other views: `blur_limit_px`) |
  "not selected" (diversity selection left it out) | "excluded" (by the user) | "dropped" (robust pass or fisheye
  failure)), `reason`, `rmse_px` and `residuals_px` (M, 2) for used views, `roll_deg`, `tilt_deg`;
- `coverage_3x3` (3, 3) and `heat` (rows, cols) corner counts of the used views, rows top to bottom;
- `coverage` (coverage.py): `percent` (mean fill of the 3x3 zones, corners relative to a well-covered zone;
  also `coverage_percent`), `zone_fill` (3, 3), `cell_fill` (rows, cols of `heat`), `radius_reach` (fraction of
  the half diagonal the corners reach), `bars` (ROS-style x / y / size / skew, 0..1), `next_views` (hints);
- `camera` (`CameraModel`; pinhole dist has 5, 8 (rational) or 12 (thin prism) OpenCV coefficients),
  `rmse_px`, `std` (1-sigma per parameter), `fixed` (held parameter groups), `parameters` (per parameter:
  name, value, std, free, reason: solve.parameter_report), `health`, `verdict`, `model_reason` (for `auto`);
- `uncertainty` (uncertainty.py): `covariance_px` (RMS over the data of the covariance 1-sigma), `fold_ratio`
  (the fold check: observed / predicted change when each fold of the views is left out; about 1 for white
  corner noise; `fold_p_value`: its chance under white noise; `fold_scale`: the ratio where that is under
  uncertainty.FOLD_ALPHA, else 1), `split_px` (per fold, the covariance figure times that fold's ratio) and
  `split_spread_px` (their standard deviation), `stated_px` (the honest figure: covariance_px x fold_scale, with
  `projection_test`'s `bias_px` in quadrature; also `uncertainty_px`, used by the verdict), `projection_test`
  (solve.check_projection: the chosen pinhole set against the radially richer one), `map` (stated 1-sigma per
  heat-map cell, NaN where no corners; also `uncertainty_map`), `at_board_distance` (`distance_m`: the median
  board distance, `rms_px`: mrcal's figure for points there, the camera placed by the board poses),
  `cross_validation_px` (RMS over the folds of the projection change when a fold is left out; also the field of
  that name);
- `solution.dropped_corners`: (view, corner, residual px) removed by the robust pass (also in the JSON);
- `to_document()`: the calibration JSON of CONVENTIONS.md (what `formats.write_calibration_json` writes), with
  the corners of every detection, so that `result_from_document` re-solves a saved calibration without images.
  Version 1 still; keys added by issue 15, all optional for readers (older files without them load as before,
  and re-solving one recomputes them): `parameters`, `projection_uncertainty` (the `uncertainty` dict) and
  `coverage` (the `coverage` dict). Meanings that changed: `coverage_percent` is the zone fill (was: the share of
  zones with any corner), `projection_uncertainty_px` the stated 1-sigma as an RMS over the data (was: the
  covariance's median), `cross_validation_px` the RMS change when a fifth of the views is left out (was: the
  median difference of two halves); `dist` may hold 8 or 12 coefficients;
- `with_excluded(result, label, exclude)`: exclude or restore one view and solve again.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Sized

import numpy as np

from core.calibration import diagnostics as diag
from core.calibration.board import board_object_points
from core.calibration.defaults import DEFAULT_MAX_VIEWS
from core.calibration.detect import Detection, DetectorSettings, FrameItem
from core.calibration.select import select_diverse, view_features, zone_of
from core.calibration.coverage import cell_fill, next_views, radius_reach, view_bars
from core.calibration.relocation import relocate_corners, relocation_summary
from core.calibration.solve import Solution, parameter_report, solve
from core.calibration.track import detect_many
from core.calibration.uncertainty import (fold_check, pixel_jacobian, projection_sigma,
                                         projection_sigma_at_distance, fold_scale, stated_sigma)
from core.camera.model import CALIBRATION_FORMAT, CALIBRATION_VERSION, CameraModel
from core.errors import GeorigInputError
from core.progress import Progress, ensure_progress

MODELS = ("pinhole", "fisheye", "auto")
# The parameter set (which distortion terms are significant) is chosen on this many of the most diverse views;
# the final robust solve then uses up to max_views diverse views with that set.
SEARCH_VIEWS = 40
# A view is set aside as blurred when its edges are wider than both of these (px, and times the median view):
# a soft lens or a low resolution blurs every view alike and is no reason to reject them all.
BLUR_ABSOLUTE_PX = 6.0
BLUR_RELATIVE = 1.5
# auto: fisheye wins only when it fits clearly better than pinhole (or pinhole fails).
AUTO_FISHEYE_RMSE_RATIO = 0.8


@dataclass
class ViewRecord:
    label: str
    status: str
    reason: str = ""
    rmse_px: float | None = None
    residuals_px: np.ndarray | None = None
    roll_deg: float | None = None
    tilt_deg: float | None = None


@dataclass
class CalibrationResult:
    model: str
    board_size: tuple[int, int]
    square_m: float
    image_size: tuple[int, int]
    camera: CameraModel
    solution: Solution
    detections: list[Detection]
    views: list[ViewRecord]
    rmse_px: float
    coverage_percent: float
    coverage_3x3: np.ndarray
    heat: np.ndarray
    std: dict[str, float]
    fixed: list[str]
    cross_validation_px: float | None
    uncertainty_px: float | None       # median projection uncertainty where the views put data (mrcal style)
    uncertainty_map: np.ndarray | None  # (rows, cols) of `heat`: RMS projection uncertainty per cell, NaN: no data
    health: list[dict]
    verdict: str
    model_reason: str = ""
    settings: dict = field(default_factory=dict)
    parameters: list[dict] = field(default_factory=list)  # solve.parameter_report: value, std, free, reason
    coverage: dict = field(default_factory=dict)          # see _coverage
    uncertainty: dict = field(default_factory=dict)       # see _uncertainty
    relocation: dict = field(default_factory=dict)        # relocation.relocation_summary

    @property
    def n_found(self) -> int:
        return sum(d.found for d in self.detections)

    @property
    def n_used(self) -> int:
        return sum(v.status == "used" for v in self.views)

    def resolve(self, excluded: set[str] | None = None, model: str | None = None) -> "CalibrationResult":
        """Solve again from the same detections (no detection), excluding the views labelled in `excluded`."""
        settings = dict(self.settings)
        return solve_views(self.detections, self.board_size, self.square_m, model or settings["requested_model"],
                           excluded=excluded or set(), max_views=settings["max_views"],
                           cross_validate=settings["cross_validate"])

    def rejection_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for view in self.views:
            if view.status in ("rejected", "dropped", "excluded"):
                key = _reason_key(view.reason)
                counts[key] = counts.get(key, 0) + 1
        return counts

    def to_document(self) -> dict:
        """The calibration JSON (CONVENTIONS.md), plus board, verdict and per-frame corners for re-solving."""
        frames = []
        for det, view in zip(self.detections, self.views):
            entry = {"source": det.source, "label": det.label, "used": view.status == "used",
                     "status": view.status, "reason": view.reason, "rmse_px": view.rmse_px}
            if det.frame_index is not None:
                entry["frame_index"] = det.frame_index
                entry["t_video_s"] = det.t_video_s
            if np.isfinite(det.edge_width_px):
                entry["edge_width_px"] = round(det.edge_width_px, 3)
            if det.tracked:
                entry["tracked"] = True
            if det.relocated:
                entry["relocated"] = True
            if det.corners is not None:
                entry["corners"] = np.round(det.corners, 4).tolist()
            frames.append(entry)
        return {
            "format": CALIBRATION_FORMAT, "version": CALIBRATION_VERSION, "model": self.model,
            "image_size": list(self.image_size), "K": self.camera.K.tolist(), "dist": self.camera.dist.tolist(),
            "rmse_px": self.rmse_px, "coverage_percent": self.coverage_percent, "health": self.health,
            "verdict": self.verdict, "fixed": self.fixed, "std": self.std,
            "cross_validation_px": self.cross_validation_px, "model_reason": self.model_reason,
            "projection_uncertainty_px": self.uncertainty_px,
            "parameters": self.parameters,
            "projection_uncertainty": _jsonable({k: v for k, v in self.uncertainty.items()}),
            "coverage": _jsonable(self.coverage),
            "corner_relocation": self.relocation,
            "board": {"cols": self.board_size[0], "rows": self.board_size[1], "square_m": self.square_m},
            "coverage_3x3": self.coverage_3x3.tolist(), "heat_map": self.heat.tolist(), "frames": frames,
            "dropped_corners": [{"label": self.detections[v].label, "corner": c, "residual_px": round(r, 4)}
                                for v, c, r in self.solution.dropped_corners],
        }


def _jsonable(value):
    """Arrays to nested lists (NaN to None), recursively, for the calibration JSON."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _reason_key(reason: str) -> str:
    for key in ("no board found", "not searched", "border", "blurred", "contrast", "mis-snap", "unreadable",
                "outlier", "fisheye solve", "excluded", "longer than"):
        if key in reason:
            return {"border": "corners at the border", "contrast": "low contrast", "fisheye solve":
                    "fisheye solve failure", "outlier": "outlier (robust pass)",
                    "longer than": "detection timed out"}.get(key, key)
    return reason or "other"


def check_board(model: str, board_size: tuple[int, int], square_m: float) -> tuple[int, int]:
    """The model, the board's inner-corner count (cols, rows) and its square size (m), checked; (cols, rows)."""
    if model not in MODELS:
        raise GeorigInputError(f"unknown model {model!r} (expected pinhole, fisheye or auto)")
    cols, rows = int(board_size[0]), int(board_size[1])
    if cols < 2 or rows < 2 or cols == rows:
        raise GeorigInputError(f"board {cols}x{rows}: give inner corners COLSxROWS, at least 2 each and not equal "
                               "(a square grid has no orientation)")
    if not square_m > 0:
        raise GeorigInputError(f"square size {square_m} m: must be positive (metres)")
    return cols, rows


def calibrate_frames(frames: Iterable[FrameItem], board_size: tuple[int, int], square_m: float,
                     model: str = "pinhole", progress: Progress | None = None, max_views: int = DEFAULT_MAX_VIEWS,
                     detector: DetectorSettings | None = None, workers: int | None = None,
                     cross_validate: bool = True) -> CalibrationResult:
    """Calibrate one camera from gray frames of a `board_size = (cols, rows)` inner-corner board with squares of
    `square_m` metres: detection (both cores), the checks on what was found, then `solve_views`.

    `frames` yields `(description, gray uint8 image or None)` (detect.FrameItem: `label`, `source`,
    `frame_index`, `t_video_s`, and `reason` for an unreadable frame). When the fast pass finds too few boards,
    `frames` is iterated a second time for a full-resolution search: give a re-iterable (a list, or
    `sources.CandidateFrames`, which decodes again); a one-shot iterator gets no second pass. Its `len()`, when
    it has one, is the progress total. Reading the user's files is `sources.calibrate`."""
    cols, rows = check_board(model, board_size, square_m)
    progress = ensure_progress(progress)
    total = len(frames) if isinstance(frames, Sized) else None
    settings = detector or DetectorSettings()
    detections = _detect_all(frames, (cols, rows), settings, workers, progress, total)
    found = [d for d in detections if d.found]
    largest = max((max(d.image_size) for d in detections), default=0)
    if (_too_few(len(found), len(detections)) and largest > settings.find_max_side
            and iter(frames) is not frames):
        # Small squares can vanish in the downscaled copy: search again at full resolution (slower, but only
        # when the fast pass found too little to calibrate well).
        progress.warn(f"the board was found in {len(found)} frame(s) at {settings.find_max_side} px; searching "
                      "again at full resolution")
        full = replace(settings, find_max_side=largest, retry_max_side=None)
        detections = _detect_all(frames, (cols, rows), full, workers, progress, total)
        found = [d for d in detections if d.found]
    if not found:
        sources = {d.source for d in detections}
        raise GeorigInputError(
            f"no {cols}x{rows} board found in any of the {len(detections)} images/frames; --board counts INNER "
            f"corners (a board of 10x7 squares is 9x6)", sources.pop() if len(sources) == 1 else None)
    if len(found) < 3:
        raise GeorigInputError(
            f"the {cols}x{rows} board was found in only {len(found)} of {len(detections)} images/frames; at least 3 "
            "views are needed (10 or more covering the whole image for a trustworthy calibration); check that "
            "--board counts the INNER corners")
    sizes = {d.image_size for d in found}
    if len(sizes) > 1:
        first = found[0]
        odd = next(d for d in found if d.image_size != first.image_size)
        raise GeorigInputError(f"image size {odd.image_size[0]}x{odd.image_size[1]} differs from "
                               f"{first.image_size[0]}x{first.image_size[1]} ({first.label}): one camera per "
                               "calibration", odd.source)
    progress.set_label("solving")
    return solve_views(detections, (cols, rows), square_m, model, max_views=max_views,
                       cross_validate=cross_validate)


def _too_few(found: int, candidates: int) -> bool:
    """Whether the fast pass found too few boards: fewer than 3, or fewer than 10 and under a quarter of the
    candidate frames (a board that is there but too small for the downscaled search)."""
    return found < 3 or (found < 10 and found < 0.25 * candidates)


def _detect_all(frames, board_size, settings, workers, progress, total) -> list[Detection]:
    progress.start(total, "detecting the board")
    shown = [0]

    def finished(n: int) -> None:  # candidates finished in any order (the parts of a clip run at once)
        progress.advance(n - shown[0])  # (and a cancel is seen here, also while the stream waits)
        shown[0] = n

    return list(detect_many(frames, board_size, settings, workers=workers, on_progress=finished))


def solve_views(detections: list[Detection], board_size: tuple[int, int], square_m: float, model: str,
                excluded: set[str] | None = None, max_views: int = DEFAULT_MAX_VIEWS,
                cross_validate: bool = True) -> CalibrationResult:
    """Select, solve and diagnose from existing detections (the cheap part, re-run by the GUI)."""
    excluded = excluded or set()
    found = [k for k, d in enumerate(detections) if d.found and d.label not in excluded]
    limit = blur_limit_px([detections[k].edge_width_px for k in found])
    blurred = {k for k in found if detections[k].edge_width_px > limit}
    candidates = [k for k in found if k not in blurred]
    if not candidates:
        raise GeorigInputError("no usable views left (every view was rejected or excluded)")
    image_size = detections[candidates[0]].image_size
    features = view_features(np.array([detections[k].corners for k in candidates]), board_size, image_size)
    zones = np.array([zone_of(detections[k].corners.mean(axis=0), image_size) for k in candidates])
    quality = np.array([detections[k].edge_width_px for k in candidates])
    search = [candidates[k] for k in select_diverse(features, min(SEARCH_VIEWS, max_views), quality, zones)]
    chosen = [candidates[k] for k in select_diverse(features, max_views, quality, zones)]
    obj_board = board_object_points(board_size, square_m)

    def points(views):
        return [obj_board for _ in views], [detections[k].corners for k in views]

    def search_solve(model_name: str) -> Solution:  # the parameter set, chosen on the search views
        return solve(model_name, *points(search), image_size, views=search, robust=False, select_robustly=True)

    model_reason = ""
    if model == "auto":
        first, model_reason = _solve_auto(*points(search), image_size, search)
    else:
        first = search_solve(model)
    relocated, video_check = relocate_corners(detections, sorted(set(search) | set(chosen)), first, image_size,
                                              len(chosen))
    if relocated is not None:  # the corners located again with the lens known: solve on those
        detections = relocated
        first = search_solve(first.model)
    # Views that broke the search solve (fisheye failures) would only break the final one again: leave them out.
    search_drops = [(v, reason) for v, reason in first.dropped_views if v in chosen]
    chosen = [k for k in chosen if k not in {v for v, _ in search_drops}]
    sol = solve(first.model, *points(chosen), image_size, views=chosen, flags=first.flags,
                initial=(first.K, first.dist))
    sol.dropped_views = search_drops + sol.dropped_views
    sol.selection, sol.specification = first.selection, first.specification
    camera = CameraModel(sol.model, image_size, sol.K, sol.dist)

    views = _view_records(detections, excluded, chosen, sol, board_size, blurred, limit)
    used_points = np.vstack([detections[v].corners[m] for v, m in zip(sol.views, sol.point_masks)])
    grid3 = diag.coverage_grid(used_points, image_size, 3, 3)
    heat = diag.heat_map(used_points, image_size)
    row_of = {k: row for row, k in enumerate(candidates)}  # the solved views are candidates: reuse their features
    used_features = features[[row_of[v] for v in sol.views]]
    coverage = _coverage(used_points, image_size, grid3, heat, used_features)
    uncertainty = _uncertainty(camera, sol, heat, cross_validate)
    health = diag.health_checks(
        sol.model, sol.dist, sol.rmse_px, coverage["percent"], len(sol.views),
        [v.roll_deg for v in views if v.status == "used"], [v.tilt_deg for v in views if v.status == "used"],
        sol.std, sol.fixed, uncertainty["cross_validation_px"], image_size, uncertainty["stated_px"],
        radius_reach=coverage["radius_reach"], covariance_px=uncertainty["covariance_px"])
    return CalibrationResult(
        model=sol.model, board_size=tuple(board_size), square_m=float(square_m), image_size=tuple(image_size),
        camera=camera, solution=sol, detections=detections, views=views, rmse_px=sol.rmse_px,
        coverage_percent=coverage["percent"], coverage_3x3=grid3, heat=heat, std=sol.std, fixed=sol.fixed,
        cross_validation_px=uncertainty["cross_validation_px"], uncertainty_px=uncertainty["stated_px"],
        uncertainty_map=uncertainty["map"], health=health, verdict=diag.verdict(health), model_reason=model_reason,
        settings={"requested_model": model, "max_views": max_views, "cross_validate": cross_validate},
        parameters=parameter_report(sol), coverage=coverage, uncertainty=uncertainty,
        relocation=relocation_summary([detections[v] for v in sol.views], camera, video_check))


def _coverage(points, image_size, grid3, heat, features) -> dict:
    """Zone and cell fill, radius reach, ROS-style bars and the next-views hints (coverage.py)."""
    zone_fill = cell_fill(grid3)
    reach = radius_reach(points, image_size)
    bars = view_bars(features)
    return {"percent": float(100.0 * np.mean(zone_fill)), "zone_fill": zone_fill, "cell_fill": cell_fill(heat),
            "radius_reach": reach, "bars": bars, "next_views": next_views(zone_fill, reach, bars)}


def _solve_auto(obj, img, image_size, chosen) -> tuple[Solution, str]:
    pinhole = fisheye = None
    errors = []
    try:
        pinhole = solve("pinhole", obj, img, image_size, views=chosen, robust=False, select_robustly=True)
    except GeorigInputError as exc:
        errors.append(f"pinhole failed: {exc}")
    try:
        fisheye = solve("fisheye", obj, img, image_size, views=chosen, robust=False, select_robustly=True)
    except GeorigInputError as exc:
        errors.append(f"fisheye failed: {exc}")
    if pinhole is None and fisheye is None:
        raise GeorigInputError("both models failed: " + "; ".join(errors))
    if fisheye is None:
        return pinhole, "pinhole (the fisheye solve failed)"
    if pinhole is None:
        return fisheye, "fisheye (the pinhole solve failed)"
    if abs(pinhole.dist[0]) > 1.0 or fisheye.rmse_px < AUTO_FISHEYE_RMSE_RATIO * pinhole.rmse_px:
        return fisheye, (f"fisheye: RMSE {fisheye.rmse_px:.3f} px against {pinhole.rmse_px:.3f} px for pinhole")
    return pinhole, f"pinhole: RMSE {pinhole.rmse_px:.3f} px (fisheye {fisheye.rmse_px:.3f} px is not clearly better)"


def blur_limit_px(edge_widths: list[float]) -> float:
    """Edge width (px) above which a view counts as blurred: max(BLUR_ABSOLUTE_PX, BLUR_RELATIVE x median)."""
    widths = np.asarray([w for w in edge_widths if np.isfinite(w)])
    return max(BLUR_ABSOLUTE_PX, BLUR_RELATIVE * float(np.median(widths))) if widths.size else BLUR_ABSOLUTE_PX


def _view_records(detections, excluded, chosen, sol: Solution, board_size, blurred=frozenset(),
                  blur_limit=BLUR_ABSOLUTE_PX) -> list[ViewRecord]:
    slot_of = {v: k for k, v in enumerate(sol.views)}
    dropped = dict(sol.dropped_views)
    chosen_set = set(chosen)
    records = []
    for k, det in enumerate(detections):
        if not det.found:
            records.append(ViewRecord(det.label, "rejected", det.reason))
        elif det.label in excluded:
            records.append(ViewRecord(det.label, "excluded", "excluded by the user"))
        elif k in blurred:
            records.append(ViewRecord(det.label, "rejected", f"blurred (edges {det.edge_width_px:.1f} px wide, "
                                                             f"limit {blur_limit:.1f})"))
        elif k in dropped:
            records.append(ViewRecord(det.label, "dropped", dropped[k]))
        elif k not in chosen_set:
            records.append(ViewRecord(det.label, "not selected", "similar to a selected view"))
        elif k in slot_of:
            slot = slot_of[k]
            res = sol.residuals[slot]
            records.append(ViewRecord(det.label, "used", "", float(np.sqrt(np.mean(np.sum(res * res, axis=1)))),
                                      res, diag.board_roll_deg(det.corners, board_size),
                                      diag.board_tilt_deg(sol.rvecs[slot])))
        else:
            records.append(ViewRecord(det.label, "dropped", "dropped by the solver"))
    return records


def _uncertainty(camera: CameraModel, sol: Solution, heat: np.ndarray, cross_validate: bool) -> dict:
    """The projection 1-sigma where the views put data (uncertainty.py): from the covariance, checked by
    leave-one-fold-out refits, the stated (honest) figure, and its map on the heat-map grid (the covariance map
    scaled to it)."""
    out = {"covariance_px": None, "split_px": [], "split_spread_px": None, "cross_validation_px": None,
           "fold_ratio": None, "fold_p_value": None, "fold_scale": None, "stated_px": None, "map": None,
           "projection_test": dict(sol.specification),
           "distance": "infinity (rotation between calibrations absorbed)"}
    if sol.cov is None or not sol.cov_names:
        return out
    pixels = diag.data_pixels(heat, camera.image_size, per_cell=2)
    D = pixel_jacobian(camera, sol.cov_names, sol.cov, pixels)
    sigma = projection_sigma(camera, sol.cov_names, sol.cov, pixels, D)
    covariance_px = float(np.sqrt(np.nanmean(sigma ** 2)))
    check = None
    if cross_validate and sol.fit is not None:
        check = fold_check(sol.fit, pixels, D, sequence=sol.views)
    stated = stated_sigma(covariance_px, check, sol.specification.get("bias_px", 0.0))
    if sol.fit is not None:
        distance = float(np.median([np.linalg.norm(t) for t in sol.fit.tvecs]))
        # mrcal's figure, a summary: one pixel per heat-map cell (a quarter of the map's; the joint covariance
        # of intrinsics and every pose costs 0.04 s at two per cell for 190 views)
        at_distance = projection_sigma_at_distance(sol.fit, camera, diag.data_pixels(heat, camera.image_size,
                                                                                      per_cell=1), distance)
        out["at_board_distance"] = {"distance_m": distance, "rms_px": float(np.sqrt(np.nanmean(at_distance ** 2)))}
    rows, cols = heat.shape
    w, h = camera.image_size
    cell_r = np.clip(((pixels[:, 1] + 0.5) / h * rows).astype(int), 0, rows - 1)
    cell_c = np.clip(((pixels[:, 0] + 0.5) / w * cols).astype(int), 0, cols - 1)
    total, count = np.zeros(heat.shape), np.zeros(heat.shape)
    np.add.at(total, (cell_r, cell_c), np.nan_to_num(sigma) ** 2)
    np.add.at(count, (cell_r, cell_c), 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        # scaled to the stated figure (noise-free corners give a zero covariance: nothing to scale)
        grid = np.where(count > 0, np.sqrt(total / count), np.nan) * (stated / covariance_px if covariance_px > 0
                                                                       else 1.0)
    out.update(covariance_px=covariance_px, stated_px=stated, map=grid)
    if check is not None:
        folds = [covariance_px * r for r in check.fold_ratios()]
        out.update(split_px=folds, split_spread_px=float(np.nanstd(folds)), fold_ratio=check.ratio,
                   fold_p_value=check.p_value, fold_scale=fold_scale(check),
                   cross_validation_px=float(np.sqrt(np.mean(check.observed_px2))))
    return out


def with_excluded(result: CalibrationResult, label: str, exclude: bool = True) -> CalibrationResult:
    """Exclude (or restore) one view by label and solve again (GUI helper)."""
    current = {v.label for v in result.views if v.status == "excluded"}
    current = current | {label} if exclude else current - {label}
    return result.resolve(excluded=current)


def detections_from_document(document: dict, path: str | Path | None = None) -> list[Detection]:
    """The per-frame detections stored in a calibration JSON (`to_document`), so a saved calibration can be
    re-solved (views excluded or restored) without detecting again. `path` (the file) names it in errors and
    anchors relative source paths."""
    try:
        size = tuple(int(v) for v in document["image_size"])
        detections = []
        for frame in document["frames"]:
            corners = frame.get("corners")
            source = str(frame["source"])
            if path is not None and not Path(source).is_absolute():
                source = str((Path(path).parent / source).resolve())
            detections.append(Detection(
                label=frame.get("label") or Path(frame["source"]).name, source=source,
                frame_index=frame.get("frame_index"), t_video_s=frame.get("t_video_s"), image_size=size,
                corners=None if corners is None else np.asarray(corners, dtype=np.float64).reshape(-1, 2),
                reason="" if corners is not None else (frame.get("reason") or "no board found"),
                edge_width_px=float(frame.get("edge_width_px", float("nan"))), tracked=bool(frame.get("tracked")),
                relocated=bool(frame.get("relocated"))))
    except (KeyError, TypeError, ValueError) as exc:
        raise GeorigInputError(f"calibration without the per-frame corners needed to re-solve ({exc}); "
                               "calibrate again from the board images", path) from None
    if not detections:
        raise GeorigInputError("calibration lists no frames; calibrate again from the board images", path)
    return detections


def result_from_document(document: dict, model: str | None = None, excluded: set[str] | None = None,
                         max_views: int = DEFAULT_MAX_VIEWS, path: str | Path | None = None) -> CalibrationResult:
    """Solve again from a saved calibration JSON (its stored corners), e.g. when the GUI reopens a project.

    `excluded`: the labels of the views to leave out (default: those the document marks excluded)."""
    board = document.get("board")
    try:
        board_size, square_m = (int(board["cols"]), int(board["rows"])), float(board["square_m"])
    except (KeyError, TypeError, ValueError):
        raise GeorigInputError("the calibration has no board description; calibrate again from the images",
                               path) from None
    detections = detections_from_document(document, path)
    if excluded is None:
        excluded = {f.get("label") for f in document.get("frames", []) if f.get("status") == "excluded"}
    return solve_views(detections, board_size, square_m, model or document.get("model", "pinhole"),
                       excluded=set(excluded) & {d.label for d in detections}, max_views=max_views)


def reopen_calibration(path: str | Path, excluded: set[str] | None = None, model: str | None = None,
                       progress: Progress | None = None) -> CalibrationResult:
    """Read a saved calibration JSON and re-solve it from its stored corners (`result_from_document`)."""
    from core.camera.model import CALIBRATION_SCHEMA
    from core.fileio import read_json

    ensure_progress(progress).start(None, "re-solving the calibration")
    document = read_json(path, CALIBRATION_FORMAT, CALIBRATION_VERSION, CALIBRATION_SCHEMA)
    return result_from_document(document, model, excluded, path=path)
