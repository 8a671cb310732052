"""`georig export FOLDER_OF_STILLS`: JPEG stills timed by their EXIF, copied without re-encoding, then tagged.

The stills are frames of the session's rendered turn drive (decoded with PyAV), written as JPEGs by OpenCV with
EXIF times set by piexif (not Georig's tag writer): each image's true UTC from truth.csv, shifted by a camera
clock error and written in the local time of a zone. The truth (times, camera centres) is the drive's, built
apart from the export.
"""
from __future__ import annotations

import contextlib
import csv
import datetime as dt
import hashlib
import io
import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest

from exif_readers import READERS, original_utc, read_records

CLOCK_ERROR_S = 2.5            # the camera's clock runs this far ahead of UTC (what --time-offset takes back)
ZONE = dt.timezone(dt.timedelta(hours=-4))   # the camera's clock is set to Ohio summer time
FRAME_STEP = 36                # every 36th frame of the 36 fps clip: one still a second
FIRST_FRAME, LAST_FRAME = 36, 684


@dataclass
class Still:
    name: str
    frame_index: int           # in the rendered clip
    utc_s: float               # true capture time
    centre: np.ndarray         # true camera centre (E, N, h ellipsoidal) from truth.csv


@dataclass
class StillsData:
    folder: Path
    stills: list[Still]
    trajectory: Path
    rig: Path


def _truth_rows(truth_csv: Path) -> dict[int, dict]:
    with open(truth_csv, newline="") as handle:
        return {int(row["frame_index"]): row for row in csv.DictReader(handle) if row["camera"] == "front"}


def _decoded_frames(video: Path, keep: set[int]) -> dict[int, np.ndarray]:
    import av

    frames = {}
    with av.open(str(video)) as container:
        for index, frame in enumerate(container.decode(video=0)):
            if index in keep:
                frames[index] = frame.to_ndarray(format="bgr24")
    return frames


def _exif_time(utc_s: float, zone=ZONE, offset_tag: bool = True) -> dict:
    """piexif Exif IFD entries: the camera's (erroneous) clock in `zone`, with microseconds as sub-seconds."""
    import piexif

    local = dt.datetime.fromtimestamp(utc_s + CLOCK_ERROR_S, tz=zone)
    entries = {piexif.ExifIFD.DateTimeOriginal: local.strftime("%Y:%m:%d %H:%M:%S").encode(),
               piexif.ExifIFD.SubSecTimeOriginal: f"{local.microsecond:06d}".encode()}
    if offset_tag:
        entries[piexif.ExifIFD.OffsetTimeOriginal] = local.strftime("%z")[:3].encode() + b":" + \
            local.strftime("%z")[3:].encode()
    return entries


def write_still(path: Path, image: np.ndarray, exif_entries: dict | None) -> None:
    """A JPEG as a camera writes one: OpenCV's encoding with an EXIF block (piexif) holding make and times."""
    import piexif

    ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    data = encoded.tobytes()
    if exif_entries is not None:
        exif = piexif.dump({"0th": {piexif.ImageIFD.Make: b"TestCam", piexif.ImageIFD.Orientation: 1},
                            "Exif": exif_entries})
        out = io.BytesIO()
        piexif.insert(exif, data, out)
        data = out.getvalue()
    path.write_bytes(data)


@pytest.fixture(scope="module")
def stills_data(turn_drive, tmp_path_factory) -> StillsData:
    truth, paths = turn_drive
    rows = _truth_rows(paths.truth_csv)
    indices = list(range(FIRST_FRAME, LAST_FRAME + 1, FRAME_STEP))
    frames = _decoded_frames(paths.videos["front"], set(indices))
    folder = tmp_path_factory.mktemp("stills") / "front"
    folder.mkdir()
    stills = []
    for k, index in enumerate(indices):
        row = rows[index]
        utc = float(row["utc_s"])
        # Names out of capture order for the second half: the export orders by EXIF time, not by name.
        name = f"IMG_{(k if k < 10 else 100 - k):04d}.JPG"
        write_still(folder / name, frames[index], _exif_time(utc))
        stills.append(Still(name, index, utc, np.array([float(row[c]) for c in ("easting", "northing",
                                                                                 "height_m")])))
    return StillsData(folder, stills, paths.trajectory_pos, paths.rig_json)


