"""GPX 1.0 / 1.1 tracks (`trkpt`, or `rtept` when a file has no track), read with the standard library's
`xml.etree.ElementTree` (expat; namespaces ignored so both versions read the same way).

Times are UTC (the GPX schema says so; a time with an offset is converted). `ele` is taken as given: GPX
heights are usually MSL (consumer receivers), sometimes ellipsoidal; a warning says so. Quality: GPX `fix`
none -> dropped, dgps -> DGPS, 2d/3d/pps -> SINGLE, absent -> ESTIMATED. Sigmas are unknown (NaN).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np

from core.errors import GeorigInputError
from core.timing.utc import parse_iso_utc
from core.trajectory.model import Quality, Trajectory
from core.trajectory.parsing import BadLines, check_lat_lon, finite_float

_FIX_QUALITY = {"2d": Quality.SINGLE, "3d": Quality.SINGLE, "pps": Quality.SINGLE, "dgps": Quality.DGPS}


def _local(tag) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def read_gpx(path: Path, data: bytes, gnss_time: str | None = None) -> Trajectory:
    try:
        root = ElementTree.fromstring(data)
    except ElementTree.ParseError as exc:
        raise GeorigInputError(f"not well-formed GPX/XML ({exc})", path, line=exc.position[0]) from None
    if _local(root.tag) != "gpx":
        raise GeorigInputError(f"XML whose root is <{_local(root.tag)}>, not <gpx>", path)
    points = [element for element in root.iter() if _local(element.tag) == "trkpt"]
    if not points:
        points = [element for element in root.iter() if _local(element.tag) == "rtept"]
    rows, skipped, no_fix = [], BadLines(what="track points"), 0
    for number, point in enumerate(points, start=1):
        children = {_local(child.tag): (child.text or "").strip() for child in point}
        try:
            lat, lon = finite_float(point.get("lat", "")), finite_float(point.get("lon", ""))
            check_lat_lon(lat, lon)
            if not children.get("time"):
                raise ValueError("no <time>")
            if not children.get("ele"):
                raise ValueError("no <ele>")
            t = parse_iso_utc(children["time"], naive_is_utc=True, what="time")  # GPX times are UTC
            ele = finite_float(children["ele"])
            fix = children.get("fix", "").lower()
            if fix == "none":
                no_fix += 1
                continue
            quality = _FIX_QUALITY.get(fix, Quality.ESTIMATED) if fix else Quality.ESTIMATED
        except (ValueError, OverflowError, OSError) as exc:
            skipped.add(number, str(exc))
            continue
        except GeorigInputError as exc:
            skipped.add(number, exc.message)
            continue
        rows.append((t, lat, lon, ele, int(quality)))
    if not rows:
        raise GeorigInputError(f"no usable track point in this GPX ({len(points)} points, {len(skipped)} without "
                               "a readable time, position or height)", path)
    warnings = [f"{path}: GPX heights taken as given (<ele>); GPX heights are usually MSL, not ellipsoidal"]
    warning = skipped.warning(path)
    if warning:
        warnings.append(warning.replace("line ", "point "))
    if no_fix:
        warnings.append(f"{path}: dropped {no_fix} points with <fix>none</fix>")
    if gnss_time is not None and gnss_time != "utc":
        warnings.append(f"{path}: GPX times are UTC by definition; --gnss-time {gnss_time} ignored")
    data_array = np.array(rows, dtype=np.float64)
    n = len(rows)
    return Trajectory(data_array[:, 0], data_array[:, 1], data_array[:, 2], data_array[:, 3],
                      data_array[:, 4].astype(np.int64), np.full(n, math.nan), np.full(n, math.nan), path, "gpx",
                      "UTC", warnings)
