"""Bad input for trajectories: binary garbage, videos, empty files; and hypothesis property tests: random and
mutated input to every parser (.pos, NMEA, GPX, CSV) raises nothing but GeorigInputError."""
import os
import sys
import types

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from core.errors import Cancelled, GeorigInputError
from core.progress import Progress
from core.trajectory import Trajectory, read_trajectory
from core.trajectory.summary import write_trajectory_csv
from core.trajectory_input import read_trajectory as read_any_trajectory
from core.trajectory.writers import write_nmea, write_rtklib_pos
from tests.trajectory.conftest import straight_drive

GARBAGE = {
    "random": bytes(np.random.default_rng(4).integers(0, 256, 4096, dtype=np.uint8)),
    "png": b"\x89PNG\r\n\x1a\n" + bytes(200),
    "elf": b"\x7fELF\x02\x01\x01" + bytes(500),
    "zip": b"PK\x03\x04" + bytes(range(256)),
}


@pytest.mark.parametrize("kind", sorted(GARBAGE))
def test_binary_garbage_is_a_clear_error(tmp_path, kind):
    path = tmp_path / "track.pos"
    path.write_bytes(GARBAGE[kind])
    with pytest.raises(GeorigInputError, match="binary data, not a trajectory") as error:
        read_trajectory(path)
    assert error.value.path == path


@pytest.mark.parametrize("text", ["", "\n\n", "hello world\n", "% only a comment\n"])
def test_empty_or_unknown_text_is_an_error(tmp_path, text):
    path = tmp_path / "track.txt"
    path.write_text(text)
    with pytest.raises(GeorigInputError):
        read_trajectory(path)


MP4_HEAD = b"\x00\x00\x00\x18ftypmp42\x00\x00\x00\x00mp42isom" + bytes(64)


def test_video_without_telemetry_module_is_an_input_error(tmp_path, monkeypatch):
    path = tmp_path / "clip.mp4"
    path.write_bytes(MP4_HEAD)
    monkeypatch.setitem(sys.modules, "core.tesla.telemetry", None)  # import of it now fails
    with pytest.raises(GeorigInputError, match="telemetry from videos is not available"):
        read_any_trajectory(path)


def test_video_is_dispatched_to_the_telemetry_reader(tmp_path, monkeypatch):
    path = tmp_path / "clip.mov"
    path.write_bytes(MP4_HEAD)
    drive = straight_drive(1.7e9, n=10)
    fake = types.ModuleType("core.tesla.telemetry")
    seen = []

    def read_sei_trajectory(video_path, progress=None):
        seen.append(video_path)
        return Trajectory(drive.t_utc[::-1], drive.lat[::-1], drive.lon[::-1], drive.height[::-1],
                          drive.quality[::-1], drive.sigma_h[::-1], drive.sigma_v[::-1], format="tesla-sei")
    fake.read_sei_trajectory = read_sei_trajectory
    monkeypatch.setitem(sys.modules, "core.tesla.telemetry", fake)
    trajectory = read_any_trajectory(path)
    assert seen == [path] and trajectory.format == "tesla-sei"
    assert np.all(np.diff(trajectory.t_utc) > 0)  # sorted like every other source


@pytest.mark.parametrize("writer", [write_rtklib_pos, write_nmea])
def test_reading_reports_progress_and_can_be_cancelled(tmp_path, writer):
    path = writer(tmp_path / "long.txt", straight_drive(1.7e9, n=2000))
    seen = []
    progress = Progress(on_update=lambda done, total, label: seen.append((done, total)))
    read_trajectory(path, progress=progress)
    assert seen[-1][0] == seen[-1][1] == len(path.read_text().splitlines())
    progress = Progress()
    progress.token.cancel()
    with pytest.raises(Cancelled):
        read_trajectory(path, progress=progress)


def test_real_tesla_clip_reads_through_read_trajectory(tmp_path):
    from core.tesla.writer import write_tesla_clip
    times = np.arange(12) / 36.0
    records = [{"latitude_deg": 40.0011 + 1e-6 * i, "longitude_deg": -83.0154, "vehicle_speed_mps": 10.0}
               for i in range(12)]
    written = write_tesla_clip(tmp_path / "2026-05-01_14-00-00-front.mp4", records, times, size=(64, 48),
                               mtime_utc=1.78e9)
    clip = written.rename(tmp_path / "2026-05-01_14-00-00-front.trajectory")
    with pytest.raises(GeorigInputError, match="is a video, not a GNSS trajectory"):
        read_trajectory(clip)  # core.trajectory alone reads GNSS files only
    trajectory = read_any_trajectory(clip)  # content, not the extension, says it is a video
    assert trajectory.format == "tesla-sei" and len(trajectory) == 12
    assert np.allclose(trajectory.lat, 40.0011 + 1e-6 * np.arange(12), atol=1e-9)