def _export(args: list[str]) -> tuple[int, str, str]:
    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["export", *args])
    return status, out.getvalue(), err.getvalue()


def _folder_state(folder: Path) -> dict[str, tuple[str, int]]:
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def exported_stills(stills_data, tmp_path_factory):
    before = _folder_state(stills_data.folder)
    outdir = tmp_path_factory.mktemp("stills_export") / "out"
    status, out, err = _export([str(stills_data.folder), "--trajectory", str(stills_data.trajectory), "--rig",
                                str(stills_data.rig), "--time-offset", str(-CLOCK_ERROR_S), "-o", str(outdir)])
    assert status == 0, err
    return outdir, before, out


def _frames_csv(outdir: Path) -> list[dict]:
    with open(outdir / "frames.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_every_still_exported_in_capture_order_with_the_folder_as_video(stills_data, exported_stills):
    outdir, _, _ = exported_stills
    rows = _frames_csv(outdir)
    by_time = sorted(stills_data.stills, key=lambda s: s.utc_s)
    assert [r["image"] for r in rows] == [f"front_{Path(s.name).stem}.jpg" for s in by_time]
    assert [int(r["frame_index"]) for r in rows] == list(range(len(by_time)))
    assert {r["video"] for r in rows} == {"front"} and {r["time_source"] for r in rows} == {"exif"}
    assert sorted(p.name for p in outdir.glob("*.jpg")) == sorted(r["image"] for r in rows)


def test_times_within_1ms_and_centres_within_1cm_of_the_truth(stills_data, exported_stills):
    from core.timing.utc import parse_iso_utc

    outdir, _, _ = exported_stills
    truth = {f"front_{Path(s.name).stem}.jpg": s for s in stills_data.stills}
    rows = _frames_csv(outdir)
    time_error = [abs(parse_iso_utc(r["utc"]) - truth[r["image"]].utc_s) for r in rows]
    centre_error = np.array([[float(r["easting"]), float(r["northing"]), float(r["height_m"])]
                             - truth[r["image"]].centre for r in rows])
    assert max(time_error) <= 0.0015       # frames.csv keeps milliseconds: 1 ms error + 0.5 ms rounding
    assert np.hypot(centre_error[:, 0], centre_error[:, 1]).max() < 0.01
    assert np.abs(centre_error[:, 2]).max() < 0.01


def _scan(jpeg: bytes) -> bytes:
    """The compressed image data: from the first DQT/SOF/DHT segment after the APP segments to the end."""
    from core.export.tags import strip_app_segments

    return strip_app_segments(jpeg)[2:]


def test_image_data_is_copied_not_reencoded(stills_data, exported_stills):
    outdir, _, _ = exported_stills
    for still in stills_data.stills:
        source = (stills_data.folder / still.name).read_bytes()
        exported = (outdir / f"front_{Path(still.name).stem}.jpg").read_bytes()
        assert _scan(exported) == _scan(source)
        decoded = [cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_COLOR) for b in (source, exported)]
        assert np.array_equal(decoded[0], decoded[1])


@pytest.mark.parametrize("reader", READERS)
def test_tags_read_back_by_independent_readers(stills_data, exported_stills, reader):
    outdir, _, _ = exported_stills
    rows = {r["image"]: r for r in _frames_csv(outdir)}
    records = read_records(sorted(outdir.glob("*.jpg")), reader)
    truth = {f"front_{Path(s.name).stem}.jpg": s for s in stills_data.stills}
    assert set(records) == set(rows)
    for name, record in records.items():
        assert abs(original_utc(record).timestamp() - truth[name].utc_s) <= 0.0015
        assert abs(record["EXIF:GPSLatitude"] - float(rows[name]["lat"])) < 1e-8
        assert abs(record["EXIF:GPSLongitude"] - abs(float(rows[name]["lon"]))) < 1e-8
        assert record["EXIF:Make"] == "Georig"     # the tags are the export's, not the camera's
        assert "EXIF:FocalLength" in record


