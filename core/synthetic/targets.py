"""A drive past checker targets on the ground and on posts, rendered with known poses: truth for mark propagation.

The scene: the straight analytic drive of `core.synthetic.drive` (its textured road through `GroundRenderer`,
without that module's GCP discs), plus
- ground targets: squares of `size_m` lying on the road plane beside the path, a 2x2 black/white checker whose
  centre (the X-corner) is the control point;
- post targets: the same checker on a vertical board at 1.2 m on a thin dark pole, turned to face the
  approaching car;
- occluders: vertical grey panels (a parked van) that hide some targets for part of the drive;
- one pair of identical ground targets 0.3 m apart edge to edge (a repeated pattern).

Targets and panels are drawn analytically on top of the road: for every pixel of a target's bounding box, 3x3
sub-pixel rays (undistorted normalized coordinates, bilinear between pixel centres) meet the target's plane;
the nearest surface wins (a z-buffer per sub-sample) and the sub-samples are averaged (area anti-aliasing).
Then a small optical blur and sensor noise. The truth of a mark is the target centre through the true pose with
the lens formulas of `core.synthetic.independent`, and its visibility is decided from the scene's geometry here
(in front, in the image, facing the camera, large enough, no panel on the line of sight), independently of any
propagation code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from core.camera import CameraModel
from core.synthetic.drive import (DriveTruth, GroundRenderer, camera_truth, make_drive, video_frame_times,
                                  write_drive_dataset, write_points_csv)
from core.synthetic.independent import project_world
from core.synthetic.site import default_camera_model

_SUB = 3                     # sub-samples per pixel axis
BLACK, WHITE, POLE, PANEL = 25.0, 225.0, 40.0, 150.0
MIN_VISIBLE_SIZE_PX = 10.0   # a target whose image is smaller than this (square root of its area, px) is not visible
MIN_VISIBLE_THIN_PX = 4.0    # nor one foreshortened thinner than this (area / longest diagonal, px)
MAX_FACING_DEG = 85.0        # nor one seen more obliquely than this
EDGE_MARGIN_PX = 8.0         # nor one whose centre is this close to the image edge


@dataclass
class PlanarItem:
    """A rectangle in the world: centre, in-plane unit axes `axis_a`, `axis_b`, half sizes (m), how it is shaded.

    `kind`: "checker" (the 2x2 target: dark where a*b > 0), "flat" (uniform `value`).
    """

    centre: np.ndarray
    axis_a: np.ndarray
    axis_b: np.ndarray
    half_a: float
    half_b: float
    kind: str = "checker"
    value: float = PANEL

    @property
    def normal(self) -> np.ndarray:
        n = np.cross(self.axis_a, self.axis_b)
        return n / np.linalg.norm(n)

    def corners(self) -> np.ndarray:
        a, b = self.axis_a * self.half_a, self.axis_b * self.half_b
        return np.array([self.centre + sa * a + sb * b for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


@dataclass
class Target:
    """A control point: the X-corner at the centre of `board` (world E, N, h)."""

    id: str
    kind: str              # "ground" or "post"
    board: PlanarItem

    @property
    def position(self) -> np.ndarray:
        return self.board.centre


@dataclass
class TargetScene:
    targets: list[Target]
    items: list[PlanarItem]    # everything drawn: boards, poles, panels
    panels: list[PlanarItem]   # the occluders (tested against lines of sight)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def make_scene(truth: DriveTruth, n_targets: int, first_m: float = 12.0, spacing_m: float = 9.0,
               ground_size_m: float = 0.8, post_size_m: float = 0.45, seed: int = 3) -> TargetScene:
    """Targets along the drive's straight path: ground and post targets alternating, one occluding panel before
    every third post target, and one twin of the first ground target 0.3 m beyond its edge (a repeated pattern)."""
    rng = np.random.default_rng(seed)
    start = truth.truth_at(truth.video_start_utc)
    E0, N0 = start.antenna[0, :2]
    forward, left, up = start.R_world_vehicle[0].T  # level: the straight drive has no grade

    def ground_at(along, lateral):
        e, n = np.array([E0, N0]) + along * forward[:2] + lateral * left[:2]
        return np.array([e, n, float(truth.ground_height(e, n))])

    targets, items, panels = [], [], []
    posts = 0
    for k in range(n_targets):
        along = first_m + spacing_m * k + rng.uniform(-1.5, 1.5)
        side = 1.0 if k % 2 == 0 else -1.0
        if k % 3 == 2:  # a post target
            half = post_size_m / 2.0
            lateral = side * rng.uniform(4.0, 5.0)
            base = ground_at(along, lateral)
            turn = math.radians(35.0) * side  # faces back along the road, turned towards it
            normal = -forward * math.cos(turn) - left * math.sin(turn)
            axis_a = _unit(np.cross(up, normal))
            board = PlanarItem(base + up * 1.2, axis_a, _unit(np.cross(normal, axis_a)), half, half)
            pole = PlanarItem(base + up * ((1.2 - half) / 2.0) - normal * 0.01, axis_a, board.axis_b, 0.03,
                              (1.2 - half) / 2.0, "flat", POLE)
            targets.append(Target(f"P{k + 1:02d}", "post", board))
            items += [board, pole]
            if posts % 2 == 0:  # a parked van between the road and this post for part of the approach
                centre = ground_at(along - 6.5, side * 2.6) + up * 1.0
                panel = PlanarItem(centre, forward, -up, 1.6, 1.0, "flat", PANEL)
                items.append(panel)
                panels.append(panel)
            posts += 1
        else:
            half = ground_size_m / 2.0
            lateral = side * rng.uniform(2.5, 3.5)
            centre = ground_at(along, lateral) + up * 0.001
            spin = rng.uniform(0, math.pi / 2)
            axis_a = forward * math.cos(spin) + left * math.sin(spin)
            board = PlanarItem(centre, axis_a, _unit(np.cross(up, axis_a)), half, half)
            targets.append(Target(f"G{k + 1:02d}", "ground", board))
            items.append(board)
    first_ground = next(t for t in targets if t.kind == "ground")
    twin_board = PlanarItem(first_ground.board.centre + forward * (ground_size_m + 0.3), first_ground.board.axis_a,
                            first_ground.board.axis_b, first_ground.board.half_a, first_ground.board.half_b)
    targets.append(Target("T01", "ground", twin_board))
    items.append(twin_board)
    return TargetScene(targets, items, panels)


class TargetRenderer:
    """The road of `GroundRenderer` with the scene's planar items drawn over it (module docstring)."""

    def __init__(self, truth: DriveTruth, camera: CameraModel, scene: TargetScene, noise_dn: float = 2.0,
                 blur_sigma_px: float = 0.5, seed: int = 5):
        self.camera = camera
        self.scene = scene
        self.ground = GroundRenderer(truth, camera)
        self.noise_dn = noise_dn
        self.blur_sigma_px = blur_sigma_px
        self._rng = np.random.default_rng(seed)
        x, y = self.ground._ray_x.astype(np.float64), self.ground._ray_y.astype(np.float64)
        # d(normalized)/d(pixel), for the sub-pixel rays
        self._dx_du, self._dx_dv = np.gradient(x, axis=1), np.gradient(x, axis=0)
        self._dy_du, self._dy_dv = np.gradient(y, axis=1), np.gradient(y, axis=0)
        self._x, self._y = x, y
        offsets = (np.arange(_SUB) + 0.5) / _SUB - 0.5
        self._sub = np.array([(du, dv) for dv in offsets for du in offsets])  # (S, 2)

    def _bbox(self, item: PlanarItem, C: np.ndarray, R_camera_world: np.ndarray):
        Xc = (item.corners() - C) @ R_camera_world.T
        if np.any(Xc[:, 2] <= 0.05):
            return None
        uv, _ = cv2.projectPoints(Xc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.camera.K, self.camera.dist)
        uv = uv.reshape(-1, 2)
        w, h = self.camera.image_size
        u0, v0 = np.floor(uv.min(axis=0)).astype(int) - 3
        u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + 3
        u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, w - 1), min(v1, h - 1)
        if u1 < u0 or v1 < v0:
            return None
        return u0, v0, u1 + 1, v1 + 1

    def render(self, C_world: np.ndarray, R_world_camera: np.ndarray) -> np.ndarray:
        """The gray image (h, w) uint8 of the scene from a camera at `C_world` with rotation `R_world_camera`."""
        C = np.asarray(C_world, dtype=np.float64)
        R_camera_world = np.asarray(R_world_camera, dtype=np.float64).T
        gray = cv2.cvtColor(self.ground.render(C, R_world_camera), cv2.COLOR_BGR2GRAY).astype(np.float32)
        boxes = [(item, self._bbox(item, C, R_camera_world)) for item in self.scene.items]
        boxes = [(item, box) for item, box in boxes if box is not None]
        if boxes:
            u0 = min(b[0] for _, b in boxes)
            v0 = min(b[1] for _, b in boxes)
            u1 = max(b[2] for _, b in boxes)
            v1 = max(b[3] for _, b in boxes)
            shape = (v1 - v0, u1 - u0, len(self._sub))
            depth = np.full(shape, np.inf, dtype=np.float32)
            value = np.zeros(shape, dtype=np.float32)
            for item, (a0, b0, a1, b1) in boxes:
                sl = (slice(b0 - v0, b1 - v0), slice(a0 - u0, a1 - u0))
                rays = self._sub_rays(a0, b0, a1, b1)                       # (h, w, S, 3) camera axes
                d_world = rays @ R_camera_world                                # world directions
                n = item.normal
                denom = d_world @ n
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = ((item.centre - C) @ n) / denom
                P = C + t[..., None] * d_world - item.centre
                a, b = P @ item.axis_a, P @ item.axis_b
                hit = (t > 0) & (np.abs(a) <= item.half_a) & (np.abs(b) <= item.half_b)
                if item.kind == "checker":
                    shade = np.where(a * b > 0, BLACK, WHITE)
                else:
                    shade = np.full(t.shape, item.value)
                closer = hit & (t < depth[sl])
                depth[sl] = np.where(closer, t, depth[sl])
                value[sl] = np.where(closer, shade, value[sl])
            background = gray[v0:v1, u0:u1, None]
            covered = np.isfinite(depth)
            mixed = np.where(covered, value, background).mean(axis=2)
            gray[v0:v1, u0:u1] = mixed
        if self.blur_sigma_px > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), self.blur_sigma_px)
        if self.noise_dn > 0:
            gray = gray + self._rng.normal(0.0, self.noise_dn, gray.shape).astype(np.float32)
        return np.clip(gray + 0.5, 0, 255).astype(np.uint8)

    def _sub_rays(self, u0, v0, u1, v1) -> np.ndarray:
        sl = (slice(v0, v1), slice(u0, u1))
        du, dv = self._sub[:, 0], self._sub[:, 1]
        x = self._x[sl][..., None] + self._dx_du[sl][..., None] * du + self._dx_dv[sl][..., None] * dv
        y = self._y[sl][..., None] + self._dy_du[sl][..., None] * du + self._dy_dv[sl][..., None] * dv
        return np.stack([x, y, np.ones_like(x)], axis=-1)


