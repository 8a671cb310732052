"""Solving for the intrinsics: pinhole Brown-Conrady (with OpenCV's rational and thin-prism terms) or fisheye
Kannala-Brandt, with the parameter set the views support, robust.

Inputs are per-view board points (M_i, 3) in metres and their detected pixels (M_i, 2); views may hold different
numbers of points (corners dropped as outliers).

Parameter selection (`select_groups`), never by a fixed magnitude: nested models are compared by the F test on
the residuals, F = ((SSR_without - SSR_with) / q) / (SSR_with / dof_with), the corner noise estimated from the
bigger model's residuals; a group of q parameters is freed when the chance that noise alone improves the fit this
much is below F_TEST_ALPHA and the views determine it (its covariance is finite). Pinhole: fx = fy, cx, cy, k1
always free; forward selection over the groups aspect ratio (fx != fy), k2, p1 p2, k3, k4..k6 (rational), s1..s4
(thin prism). Fisheye: k1, k2 always free; k4, then k3, held at 0 when the test does not support them.
`Solution.selection` keeps the reason per group (for the calibration JSON's per-parameter report).
A group the F test picks is refined to convergence and freed only if it stays determined and the fit stays a lens
over the corners' reach (`folds_within`); the rational and thin-prism groups must also lower the expected
projection error (`_worth_freeing`). The chosen set is then checked against a radially richer one on the
projection (`check_projection`, specification.py): a material bias frees the richer set, a small one is kept
(`Solution.specification["bias_px"]`) for the stated 1-sigma.

The fits: a cold start by `cv2.calibrateCamera` / `cv2.fisheye.calibrate`, then refine.py's Levenberg-Marquardt
with poses eliminated (OpenCV's residuals and Jacobians), which also gives the covariance of the free intrinsics
(scaled by the residual variance, as calibrateCameraExtended does, without its cost that grows with the cube of
the number of views). Warm starts (`initial`) find the poses by PnP and refine.

Fisheye failures: `cv2.fisheye.calibrate`'s known failures name a view ("ill-conditioned matrix for input array
N") or none (InitExtrinsics assertions, divergence): the named view is dropped and the solve retried; an unnamed
failure is located by dropping each view in turn.

Robust pass (`solve`): after the first solve, corners with residual > max(CORNER_OUTLIER_FACTOR x median, 0.3 px)
and views with RMSE > max(VIEW_OUTLIER_FACTOR x median view RMSE, 0.5 px) are dropped, and the solve repeats
with the same parameter set; every drop is recorded with its reason. The parameter set itself is chosen again
without the outlier corners (`select_robustly`): the F test assumes white noise, and a single mis-detected corner
made every group "significant" in a 10-view rendered set (stated 1-sigma 0.89 px against a true 0.23 px).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.calibration.diagnostics import data_pixels, heat_map
from core.calibration.fdist import f_survival
from core.calibration.refine import ALL_PARAMS, Fit, full_dist, refine
from core.calibration.specification import projection_specification_test
from core.errors import GeorigInputError

# A parameter group is freed when the F test gives a p-value below this (the chance that the fit improves this
# much from noise alone).
F_TEST_ALPHA = 1e-3
# Each trial starts from the converged smaller model: Gauss-Newton reaches the bigger one's optimum in two steps
# for a group of one or two terms (the same p-values to the printed digits with 4 steps, on 18 rendered still
# sets and 3 real or video sets), in four for the nearly degenerate high-order groups (HIGH_ORDER_GROUPS).
TRIAL_ITERATIONS = 2
HIGH_ORDER_TRIAL_ITERATIONS = 4
CORNER_OUTLIER_FACTOR = 5.0
VIEW_OUTLIER_FACTOR = 3.0
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
_FISHEYE_BASE = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_CHECK_COND | cv2.fisheye.CALIB_FIX_SKEW


@dataclass
class Solution:
    """One solve. `views` are indices into the caller's list; rvecs/tvecs/residuals follow `views`."""

    model: str
    image_size: tuple[int, int]
    K: np.ndarray
    dist: np.ndarray
    views: list[int]
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    residuals: list[np.ndarray]           # (M_i, 2) projected - detected, px
    point_masks: list[np.ndarray]         # (M_i_all,) bool: which of the view's corners were used
    flags: int
    fixed: list[str]                      # parameters held fixed, e.g. ["k3", "aspect ratio"]
    std: dict[str, float] = field(default_factory=dict)
    # Covariance of the free intrinsics (poses eliminated), in the order of `cov_names` ("f" is the common focal
    # length fy when the aspect ratio is fixed); used for the projection uncertainty.
    cov_names: list[str] = field(default_factory=list)
    cov: np.ndarray | None = None
    dropped_views: list[tuple[int, str]] = field(default_factory=list)
    dropped_corners: list[tuple[int, int, float]] = field(default_factory=list)  # (view, corner, residual px)
    fit: Fit | None = None                # the refinement behind it (normal-equation blocks for the uncertainty)
    selection: dict[str, str] = field(default_factory=dict)  # parameter group -> why it is free or held
    # The projection specification test of the chosen set against the radially richer one (`check_projection`):
    # richer (groups), statistic, dof, p_value, bias_px (RMS projection bias estimate over the data, px), freed.
    specification: dict = field(default_factory=dict)

    @property
    def rmse_px(self) -> float:
        r = np.concatenate([res.reshape(-1, 2) for res in self.residuals])
        return float(np.sqrt(np.mean(np.sum(r * r, axis=1))))

    @property
    def per_view_rmse(self) -> np.ndarray:
        return np.array([float(np.sqrt(np.mean(np.sum(r * r, axis=1)))) for r in self.residuals])