# ---- property tests -------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def valid_files(tmp_path_factory):
    """One small valid file of each format, as bytes."""
    folder = tmp_path_factory.mktemp("valid")
    drive = straight_drive(1.7e9, n=12)
    files = {
        "pos": write_rtklib_pos(folder / "a.pos", drive).read_bytes(),
        "pos-week": write_rtklib_pos(folder / "b.pos", drive, time_format="gpsweek").read_bytes(),
        "nmea": write_nmea(folder / "a.nmea", drive, geoid_separation_m=-30.0).read_bytes(),
        "csv": write_trajectory_csv(drive, folder / "a.csv").read_bytes(),
        "gpx": (b'<?xml version="1.0"?><gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>'
                + b"".join(b'<trkpt lat="%.7f" lon="%.7f"><ele>%.2f</ele><time>2024-06-01T12:00:%02d.5Z</time>'
                           b"</trkpt>" % (drive.lat[i], drive.lon[i], drive.height[i], i) for i in range(12))
                + b"</trkseg></trk></gpx>\n"),
    }
    for name, data in files.items():
        (folder / f"check.{name}").write_bytes(data)
        assert len(read_trajectory(folder / f"check.{name}")) > 0, name
    return files


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz") / "input"


def _read_or_input_error(path, data: bytes, **options):
    """Read `data` as a trajectory: either a clean trajectory or a GeorigInputError, nothing else."""
    path.write_bytes(data)
    try:
        trajectory = read_trajectory(path, **options)
    except GeorigInputError as error:
        assert str(error) and "\n" not in str(error)
        event("GeorigInputError")
        return None
    event(f"read {trajectory.format}")  # --hypothesis-show-statistics shows how many inputs still parse
    assert len(trajectory) > 0
    assert np.all(np.isfinite(trajectory.t_utc)) and np.all(np.diff(trajectory.t_utc) > 0)
    assert np.all(np.abs(trajectory.lat) <= 90) and np.all(np.abs(trajectory.lon) <= 180)
    assert np.all(np.isfinite(trajectory.height))
    return trajectory


@st.composite
def mutated(draw, valid):
    """A valid file with random edits: bytes flipped, spans deleted, duplicated or overwritten, truncation."""
    name = draw(st.sampled_from(sorted(valid)))
    data = bytearray(valid[name])
    for _ in range(draw(st.integers(1, 6))):
        if not data:
            break
        operation = draw(st.sampled_from(["flip", "delete", "insert", "duplicate", "truncate", "digit"]))
        at = draw(st.integers(0, len(data) - 1))
        if operation == "flip":
            data[at] = draw(st.integers(0, 255))
        elif operation == "delete":
            del data[at:at + draw(st.integers(1, 40))]
        elif operation == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=20))
        elif operation == "duplicate":
            end = min(len(data), at + draw(st.integers(1, 200)))
            data[at:at] = data[at:end]
        elif operation == "truncate":
            del data[at:]
        else:
            data[at] = ord(draw(st.sampled_from("0123456789-.,*$:/% eEnN")))
    return bytes(data)


# GEORIG_FUZZ_EXAMPLES=5000 for a longer hunt by hand; the suite runs 200 per test.
FUZZ = settings(max_examples=int(os.environ.get("GEORIG_FUZZ_EXAMPLES", "200")), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow])


@FUZZ
@given(data=st.data())
def test_mutated_files_raise_only_georig_input_error(valid_files, scratch, data):
    blob = data.draw(mutated(valid_files))
    gnss_time = data.draw(st.sampled_from([None, "gpst", "utc"]))
    _read_or_input_error(scratch, blob, gnss_time=gnss_time)


PREFIXES = ["", "% (lat/lon/height=WGS84/ellipsoidal)\n%  GPST  latitude(deg) longitude(deg)  height(m)   Q  ns\n",
            "$GNGGA,", "utc,lat,lon,height_m,q\n", '<?xml version="1.0"?><gpx version="1.1">', "2024/06/01 "]


@FUZZ
@given(prefix=st.sampled_from(PREFIXES),
       body=st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=400))