# --- truth ------------------------------------------------------------------------------------------------------
def true_pixel(camera: CameraModel, X_world: np.ndarray, C_world: np.ndarray, R_world_camera: np.ndarray) -> np.ndarray:
    """The distorted pixel of a world point through a pose, by `core.synthetic.independent` (NaN behind)."""
    return project_world(camera, X_world, R_world_camera, np.asarray(C_world, float))[0]


def _segment_hits_rectangle(P0: np.ndarray, P1: np.ndarray, item: PlanarItem) -> bool:
    n = item.normal
    d = P1 - P0
    denom = float(d @ n)
    if abs(denom) < 1e-12:
        return False
    s = float((item.centre - P0) @ n) / denom
    if not 0.0 < s < 1.0:
        return False
    P = P0 + s * d - item.centre
    return abs(P @ item.axis_a) <= item.half_a and abs(P @ item.axis_b) <= item.half_b


def visibility(camera: CameraModel, target: Target, scene: TargetScene, C_world, R_world_camera) -> tuple[bool, str]:
    """(visible, why not) of a target's centre from a true pose, by the scene's geometry alone."""
    C = np.asarray(C_world, float)
    X = target.position
    Xc = np.asarray(R_world_camera).T @ (X - C)
    if Xc[2] <= 0.1:
        return False, "behind"
    uv = true_pixel(camera, X, C, R_world_camera)
    w, h = camera.image_size
    if not (EDGE_MARGIN_PX <= uv[0] <= w - 1 - EDGE_MARGIN_PX and EDGE_MARGIN_PX <= uv[1] <= h - 1 - EDGE_MARGIN_PX):
        return False, "outside"
    view = _unit(C - X)
    if math.degrees(math.acos(min(1.0, abs(float(view @ target.board.normal))))) > MAX_FACING_DEG:
        return False, "oblique"
    if float(view @ target.board.normal) <= 0:
        return False, "back side"
    corners = [true_pixel(camera, P, C, R_world_camera) for P in target.board.corners()]
    if any(not np.all(np.isfinite(p)) for p in corners):
        return False, "behind"
    q = np.array(corners)
    d1, d2 = q[2] - q[0], q[3] - q[1]
    area = 0.5 * abs(float(d1[0] * d2[1] - d1[1] * d2[0]))
    diagonal = max(np.linalg.norm(q[2] - q[0]), np.linalg.norm(q[3] - q[1]))
    if math.sqrt(area) < MIN_VISIBLE_SIZE_PX or area / diagonal < MIN_VISIBLE_THIN_PX:
        return False, "small"
    if any(_segment_hits_rectangle(C, X, panel) for panel in scene.panels):
        return False, "occluded"
    return True, ""