# --- parameter groups ---------------------------------------------------------------------------------------------
# Pinhole: fx = fy, cx, cy and k1 are always free; each group below is freed only when the F test says so. A group
# needs the ones in its `after` tuple free first (k3 after k2, the rational terms after k3).
PINHOLE_GROUPS = {
    "aspect": {"names": ("fy",), "label": "aspect ratio (fx = fy)", "after": ()},
    "k2": {"names": ("k2",), "label": "k2", "after": ()},
    "tangential": {"names": ("p1", "p2"), "label": "p1, p2", "after": ()},
    "k3": {"names": ("k3",), "label": "k3", "after": ("k2",)},
    "rational": {"names": ("k4", "k5", "k6"), "label": "k4, k5, k6 (rational)", "after": ("k3",)},
    "prism": {"names": ("s1", "s2", "s3", "s4"), "label": "s1..s4 (thin prism)", "after": ("tangential",)},
}
FISHEYE_GROUPS = {
    "k3": {"names": ("k3",), "label": "k3", "after": ()},
    "k4": {"names": ("k4",), "label": "k4", "after": ("k3",)},
}


def _groups_of(model: str, flags: int) -> set[str]:
    if model == "fisheye":
        return {g for g, flag in (("k3", cv2.fisheye.CALIB_FIX_K3), ("k4", cv2.fisheye.CALIB_FIX_K4))
                if not flags & flag}
    groups = {g for g, flag in (("aspect", cv2.CALIB_FIX_ASPECT_RATIO), ("k2", cv2.CALIB_FIX_K2),
                                ("tangential", cv2.CALIB_ZERO_TANGENT_DIST), ("k3", cv2.CALIB_FIX_K3))
              if not flags & flag}
    if flags & cv2.CALIB_RATIONAL_MODEL and not flags & cv2.CALIB_FIX_K4:
        groups.add("rational")
    if flags & cv2.CALIB_THIN_PRISM_MODEL and not flags & cv2.CALIB_FIX_S1_S2_S3_S4:
        groups.add("prism")
    return groups


def _flags_of(model: str, groups: set[str]) -> int:
    if model == "fisheye":
        flags = _FISHEYE_BASE
        flags |= 0 if "k3" in groups else cv2.fisheye.CALIB_FIX_K3
        return flags | (0 if "k4" in groups else cv2.fisheye.CALIB_FIX_K4)
    flags = 0
    for group, flag in (("aspect", cv2.CALIB_FIX_ASPECT_RATIO), ("k2", cv2.CALIB_FIX_K2),
                        ("tangential", cv2.CALIB_ZERO_TANGENT_DIST), ("k3", cv2.CALIB_FIX_K3)):
        flags |= 0 if group in groups else flag
    if "rational" in groups:
        flags |= cv2.CALIB_RATIONAL_MODEL
    if "prism" in groups:
        flags |= cv2.CALIB_THIN_PRISM_MODEL
        flags |= 0 if "rational" in groups else cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6
    return flags


def free_names(model: str, groups: set[str]) -> list[str]:
    """The free intrinsics (refine.py's names, "f" for a held aspect ratio) of a parameter-group set."""
    if model == "fisheye":
        return ["fx", "fy", "cx", "cy", "k1", "k2"] + [g for g in ("k3", "k4") if g in groups]
    names = ["fx", "fy"] if "aspect" in groups else ["f"]
    names += ["cx", "cy", "k1"]
    for group in ("k2", "tangential", "k3", "rational", "prism"):
        if group in groups:
            names += list(PINHOLE_GROUPS[group]["names"])
    return names


def fixed_labels(model: str, groups: set[str]) -> list[str]:
    table = FISHEYE_GROUPS if model == "fisheye" else PINHOLE_GROUPS
    return [spec["label"] for g, spec in table.items() if g not in groups]


def dist_length(model: str, groups: set[str]) -> int:
    """How many OpenCV distortion coefficients the model writes: 4 fisheye; pinhole 5, 8 (rational), 12 (prism)."""
    if model == "fisheye":
        return 4
    return 12 if "prism" in groups else 8 if "rational" in groups else 5


