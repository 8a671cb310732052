"""Calibration files: Georig JSON, OpenCV FileStorage YAML, COLMAP cameras.txt, Metashape calibration XML.

Pixel conventions differ and are converted here:
- Georig / OpenCV: origin at the centre of the top-left pixel.
- COLMAP: origin at the top-left corner of the image, so the centre of the top-left pixel is (0.5, 0.5):
  `cx_colmap = cx + 0.5`. OPENCV is fx, fy, cx, cy, k1, k2, p1, p2; when k3 is not zero FULL_OPENCV is written
  (fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6) when k3 or the rational k4..k6 are not zero; fisheye is
  OPENCV_FISHEYE (fx, fy, cx, cy, k1, k2, k3, k4). Thin-prism terms have no COLMAP model: refused.
- Metashape (Agisoft "calibration" XML, frame or fisheye projection): `f` is fy, `b1 = fx - fy`, `cx, cy` are the
  principal point's offset from the image centre in a corner-origin system: `cx_ms = cx + 0.5 - w / 2`.
  Its tangential terms are swapped with respect to OpenCV: `P1 = p2`, `P2 = p1`. The fisheye projection uses the
  equidistant angle theta with the radial polynomial on theta, so k1..k4 are Kannala-Brandt's as they are.
  The frame model has no rational or thin-prism terms: a pinhole camera using them is refused.
"""
from __future__ import annotations

import datetime as dt
from pathlib import Path

import cv2
import numpy as np

from core.camera.model import CameraModel
from core.fileio import atomic_write_json, atomic_write_text


def write_calibration_json(path: str | Path, document: dict) -> Path:
    """Write the calibration JSON (a `CalibrationResult.to_document()`), atomically."""
    return atomic_write_json(path, document)


def opencv_yaml_text(camera: CameraModel, rmse_px: float | None = None, extra: dict | None = None) -> str:
    """The camera in OpenCV FileStorage YAML (`camera_matrix`, `distortion_coefficients`, as OpenCV's samples)."""
    fs = cv2.FileStorage("calibration.yml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("image_width", int(camera.image_size[0]))
    fs.write("image_height", int(camera.image_size[1]))
    fs.write("camera_model", camera.model)
    fs.write("camera_matrix", camera.K)
    fs.write("distortion_coefficients", camera.dist.reshape(-1, 1))
    if rmse_px is not None:
        fs.write("avg_reprojection_error", float(rmse_px))
    for key, value in (extra or {}).items():
        fs.write(key, value)
    return fs.releaseAndGetString()


def write_opencv_yaml(path: str | Path, camera: CameraModel, rmse_px: float | None = None) -> Path:
    return atomic_write_text(path, opencv_yaml_text(camera, rmse_px))


def read_opencv_yaml(path: str | Path, image_size: tuple[int, int] | None = None) -> CameraModel:
    """A camera from an OpenCV YAML with `camera_matrix` and `distortion_coefficients` (this module's or
    OpenCV's calibration sample's). `image_size` is used when the file has no image_width/height."""
    from core.errors import GeorigInputError

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise GeorigInputError("cannot read as OpenCV YAML", path)
    try:
        K = fs.getNode("camera_matrix").mat()
        dist = fs.getNode("distortion_coefficients").mat()
        if K is None or dist is None:
            raise GeorigInputError("no camera_matrix / distortion_coefficients", path)
        width, height = fs.getNode("image_width").real(), fs.getNode("image_height").real()
        size = (int(width), int(height)) if width > 0 and height > 0 else image_size
        if size is None:
            raise GeorigInputError("no image_width / image_height in the file, and no video of this camera to take the "
                                   "frame size from (add its videos to the survey, or the two keys to the file)", path)
        model = fs.getNode("camera_model").string() or "pinhole"
        return CameraModel(model, size, K, dist.ravel())
    finally:
        fs.release()


def colmap_camera_line(camera: CameraModel, camera_id: int = 1) -> str:
    """One line of COLMAP's cameras.txt for this camera."""
    w, h = camera.image_size
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx + 0.5, camera.cy + 0.5
    d = camera.dist
    if camera.model != "fisheye":
        _refuse_terms(camera, 8, "COLMAP", "thin-prism terms s1..s4")
        d = np.concatenate([d, np.zeros(max(0, 8 - len(d)))])
    if camera.model == "fisheye":
        name, params = "OPENCV_FISHEYE", [fx, fy, cx, cy, d[0], d[1], d[2], d[3]]
    elif np.any(np.abs(d[4:8]) > 0):
        name, params = "FULL_OPENCV", [fx, fy, cx, cy, d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7]]
    else:
        name, params = "OPENCV", [fx, fy, cx, cy, d[0], d[1], d[2], d[3]]
    return f"{camera_id} {name} {w} {h} " + " ".join(repr(float(p)) for p in params)


def _refuse_terms(camera: CameraModel, keep: int, target: str, what: str) -> None:
    """A pinhole camera whose distortion terms beyond the first `keep` are not all zero cannot be written."""
    from core.errors import GeorigInputError

    if np.any(np.abs(np.asarray(camera.dist)[keep:]) > 0):
        raise GeorigInputError(f"{target} has no {what}; this calibration uses them (export OpenCV YAML instead)")