# --- dataset ----------------------------------------------------------------------------------------------------
@dataclass
class TargetDrive:
    folder: Path
    video: Path
    trajectory_pos: Path
    rig_json: Path
    calibration: Path
    gcps_csv: Path
    camera: CameraModel
    scene: TargetScene
    C_world: np.ndarray          # (N, 3) true camera centre per video frame
    R_world_camera: np.ndarray       # (N, 3, 3)
    frame_utc: np.ndarray        # (N,) true UTC per video frame
    fps: float
    extra: dict = field(default_factory=dict)

    def truth_marks(self, frame_index: int) -> dict[str, tuple[np.ndarray, bool, str]]:
        """Per target id: (true pixel, visible, why not) in video frame `frame_index`."""
        C, R = self.C_world[frame_index], self.R_world_camera[frame_index]
        out = {}
        for target in self.scene.targets:
            visible, why = visibility(self.camera, target, self.scene, C, R)
            out[target.id] = (true_pixel(self.camera, target.position, C, R), visible, why)
        return out


def write_target_drive(folder: str | Path, duration_s: float = 5.0, fps: float = 36.0, video_size=(640, 480),
                       n_targets: int = 8, speed_mps: float = 10.0, crf: int = 18, seed: int = 0,
                       reuse_video: bool = False) -> TargetDrive:
    """The dataset of `write_drive_dataset` (front clip with steady frame times, trajectory.pos, rig.json, the
    calibration, truth.csv) for the target scene, its gcps.csv the targets' true centres.
    `reuse_video`: keep a clip already rendered there with the same arguments (benchmarks)."""
    truth = make_drive("straight", duration_s=duration_s, speed_mps=speed_mps, seed=seed,
                       gcp_spacing_m=None)  # this module draws its own targets
    camera = default_camera_model(video_size)
    scene = make_scene(truth, n_targets, seed=seed + 3)
    paths = write_drive_dataset(folder, truth, camera, fps=fps, jitter_s=0.0, crf=crf, reuse_video=reuse_video,
                                renderer=TargetRenderer(truth, camera, scene, seed=seed + 5))
    gcps = write_points_csv(paths.gcps_csv, {t.id: t.position for t in scene.targets})
    name = truth.rig.cameras[0].name
    frame_utc = truth.video_start_utc + video_frame_times(duration_s, fps)
    poses = camera_truth(truth.truth_at(frame_utc), truth.rig.cameras[0])
    return TargetDrive(paths.folder, paths.videos[name], paths.trajectory_pos, paths.rig_json,
                       paths.calibrations[name], gcps, camera, scene, poses.C_world, poses.R_world_camera, frame_utc,
                       fps)