def f_test_p(ssr_small: float, ssr_big: float, extra: int, dof_big: int) -> float:
    """P-value of the F test that `extra` more parameters lower the sum of squared residuals from `ssr_small` to
    `ssr_big` by chance alone (the corner noise estimated from the bigger model's residuals, `dof_big`)."""
    if ssr_big <= 0 or dof_big <= 0 or extra <= 0:
        return 1.0
    F = max(ssr_small - ssr_big, 0.0) / extra / (ssr_big / dof_big)
    return f_survival(F, extra, dof_big)


def _rmse(fit: Fit) -> float:
    return float(np.sqrt(fit.ssr / max(fit.n_obs / 2, 1)))


def _test_group(fit_small: Fit, fit_big: Fit) -> dict:
    """The F test between two nested fits, as a record for the parameter report."""
    extra = len(fit_big.names) - len(fit_small.names)
    p = f_test_p(fit_small.ssr, fit_big.ssr, extra, fit_big.dof)
    determined = fit_big.covariance() is not None
    return {"p_value": p, "determined": determined, "rmse_without_px": _rmse(fit_small),
            "rmse_with_px": _rmse(fit_big), "free": bool(determined and p < F_TEST_ALPHA)}


def _reason(test: dict) -> str:
    rmse = f"RMSE {test['rmse_without_px']:.4f} -> {test['rmse_with_px']:.4f} px"
    if test["free"]:
        return f"free: the fit improves beyond chance (F test p = {test['p_value']:.1e}; {rmse})"
    if not test["determined"]:
        return "held: these views do not determine it"
    return f"held: freeing it improves the fit no more than chance explains (F test p = {test['p_value']:.2g}; {rmse})"


def select_groups(model: str, obj, img, base: Fit, image_size: tuple[int, int]) -> tuple[set[str], Fit, dict[str, str]]:
    """Forward selection of the pinhole parameter groups by F tests: from fx = fy, cx, cy, k1 add, one at a
    time, the group with the smallest p-value while it is below F_TEST_ALPHA and the views determine it.
    The group to be freed is refined to convergence first: it is freed only if it stays determined and the
    converged fit is a lens over the corners' reach (`folds_within`); otherwise it is held with that reason and
    the next candidate tried. (A rational fit sane after the trial's 4 steps reached, converged, a denominator
    of -0.6 just outside the corners: 9.9 px from the truth at the edge of the data, a covariance of 700 px.)
    The many, nearly degenerate terms of HIGH_ORDER_GROUPS must also lower the expected projection error over
    the data (`_worth_freeing`), not only the residuals.
    Returns the groups, the fit, and the reason per group (fisheye: `choose_fisheye_flags`)."""
    table = PINHOLE_GROUPS
    reasons: dict[str, str] = {}
    groups, fit, refused = set(), base, set()
    reach = radial_reach(base, obj)
    pixels = data_pixels(heat_map(np.vstack([np.asarray(i).reshape(-1, 2) for i in img]), image_size),
                         image_size, per_cell=1)
    while True:
        trials = {}
        for group, spec in table.items():
            if group in groups or group in refused or not all(g in groups for g in spec["after"]):
                continue
            steps = HIGH_ORDER_TRIAL_ITERATIONS if group in HIGH_ORDER_GROUPS else TRIAL_ITERATIONS
            bigger = refine(model, obj, img, fit.K, fit.dist, fit.rvecs, fit.tvecs,
                            free_names(model, groups | {group}), iterations=steps)
            trials[group] = (_test_group(fit, bigger), bigger)
        for group, (test, _) in trials.items():
            reasons[group] = _reason(test)
        for best in sorted((g for g in trials if trials[g][0]["free"]), key=lambda g: trials[g][0]["p_value"]):
            trial = trials[best][1]
            converged = refine(model, obj, img, trial.K, trial.dist, trial.rvecs, trial.tvecs, trial.names)
            if converged.covariance() is None:
                held = "held: converged with it free, the fit is no longer determined by these views"
            elif folds_within(converged, reach):
                held = "held: converged with it free, the fit folds the image within the corners' reach (not a lens)"
            else:
                held = _worth_freeing(best, fit, converged, image_size, pixels)
            if not held:
                groups, fit = groups | {best}, converged
                break
            refused.add(best)
            reasons[best] = f"{held} ({reasons[best].split('(', 1)[1]}"
        else:
            return groups, fit, reasons


# Groups of many, nearly degenerate terms (the rational k4..k6 trade with k1..k3, and the thin prism with the
# centre and tangential terms): freed only when they also lower the expected projection error over the data,
# i.e. when the smaller model's estimated squared bias exceeds the variance they add (specification.py). Their F
# test is the one that corner errors which are not white (detector bias on rendered images) fool: freed by it
# alone, the rational terms of a rational-only lens came out with 5x the covariance of k1..k3 and no better.
HIGH_ORDER_GROUPS = ("rational", "prism")


