"""The embedded demo: a synthetic survey with known truth, built on the fly, then run through the workflow.

`build_demo_dataset(folder)` writes what a surveyor brings home, plus what Georig makes of it:

1. `calibration/board.mp4`: a checkerboard (9x6 inner corners, 10 cm squares) waved in front of the camera,
   rendered through a pinhole camera whose lens is a real one: OpenCV's published calibration of its
   `left*.jpg` camera (tests/data/opencv_left in the repository), scaled to 1280x960. `calibration/front.calib.json` is Georig's
   calibration of that clip.
2. `drive/`: a 20 s drive through a smooth 90-degree turn at 11.2 m/s near Columbus, Ohio (UTM 17N): an RTKLIB
   `.pos` in GPST at 5 Hz with the paper's PPK noise (4.5 mm horizontal, 9 mm vertical), the front camera's 36 fps clip whose mtime is the end of recording (the paper's
   Eq. 5), surveyed control points (`gcps.csv`) and the exact truth (`truth.csv`). The clip carries Tesla SEI
   telemetry in every frame, as recent Tesla firmware writes it: the true speed and true heading, gear D, and
   the car's GPS degraded as a real one is (`core.tesla.synthetic.car_records`: a fix per whole second, shown
   late and held, with metre-level bias and noise). Its frames, frame times and mtime are those rendered.
3. `rig.json`: the rig as a surveyor first writes it: the tape-measured lever arm (a few cm off) and a
   boresight of 0/0/0, while the true camera is pitched 3 degrees down.
4. `export_nominal/`: frames exported at 5 fps with that rig; `marks.csv`: control points "clicked" in some of
   those frames (the true projections through the true lens, with 0.3 px noise, as a careful surveyor clicks).

`run_demo(folder)` then solves each marked frame's pose (PnP), calibrates the rig from the marks (boresight,
lever arm, clock offset), exports again with the solved rig into `export/`, and compares every number with the
truth. `DemoReport.lines()` is what `georig demo` prints.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.camera import CameraModel
from core.fileio import atomic_write_json, read_json
from core.numbers import signed
from core.progress import Progress, ensure_progress
from core.synthetic.site import SITE

DEMO_FORMAT = "georig-demo"
DEMO_VERSION = 3
BOARD_SIZE = (9, 6)
BOARD_SQUARE_M = 0.10
CALIBRATION_FPS = 12.0
EXPORT_FPS = 5.0
MARK_NOISE_PX = 0.3
MARKED_FRAME_STEP = 4          # mark every 4th exported frame
MAX_MARK_RANGE_M = 45.0
TAPE_LEVER_ERROR_M = (0.03, -0.02, 0.025)
CRS = SITE.crs
GCP_SPACING_M = 6.0           # surveyed targets along the road, alternately left and right
MIN_MARKS_PER_FRAME = 5
FIX_LEVER = False
# The GNSS epochs carry the noise of the paper's PPK solution (sigma N 3.4 mm, E 2.9 mm, U 9.0 mm): per axis.
PPK_NOISE_H_M = 0.0045       # horizontal RMS (both axes together)
PPK_NOISE_V_M = 0.009
CAR_GPS_SEED = 5             # the car's GPS noise in the clip's SEI telemetry



@dataclass(frozen=True)
class DemoScale:
    """How big the demo is: the full one (HW3-sized 1280x960 clips) or a quick one for tests."""

    video_size: tuple[int, int] = (1280, 960)
    drive_seconds: float = 20.0
    calibration_seconds: float = 16.0

    @property
    def name(self) -> str:
        return f"{self.video_size[0]}x{self.video_size[1]}-{self.drive_seconds:g}s"


FULL = DemoScale()
QUICK = DemoScale(video_size=(640, 480), drive_seconds=8.0, calibration_seconds=10.0)

# OpenCV's published calibration of samples/data/left*.jpg (640x480), a real lens: tests/data/opencv_left.
_REAL_LENS_640 = {"fx": 535.92, "fy": 535.92, "cx": 342.28, "cy": 235.57,
                  "dist": [-0.26637, -0.03859, 0.0017832, -0.00028122, 0.23839]}


def true_camera(image_size=FULL.video_size) -> CameraModel:
    """The demo's true camera: the real opencv_left lens scaled from 640x480 to `image_size`."""
    w, h = image_size
    s = w / 640.0
    lens = _REAL_LENS_640
    K = np.array([[lens["fx"] * s, 0, (lens["cx"] + 0.5) * s - 0.5], [0, lens["fy"] * s, (lens["cy"] + 0.5) * s - 0.5],
                  [0, 0, 1]])
    return CameraModel("pinhole", (w, h), K, np.asarray(lens["dist"]))


