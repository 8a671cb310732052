"""The plane-induced template map (core.marks.template.plane_map), exact at a coarse grid and bilinear between,
against the map computed at every pixel from its definition: the ray of each destination pixel meets the plane,
the plane point is projected into the source frame, the point seen at the centre goes onto the source mark."""
import math

import numpy as np
import pytest

from core.marks.template import View, plane_map
from core.synthetic.site import default_camera_model


def _R_world_camera(heading_deg: float, pitch_down_deg: float) -> np.ndarray:
    """OpenCV camera axes (x right, y down, z forward) in ENU world axes, looking along `heading_deg` (from north,
    clockwise), tilted down by `pitch_down_deg`."""
    h, p = math.radians(heading_deg), math.radians(pitch_down_deg)
    forward = np.array([math.sin(h) * math.cos(p), math.cos(h) * math.cos(p), -math.sin(p)])
    right = np.array([math.cos(h), -math.sin(h), 0.0])
    down = np.cross(forward, right)
    return np.column_stack([right, down, forward])


def _map_at_every_pixel(src: View, src_uv, dst: View, dst_uv, X, normal, half):
    offsets = np.arange(-half, half + 1, dtype=np.float64)
    du, dv = np.meshgrid(offsets, offsets)
    pixels = np.column_stack([du.ravel() + dst_uv[0], dv.ravel() + dst_uv[1]])
    rays = dst.camera.rays(pixels) @ dst.R_world_camera.T
    t = ((X - dst.C_world) @ normal) / (rays @ normal)
    Q = dst.C_world + t[:, None] * rays
    seen = src.camera.project((Q - src.C_world) @ src.R_world_camera)
    seen = seen - seen[len(seen) // 2] + src_uv
    return seen[:, 0].reshape(du.shape), seen[:, 1].reshape(du.shape)


@pytest.mark.parametrize("point, normal, dst_y", [
    ((0.8, 12.0, 0.0), (0.0, 0.0, 1.0), 6.0),      # a ground target ahead, seen from half the range
    ((2.8, 8.0, 0.0), (0.0, 0.0, 1.0), 4.0),       # near the right edge at 4 m: grazing and distorted
    ((-2.0, 10.0, 1.2), (0.3, -0.954, 0.0), 5.0),  # a board on a post, turned towards the road
])
def test_the_grid_map_is_the_per_pixel_map(point, normal, dst_y):
    camera = default_camera_model((1280, 960))
    X, n = np.array(point), np.array(normal) / np.linalg.norm(normal)
    R = _R_world_camera(5.0, 8.0)
    src = View(None, camera, np.array([0.0, 0.0, 1.6]), R)
    dst = View(None, camera, np.array([0.2, dst_y, 1.6]), R)
    src_uv = camera.project_world(X[None], R.T, src.C_world)[0]
    dst_uv = camera.project_world(X[None], R.T, dst.C_world)[0] + np.array([0.4, -0.3])   # a prediction error
    assert np.all((src_uv > 20) & (src_uv < [1260, 940])) and np.all((dst_uv > 20) & (dst_uv < [1260, 940]))
    for half in (10, 14):
        map_u, map_v = plane_map(src, src_uv, dst, dst_uv, X, n, half)
        exact_u, exact_v = _map_at_every_pixel(src, src_uv, dst, dst_uv, X, n, half)
        assert map_u.shape == exact_u.shape == (2 * half + 1, 2 * half + 1)
        assert map_u[half, half] == pytest.approx(src_uv[0], abs=1e-3)
        assert map_v[half, half] == pytest.approx(src_uv[1], abs=1e-3)
        assert np.max(np.hypot(map_u - exact_u, map_v - exact_v)) < 0.02   # px of the source image
        offsets = np.arange(-half, half + 1)
        shifted_u, shifted_v = np.meshgrid(offsets + src_uv[0], offsets + src_uv[1])
        assert np.max(np.hypot(exact_u - shifted_u, exact_v - shifted_v)) > 2.0   # the map is no translation