def _worth_freeing(group: str, fit: Fit, bigger: Fit, image_size, pixels) -> str:
    """"" when `group` may be freed (not high order, or the projection test says the bias it removes exceeds
    the variance it adds); else the reason it is held."""
    if group not in HIGH_ORDER_GROUPS:
        return ""
    test = projection_specification_test(fit, bigger, image_size, pixels)
    if test is None:
        return "held: the projection change it brings is undetermined"
    if test.excess_px2 > test.expected_px2:  # the test's `material` without its p-value: the F test gave that
        return ""
    return (f"held: it would not lower the projection error (bias without it ~{np.sqrt(test.excess_px2):.3f} px "
            f"RMS, variance it adds ~{np.sqrt(test.expected_px2):.3f} px RMS)")


# A pinhole model is a lens where its radial mapping r_d = r (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4
# + k6 r^6) rises with r and its denominator stays positive: checked out to this multiple of the largest
# normalised radius the corners reach.
RADIAL_CHECK_REACH = 1.2


def radial_reach(fit: Fit, obj) -> float:
    """The largest normalised radius |(X / Z, Y / Z)| of the board corners in the fit's poses."""
    reach = 0.0
    for o, r, t in zip(obj, fit.rvecs, fit.tvecs):
        X = np.asarray(o, dtype=np.float64).reshape(-1, 3) @ cv2.Rodrigues(r)[0].T + np.asarray(t).reshape(1, 3)
        reach = max(reach, float(np.max(np.hypot(X[:, 0], X[:, 1]) / X[:, 2])))
    return reach


def folds_within(fit: Fit, reach: float) -> bool:
    """Whether the fit's radial mapping (pinhole) stops rising or meets a pole within RADIAL_CHECK_REACH x
    `reach` (normalised radius)."""
    if fit.model != "pinhole":
        return False
    k = full_dist("pinhole", fit.dist)
    r = np.linspace(0.0, RADIAL_CHECK_REACH * reach, 256)
    r2 = r * r
    numerator = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]))
    denominator = 1 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]))
    return bool(np.any(denominator <= 0) or np.any(np.diff(r * numerator / denominator) <= 0))


# --- pinhole ------------------------------------------------------------------------------------------------------
def _solution_from_fit(fit: Fit, obj, img, image_size, flags, views, masks) -> Solution:
    """A `Solution` from a refined fit: distortion cut to the model's length, residuals, 1-sigma, covariance."""
    model = fit.model
    groups = _groups_of(model, flags)
    dist = fit.dist[:dist_length(model, groups)].copy()
    residuals = []
    for o, i, r, t in zip(obj, img, fit.rvecs, fit.tvecs):
        residuals.append(project_view(model, o, r, t, fit.K, dist) - np.asarray(i, dtype=np.float64).reshape(-1, 2))
    sol = Solution(model, tuple(image_size), fit.K.copy(), dist, list(views), list(fit.rvecs), list(fit.tvecs),
                   residuals, list(masks), flags, fixed_labels(model, groups), fit=fit)
    cov = fit.covariance()
    names = list(ALL_PARAMS[model][:4 + len(dist)])
    sol.std = {name: 0.0 for name in names}
    if cov is not None:
        sol.cov_names, sol.cov = list(fit.names), cov
        sigma = dict(zip(fit.names, np.sqrt(np.clip(np.diag(cov), 0, None)).tolist()))
        if "f" in sigma:
            sigma["fy"] = sigma.pop("f")
            sigma["fx"] = float(sigma["fy"] * fit.K[0, 0] / fit.K[1, 1])
        sol.std.update({k: float(v) for k, v in sigma.items() if k in sol.std})
    return sol


def project_view(model: str, obj: np.ndarray, rvec, tvec, K, dist) -> np.ndarray:
    """Pixels (M, 2) of board points (M, 3) seen with pose (rvec, tvec)."""
    o = np.asarray(obj, dtype=np.float64).reshape(-1, 1, 3)
    if model == "fisheye":
        proj, _ = cv2.fisheye.projectPoints(o, rvec, tvec, K, dist)
    else:
        proj, _ = cv2.projectPoints(o, rvec, tvec, K, dist)
    return proj.reshape(-1, 2)


