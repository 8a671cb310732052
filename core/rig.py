"""The camera rig: per camera, its calibration, lever arm, boresight and clock offset (`rig.json`).

Lever arm `lever_arm_m`: camera projection centre minus antenna phase centre, in the vehicle frame (m).
Boresight `boresight_deg`: yaw/pitch/roll of the camera relative to the vehicle (CONVENTIONS.md); the matrix
`R_vehicle_camera` (OpenCV camera axes) is what computations use.
`time_offset_s`: seconds added to the camera's frame times to get true UTC.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core import schema
from core.camera import CameraModel
from core.errors import GeorigInputError
from core.fileio import atomic_write_json, read_json
from core.geo.rotations import R_vehicle_camera_from_boresight

RIG_FORMAT = "georig-rig"
RIG_VERSION = 1

RIG_CAMERA_SCHEMA = schema.obj({
    "name": schema.string(nullable=False), "calibration": schema.string(),
    "lever_arm_m": schema.array(schema.number(-100.0, 100.0), length=3),
    "boresight_deg": schema.obj({k: schema.number(-360.0, 360.0) for k in ("yaw", "pitch", "roll")}),
    "time_offset_s": schema.number(-1e6, 1e6),
    "std": schema.obj(),        # 1-sigma of a solved rig (written by the rig solve)
    "rig_solve": schema.obj(),  # the rig solve's report
    # read by the export (EXIF Make/Model, focal length in 35 mm) and the TeslaCam matcher (core.tesla.clips):
    "make": schema.string(), "model": schema.string(), "sensor_width_mm": schema.number(0.0, nullable=True),
    "tesla_camera": schema.string(),
}, required=("name",))  # a new key a reader uses must be added here, or rig files that carry it are refused
RIG_SCHEMA = schema.obj({"format": schema.string(), "version": schema.integer(1),
                         "cameras": schema.array(RIG_CAMERA_SCHEMA)})


@dataclass
class RigCamera:
    name: str
    calibration: Path | None = None  # absolute path once loaded
    lever_arm_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    boresight_deg: dict[str, float] = field(default_factory=lambda: {"yaw": 0.0, "pitch": 0.0, "roll": 0.0})
    time_offset_s: float = 0.0
    extra: dict = field(default_factory=dict)  # other keys (1-sigma, residuals, ...) kept as they are

    @property
    def R_vehicle_camera(self) -> np.ndarray:
        b = self.boresight_deg
        return R_vehicle_camera_from_boresight(b.get("yaw", 0.0), b.get("pitch", 0.0), b.get("roll", 0.0))

    def camera_model(self) -> CameraModel:
        if self.calibration is None:
            raise GeorigInputError(f"rig camera {self.name!r} has no calibration file")
        return CameraModel.load(self.calibration)


@dataclass
class Rig:
    cameras: list[RigCamera]
    path: Path | None = None

    def camera(self, name: str) -> RigCamera:
        for cam in self.cameras:
            if cam.name == name:
                return cam
        raise GeorigInputError(f"no camera named {name!r} in the rig (has: {', '.join(self.names)})", self.path)

    @property
    def names(self) -> list[str]:
        return [cam.name for cam in self.cameras]

    @classmethod
    def load(cls, path: str | Path) -> "Rig":
        path = Path(path).resolve()
        document = read_json(path, RIG_FORMAT, RIG_VERSION, RIG_SCHEMA)
        cameras = []
        raw = document.get("cameras")
        if not isinstance(raw, list) or not raw:
            raise GeorigInputError("a rig needs a non-empty 'cameras' list", path)
        for index, entry in enumerate(raw):
            try:
                name = str(entry["name"])
                calib = entry.get("calibration")
                lever = np.asarray(entry.get("lever_arm_m", [0.0, 0.0, 0.0]), dtype=np.float64)
                if lever.shape != (3,) or not np.all(np.isfinite(lever)):
                    raise ValueError("lever_arm_m must be three numbers")
                bore = {k: float(entry.get("boresight_deg", {}).get(k, 0.0)) for k in ("yaw", "pitch", "roll")}
                offset = float(entry.get("time_offset_s", 0.0))
            except (KeyError, TypeError, ValueError, AttributeError) as exc:
                raise GeorigInputError(f"camera {index + 1}: {exc}", path) from None
            known = {"name", "calibration", "lever_arm_m", "boresight_deg", "time_offset_s"}
            cameras.append(RigCamera(
                name=name, calibration=(path.parent / calib).resolve() if calib else None, lever_arm_m=lever,
                boresight_deg=bore, time_offset_s=offset,
                extra={k: v for k, v in entry.items() if k not in known}))
        return cls(cameras=cameras, path=path)

    def to_dict(self, relative_to: Path) -> dict:
        cameras = []
        for cam in self.cameras:
            entry = dict(cam.extra)
            entry.update({"name": cam.name, "lever_arm_m": [float(v) for v in cam.lever_arm_m],
                          "boresight_deg": {k: float(cam.boresight_deg.get(k, 0.0)) for k in ("yaw", "pitch", "roll")},
                          "time_offset_s": float(cam.time_offset_s)})
            if cam.calibration is not None:
                entry["calibration"] = _relative_path(cam.calibration, relative_to)
            cameras.append(entry)
        return {"format": RIG_FORMAT, "version": RIG_VERSION, "cameras": cameras}

    def save(self, path: str | Path) -> Path:
        path = Path(path).resolve()
        return atomic_write_json(path, self.to_dict(path.parent))


def _relative_path(target: Path, base: Path) -> str:
    import os
    return Path(os.path.relpath(Path(target).resolve(), base)).as_posix()


def files_named_by(path: str | Path) -> list[Path]:
    """The calibration files a rig file names (inputs of any command given the rig); [] when `path` is not a
    readable rig (the command that reads it says why)."""
    try:
        return [cam.calibration for cam in Rig.load(path).cameras if cam.calibration is not None]
    except (GeorigInputError, OSError):
        return []


MAX_LEVER_ARM_M = 10.0      # farther than any camera from a car's antenna: a unit slip (cm or mm typed as m)
MAX_CLOCK_OFFSET_S = 60.0   # a longer offset is a wrong time zone or time source, not a clock offset


def rig_problems(rig: Rig, need_calibration: bool = True) -> list[str]:
    """What is wrong with a rig before it is used, one sentence per problem (empty: it can be used): duplicate
    or empty names, a missing calibration file (unless `need_calibration` is False: a rig being set up before
    its cameras are calibrated), a lever arm longer than 10 m, angles out of range, a clock offset over a
    minute."""
    problems = []
    names = [cam.name.strip() for cam in rig.cameras]
    if not rig.cameras:
        problems.append("the rig has no camera")
    for cam, name in zip(rig.cameras, names):
        label = f"camera {name!r}" if name else "a camera without a name"
        if not name:
            problems.append("every camera needs a name")
        elif names.count(name) > 1:
            problems.append(f"{label} appears {names.count(name)} times: names must be unique")
        if cam.calibration is None:
            if need_calibration:
                problems.append(f"{label} has no calibration: calibrate it or choose its calibration file")
        elif not Path(cam.calibration).is_file():
            problems.append(f"{label}: calibration file {cam.calibration} does not exist")
        length = float(np.linalg.norm(cam.lever_arm_m))
        if not np.all(np.isfinite(cam.lever_arm_m)) or length > MAX_LEVER_ARM_M:
            problems.append(f"{label}: lever arm {length:.2f} m is longer than {MAX_LEVER_ARM_M:g} m "
                            "(metres expected, not cm or mm)")
        b = cam.boresight_deg
        if not -180.0 <= b.get("yaw", 0.0) <= 180.0 or not -180.0 <= b.get("roll", 0.0) <= 180.0:
            problems.append(f"{label}: yaw and roll must be within -180..180 deg")
        if not -90.0 <= b.get("pitch", 0.0) <= 90.0:
            problems.append(f"{label}: pitch must be within -90..90 deg")
        if not abs(cam.time_offset_s) <= MAX_CLOCK_OFFSET_S:
            problems.append(f"{label}: clock offset {cam.time_offset_s:g} s is over {MAX_CLOCK_OFFSET_S:g} s: "
                            "check the time source and time zone instead")
    return problems