def test_random_text_raises_only_georig_input_error(scratch, prefix, body):
    _read_or_input_error(scratch, (prefix + body).encode("utf-8"), gnss_time="gpst")


@FUZZ
@given(prefix=st.sampled_from([b"", b"\x1f\x8b", b"\x1f\x8b\x08\x00", b"\xff\xfe", b"\xfe\xff"]),
       blob=st.binary(max_size=600))
def test_random_bytes_raise_only_georig_input_error(scratch, prefix, blob):
    _read_or_input_error(scratch, prefix + blob)


@FUZZ
@given(data=st.data())
def test_mutated_compressed_or_utf16_files_raise_only_georig_input_error(valid_files, scratch, data):
    import gzip
    blob = data.draw(mutated(valid_files))
    wrapped = data.draw(st.sampled_from(["gzip", "utf-16"]))
    if wrapped == "gzip":
        packed = bytearray(gzip.compress(blob))
        for _ in range(data.draw(st.integers(0, 3))):
            packed[data.draw(st.integers(0, len(packed) - 1))] = data.draw(st.integers(0, 255))
        _read_or_input_error(scratch, bytes(packed))
    else:
        _read_or_input_error(scratch, blob.decode("utf-8", "replace").encode("utf-16")[:data.draw(st.integers(2, 4000))])


LINE_PIECES = st.lists(st.one_of(
    st.sampled_from(["2024/06/01", "12:00:00.000", "2318", "216000.000", "40.0", "-83.0", "250.0", "1", "5", "0",
                     "nan", "inf", "1e308", "-1e308", "99", "$GNGGA", "$GNRMC", "$GNGST", "$GNZDA", "N", "S", "E", "W",
                     "4000.0000", "08300.0000", "120000.00", "010624", "M", "*", "*00", "A", "V", "2024-06-01T12:00:00Z"]),
    st.text(alphabet="0123456789.-+:/,eE ", max_size=12)), max_size=20)


@FUZZ
@given(prefix=st.sampled_from(PREFIXES), lines=st.lists(LINE_PIECES, min_size=1, max_size=8),
       separator=st.sampled_from([" ", ",", ";"]))
def test_plausible_tokens_raise_only_georig_input_error(scratch, prefix, lines, separator):
    text = prefix + "\n".join(separator.join(pieces) for pieces in lines) + "\n"
    _read_or_input_error(scratch, text.encode("utf-8"), gnss_time="utc")


# Each parser directly (no format detection in front of it), on mutated valid text of its own format.
def _parsers():
    from core.trajectory import gpx, nmea, plaincsv, pos
    return {
        "pos": lambda path, data: pos.read_pos(path, data.decode("utf-8", "replace"), "gpst"),
        "pos-week": lambda path, data: pos.read_pos(path, data.decode("utf-8", "replace"), None),
        "nmea": lambda path, data: nmea.read_nmea(path, data.decode("utf-8", "replace")),
        "csv": lambda path, data: plaincsv.read_csv(path, data.decode("utf-8", "replace")),
        "gpx": lambda path, data: gpx.read_gpx(path, data),
    }


@FUZZ
@given(data=st.data())
def test_each_parser_on_its_own_mutated_format(valid_files, scratch, data):
    name = data.draw(st.sampled_from(sorted(valid_files)))
    blob = data.draw(mutated({name: valid_files[name]}))
    try:
        trajectory = _parsers()[name](scratch, blob)
    except GeorigInputError:
        event("GeorigInputError")
        return
    event(f"read {name}")
    assert np.all(np.isfinite(trajectory.t_utc)) and np.all(np.abs(trajectory.lat) <= 90)


XML_TEXT = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), max_size=30).map(
    lambda text: text.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;"))


@FUZZ
@given(points=st.lists(st.tuples(XML_TEXT, XML_TEXT, XML_TEXT, XML_TEXT, XML_TEXT), min_size=1, max_size=5),
       version=st.sampled_from(["1/0", "1/1"]))
def test_gpx_with_random_field_values(scratch, points, version):
    body = "".join(f'<trkpt lat="{lat}" lon="{lon}"><ele>{ele}</ele><time>{time}</time><fix>{fix}</fix></trkpt>'
                   for lat, lon, ele, time, fix in points)
    text = f'<?xml version="1.0"?><gpx xmlns="http://www.topografix.com/GPX/{version}"><trk><trkseg>{body}' \
           "</trkseg></trk></gpx>"
    _read_or_input_error(scratch, text.encode("utf-8"))