def poses_for(model: str, obj, img, K, dist) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Each view's board pose (rvec, tvec) for known intrinsics (PnP), to warm-start a refinement: `obj` (M_i, 3)
    board points on the plane z = 0 (m), `img` (M_i, 2) px."""
    rvecs, tvecs = [], []
    for o, i in zip(obj, img):
        o = np.asarray(o, dtype=np.float64).reshape(-1, 3)
        i = np.asarray(i, dtype=np.float64).reshape(-1, 2)
        if model == "fisheye":
            ok, r, t = cv2.fisheye.solvePnP(o.reshape(-1, 1, 3), i.reshape(-1, 1, 2), K, dist)
        else:  # a planar board (z = 0): IPPE's closed form, a fifth of the iterative default's time (the
            # refinement polishes every pose anyway: the same calibration to 1e-8 px on the bench's board video)
            ok, r, t = cv2.solvePnP(o, i, K, dist, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            raise GeorigInputError("a view's board pose cannot be found with the starting intrinsics")
        rvecs.append(r.reshape(3, 1))
        tvecs.append(t.reshape(3, 1))
    return rvecs, tvecs


def _pinhole_once(obj, img, image_size, flags, views, masks, initial=None, poses=None) -> Solution:
    """One pinhole solve; `initial` (K, dist) warm-starts it (the parameter set in `flags` must be settled):
    poses by PnP (or `poses`, (rvecs, tvecs) per view, a previous solve's), then the Levenberg-Marquardt
    refinement of refine.py (OpenCV's residuals and Jacobians)."""
    names = free_names("pinhole", _groups_of("pinhole", flags))
    if initial is None:
        dist0 = np.zeros(dist_length("pinhole", _groups_of("pinhole", flags)))
        try:
            _, K, dist, rvecs, tvecs = cv2.calibrateCamera(
                [o.astype(np.float32) for o in obj], [i.astype(np.float32) for i in img], tuple(image_size),
                np.eye(3), dist0, flags=flags, criteria=_CRITERIA)
        except cv2.error as exc:
            raise GeorigInputError(f"the pinhole solve failed ({_cv_message(exc)}); check the board size and views")
        fit = refine("pinhole", obj, img, K, dist.ravel(), list(rvecs), list(tvecs), names, iterations=3)
    else:
        K, dist = initial[0].copy(), full_dist("pinhole", initial[1])
        if flags & cv2.CALIB_FIX_ASPECT_RATIO:
            K[0, 0] = K[1, 1]
        rvecs, tvecs = poses if poses is not None else poses_for("pinhole", obj, img, K, dist)
        fit = refine("pinhole", obj, img, K, dist, rvecs, tvecs, names)
    return _solution_from_fit(fit, obj, img, image_size, flags, views, masks)


def choose_pinhole_flags(obj, img, image_size, views, masks, near=None) -> Solution:
    """The pinhole parameter set these views support (F tests, `select_groups`), solved. `near` (K, dist): a
    solution of nearly the same corners, whose poses (PnP) start the base model (fx = fy, cx, cy, k1; the other
    terms at 0) instead of a cold OpenCV solve."""
    base_flags = _flags_of("pinhole", set())
    if near is None:
        base = _pinhole_once(obj, img, image_size, base_flags, views, masks).fit
    else:
        rvecs, tvecs = poses_for("pinhole", obj, img, near[0], full_dist("pinhole", near[1]))
        K0 = near[0].copy()
        K0[0, 0] = K0[1, 1]
        dist0 = np.zeros(len(ALL_PARAMS["pinhole"]) - 4)
        dist0[0] = near[1][0]
        base = refine("pinhole", obj, img, K0, dist0, rvecs, tvecs, free_names("pinhole", set()))
    groups, fit, reasons = select_groups("pinhole", obj, img, base, image_size)
    groups, fit, specification = check_projection(obj, img, image_size, groups, fit, reasons)
    sol = _solution_from_fit(fit, obj, img, image_size, _flags_of("pinhole", groups), views, masks)
    sol.selection, sol.specification = reasons, specification
    return sol


# The radially richer sets a pinhole set is checked against (specification.py), the first the views determine:
# the shapes k1, k2 cannot follow. The rational terms of a lens without them are often undetermined.
RICHER_RADIAL = (("k2", "k3", "rational"), ("k2", "k3"))
# The richer fit starts from the chosen one; its projection settles within ~10 steps (the rational terms then creep
# along a valley in which the projection hardly moves).
RICH_ITERATIONS = 15


def check_projection(obj, img, image_size, groups: set[str], fit: Fit, reasons: dict[str, str]):
    """The chosen pinhole set against a radially richer one (RICHER_RADIAL), by the projection specification
    test over the pixels where the corners lie: when the chosen set's projection differs from the richer fit's
    by more than chance explains (p < F_TEST_ALPHA) and its squared bias exceeds the variance the richer set adds,
    it is biased and the richer set is taken (its reasons updated); otherwise its estimated bias (`bias_px`) is
    kept for the stated 1-sigma. Returns the groups, the fit and the test record (empty when nothing richer is determined)."""
    pixels = data_pixels(heat_map(np.vstack([np.asarray(i).reshape(-1, 2) for i in img]), image_size),
                         image_size, per_cell=1)
    for extra in RICHER_RADIAL:
        richer = groups | set(extra)
        if richer == groups:
            return groups, fit, {}
        rich = refine("pinhole", obj, img, fit.K, fit.dist, fit.rvecs, fit.tvecs, free_names("pinhole", richer),
                      iterations=RICH_ITERATIONS)
        if folds_within(rich, radial_reach(rich, obj)):
            continue  # a richer "fit" with a pole or a fold near the corners is no reference for the projection
        test = projection_specification_test(fit, rich, image_size, pixels)
        if test is not None:
            break
    else:
        return groups, fit, {}
    record = {"richer": sorted(richer - groups), "statistic": test.statistic, "dof": test.dof,
              "p_value": test.p_value, "bias_px": float(np.sqrt(test.excess_px2)), "freed": False}
    if test.material(F_TEST_ALPHA):
        for group in richer - groups:
            reasons[group] = ("free: the projection with it held differs from the richer fit's beyond chance "
                              f"(projection test p = {test.p_value:.1e}, bias ~{record['bias_px']:.3f} px RMS)")
        record.update(freed=True, bias_px=0.0)
        return richer, rich, record
    return groups, fit, record


# --- fisheye ------------------------------------------------------------------------------------------------------
def _cv_message(exc: cv2.error) -> str:
    """The human part of an OpenCV error: the message before "in function", or the first "> " detail line."""
    text = str(exc)
    match = re.search(r"error: \(-?\d+:[^)]*\) (.*?) in function", text, re.S)
    if match and match.group(1).strip():
        return match.group(1).strip().splitlines()[0][:200]
    details = [line[1:].strip() for line in text.splitlines() if line.startswith(">")]
    return (details[0] if details else text.strip().splitlines()[-1])[:200]


def _fisheye_calibrate(obj, img, image_size, flags, initial=None):
    objs = [o.reshape(-1, 1, 3).astype(np.float64) for o in obj]
    imgs = [i.reshape(-1, 1, 2).astype(np.float64) for i in img]
    K0, d0 = (np.eye(3), np.zeros(4)) if initial is None else (initial[0].copy(), initial[1][:4].copy())
    guess = 0 if initial is None else cv2.fisheye.CALIB_USE_INTRINSIC_GUESS
    return cv2.fisheye.calibrate(objs, imgs, tuple(image_size), K0, d0, flags=flags | guess, criteria=_CRITERIA)


def _fisheye_once(obj, img, image_size, flags, views, masks, dropped: list[tuple[int, str]],
                  initial=None, poses=None) -> Solution:
    """Solve, dropping the views OpenCV names as ill-conditioned (or that break InitExtrinsics) and retrying.
    `initial` (K, dist), the parameter set in `flags` settled: poses by PnP, then the refinement of refine.py,
    as for the pinhole model (or `poses`, a previous solve's); OpenCV's solve when a view's pose cannot be found
    that way. (OpenCV's solve
    recomputes every view's pose at each of its steps: warm-started on a board video's 188 views it took 2.8 s.)"""
    obj, img, views, masks = list(obj), list(img), list(views), list(masks)
    if initial is not None:
        K, dist = initial[0].copy(), full_dist("fisheye", initial[1])
        try:
            rvecs, tvecs = poses if poses is not None else poses_for("fisheye", obj, img, K, dist)
        except (GeorigInputError, cv2.error):
            pass  # OpenCV's solve below, which names and drops a view that breaks it
        else:
            fit = refine("fisheye", obj, img, K, dist, rvecs, tvecs,
                         free_names("fisheye", _groups_of("fisheye", flags)))
            return _solution_from_fit(fit, obj, img, image_size, flags, views, masks)
    while True:
        if len(views) < 3:
            raise GeorigInputError("the fisheye solve failed: fewer than 3 usable views remain "
                                   f"(dropped: {', '.join(str(v) for v, _ in dropped) or 'none'})")
        try:
            _, K, D, rvecs, tvecs = _fisheye_calibrate(obj, img, image_size, flags, initial)
        except cv2.error as exc:
            message = _cv_message(exc)
            match = re.search(r"input array (\d+)", str(exc))
            bad = int(match.group(1)) if match else _find_failing_view(obj, img, image_size, flags)
            if bad is None:
                raise GeorigInputError(f"the fisheye solve failed ({message}); no single view explains it")
            dropped.append((views[bad], f"fisheye solve: {message}"))
            del obj[bad], img[bad], views[bad], masks[bad]
            continue
        K, D = np.asarray(K), np.asarray(D).ravel()
        if not np.all(np.isfinite(K)) or not np.all(np.isfinite(D)):
            raise GeorigInputError("the fisheye solve diverged (non-finite parameters)")
        fit = refine("fisheye", obj, img, K, D, list(rvecs), list(tvecs),
                     free_names("fisheye", _groups_of("fisheye", flags)), iterations=3)
        return _solution_from_fit(fit, obj, img, image_size, flags, views, masks)


def _find_failing_view(obj, img, image_size, flags) -> int | None:
    """For errors that name no view: the view whose removal lets the fisheye solve succeed with the lowest RMSE
    (removing a good view can also get past InitExtrinsics by luck; the culprit leaves the best fit)."""
    best, best_rms = None, np.inf
    for k in range(len(obj)):
        try:
            rms = _fisheye_calibrate(obj[:k] + obj[k + 1:], img[:k] + img[k + 1:], image_size, flags)[0]
        except cv2.error:
            continue  # removing view k does not help: it is not the culprit
        if rms < best_rms:
            best, best_rms = k, rms
    return best


def choose_fisheye_flags(obj, img, image_size, views, masks, dropped) -> Solution:
    """The fisheye solve with k4, then k3, held at 0 while the F test does not support them. Each trial is a
    full OpenCV solve: holding a term can expose a view that breaks the solve (named and dropped, as always);
    the two fits of a test are then compared on the same views."""
    flags = _FISHEYE_BASE
    sol = _fisheye_once(obj, img, image_size, flags, views, masks, dropped)
    reasons: dict[str, str] = {}

    def subset(sol_views):
        keep = [views.index(v) for v in sol_views]
        return [obj[k] for k in keep], [img[k] for k in keep], [masks[k] for k in keep]

    for group, flag in (("k4", cv2.fisheye.CALIB_FIX_K4), ("k3", cv2.fisheye.CALIB_FIX_K3)):
        sub_obj, sub_img, sub_masks = subset(sol.views)
        trial = _fisheye_once(sub_obj, sub_img, image_size, flags | flag, sol.views, sub_masks, dropped)
        if trial.views != sol.views:
            sub_obj, sub_img, sub_masks = subset(trial.views)
            sol = _fisheye_once(sub_obj, sub_img, image_size, flags, trial.views, sub_masks, dropped)
        test = _test_group(trial.fit, sol.fit)
        reasons[group] = _reason(test)
        if test["free"]:
            break
        flags, sol = flags | flag, trial
    sol.selection = reasons
    return sol


# --- the robust two-pass solve ------------------------------------------------------------------------------------
def _solve_with_flags(model, obj, img, image_size, flags, views, masks, dropped, initial=None,
                      poses=None) -> Solution:
    if model == "pinhole":
        return _pinhole_once(obj, img, image_size, flags, views, masks, initial, poses)
    return _fisheye_once(obj, img, image_size, flags, views, masks, dropped, initial, poses)


def solve(model: str, object_points: list[np.ndarray], image_points: list[np.ndarray],
          image_size: tuple[int, int], views: list[int] | None = None, flags: int | None = None,
          robust: bool = True, initial: tuple[np.ndarray, np.ndarray] | None = None,
          select_robustly: bool | None = None) -> Solution:
    """Solve `model` ("pinhole" | "fisheye") on the given views; choose the parameter set unless `flags` given.

    `views` labels each entry (defaults to 0..n-1) so that drops can be reported in the caller's numbering.
    `initial` (K, dist) warm-starts a solve whose `flags` are given (fewer iterations, same optimum).
    `robust`: the robust pass after the solve. `select_robustly` (default: as `robust`): choose the parameter set
    again without the corners the robust rule calls outliers (one mis-detected corner, 4.8 px in a rendered
    10-view set, makes every group "significant" to the F test, which assumes white noise); a search solve
    (`robust=False`, its set reused by the final robust solve) asks for it.
    """
    n = len(object_points)
    views = list(range(n)) if views is None else list(views)
    min_views = 3
    if n < min_views:
        raise GeorigInputError(f"only {n} usable view(s) of the board; at least {min_views} are needed "
                               "(more than 10, covering the whole image, for a trustworthy calibration)")
    masks = [np.ones(len(o), bool) for o in object_points]
    dropped: list[tuple[int, str]] = []
    if flags is None:
        if model == "pinhole":
            sol = choose_pinhole_flags(object_points, image_points, image_size, views, masks)
        else:
            sol = choose_fisheye_flags(object_points, image_points, image_size, views, masks, dropped)
    else:
        sol = _solve_with_flags(model, object_points, image_points, image_size, flags, views, masks, dropped,
                                initial)
    sol.dropped_views = list(dropped)
    if flags is None and (robust if select_robustly is None else select_robustly):
        sol = _reselect_without_outliers(model, sol, object_points, image_points, image_size, views, min_views,
                                         dropped)
    if not robust:
        return sol
    selection, specification = sol.selection, sol.specification
    for _ in range(2):
        screen = _screen_outliers(sol, min_views)
        if screen is None:
            break
        keep_views, new_masks, new_drops, corner_drops = screen
        obj, img = _masked_points(object_points, image_points, views, keep_views, new_masks)
        previous_drops = sol.dropped_views + new_drops
        previous_corners = sol.dropped_corners + corner_drops
        # The kept views start from their poses in this solution (a few corners fewer moves them a little; PnP
        # for 550 views cost 0.03 s)
        pose_of = {v: (r, t) for v, r, t in zip(sol.views, sol.rvecs, sol.tvecs)}
        poses = ([pose_of[v][0] for v in keep_views], [pose_of[v][1] for v in keep_views])
        sol = _solve_with_flags(model, obj, img, image_size, sol.flags, keep_views, new_masks, dropped,
                                (sol.K, sol.dist), poses)
        sol.dropped_views = previous_drops + [d for d in dropped if d not in previous_drops]
        sol.dropped_corners = previous_corners
    sol.selection, sol.specification = selection, specification
    return sol


def _masked_points(object_points, image_points, views, keep_views, masks):
    """The kept views' points (caller's numbering in `views`), each cut to its corner mask."""
    by_view = {v: k for k, v in enumerate(views)}
    obj = [object_points[by_view[v]][m] for v, m in zip(keep_views, masks)]
    img = [image_points[by_view[v]][m] for v, m in zip(keep_views, masks)]
    return obj, img


def _screen_outliers(sol: Solution, min_views: int, drop_views: bool = True):
    """The robust pass's rule on one solution: corners with residual > max(CORNER_OUTLIER_FACTOR x median,
    0.3 px) and (`drop_views`) views with RMSE > max(VIEW_OUTLIER_FACTOR x median, 0.5 px). Returns (kept
    views, their corner masks over all their corners, dropped views with reasons, dropped corners (view, corner,
    residual px)), or None when nothing is an outlier."""
    norms = np.concatenate([np.linalg.norm(r, axis=1) for r in sol.residuals])
    corner_limit = max(CORNER_OUTLIER_FACTOR * float(np.median(norms)), 0.3)
    view_rmse = sol.per_view_rmse
    view_limit = max(VIEW_OUTLIER_FACTOR * float(np.median(view_rmse)), 0.5)
    keep_views, new_masks, new_drops, corner_drops = [], [], [], []
    for slot, v in enumerate(sol.views):
        if drop_views and view_rmse[slot] > view_limit and len(sol.views) - len(new_drops) > min_views:
            new_drops.append((v, f"outlier view: RMSE {view_rmse[slot]:.2f} px > {view_limit:.2f} px"))
            continue
        mask = sol.point_masks[slot].copy()
        used = np.flatnonzero(mask)
        residual = np.linalg.norm(sol.residuals[slot], axis=1)
        bad = residual > corner_limit
        corner_drops += [(v, int(corner), float(value)) for corner, value in zip(used[bad], residual[bad])]
        mask[used[bad]] = False
        if mask.sum() < 4:
            new_drops.append((v, "outlier view: too few corners left after dropping outliers"))
            continue
        keep_views.append(v)
        new_masks.append(mask)
    if not new_drops and not corner_drops:
        return None
    return keep_views, new_masks, new_drops, corner_drops


def _reselect_without_outliers(model, sol: Solution, object_points, image_points, image_size, views, min_views,
                               dropped) -> Solution:
    """The parameter selection again, without the corners the robust rule drops (the solution as it is when none
    is an outlier); the drops are recorded on the returned solution. Views are not judged here: a view's RMSE
    under the polluted selection is inflated by its own outlier corners (the robust pass judges them after)."""
    screen = _screen_outliers(sol, min_views, drop_views=False)
    if screen is None:
        return sol
    keep_views, masks, view_drops, corner_drops = screen
    obj, img = _masked_points(object_points, image_points, views, keep_views, masks)
    if model == "pinhole":
        again = choose_pinhole_flags(obj, img, image_size, keep_views, masks, near=(sol.K, sol.dist))
    else:
        again = choose_fisheye_flags(obj, img, image_size, keep_views, masks, dropped)
    again.dropped_views = sol.dropped_views + view_drops + [d for d in dropped if d not in sol.dropped_views]
    again.dropped_corners = sol.dropped_corners + corner_drops
    return again


def parameter_report(sol: Solution) -> list[dict]:
    """Per parameter: name, value, 1-sigma (0 when held), free, and why it is free or held (`selection`)."""
    table = FISHEYE_GROUPS if sol.model == "fisheye" else PINHOLE_GROUPS
    groups = _groups_of(sol.model, sol.flags)
    values = dict(zip(("fx", "fy", "cx", "cy"), (sol.K[0, 0], sol.K[1, 1], sol.K[0, 2], sol.K[1, 2])))
    values.update(zip(ALL_PARAMS[sol.model][4:], full_dist(sol.model, sol.dist)))
    group_of = {name: g for g, spec in table.items() for name in spec["names"]}
    report = []
    for name in ALL_PARAMS[sol.model]:
        group = group_of.get(name)
        free = group is None or group in groups
        if group is None:
            reason = "free: always estimated"
        elif group in sol.selection:
            reason = sol.selection[group]
        else:
            needs = ", ".join(table[g]["label"] for g in table[group]["after"] if g not in groups)
            reason = f"held: needs {needs} free first" if needs else ("free" if free else "held")
        if name == "fy" and not free:
            reason += "; fy = fx"
        report.append({"name": name, "value": float(values[name]), "std": float(sol.std.get(name, 0.0)),
                       "free": bool(free), "reason": reason})
    return report