def demo_drive(scale: DemoScale):
    """The demo's drive (a `core.synthetic.drive.DriveTruth`): the truth every demo number is compared with."""
    from core.synthetic.drive import make_drive

    return make_drive("turn", duration_s=scale.drive_seconds, gcp_spacing_m=GCP_SPACING_M, noise_h_m=PPK_NOISE_H_M,
                      noise_v_m=PPK_NOISE_V_M, sigma_h_m=PPK_NOISE_H_M, sigma_v_m=PPK_NOISE_V_M, seed=3)


@dataclass
class DemoDataset:
    """Paths of the demo's files (module docstring). All absolute."""

    folder: Path
    crs: str
    board_size: tuple[int, int]
    square_m: float
    calibration_video: Path
    calibration_json: Path
    drive_video: Path
    trajectory_pos: Path
    rig_json: Path
    gcps_csv: Path
    truth_csv: Path
    export_nominal_dir: Path
    marks_csv: Path
    scale: str = FULL.name
    camera: str = "front"

    @property
    def frames_csv(self) -> Path:
        return self.export_nominal_dir / "frames.csv"

    def to_dict(self) -> dict:
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in self.__dict__.items()}

    @classmethod
    def from_dict(cls, folder: Path, document: dict) -> "DemoDataset":
        values = dict(document)
        for key in ("folder", "calibration_video", "calibration_json", "drive_video", "trajectory_pos",
                    "rig_json", "gcps_csv", "truth_csv", "export_nominal_dir", "marks_csv"):
            values[key] = Path(values[key])
        values["board_size"] = tuple(values["board_size"])
        return cls(**values)


def ensure_demo_dataset(folder: str | Path, progress: Progress | None = None, scale: DemoScale = FULL) -> DemoDataset:
    """The demo dataset in `folder`: reused when a complete one of this version and scale is there, else built."""
    folder = Path(folder).resolve()
    stamp = folder / "demo.json"
    if stamp.is_file():
        document = read_json(stamp)
        if document.get("format") == DEMO_FORMAT and document.get("version") == DEMO_VERSION:
            dataset = DemoDataset.from_dict(folder, document["dataset"])
            files = (dataset.calibration_json, dataset.marks_csv, dataset.frames_csv)
            if dataset.scale == scale.name and all(Path(p).exists() for p in files):
                return dataset
    return build_demo_dataset(folder, progress, scale)


def build_demo_dataset(folder: str | Path, progress: Progress | None = None, scale: DemoScale = FULL) -> DemoDataset:
    """Render and prepare the demo (module docstring, steps 1-4) in `folder` (created; files replaced)."""
    from core.calibration.formats import write_calibration_json
    from core.calibration import calibrate
    from core.export.engine import export_frames
    from core.rig import Rig, RigCamera
    from core.synthetic.checkerboard import render_calibration_video
    from core.synthetic.drive import write_drive_dataset
    from core.trajectory import read_trajectory

    progress = ensure_progress(progress)
    folder = Path(folder).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    camera = true_camera(scale.video_size)

    progress.start(None, "rendering the calibration video")
    calib_dir = folder / "calibration"
    calib_dir.mkdir(exist_ok=True)
    board_video = calib_dir / "board.mp4"
    render_calibration_video(board_video, camera, BOARD_SIZE, BOARD_SQUARE_M, duration_s=scale.calibration_seconds,
                             fps=CALIBRATION_FPS, seed=7, progress=progress)
    result = calibrate([board_video], BOARD_SIZE, BOARD_SQUARE_M, model="pinhole", progress=progress)
    calibration_json = write_calibration_json(calib_dir / "front.calib.json", result.to_document())

    progress.start(None, "rendering the drive")
    truth = demo_drive(scale)
    true_rig = truth.rig
    drive = write_drive_dataset(folder / "drive", truth, camera_model=camera, video_size=scale.video_size, fps=36.0,
                                progress=progress)
    _add_tesla_sei(drive.videos["front"], truth)

    true_front = true_rig.camera("front")
    nominal = Rig([RigCamera(name="front", calibration=calibration_json,
                             lever_arm_m=np.asarray(true_front.lever_arm_m) + np.asarray(TAPE_LEVER_ERROR_M),
                             boresight_deg={"yaw": 0.0, "pitch": 0.0, "roll": 0.0},
                             extra={"make": "Georig demo", "model": "front camera (synthetic)"})])
    rig_json = nominal.save(folder / "rig.json")

    progress.start(None, "exporting with the nominal rig")
    trajectory = read_trajectory(drive.trajectory_pos)
    export_dir = folder / "export_nominal"
    export_frames([drive.videos["front"]], trajectory, nominal, export_dir, fps=EXPORT_FPS, crs=CRS,
                  overwrite=True, progress=progress)
    marks_csv = _write_simulated_marks(folder / "marks.csv", export_dir / "frames.csv", truth, camera)

    dataset = DemoDataset(folder=folder, crs=CRS, board_size=BOARD_SIZE, square_m=BOARD_SQUARE_M,
                          calibration_video=board_video, calibration_json=calibration_json,
                          drive_video=drive.videos["front"], trajectory_pos=drive.trajectory_pos, rig_json=rig_json,
                          gcps_csv=drive.gcps_csv, truth_csv=drive.truth_csv, export_nominal_dir=export_dir,
                          marks_csv=marks_csv, scale=scale.name)
    atomic_write_json(folder / "demo.json", {"format": DEMO_FORMAT, "version": DEMO_VERSION,
                                             "dataset": dataset.to_dict()})
    return dataset