def test_input_folder_untouched(stills_data, exported_stills):
    _, before, _ = exported_stills
    assert _folder_state(stills_data.folder) == before


def test_sidecars_and_manifest_as_for_a_video(exported_stills):
    outdir, _, _ = exported_stills
    for name in ("geo.txt", "IMPORT.md", "export.json", "metashape_reference.csv", "colmap_ref_images.txt"):
        assert (outdir / name).is_file(), name
    assert len(list((outdir / "manifest").glob("*.json"))) == 1
    geo = [line.split()[0] for line in (outdir / "geo.txt").read_text().splitlines() if line.endswith(".jpg")
           or ".jpg " in line]
    assert geo == [r["image"] for r in _frames_csv(outdir)]


def _copy_stills(data: StillsData, target: Path, count: int = 4) -> Path:
    target.mkdir(parents=True)
    for still in sorted(data.stills, key=lambda s: s.utc_s)[:count]:
        shutil.copy2(data.folder / still.name, target / still.name)
    return target


def _args(data: StillsData, folder: Path, outdir: Path, *extra) -> list[str]:
    return [str(folder), "--trajectory", str(data.trajectory), "--rig", str(data.rig), "--time-offset",
            str(-CLOCK_ERROR_S), "-o", str(outdir), *extra]


def _one_line_naming(err: str, path: Path) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and str(path) in lines[0], err


def test_local_time_without_offset_needs_the_zone(stills_data, turn_drive, tmp_path):
    """No OffsetTimeOriginal: refused without --tz (naming the image); with the zone, through the workflow the
    app calls, the times are those of the truth."""
    from core.timing.utc import parse_iso_utc
    from core.workflows.export import ExportOptions, run_export

    truth, paths = turn_drive
    folder = tmp_path / "naive"
    folder.mkdir()
    chosen = sorted(stills_data.stills, key=lambda s: s.utc_s)[:3]
    frames = _decoded_frames(paths.videos["front"], {s.frame_index for s in chosen})
    for still in chosen:
        write_still(folder / still.name, frames[still.frame_index], _exif_time(still.utc_s, offset_tag=False))
    status, _, err = _export(_args(stills_data, folder, tmp_path / "out"))
    assert status == 2 and "time zone" in err
    _one_line_naming(err, folder / chosen[0].name)
    assert not (tmp_path / "out").exists()
    result = run_export(ExportOptions(sources=(folder,), trajectory=stills_data.trajectory, rig=stills_data.rig,
                                      output=tmp_path / "out", tz="America/New_York",
                                      time_offset_s=-CLOCK_ERROR_S))
    exported = {r.image: r.utc_s for r in result.export.written}
    assert len(exported) == 3
    for still in chosen:
        assert abs(exported[f"front_{Path(still.name).stem}.jpg"] - still.utc_s) < 1e-3
    assert abs(parse_iso_utc(_frames_csv(tmp_path / "out")[0]["utc"]) - chosen[0].utc_s) <= 0.0015


def test_manual_start_and_interval_for_stills_without_times(stills_data, turn_drive, tmp_path):
    from core.export.tags import strip_app_segments

    truth, _ = turn_drive
    folder = tmp_path / "front"
    folder.mkdir()
    chosen = sorted(stills_data.stills, key=lambda s: s.utc_s)[:4]
    for k, still in enumerate(chosen):  # the EXIF removed: names in order, one a second
        (folder / f"P{k:03d}.jpg").write_bytes(strip_app_segments((stills_data.folder / still.name).read_bytes()))
    start = truth.video_start_utc + 5.0
    iso = dt.datetime.fromtimestamp(start, tz=dt.timezone.utc).isoformat()
    status, _, err = _export([str(folder), "--trajectory", str(stills_data.trajectory), "--rig",
                              str(stills_data.rig), "--time-source", "manual", "--start", iso, "-o",
                              str(tmp_path / "no_interval")])
    assert status == 2 and "--interval" in err
    status, _, err = _export([str(folder), "--trajectory", str(stills_data.trajectory), "--rig",
                              str(stills_data.rig), "--time-source", "manual", "--start", iso, "--interval", "1.0",
                              "-o", str(tmp_path / "out")])
    assert status == 0, err
    rows = _frames_csv(tmp_path / "out")
    exact = truth.truth_at(start + np.arange(4) * 1.0).cameras["front"].C_world
    got = np.array([[float(r[c]) for c in ("easting", "northing", "height_m")] for r in rows])
    assert [r["image"] for r in rows] == [f"front_P{k:03d}.jpg" for k in range(4)]
    assert np.abs(got - exact).max() < 0.01


