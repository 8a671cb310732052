"""The export's `frames.csv`: its columns, its one row type `FrameRecord`, its reader and its writer.

One row per exported JPEG (CONVENTIONS.md, "Export"): the frame's source (`image, camera, video, frame_index,
video_time_s`), its nominal UTC (`utc`, ISO 8601 with ms and Z; `utc_s`, the same in POSIX seconds to the
microsecond, preferred when present), the camera centre (`lat, lon` WGS84 degrees, `height_m` ellipsoidal;
`easting, northing` in `crs`), the camera attitude (Pix4D `omega/phi/kappa_deg` in `crs`, `yaw/pitch/roll_deg`
of the XMP), the vehicle (`heading_deg` true, `heading_grid_deg`, `vehicle_pitch_deg`, `speed_mps`, the antenna
position), the GNSS 1-sigma (`sigma_h_m`, `sigma_v_m`, `gnss_q`) and the clock (`time_source`, `time_offset_s`:
the total offset the export applied), and the exported height (`height_exported_m` in `vertical_datum`, the
height EXIF and the sidecars carry; `height_m` stays ellipsoidal). Optional columns, written only when some row has them:
`sigma_attitude_deg` (1-sigma of each camera axis) and `sigma_time_s` (1-sigma of the video's clock offset).

Columns are read by name; an absent column reads as NaN / "" (a number / a text), so files from older exports
and hand-made ones read too. Readers name the columns they need (`required=`).
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field, fields
from pathlib import Path, PurePosixPath
from typing import Iterable

from core.errors import GeorigInputError
from core.fileio import atomic_write_text
from core.records.csv_rows import number, read_rows
from core.timing.utc import iso_utc_ms, parse_iso_utc

FRAMES_CSV = "frames.csv"
FRAMES_CSV_COLUMNS = (
    "image", "camera", "video", "frame_index", "video_time_s", "utc", "lat", "lon", "height_m", "easting",
    "northing", "crs", "heading_deg", "omega_deg", "phi_deg", "kappa_deg", "yaw_deg", "pitch_deg", "roll_deg",
    "sigma_h_m", "sigma_v_m", "gnss_q", "img_direction_deg", "heading_grid_deg", "vehicle_pitch_deg", "speed_mps",
    "antenna_easting", "antenna_northing", "antenna_height_m", "time_source", "time_offset_s", "utc_s",
    "height_exported_m", "vertical_datum")
OPTIONAL_COLUMNS = ("sigma_attitude_deg", "sigma_time_s")
NAN = math.nan


@dataclass(frozen=True)
class FrameRecord:
    """One exported frame: its name, times and pose (camera centre in the CRS and WGS84; angles in degrees).

    NaN (numbers) or "" (texts) where the file has no such column. `line` is the row's line in the file read
    (0 when not read from a file); it is not part of the record's identity.
    """

    image: str
    camera: str = ""
    video: str = ""
    frame_index: int = -1
    video_time_s: float = NAN
    utc_s: float = NAN               # nominal UTC (time source + the offset in `time_offset_s`), POSIX seconds
    lat: float = NAN
    lon: float = NAN
    height_m: float = NAN            # ellipsoidal (WGS84)
    easting: float = NAN
    northing: float = NAN
    crs: str = ""
    heading_deg: float = NAN         # vehicle, true north
    heading_grid_deg: float = NAN
    vehicle_pitch_deg: float = NAN
    speed_mps: float = NAN
    omega_deg: float = NAN
    phi_deg: float = NAN
    kappa_deg: float = NAN
    yaw_deg: float = NAN
    pitch_deg: float = NAN
    roll_deg: float = NAN
    img_direction_deg: float = NAN
    sigma_h_m: float = NAN
    sigma_v_m: float = NAN
    gnss_q: int = 0
    antenna_easting: float = NAN
    antenna_northing: float = NAN
    antenna_height_m: float = NAN
    time_source: str = ""
    time_offset_s: float = NAN       # the total clock offset already in `utc_s`
    height_exported_m: float = NAN   # the height in `vertical_datum` (EXIF GPSAltitude, the sidecars' z)
    vertical_datum: str = ""         # core.geo.geoid VerticalDatum.name: egm96, egm2008, ellipsoid
    sigma_attitude_deg: float = NAN
    sigma_time_s: float = NAN
    height_exported_m: float = NAN   # the camera centre's height in `vertical_datum`: EXIF GPSAltitude, sidecars' z
    vertical_datum: str = ""         # core.geo.geoid VerticalDatum.name (egm96, egm2008, ellipsoid)
    line: int = field(default=0, compare=False)

    def cells(self, columns: Iterable[str]) -> list[str]:
        """The row's cells for `columns` (`utc` as ISO 8601 with ms and Z; NaN as an empty cell)."""
        return [iso_utc_ms(self.utc_s) if name == "utc" else _format(getattr(self, name)) for name in columns]