def _add_tesla_sei(video: Path, truth, seed: int = CAR_GPS_SEED) -> Path:
    """Remux `video` (packets copied, not re-encoded) with one Tesla SEI record per frame (module docstring).

    Frame `i` (true UTC = start + its PTS: the demo's clock is exact) carries the truth's speed and true heading
    at that time, gear D and the car's degraded GPS fix. The frames, their PTS and the file's mtime (Eq. 5)
    stay exactly what `write_drive_dataset` wrote.
    """
    import os

    from core.tesla.synthetic import car_records
    from core.tesla.writer import remux_with_sei, tesla_sei_nal
    from core.video.reader import probe

    video = Path(video)
    mtime_ns = video.stat().st_mtime_ns
    info = probe(video)
    frame_times = [float(t) for t in info.frame_times_s]
    frame_utc = truth.video_start_utc + np.asarray(info.frame_times_s, dtype=np.float64)
    sample = truth.truth_at(frame_utc)
    records = car_records(truth, frame_utc, np.random.default_rng(seed), speed_noise=0.0)
    for record, speed, heading in zip(records, sample.speed_mps, sample.heading_true_deg):
        record.update(gear_state=1, vehicle_speed_mps=float(speed), heading_deg=float(heading % 360.0))
    creation = info.creation_time.strftime("%Y-%m-%dT%H:%M:%S.%fZ") if info.creation_time else None
    plain = video.with_name(f".{video.stem}.plain{video.suffix}")
    os.replace(video, plain)
    try:
        remux_with_sei(plain, video, frame_times, [tesla_sei_nal(r) for r in records], creation)
    except BaseException:
        os.replace(plain, video)
        raise
    plain.unlink()
    os.utime(video, ns=(mtime_ns, mtime_ns))
    return video


def _write_simulated_marks(path: Path, frames_csv: Path, truth, camera: CameraModel, seed: int = 11) -> Path:
    """Marks of the GCPs in every MARKED_FRAME_STEP-th exported frame: true projection + MARK_NOISE_PX noise.

    The true pose of a frame comes from the truth at the frame's true UTC (the demo's clip clock is exact, so
    that is the exported `utc`). Points farther than MAX_MARK_RANGE_M or within 20 px of the border are left
    out, as a surveyor would not click them.
    """
    from core.records.frames_csv import read_frames_csv
    from core.records.marks import Mark, write_marks
    from core.synthetic.independent import project

    rng = np.random.default_rng(seed)
    gcp_ids = [g.id for g in truth.gcps]
    gcp_xyz = np.array([[g.easting, g.northing, g.height] for g in truth.gcps])
    marks: list[Mark] = []
    w, h = camera.image_size
    for row in read_frames_csv(frames_csv, required=("image", "camera", "utc"))[::MARKED_FRAME_STEP]:
        sample = truth.truth_at(row.utc_s)
        pose = sample.cameras[row.camera]
        C, R_world_camera = pose.C_world[0], pose.R_world_camera[0]
        X_camera = (gcp_xyz - C) @ R_world_camera
        uv = project(camera.model, camera.K, camera.dist, X_camera)  # truth apart from CameraModel.project
        keep = ((X_camera[:, 2] > 1.0) & (np.linalg.norm(X_camera, axis=1) < MAX_MARK_RANGE_M)
                & (uv[:, 0] > 20) & (uv[:, 0] < w - 21) & (uv[:, 1] > 20) & (uv[:, 1] < h - 21))
        noisy = uv + rng.normal(0.0, MARK_NOISE_PX, uv.shape)
        image_marks = [Mark(row.image, gcp_ids[i], float(noisy[i, 0]), float(noisy[i, 1]))
                       for i in np.flatnonzero(keep)]
        if len(image_marks) >= MIN_MARKS_PER_FRAME:
            marks += image_marks
    return write_marks(path, marks)