# --- scoring proposals against the truth (tests and bench) -------------------------------------------------------
FOUND_PX = 1.5   # an accepted mark within this of the true pixel is on the target; farther, it is a false mark


@dataclass
class MarkScore:
    visible_pairs: int
    found: int                 # visible pairs with an accepted mark within FOUND_PX
    errors_px: np.ndarray      # pixel errors of those marks
    accepted: int
    false: int                 # accepted marks farther than FOUND_PX, or where the target is hidden
    false_marks: list = field(default_factory=list)

    @property
    def found_fraction(self) -> float:
        return self.found / self.visible_pairs if self.visible_pairs else math.nan

    @property
    def false_fraction(self) -> float:
        return self.false / self.accepted if self.accepted else 0.0

    def within(self, px: float) -> float:
        return float(np.mean(self.errors_px <= px)) if len(self.errors_px) else math.nan

    def line(self) -> str:
        p50, p90 = (np.percentile(self.errors_px, [50, 90]) if len(self.errors_px) else (math.nan, math.nan))
        return (f"found {self.found}/{self.visible_pairs} visible pairs ({100 * self.found_fraction:.1f} %), "
                f"{100 * self.within(0.6):.1f} % within 0.6 px, error p50 {p50:.2f} px p90 {p90:.2f} px, "
                f"false {self.false}/{self.accepted} accepted ({100 * self.false_fraction:.1f} %)")


def score_marks(drive: TargetDrive, frame_index_of: dict[str, int], marks) -> MarkScore:
    """Score marks (anything with image, point_id, u, v and `status` or none) against the truth. Marks of targets
    seen too small or too obliquely to count as visible are neither found nor false when they are on target."""
    truth = {image: drive.truth_marks(index) for image, index in frame_index_of.items()}
    visible = sum(1 for marks_here in truth.values() for _, is_visible, _ in marks_here.values() if is_visible)
    errors, false, accepted, found_pairs = [], [], 0, set()
    for mark in marks:
        if getattr(mark, "status", "accepted") != "accepted":
            continue
        accepted += 1
        uv, is_visible, why = truth[mark.image][mark.point_id]
        error = float(np.hypot(mark.u - uv[0], mark.v - uv[1])) if np.all(np.isfinite(uv)) else math.inf
        on_target = error <= FOUND_PX and why not in ("occluded", "behind", "outside", "back side")
        if not on_target:
            false.append((mark, error, why))
        elif is_visible and (mark.image, mark.point_id) not in found_pairs:
            found_pairs.add((mark.image, mark.point_id))
            errors.append(error)
    return MarkScore(visible, len(found_pairs), np.array(errors), accepted, len(false), false)