_TYPES = {f.name: f.type for f in fields(FrameRecord) if f.name != "line"}


def _format(value) -> str:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.9f}".rstrip("0").rstrip(".")
    return str(value)


def frames_csv_text(records: Iterable[FrameRecord]) -> str:
    """frames.csv as text: `FRAMES_CSV_COLUMNS`, plus each optional column that some record fills."""
    records = list(records)
    columns = FRAMES_CSV_COLUMNS + tuple(name for name in OPTIONAL_COLUMNS
                                         if any(math.isfinite(getattr(r, name)) for r in records))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(record.cells(columns) for record in records)
    return buffer.getvalue()


def write_frames_csv(path: str | Path, records: Iterable[FrameRecord]) -> Path:
    """Write frames.csv atomically (a folder gets `frames.csv` inside it). Returns the file's path."""
    path = Path(path)
    if path.is_dir():
        path = path / FRAMES_CSV
    return atomic_write_text(path, frames_csv_text(records))


def read_frames_csv(path: str | Path, required: Iterable[str] = ("image",)) -> list[FrameRecord]:
    """The rows of a frames.csv in file order.

    `required`: the columns the caller needs, present in the header and filled in every row (`utc` is filled
    when `utc_s` or `utc` is). Raises `GeorigInputError` naming the line of a bad row; an image listed twice
    and a file without rows are errors.
    """
    path = Path(path)
    header, rows = read_rows(path)
    required = tuple(required)
    missing = [name for name in required if name not in header and not (name == "utc" and "utc_s" in header)]
    if missing:
        raise GeorigInputError(f"frames.csv lacks the column(s) {', '.join(missing)}", path, line=1)
    index = {name: header.index(name) for name in (*_TYPES, "utc") if name in header}
    records: list[FrameRecord] = []
    seen: dict[str, int] = {}
    for line, cells in rows:
        values = {}
        for name, kind in _TYPES.items():
            column = index.get(name)
            text = cells[column] if column is not None and column < len(cells) else ""
            if name in required and not text:
                raise GeorigInputError(f"missing {name}", path, line=line)
            if not text or name == "utc_s":
                continue
            if kind == "str":
                values[name] = text
            elif kind == "int":
                value = number(cells, column, name, path, line)
                if value != int(value):
                    raise GeorigInputError(f"{name} {text!r} is not a whole number", path, line=line)
                values[name] = int(value)
            else:
                values[name] = number(cells, column, name, path, line)
        values["utc_s"] = _utc_s(cells, index, path, line, "utc" in required)
        if "image" not in values:
            raise GeorigInputError("empty image name", path, line=line)
        record = FrameRecord(**values, line=line)
        if record.image in seen:
            raise GeorigInputError(f"image {record.image!r} is listed twice (first on line {seen[record.image]})",
                                   path, line=line)
        seen[record.image] = line
        records.append(record)
    if not records:
        raise GeorigInputError("no frames in the file", path)
    return records


def _utc_s(cells: list[str], index: dict[str, int], path: Path, line: int, needed: bool) -> float:
    """UTC POSIX seconds: `utc_s` (microseconds) when filled, else the ISO `utc` (milliseconds), else NaN."""
    def cell(name):
        column = index.get(name)
        return cells[column] if column is not None and column < len(cells) else ""

    if cell("utc_s"):
        return number(cells, index["utc_s"], "utc_s", path, line)
    if cell("utc"):
        return parse_iso_utc(cell("utc"), path, line)
    if needed:
        raise GeorigInputError("missing utc", path, line=line)
    return NAN


def index_by_image(records: Iterable[FrameRecord]) -> dict[str, FrameRecord]:
    """The records by image name as written in the file."""
    return {record.image: record for record in records}


def match_image(name: str, frames: dict[str, FrameRecord]) -> FrameRecord | None:
    """The frame of a mark's image name: the same name, else the same file name without folders (if unique)."""
    if name in frames:
        return frames[name]
    base = PurePosixPath(name.replace("\\", "/")).name
    matches = [record for key, record in frames.items() if PurePosixPath(key.replace("\\", "/")).name == base]
    return matches[0] if len(matches) == 1 else None