def _no_exif_time(data: StillsData, folder: Path) -> tuple[Path, str]:
    _copy_stills(data, folder)
    write_still(folder / "NO_TIME.JPG", np.zeros((240, 320, 3), np.uint8), {})
    return folder / "NO_TIME.JPG", "DateTimeOriginal"


def _png_named_jpg(data: StillsData, folder: Path) -> tuple[Path, str]:
    _copy_stills(data, folder)
    (folder / "IMG_9999.jpg").write_bytes(cv2.imencode(".png", np.zeros((240, 320, 3), np.uint8))[1].tobytes())
    return folder / "IMG_9999.jpg", "not a JPEG"


def _only_pngs(data: StillsData, folder: Path) -> tuple[Path, str]:
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), np.zeros((240, 320, 3), np.uint8))
    return folder, "JPEG"


def _mixed_sizes(data: StillsData, folder: Path) -> tuple[Path, str]:
    _copy_stills(data, folder)
    write_still(folder / "IMG_8888.JPG", np.zeros((480, 640, 3), np.uint8), _exif_time(data.stills[0].utc_s + 0.5))
    return folder / "IMG_8888.JPG", "640x480"


def _other_aspect_than_the_calibration(data: StillsData, folder: Path) -> tuple[Path, str]:
    folder.mkdir()
    write_still(folder / "wide.jpg", np.zeros((180, 320, 3), np.uint8), _exif_time(data.stills[0].utc_s))
    return folder, "aspect ratio"


@pytest.mark.parametrize("make_bad_input", [_no_exif_time, _png_named_jpg, _only_pngs, _mixed_sizes,
                                            _other_aspect_than_the_calibration])
def test_bad_stills_are_refused_in_one_line_naming_the_file(stills_data, tmp_path, make_bad_input):
    named, problem = make_bad_input(stills_data, tmp_path / "front")
    status, _, err = _export(_args(stills_data, tmp_path / "front", tmp_path / "out"))
    assert status == 2 and problem in err
    _one_line_naming(err, named)
    assert not (tmp_path / "out").exists()


def test_an_image_outside_the_trajectory_is_skipped_and_named(stills_data, turn_drive, tmp_path):
    truth, _ = turn_drive
    folder = _copy_stills(stills_data, tmp_path / "front")
    late = folder / "IMG_LATE.JPG"
    write_still(late, np.zeros((240, 320, 3), np.uint8), _exif_time(truth.video_end_utc + 60.0))
    status, out, err = _export(_args(stills_data, folder, tmp_path / "out"))
    assert status == 0, err
    assert "IMG_LATE.JPG" in err and "skipped" in err
    rows = _frames_csv(tmp_path / "out")
    assert len(rows) == 4 and "front_IMG_LATE.jpg" not in {r["image"] for r in rows}
    assert not (tmp_path / "out" / "front_IMG_LATE.jpg").exists()


def test_output_rules_as_for_a_video(stills_data, tmp_path):
    """Into the input folder: refused; into a finished export: refused without --overwrite, --resume keeps it."""
    folder = _copy_stills(stills_data, tmp_path / "front")
    before = _folder_state(folder)
    status, _, err = _export(_args(stills_data, folder, folder))
    assert status == 2 and _folder_state(folder) == before
    outdir = tmp_path / "out"
    assert _export(_args(stills_data, folder, outdir))[0] == 0
    exported = _folder_state(outdir)
    status, _, err = _export(_args(stills_data, folder, outdir))
    assert status == 2 and _folder_state(outdir) == exported
    status, _, err = _export(_args(stills_data, folder, outdir, "--resume"))
    assert status == 0 and "1 of 1 clips are complete" in err
    assert {k: v[0] for k, v in _folder_state(outdir).items() if k.endswith(".jpg")} == \
        {k: v[0] for k, v in exported.items() if k.endswith(".jpg")}
    assert _folder_state(folder) == before