def write_colmap_cameras(path: str | Path, camera: CameraModel) -> Path:
    text = ("# Camera list with one line of data per camera:\n"
            "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
            "# Number of cameras: 1\n" + colmap_camera_line(camera) + "\n")
    return atomic_write_text(path, text)


def metashape_xml_text(camera: CameraModel, date_iso: str | None = None) -> str:
    """The camera as an Agisoft Metashape calibration XML (Tools > Camera Calibration > Load)."""
    if camera.model != "fisheye":
        _refuse_terms(camera, 5, "Metashape's frame model", "rational (k4..k6) or thin-prism terms")
    w, h = camera.image_size
    f = camera.fy
    b1 = camera.fx - camera.fy
    b2 = camera.K[0, 1]
    cx = camera.cx + 0.5 - w / 2.0
    cy = camera.cy + 0.5 - h / 2.0
    d = [float(x) for x in camera.dist]
    w, h, f, b1, b2, cx, cy = int(w), int(h), float(f), float(b1), float(b2), float(cx), float(cy)
    if date_iso is None:
        date_iso = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<calibration>",
             f"  <projection>{'fisheye' if camera.model == 'fisheye' else 'frame'}</projection>",
             f"  <width>{w}</width>", f"  <height>{h}</height>", f"  <f>{f!r}</f>", f"  <cx>{cx!r}</cx>",
             f"  <cy>{cy!r}</cy>"]
    if b1:
        lines.append(f"  <b1>{b1!r}</b1>")
    if b2:
        lines.append(f"  <b2>{b2!r}</b2>")
    if camera.model == "fisheye":
        lines += [f"  <k1>{d[0]!r}</k1>", f"  <k2>{d[1]!r}</k2>", f"  <k3>{d[2]!r}</k3>", f"  <k4>{d[3]!r}</k4>"]
    else:
        lines += [f"  <k1>{d[0]!r}</k1>", f"  <k2>{d[1]!r}</k2>", f"  <k3>{d[4]!r}</k3>",
                  f"  <p1>{d[3]!r}</p1>", f"  <p2>{d[2]!r}</p2>"]
    lines += [f"  <date>{date_iso}</date>", "</calibration>", ""]
    return "\n".join(lines)


def write_metashape_xml(path: str | Path, camera: CameraModel) -> Path:
    return atomic_write_text(path, metashape_xml_text(camera))


def metashape_project(camera: CameraModel, X_camera: np.ndarray) -> np.ndarray:
    """Project camera-frame points with Metashape's frame model from the values `metashape_xml_text` writes,
    in OpenCV pixel coordinates: the round-trip check of the conversion (frame projection only)."""
    w, h = camera.image_size
    d = camera.dist
    k1, k2, k3, P1, P2 = d[0], d[1], d[4], d[3], d[2]
    f, b1, b2 = camera.fy, camera.fx - camera.fy, camera.K[0, 1]
    cx, cy = camera.cx + 0.5 - w / 2.0, camera.cy + 0.5 - h / 2.0
    x = X_camera[:, 0] / X_camera[:, 2]
    y = X_camera[:, 1] / X_camera[:, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * radial + P1 * (r2 + 2 * x * x) + 2 * P2 * x * y
    yd = y * radial + P2 * (r2 + 2 * y * y) + 2 * P1 * x * y
    u = w * 0.5 + cx + xd * (f + b1) + yd * b2
    v = h * 0.5 + cy + yd * f
    return np.column_stack([u - 0.5, v - 0.5])


def read_calibration_file(path: str | Path, image_size: tuple[int, int] | None = None) -> CameraModel:
    """A camera from an existing calibration: Georig JSON (`"format": "georig-calibration"`) or OpenCV
    FileStorage YAML/XML (`camera_matrix`, `distortion_coefficients`, image_width/height; `image_size` (w, h)
    where the YAML has none). Raises `GeorigInputError` naming the file for anything else."""
    from core.errors import GeorigInputError

    path = Path(path)
    if path.suffix.lower() == ".json":
        return CameraModel.load(path)
    if path.suffix.lower() in (".yml", ".yaml", ".xml"):
        return read_opencv_yaml(path, image_size)
    raise GeorigInputError("not a calibration file Georig reads (Georig .json, OpenCV .yml/.yaml/.xml)", path)


def import_calibration(path: str | Path, target: str | Path, image_size: tuple[int, int] | None = None) -> Path:
    """Make an existing calibration usable by the rig: a Georig JSON is used where it is (returned as it is);
    an OpenCV YAML is converted into a Georig calibration JSON at `target` (the YAML is left untouched), which
    records where it came from; `image_size` (w, h) is the camera's frame size where the YAML states none.
    Returns the Georig JSON's path."""
    from core.camera.model import CALIBRATION_FORMAT, CALIBRATION_VERSION

    path = Path(path).resolve()
    camera = read_calibration_file(path, image_size)
    if path.suffix.lower() == ".json":
        return path
    document = {"format": CALIBRATION_FORMAT, "version": CALIBRATION_VERSION, **camera.to_dict(),
                "source": str(path)}
    return write_calibration_json(target, document)