# --- running the workflow on it ---------------------------------------------------------------------------------
@dataclass
class DemoReport:
    """What the demo reached against the truth. Distances in metres, angles in degrees, pixels in px."""

    folder: Path
    calibration_rmse_px: float = float("nan")
    calibration_vs_truth_px: float = float("nan")      # max projection difference where views put data
    calibration_verdict: str = ""
    pnp_images: int = 0
    pnp_position_error_m: float = float("nan")         # max over solved frames
    pnp_attitude_error_deg: float = float("nan")
    nominal_attitude_error_deg: float = float("nan")   # export with the nominal rig: max attitude error
    nominal_position_error_m: float = float("nan")
    nominal_utc_error_s: float = float("nan")          # the clip clock (Eq. 5 from the mtime) against the truth
    rig_boresight_error_deg: float = float("nan")
    rig_lever_error_m: float = float("nan")
    rig_time_offset_s: float = float("nan")
    frames_exported: int = 0
    export_h_error_m: float = float("nan")             # solved rig: max horizontal camera-centre error
    export_v_error_m: float = float("nan")
    export_attitude_error_deg: float = float("nan")
    export_utc_error_s: float = float("nan")
    export_dir: Path | None = None
    notes: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        cm, mm = 100.0, 1000.0
        return [
            f"calibration: RMSE {self.calibration_rmse_px:.3f} px, within {self.calibration_vs_truth_px:.3f} px "
            f"of the true lens where the board went ({self.calibration_verdict})",
            f"PnP on {self.pnp_images} marked frames: centres within {self.pnp_position_error_m * cm:.1f} cm, "
            f"attitude within {self.pnp_attitude_error_deg:.3f} deg of the truth",
            f"nominal rig (tape lever arm, boresight 0/0/0): centres off by up to "
            f"{self.nominal_position_error_m * cm:.1f} cm, attitude by up to {self.nominal_attitude_error_deg:.2f} deg;"
            f" frame UTC from the file time within {self.nominal_utc_error_s * mm:.2f} ms",
            f"rig solve: boresight within {self.rig_boresight_error_deg:.3f} deg, lever arm within "
            f"{self.rig_lever_error_m * cm:.1f} cm, clock offset {signed(self.rig_time_offset_s * mm, 1)} ms (truth 0)",
            f"export with the solved rig: {self.frames_exported} frames, centres within "
            f"{self.export_h_error_m * cm:.1f} cm horizontally and {self.export_v_error_m * cm:.1f} cm vertically, "
            f"attitude within {self.export_attitude_error_deg:.3f} deg, UTC within "
            f"{self.export_utc_error_s * mm:.2f} ms (with the solved clock offset)",
            *self.notes,
        ]


