"""Session fixtures: synthetic board views with known truth, rendered once, written as PNG folders."""
from __future__ import annotations

from pathlib import Path

import cv2
import pytest

from calibration_truth import BOARD, FISHEYE_TRUTH, PINHOLE_TRUTH, RENDERED_LENSES, SQUARE_M
from core.calibration.detect import detect_board
from core.synthetic.checkerboard import render_views


def _write(folder: Path, images) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for k, image in enumerate(images):
        cv2.imwrite(str(folder / f"view{k:02d}.png"), image)
    return folder


@pytest.fixture(scope="session")
def pinhole_views(tmp_path_factory):
    views = render_views(PINHOLE_TRUTH, BOARD, SQUARE_M, 24, seed=11, noise_sigma=1.5, blur_sigma=0.7,
                         size_range=(0.3, 0.55))
    return _write(tmp_path_factory.mktemp("pinhole"), views.images), views


@pytest.fixture(scope="session")
def fisheye_views(tmp_path_factory):
    views = render_views(FISHEYE_TRUTH, BOARD, SQUARE_M, 24, seed=5, noise_sigma=1.5, blur_sigma=0.7,
                         size_range=(0.2, 0.32), max_tilt_deg=35.0)
    return _write(tmp_path_factory.mktemp("fisheye"), views.images), views


def _rendered_sets(truth, n_views: int, draws: int) -> list[list]:
    """`draws` sets of `n_views` rendered views (noise 1.5 gray levels, blur 0.7 px), each from its own pose
    seed, detected: one calibration's error is a single draw, and on rendered images only new poses are new
    draws (the corner error is mostly a fixed function of the pose)."""
    sets = []
    for draw in range(draws):
        views = render_views(truth, BOARD, SQUARE_M, n_views, seed=300 + draw, noise_sigma=1.5, blur_sigma=0.7,
                             size_range=(0.3, 0.55))
        sets.append([detect_board(image, BOARD, label=f"v{k:02d}", source=f"draw{draw}")
                     for k, image in enumerate(views.images)])
    return sets


@pytest.fixture(scope="session")
def rendered_draws():
    """8 pinhole sets of 40 views; their first 10 and 20 views are sets of their own (the poses cycle the 9
    zones)."""
    return _rendered_sets(PINHOLE_TRUTH, 40, 8)


@pytest.fixture(scope="session")
def rendered_lens_draws():
    """6 sets of 20 views each of the non-square (fx / fy = 1.0014) and the k3 lens."""
    return {lens: _rendered_sets(RENDERED_LENSES[lens], 20, 6) for lens in ("non-square", "k3")}