def test_colour_profile_and_adobe_segment_are_kept(stills_data, tmp_path):
    """An ICC profile (APP2) and Adobe's colour transform (APP14) decide how the pixels look and decode: the
    exported image carries them byte for byte, after the export's EXIF and XMP."""
    from core.export.tags import jpeg_segments

    folder = _copy_stills(stills_data, tmp_path / "front", count=1)
    path = next(folder.iterdir())
    data = path.read_bytes()
    icc = b"\xff\xe2" + (2 + 14 + 128).to_bytes(2, "big") + b"ICC_PROFILE\x00\x01\x01" + bytes(range(128))
    adobe = b"\xff\xee\x00\x0eAdobe\x00\x64\x00\x00\x00\x00\x01"
    path.write_bytes(data[:2] + icc + adobe + data[2:])
    assert _export(_args(stills_data, folder, tmp_path / "out"))[0] == 0
    exported = next((tmp_path / "out").glob("*.jpg")).read_bytes()
    markers = [m for m, _ in jpeg_segments(exported)]
    assert markers[:4] == [0xE1, 0xE1, 0xE2, 0xEE]
    assert exported.count(icc) == 1 and exported.count(adobe) == 1
    assert _scan(exported) == _scan(path.read_bytes())


def test_resume_redoes_a_folder_whose_image_changed(stills_data, tmp_path):
    import os

    folder = _copy_stills(stills_data, tmp_path / "front")
    outdir = tmp_path / "out"
    assert _export(_args(stills_data, folder, outdir))[0] == 0
    image = sorted(folder.iterdir())[1]
    stat = image.stat()
    os.utime(image, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))   # the same bytes, touched
    status, _, err = _export(_args(stills_data, folder, outdir, "--resume"))
    assert status == 0 and "clips are complete" not in err
    assert len(_frames_csv(outdir)) == 4


def test_start_and_end_keep_the_stills_between(stills_data, tmp_path):
    from core.timing.utc import iso_utc_ms

    folder = _copy_stills(stills_data, tmp_path / "front", count=6)
    times = sorted(s.utc_s for s in stills_data.stills)[:6]
    status, _, err = _export(_args(stills_data, folder, tmp_path / "out", "--start", iso_utc_ms(times[1] - 0.1),
                                   "--end", iso_utc_ms(times[4] + 0.1)))
    assert status == 0, err
    assert len(_frames_csv(tmp_path / "out")) == 4 and "2 of 6 images outside --start/--end" in err


def test_a_rotated_image_is_exported_as_stored_and_said(stills_data, tmp_path):
    """EXIF Orientation 6 (shown turned 90 degrees): the pixels are exported as stored, which the calibration
    describes, without the tag; a warning says so."""
    import piexif

    folder = _copy_stills(stills_data, tmp_path / "front", count=2)
    path = sorted(folder.iterdir())[0]
    exif = piexif.load(str(path))
    exif["0th"][piexif.ImageIFD.Orientation] = 6
    piexif.insert(piexif.dump(exif), str(path))
    status, _, err = _export(_args(stills_data, folder, tmp_path / "out"))
    assert status == 0 and "Orientation other than 1" in err
    exported = tmp_path / "out" / f"front_{path.stem}.jpg"
    assert _scan(exported.read_bytes()) == _scan(path.read_bytes())
    assert piexif.ImageIFD.Orientation not in piexif.load(str(exported))["0th"]


def test_a_single_still_named_as_a_clip_is_refused(stills_data, tmp_path):
    """PyAV opens a JPEG as a one-frame video: named alone it was exported on the file's mtime clock."""
    folder = _copy_stills(stills_data, tmp_path / "front")
    one = sorted(folder.iterdir())[0]
    status, _, err = _export(_args(stills_data, one, tmp_path / "out"))
    assert status == 2 and "stills are exported as a folder" in err
    _one_line_naming(err, one)
    assert not (tmp_path / "out").exists()
