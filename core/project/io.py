"""Read and write `*.georig.json`: format "georig-project", version 1, paths relative to the project file.

The reader is strict: a file of a newer version, or one that is damaged (not JSON, wrong types), is refused with
a `GeorigInputError` naming the file and the key, and nothing is written. `save_project` writes atomically
(core.fileio) with sorted keys, and refuses to replace a file that is not a project this version can read (a
newer or damaged one), so a user's newer project is never overwritten by an older Georig.
Hand-parsed on purpose (rather than a schema library): each key's check gives a message a surveyor can act on.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

from core import schema
from core.errors import GeorigInputError
from core.fileio import atomic_write_json, read_json
from core.geo.geoid import VERTICAL_DATUMS
from core.project.keys import K
from core.project.model import (
    CAMERA_MODELS, GNSS_TIME_SCALES, CalibrationSetup, ControlPointSetup, ExportSetup, Mark,
    Project, TrajectorySetup)
from core.timing import DEFAULT_TIME_SOURCE, TIME_SOURCES

PROJECT_FORMAT = "georig-project"
PROJECT_VERSION = 1
PROJECT_SUFFIX = ".georig.json"
GCP_DATUMS = ("",) + tuple(VERTICAL_DATUMS)   # "": not stated, the ellipsoid


# --- reading ------------------------------------------------------------------------------------------------
class _Reader:
    """Typed access to one JSON object, with errors that name the file and the key path."""

    def __init__(self, document: dict, path: Path, base: Path, where: str = ""):
        self.document, self.path, self.base, self.where = document, path, base, where

    def _fail(self, key: str, what: str):
        raise GeorigInputError(f"damaged project file: '{self.where}{key}' {what}", self.path)

    def section(self, key: str) -> "_Reader":
        value = self.document.get(key, {})
        if not isinstance(value, dict):
            self._fail(key, "must be an object")
        return _Reader(value, self.path, self.base, f"{self.where}{key}.")

    def string(self, key: str, default: str = "") -> str:
        value = self.document.get(key, default)
        if value is None:
            return default
        if not isinstance(value, str):
            self._fail(key, "must be text")
        return value

    def choice(self, key: str, allowed: tuple, default):
        value = self.document.get(key, default)
        if value not in allowed:
            self._fail(key, f"must be one of {', '.join(str(a) for a in allowed)}")
        return value

    def number(self, key: str, default: float, minimum: float | None = None) -> float:
        value = self.document.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self._fail(key, "must be a finite number")
        if minimum is not None and value < minimum:
            self._fail(key, f"must be at least {minimum}")
        return float(value)

    def integer(self, key: str, default: int, minimum: int | None = None) -> int:
        value = self.document.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self._fail(key, "must be a whole number")
        if minimum is not None and value < minimum:
            self._fail(key, f"must be at least {minimum}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.document.get(key, default)
        if not isinstance(value, bool):
            self._fail(key, "must be true or false")
        return value

    def path_or_none(self, key: str) -> Path | None:
        value = self.document.get(key)
        if value is None or value == "":
            return None
        if not isinstance(value, str) or "\x00" in value:
            self._fail(key, "must be a file path")
        return _absolute(value, self.base)

    def paths(self, key: str) -> list[Path]:
        value = self.document.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) and v and "\x00" not in v for v in value):
            self._fail(key, "must be a list of file paths")
        return [_absolute(v, self.base) for v in value]

    def strings(self, key: str) -> list[str]:
        value = self.document.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self._fail(key, "must be a list of text")
        return list(value)

    def objects(self, key: str) -> list["_Reader"]:
        value = self.document.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self._fail(key, "must be a list of objects")
        return [_Reader(v, self.path, self.base, f"{self.where}{key}[{i}].") for i, v in enumerate(value)]

    def required_string(self, key: str) -> str:
        if key not in self.document:
            self._fail(key, "is missing")
        value = self.string(key)
        if not value:
            self._fail(key, "must not be empty")
        return value


def _absolute(text: str, base: Path) -> Path:
    path = Path(text)
    return path if path.is_absolute() else (base / path).resolve()


def _keys_of(example) -> "schema.Spec":
    """The key schema of a document shaped like `example` (values are checked by `_Reader`)."""
    if isinstance(example, dict):
        return schema.obj({key: _keys_of(value) for key, value in example.items()})
    return schema.ANY


def project_schema() -> "schema.Spec":
    """Every key the project file may hold: those `project_to_dict` writes (one list of them, K)."""
    spec = _keys_of(project_to_dict(Project(), Path.cwd()))
    mark = schema.obj({key: schema.ANY for key in (K.MARK_IMAGE, K.MARK_ID, K.MARK_U, K.MARK_V)})
    control_points = dict(spec.keys[K.CONTROL_POINTS].keys, **{K.MARKS: schema.array(mark)})
    return schema.obj(dict(spec.keys, **{K.CONTROL_POINTS: schema.obj(control_points)}))


def load_project(path: str | Path) -> Project:
    """Read a project file. A newer version or a damaged file raises `GeorigInputError`; nothing is written."""
    path = Path(path).resolve()
    try:
        document = read_json(path, PROJECT_FORMAT, PROJECT_VERSION, project_schema())
    except RecursionError:
        raise GeorigInputError("damaged project file: nested too deeply", path) from None
    if document.get(K.FORMAT) != PROJECT_FORMAT:
        raise GeorigInputError(f"not a Georig project (no \"format\": \"{PROJECT_FORMAT}\")", path)
    version = document.get(K.VERSION)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise GeorigInputError("damaged project file: 'version' must be a whole number from 1", path)
    root = _Reader(document, path, path.parent)

    cal = root.section(K.CALIBRATION)
    calibration = CalibrationSetup(
        sources=cal.paths(K.SOURCES), board_cols=cal.integer(K.BOARD_COLS, 9, minimum=2),
        board_rows=cal.integer(K.BOARD_ROWS, 6, minimum=2), square_m=cal.number(K.SQUARE_M, 0.025, minimum=1e-6),
        model=cal.choice(K.MODEL, CAMERA_MODELS, "pinhole"), excluded_views=sorted(set(cal.strings(K.EXCLUDED_VIEWS))),
        result=cal.path_or_none(K.RESULT), camera=cal.string(K.CALIBRATED_CAMERA))

    cp = root.section(K.CONTROL_POINTS)
    marks = []
    for entry in cp.objects(K.MARKS):
        marks.append(Mark(image=entry.required_string(K.MARK_IMAGE), point_id=entry.required_string(K.MARK_ID),
                          u=entry.number(K.MARK_U, math.nan), v=entry.number(K.MARK_V, math.nan)))
    control_points = ControlPointSetup(calibration=cp.path_or_none(K.CALIBRATION_FILE), gcps=cp.path_or_none(K.GCPS),
                                       crs=cp.string(K.CRS), images=cp.paths(K.IMAGES), marks=marks,
                                       check_ids=sorted(set(cp.strings(K.CHECK_IDS))),
                                       gcp_datum=cp.choice(K.GCP_DATUM, GCP_DATUMS, ""))

    tr = root.section(K.TRAJECTORY)
    trajectory = TrajectorySetup(path=tr.path_or_none(K.PATH), gnss_time=tr.choice(K.GNSS_TIME, GNSS_TIME_SCALES, None))

    ex = root.section(K.EXPORT)
    export = ExportSetup(
        videos=ex.paths(K.VIDEOS), camera=ex.string(K.CAMERA), time_source=ex.choice(K.TIME_SOURCE, TIME_SOURCES, DEFAULT_TIME_SOURCE),
        time_offset_s=ex.number(K.TIME_OFFSET_S, 0.0), time_offset_auto=ex.boolean(K.TIME_OFFSET_AUTO, False),
        time_zone=ex.string(K.TIME_ZONE), fps=ex.number(K.FPS, 5.0, minimum=1e-3),
        still_interval_s=ex.number(K.STILL_INTERVAL_S, 0.0, minimum=0.0),
        start=ex.string(K.START), end=ex.string(K.END), crs=ex.string(K.CRS),
        undistort=ex.boolean(K.UNDISTORT, False), sidecars=ex.boolean(K.SIDECARS, True),
        jpeg_quality=ex.integer(K.JPEG_QUALITY, 95, minimum=1), output_dir=ex.path_or_none(K.OUTPUT_DIR),
        overwrite=ex.boolean(K.OVERWRITE, False), scheduler=ex.string(K.SCHEDULER))
    if export.jpeg_quality > 100:
        raise GeorigInputError("damaged project file: 'export.jpeg_quality' must be at most 100", path)

    return Project(name=root.string(K.NAME, path.name.removesuffix(PROJECT_SUFFIX)), path=path,
                   calibration=calibration, control_points=control_points, trajectory=trajectory,
                   rig=root.path_or_none(K.RIG), export=export)


# --- writing ------------------------------------------------------------------------------------------------
def _relative(path: Path | None, base: Path) -> str | None:
    if path is None:
        return None
    try:
        return Path(os.path.relpath(Path(path).resolve(), base)).as_posix()
    except ValueError:  # another drive on Windows: no relative path exists
        return Path(path).resolve().as_posix()


def project_to_dict(project: Project, base: Path) -> dict:
    """The JSON document of a project, its paths relative to `base` (the project file's folder)."""
    cal, cp, tr, ex = project.calibration, project.control_points, project.trajectory, project.export
    return {
        K.FORMAT: PROJECT_FORMAT,
        K.VERSION: PROJECT_VERSION,
        K.NAME: project.name,
        K.CALIBRATION: {
            K.SOURCES: [_relative(p, base) for p in cal.sources], K.BOARD_COLS: cal.board_cols,
            K.BOARD_ROWS: cal.board_rows, K.SQUARE_M: cal.square_m, K.MODEL: cal.model,
            K.EXCLUDED_VIEWS: sorted(set(cal.excluded_views)), K.RESULT: _relative(cal.result, base),
            K.CALIBRATED_CAMERA: cal.camera},
        K.CONTROL_POINTS: {
            K.CALIBRATION_FILE: _relative(cp.calibration, base), K.GCPS: _relative(cp.gcps, base), K.CRS: cp.crs,
            K.IMAGES: [_relative(p, base) for p in cp.images],
            K.MARKS: [{K.MARK_IMAGE: m.image, K.MARK_ID: m.point_id, K.MARK_U: m.u, K.MARK_V: m.v}
                      for m in sorted(cp.marks, key=lambda m: (m.image, m.point_id))],
            K.CHECK_IDS: sorted(set(cp.check_ids)), K.GCP_DATUM: cp.gcp_datum},
        K.TRAJECTORY: {K.PATH: _relative(tr.path, base), K.GNSS_TIME: tr.gnss_time},
        K.RIG: _relative(project.rig, base),
        K.EXPORT: {
            K.VIDEOS: [_relative(p, base) for p in ex.videos], K.CAMERA: ex.camera, K.TIME_SOURCE: ex.time_source,
            K.TIME_OFFSET_S: ex.time_offset_s, K.TIME_OFFSET_AUTO: ex.time_offset_auto, K.TIME_ZONE: ex.time_zone,
            K.STILL_INTERVAL_S: ex.still_interval_s,
            K.FPS: ex.fps, K.START: ex.start, K.END: ex.end, K.CRS: ex.crs,
            K.UNDISTORT: ex.undistort, K.SIDECARS: ex.sidecars, K.JPEG_QUALITY: ex.jpeg_quality,
            K.OUTPUT_DIR: _relative(ex.output_dir, base), K.OVERWRITE: ex.overwrite, K.SCHEDULER: ex.scheduler},
    }


def _check_replaceable(path: Path) -> None:
    """Refuse to replace a file that is not a project this version reads: a newer or damaged one."""
    if not path.exists():
        return
    try:
        text = path.read_text(encoding="utf-8")
        document = json.loads(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise GeorigInputError("exists and is not a readable Georig project; refusing to overwrite it "
                               "(save under another name)", path) from None
    if not isinstance(document, dict) or document.get(K.FORMAT) != PROJECT_FORMAT:
        raise GeorigInputError("exists and is not a Georig project; refusing to overwrite it "
                               "(save under another name)", path)
    version = document.get(K.VERSION)
    if not isinstance(version, int) or isinstance(version, bool) or version > PROJECT_VERSION:
        raise GeorigInputError(f"was written by a newer Georig (version {version}); refusing to overwrite it "
                               f"(save under another name)", path)


def save_project(project: Project, path: str | Path | None = None) -> Path:
    """Write the project atomically to `path` (default: `project.path`) and make that its path."""
    if path is None and project.path is None:
        raise GeorigInputError("the project has no file yet: choose where to save it")
    target = Path(path if path is not None else project.path).resolve()
    if not target.name.endswith(PROJECT_SUFFIX):
        target = target.with_name(target.name.removesuffix(".json") + PROJECT_SUFFIX)
    _check_replaceable(target)
    atomic_write_json(target, project_to_dict(project, target.parent))
    project.path = target
    return target