def run_demo(folder: str | Path, progress: Progress | None = None, scale: DemoScale = FULL) -> DemoReport:
    """Build the demo dataset and run calibrate -> pnp -> rig solve -> export on it; compare with the truth."""
    from core.calibration.diagnostics import projection_difference
    from core.export.engine import export_frames
    from core.pose.batch import solve_poses
    from core.pose.gcps import read_gcps
    from core.records.marks import group_by_image, read_marks
    from core.pose.poses_io import write_poses
    from core.pose.rig_solve import solve_rig
    from core.rig import Rig
    from core.trajectory import read_trajectory

    progress = ensure_progress(progress)
    dataset = build_demo_dataset(folder, progress, scale)
    report = DemoReport(folder=dataset.folder)
    truth = _Truth(dataset, scale)
    camera_true = true_camera(scale.video_size)

    calib = read_json(dataset.calibration_json)
    solved_camera = CameraModel.load(dataset.calibration_json)
    report.calibration_rmse_px = float(calib["rmse_px"])
    report.calibration_verdict = str(calib.get("verdict", ""))
    pixels = _data_pixels(calib, camera_true.image_size)
    report.calibration_vs_truth_px = float(np.nanmax(projection_difference(camera_true, solved_camera, pixels)))

    progress.start(None, "PnP")
    gcps = read_gcps(dataset.gcps_csv, crs=dataset.crs)
    marks = group_by_image(read_marks(dataset.marks_csv))
    solution = solve_poses(solved_camera, gcps, marks, progress=progress)
    write_poses(dataset.folder / "poses.json", solution, dataset.crs, calibration=str(dataset.calibration_json))
    frames = _read_frames(dataset.frames_csv)
    pos_err, att_err = [], []
    for pose in solution.images:
        C_true, R_true = truth.camera_pose(frames[pose.image].utc_s)
        pos_err.append(np.linalg.norm(pose.position - C_true))
        att_err.append(_angle(pose.R_world_camera, R_true))
    report.pnp_images = len(solution.images)
    report.pnp_position_error_m = float(max(pos_err))
    report.pnp_attitude_error_deg = float(max(att_err))
    (report.nominal_position_error_m, _, _, report.nominal_attitude_error_deg,
     report.nominal_utc_error_s) = truth.compare_export(dataset.frames_csv)

    progress.start(None, "rig solve")
    trajectory = read_trajectory(dataset.trajectory_pos)
    nominal = Rig.load(dataset.rig_json)
    solved = solve_rig(nominal, trajectory, dataset.frames_csv, gcps, marks, crs=dataset.crs, fix_lever=FIX_LEVER,
                       progress=progress)
    solved_rig = solved.rig
    solved_rig.save(dataset.folder / "rig_solved.json")
    cam = solved_rig.camera("front")
    true_cam = truth.rig.camera("front")
    report.rig_boresight_error_deg = _angle(cam.R_vehicle_camera, true_cam.R_vehicle_camera)
    report.rig_lever_error_m = float(np.linalg.norm(np.asarray(cam.lever_arm_m) - np.asarray(true_cam.lever_arm_m)))
    report.rig_time_offset_s = float(cam.time_offset_s)
    verdict = cam.extra.get("rig_solve", {}).get("verdict")
    if verdict:
        report.notes.append(f"rig solve verdict: {verdict}")

    progress.start(None, "exporting with the solved rig")
    export_dir = dataset.folder / "export"
    result = export_frames([dataset.drive_video], trajectory, solved_rig, export_dir, fps=EXPORT_FPS,
                           crs=dataset.crs, overwrite=True, progress=progress)
    report.frames_exported = result.frames_written
    report.export_dir = export_dir
    (_, report.export_h_error_m, report.export_v_error_m, report.export_attitude_error_deg,
     report.export_utc_error_s) = truth.compare_export(export_dir / "frames.csv")
    return report


class _Truth:
    """The demo's truth, read back from `truth.csv` and the drive definition."""

    def __init__(self, dataset: DemoDataset, scale: DemoScale):
        self.drive = demo_drive(scale)
        self.rig = self.drive.rig
        self.frame_utc = {}
        with open(dataset.truth_csv, newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                self.frame_utc[int(row["frame_index"])] = float(row["utc_s"])

    def camera_pose(self, utc_s: float):
        pose = self.drive.truth_at(utc_s).cameras["front"]
        return pose.C_world[0], pose.R_world_camera[0]

    def compare_export(self, frames_csv: Path):
        """(max 3D, max horizontal, max vertical centre error (m), max attitude error (deg), max UTC error (s))."""
        from core.geo.rotations import R_world_camera_from_opk

        worst = np.zeros(5)
        for row in _read_frames(frames_csv).values():
            t_true = self.frame_utc[row.frame_index]
            C_true, R_true = self.camera_pose(t_true)
            d = np.array([row.easting, row.northing, row.height_m]) - C_true
            R = R_world_camera_from_opk(row.omega_deg, row.phi_deg, row.kappa_deg)
            errors = [np.linalg.norm(d), np.hypot(d[0], d[1]), abs(d[2]), _angle(R, R_true),
                      abs(row.utc_s - t_true)]
            worst = np.maximum(worst, errors)
        return tuple(float(v) for v in worst)


def _read_frames(frames_csv: Path) -> dict:
    """The export's rows by image name, with the columns the comparison with the truth needs."""
    from core.records.frames_csv import index_by_image, read_frames_csv

    return index_by_image(read_frames_csv(frames_csv, required=(
        "image", "frame_index", "utc", "easting", "northing", "height_m", "omega_deg", "phi_deg", "kappa_deg")))


def _data_pixels(calibration: dict, image_size) -> np.ndarray:
    """Pixels where the calibration's used views put corners (the only place a calibration is known)."""
    points = [np.asarray(f["corners"]).reshape(-1, 2) for f in calibration.get("frames", [])
              if f.get("used") and f.get("corners") is not None]
    if not points:
        w, h = image_size
        return np.array([[w / 2, h / 2]])
    return np.concatenate(points)


def _angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    from core.geo.rotations import angle_between_rotations_deg

    return angle_between_rotations_deg(R_a, R_b)
