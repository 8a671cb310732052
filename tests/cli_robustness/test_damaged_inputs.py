"""Damaged and careless inputs: a truncated video says so and keeps its clock; JSON files are checked against
their schema (a misspelt key names the closest valid one); numbers from files are finite and plausible with
the file and line; non-UTF-8 text is one line naming the file. Every case through the real CLI or the core
reader it uses, with hypothesis where the space of damage is large."""
from __future__ import annotations

import csv
import io
import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import GeorigInputError
from tests.cli_robustness.conftest import assert_one_line_error, georig, tree_state


# --- video --------------------------------------------------------------------------------------------------
def _frames_by_image(folder):
    with open(folder / "frames.csv", newline="") as handle:
        return {row["image"]: row for row in csv.DictReader(handle)}


def test_a_truncated_faststart_video_says_so_and_keeps_its_clock(survey, tmp_path):
    """The issue's case: cut to 30 % of its bytes, the clip used to export every frame ~100 m off."""
    import os

    from core.video.writer import faststart_copy

    (tmp_path / "whole").mkdir()
    whole = faststart_copy(survey.video, tmp_path / "whole" / "front.mp4")
    mtime = survey.video.stat().st_mtime  # the end of the recording, kept by the copy
    os.utime(whole, (mtime, mtime))
    cut = tmp_path / "cut" / "front.mp4"
    cut.parent.mkdir()
    data = whole.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.3)])
    os.utime(cut, (mtime, mtime))
    runs = {}
    for name, video in (("whole", whole), ("cut", cut)):
        runs[name] = georig("export", video, "--trajectory", survey.pos, "--rig", survey.rig, "-o", tmp_path / name
                            / "out")
        assert runs[name].status == 0, runs[name].err
    assert "truncated" not in runs["whole"].err
    warning = [line for line in runs["cut"].err.splitlines() if "truncated" in line]
    assert len(warning) == 1 and str(cut) in warning[0] and "readable of the" in warning[0], runs["cut"].err
    whole_frames, cut_frames = _frames_by_image(tmp_path / "whole" / "out"), _frames_by_image(tmp_path / "cut" / "out")
    assert 0 < len(cut_frames) < len(whole_frames)
    for image, row in cut_frames.items():  # same frames, same times, same places (mm), not shifted
        assert float(row["utc_s"]) == pytest.approx(float(whole_frames[image]["utc_s"]), abs=1e-6)
        assert float(row["easting"]) == pytest.approx(float(whole_frames[image]["easting"]), abs=1e-3)
        assert float(row["northing"]) == pytest.approx(float(whole_frames[image]["northing"]), abs=1e-3)


def test_a_video_that_is_not_a_video_is_one_line(own_survey):
    own_survey.video.write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(range(256)) * 4)
    run = georig("budget", "--rig", own_survey.rig, "--trajectory", own_survey.pos, "--video", own_survey.video)
    assert_one_line_error(run, str(own_survey.video))


# --- JSON schemas -------------------------------------------------------------------------------------------
def _misspell(document_path, old, new):
    text = document_path.read_text()
    assert f'"{old}"' in text
    document_path.write_text(text.replace(f'"{old}"', f'"{new}"', 1))


@pytest.mark.parametrize("command", ["export", "rig solve", "budget"])
def test_a_misspelt_rig_key_is_an_error_naming_the_closest_valid_one(own_survey, tmp_path, command):
    """`lever_arm` for `lever_arm_m` used to give a zero lever arm silently (0.8 m off)."""
    s = own_survey
    _misspell(s.rig, "lever_arm_m", "lever_arm")
    argv = {"export": ["export", s.video, "--trajectory", s.pos, "--rig", s.rig, "-o", tmp_path / "out"],
            "rig solve": ["rig", "solve", "--rig", s.rig, "--trajectory", s.pos, "--frames", s.frames, "--gcps",
                          s.gcps, "--marks", s.marks, "-o", tmp_path / "r.json"],
            "budget": ["budget", "--rig", s.rig, "--trajectory", s.pos, "--video", s.video]}[command]
    line = assert_one_line_error(georig(*argv), str(s.rig), "'lever_arm'", "did you mean 'lever_arm_m'")
    assert re.search(r"rig\.json:\d+: cameras\[0\]\.lever_arm", line), line
    assert not (tmp_path / "out").exists()


def _known_keys(document):
    return [key for key in document if key not in ("format", "version")]


def _typo(key: str, data) -> str:
    """A plausible slip of the fingers on `key`."""
    kind = data.draw(st.sampled_from(["drop", "double", "swap", "case", "suffix"]))
    i = data.draw(st.integers(0, len(key) - 1))
    if kind == "drop" and len(key) > 1:
        return key[:i] + key[i + 1:]
    if kind == "double":
        return key[:i] + key[i] + key[i:]
    if kind == "swap" and i + 1 < len(key):
        return key[:i] + key[i + 1] + key[i] + key[i + 2:]
    if kind == "case":
        return key.upper()
    return key + "s"


def _document_cases(survey):
    from core.camera import CameraModel
    from core.pose.poses_io import read_poses
    from core.project.io import load_project, project_to_dict
    from core.project.model import Project
    from core.rig import Rig

    rig = json.loads(survey.rig.read_text())
    calib = json.loads(survey.calib.read_text())
    project = project_to_dict(Project(), survey.folder)
    poses = {"format": "georig-poses", "version": 1, "crs": "EPSG:32617", "images": [
        {"image": "a.jpg", "position": [1.0, 2.0, 3.0], "omega_deg": 0.0, "phi_deg": 0.0, "kappa_deg": 0.0}]}
    return {
        "rig camera": (rig, lambda d: d["cameras"][0], Rig.load, ".json"),
        "calibration": (calib, lambda d: d, CameraModel.load, ".json"),
        "project": (project, lambda d: d, load_project, ".georig.json"),
        "project section": (project, lambda d: d["export"], load_project, ".georig.json"),
        "poses image": (poses, lambda d: d["images"][0], read_poses, ".json"),
    }


@pytest.mark.parametrize("case", ["rig camera", "calibration", "project", "project section", "poses image"])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_misspelt_key_of_any_json_input_is_named(survey, tmp_path, case, data):
    document, where, reader, suffix = _document_cases(survey)[case]
    document = json.loads(json.dumps(document))
    block = where(document)
    keys = _known_keys(block)
    key = data.draw(st.sampled_from(keys))
    wrong = _typo(key, data)
    if wrong in block:
        return
    block[wrong] = block.pop(key)
    path = tmp_path / f"damaged{suffix}"
    path.write_text(json.dumps(document, indent=2))
    if case == "rig camera":  # the calibration it names is relative to the rig file
        (tmp_path / "front.calib.json").write_text(survey.calib.read_text())
    with pytest.raises(GeorigInputError) as caught:
        reader(path)
    message = caught.value.one_line()
    assert str(path) in message and f"unknown key {wrong!r}" in message, message


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity", "1e400", '"0.8"', "null"])
def test_a_lever_arm_that_is_not_a_finite_number_is_named(own_survey, tmp_path, value):
    text = own_survey.rig.read_text()
    document = json.loads(text)
    lever = document["cameras"][0]["lever_arm_m"]
    own_survey.rig.write_text(text.replace(json.dumps(lever[1]), value, 1) if json.dumps(lever[1]) in text else
                              pytest.fail("lever arm value not found"))
    run = georig("budget", "--rig", own_survey.rig, "--trajectory", own_survey.pos, "--video", own_survey.video)
    assert_one_line_error(run, str(own_survey.rig), "lever_arm_m[1]")


# --- numbers on the command line ----------------------------------------------------------------------------
def _number_options():
    """(command words, required arguments, option) for every float option of every command: found from the parser
    itself, so a new option is covered without touching this test."""
    import argparse

    from cli.main import build_parser

    cases = []

    def walk(parser, words):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, words + [name])
        if words and not any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
            required = []
            for action in parser._actions:
                if action.required and action.option_strings:
                    required += [action.option_strings[-1], "x"]
                elif not action.option_strings and action.dest != "help" and action.nargs in ("+", None):
                    required.append("x")
            for action in parser._actions:
                if action.type is float and action.option_strings:
                    cases.append((tuple(words), tuple(required), action.option_strings[-1],
                                  action.nargs if isinstance(action.nargs, int) else 1))

    walk(build_parser(), [])
    return cases


NUMBER_OPTIONS = _number_options()


def test_every_command_has_its_float_options_found():
    commands = {words for words, *_ in NUMBER_OPTIONS}
    assert {("export",), ("trajectory",), ("measure",), ("budget",), ("calibrate",), ("sync",)} <= commands
    assert len(NUMBER_OPTIONS) >= 20


@pytest.mark.parametrize("words, required, option, count", NUMBER_OPTIONS,
                         ids=[f"{' '.join(w)} {o}" for w, _, o, _ in NUMBER_OPTIONS])
@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_every_float_option_refuses_non_finite_numbers(words, required, option, count, bad):
    run = georig(*words, *required, option, *([bad] + ["1"] * (count - 1)))
    assert_one_line_error(run, option)


@pytest.mark.parametrize("argv, needle", [
    (["export", "v.mp4", "--trajectory", "t", "--rig", "r", "-o", "o", "--fps", "0"], "--fps must be positive"),
    (["export", "v.mp4", "--trajectory", "t", "--rig", "r", "-o", "o", "--quality", "101"], "--quality"),
    (["export", "v.mp4", "--trajectory", "t", "--rig", "r", "-o", "o", "--max-gap", "-1"], "--max-gap"),
    (["trajectory", "t.pos", "--max-gap", "0"], "--max-gap must be positive"),
    (["calibrate", "a.png", "--board", "9x6", "--square", "-0.02", "-o", "c.json"], "--square"),
    (["calibrate", "a.png", "--board", "9x6", "--square", "0.02", "--max-views", "2", "-o", "c.json"], "--max-views"),
    (["measure", "--frames", "f", "--calib", "c", "--marks", "m", "-o", "p.csv", "--min-angle-deg", "120"],
     "--min-angle-deg"),
    (["budget", "--rig", "r", "--trajectory", "t", "--video", "v", "--range-m", "5", "-1"], "--range-m"),
])
def test_numbers_out_of_range_are_refused_with_the_range(argv, needle):
    assert_one_line_error(georig(*argv), needle)


@pytest.mark.parametrize("value", ["inf", "nan", "-1e400", "soon"])
def test_time_offset_must_be_finite_seconds(survey, tmp_path, value):
    run = georig("export", survey.video, "--trajectory", survey.pos, "--rig", survey.rig, "-o", tmp_path / "o",
                 "--time-offset", value)
    assert_one_line_error(run, "--time-offset")
    assert not (tmp_path / "o").exists()


def test_max_gap_nan_does_not_interpolate_across_gaps(survey):
    """The issue's case: `--max-gap nan` interpolated across a 10-minute gap. Refused by the CLI, and by the core
    for any other caller (the app)."""
    from core.geo.crs import ProjectedCRS
    from core.georef.interpolate import TrajectoryInterpolator
    from core.trajectory import read_trajectory
    from core.trajectory.summary import summarize

    run = georig("trajectory", survey.pos, "--max-gap", "nan")
    assert_one_line_error(run, "--max-gap must be a finite number, not nan")
    trajectory = read_trajectory(survey.pos)
    crs = ProjectedCRS.for_points(trajectory.lat, trajectory.lon)
    for bad in (float("nan"), float("inf"), 0.0, -1.0):
        with pytest.raises(GeorigInputError, match="--max-gap"):
            TrajectoryInterpolator(trajectory, crs, max_gap_s=bad)
        with pytest.raises(GeorigInputError, match="--max-gap"):
            summarize(trajectory, max_gap_s=bad)


# --- numbers in files ---------------------------------------------------------------------------------------
def _rewrite_cell(path, line_number, column, value):
    rows = path.read_text().splitlines()
    header = rows[0].split(",")
    cells = rows[line_number - 1].split(",")
    cells[header.index(column)] = value
    rows[line_number - 1] = ",".join(cells)
    path.write_text("\n".join(rows) + "\n")


def _command_reading(s, which, tmp_path):
    return {"frames": ["measure", "--frames", s.frames, "--calib", s.calib, "--marks", s.marks, "-o",
                       tmp_path / "p.csv"],
            "gcps": ["pnp", "--calib", s.calib, "--gcps", s.gcps, "--marks", s.marks, "-o", tmp_path / "p.json"],
            "marks": ["pnp", "--calib", s.calib, "--gcps", s.gcps, "--marks", s.marks, "-o", tmp_path / "p.json"],
            "points": ["accuracy", "--measured", s.points, "--truth", s.gcps]}[which]


NUMERIC_COLUMNS = {"frames": ["easting", "northing", "height_m", "omega_deg", "phi_deg", "kappa_deg", "sigma_h_m"],
                   "gcps": ["easting", "northing", "height"], "marks": ["u", "v"],
                   "points": ["easting", "northing", "height_m", "cov_ee"]}


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_non_finite_or_absurd_number_in_a_file_names_the_file_and_line(survey, tmp_path_factory, data):
    which = data.draw(st.sampled_from(sorted(NUMERIC_COLUMNS)))
    column = data.draw(st.sampled_from(NUMERIC_COLUMNS[which]))
    value = data.draw(st.sampled_from(["inf", "-inf", "1e300", "-1e300", "1e400", "Infinity"]))
    folder = tmp_path_factory.mktemp("cell")
    s = survey.copy_to(folder / "s")
    path = getattr(s, which)
    n_lines = len(path.read_text().splitlines())
    line = data.draw(st.integers(2, n_lines))
    _rewrite_cell(path, line, column, value)
    before = tree_state(s.folder)
    message = assert_one_line_error(georig(*_command_reading(s, which, folder)), f"{path}:{line}", column)
    assert len(message) < 400 and not re.search(r"\d{20}", message), message  # no 300-digit number
    assert tree_state(s.folder) == before


def test_an_absurd_gcp_northing_is_blamed_on_the_gcp_file(own_survey, tmp_path):
    """The issue's case: 1e300 was blamed on marks.csv, with a 300-digit number."""
    _rewrite_cell(own_survey.gcps, 3, "northing", "1e300")
    run = georig("pnp", "--calib", own_survey.calib, "--gcps", own_survey.gcps, "--marks", own_survey.marks, "-o",
                 tmp_path / "p.json")
    assert_one_line_error(run, f"{own_survey.gcps}:3: northing 1e+300 is out of range")


# --- text that is not UTF-8 ---------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["frames", "gcps", "marks", "points", "rig", "calib"])
def test_a_file_that_is_not_utf8_is_one_line_naming_it(own_survey, tmp_path, which):
    s = own_survey
    path = getattr(s, which)
    lines = path.read_bytes().split(b"\n")
    lines[1] = lines[1] + "  # relevé".encode("latin-1") if which in ("rig", "calib") else \
        lines[1].replace(b",", "é,".encode("latin-1"), 1)
    path.write_bytes(b"\n".join(lines))
    argv = {"frames": _command_reading(s, "frames", tmp_path), "gcps": _command_reading(s, "gcps", tmp_path),
            "marks": _command_reading(s, "marks", tmp_path), "points": _command_reading(s, "points", tmp_path),
            "rig": ["budget", "--rig", s.rig, "--trajectory", s.pos, "--video", s.video],
            "calib": ["pnp", "--calib", s.calib, "--gcps", s.gcps, "--marks", s.marks, "-o", tmp_path / "p.json"]}
    assert_one_line_error(georig(*argv[which]), f"{path}:2: not UTF-8")


def test_a_latin1_trajectory_csv_is_read_or_refused_in_one_line(tmp_path):
    """The trajectory readers sniff the format and decode leniently (core.trajectory.reader): a Latin-1 comment
    does not stop them, a Latin-1 header they cannot use is one line naming the file."""
    path = tmp_path / "track.csv"
    path.write_bytes("time,lat,lon,height\n2024-06-12T15:30:00Z,39.9,-83.0,190\n"
                     "2024-06-12T15:30:01Z,39.9,-83.0,190\n# café\n".encode("latin-1"))
    run = georig("trajectory", path)
    assert run.status == 0 and "2 epochs" in run.out, run.err
    path.write_bytes("zeit,breite,länge,höhe\n2024-06-12T15:30:00Z,39.9,-83.0,190\n".encode("latin-1"))
    assert_one_line_error(georig("trajectory", path), str(path))


# --- messages that name the right file, once ----------------------------------------------------------------
def test_rig_solve_without_a_marked_export_frame_is_one_error_naming_frames_csv(own_survey, tmp_path):
    s = own_survey
    text = s.marks.read_text().replace("front_", "rear_")  # marks of frames this export does not have
    s.marks.write_text(text)
    run = georig("rig", "solve", "--rig", s.rig, "--trajectory", s.pos, "--frames", s.frames, "--gcps", s.gcps,
                 "--marks", s.marks, "-o", tmp_path / "r.json")
    assert_one_line_error(run, str(s.frames), "marked image")


def test_budget_on_a_one_frame_clip_has_a_budget(survey, tmp_path):
    import os

    from core.video.reader import probe
    from core.video.writer import write_video

    info = probe(survey.video)
    clip = tmp_path / "one.mp4"
    write_video(clip, [np.zeros((120, 160, 3), np.uint8)], fps=15.0)
    end = info.mtime_utc - info.duration_s / 2  # mid-drive
    os.utime(clip, (end, end))
    run = georig("budget", "--rig", survey.rig, "--trajectory", survey.pos, "--video", clip)
    assert run.status == 0, run.err
    assert "one.mp4: combined" in run.out and "overlap" not in run.err


def test_budget_and_export_refuse_a_calibration_of_another_image_size_alike(own_survey, tmp_path):
    s = own_survey
    document = json.loads(s.calib.read_text())
    document["image_size"] = [document["image_size"][0], document["image_size"][0]]  # square: another aspect
    s.calib.write_text(json.dumps(document))
    budget = assert_one_line_error(georig("budget", "--rig", s.rig, "--trajectory", s.pos, "--video", s.video))
    export = assert_one_line_error(georig("export", s.video, "--trajectory", s.pos, "--rig", s.rig, "-o",
                                          tmp_path / "o"))
    assert "another aspect ratio" in budget
    assert budget == export


def test_the_leap_second_warning_is_said_once_per_command(tmp_path, monkeypatch, request):
    import calendar

    from core.timing import gpstime
    from core.trajectory.writers import write_rtklib_pos
    from tests.trajectory.conftest import straight_drive

    monkeypatch.setattr(gpstime, "LEAP_SECOND_FILES", ())
    gpstime.leap_table.cache_clear()
    request.addfinalizer(gpstime.leap_table.cache_clear)
    pos = write_rtklib_pos(tmp_path / "late.pos", straight_drive(calendar.timegm((2027, 3, 1, 0, 0, 0)), n=50))
    run = georig("trajectory", pos)
    assert run.status == 0, run.err
    assert len([line for line in run.err.splitlines() if "leap-second" in line]) == 1


def test_an_up_to_date_system_leap_table_is_not_warned_about(tmp_path, monkeypatch, request):
    """A leap-seconds.list valid for longer than the built-in table (a newer tzdata) takes over."""
    import calendar

    from core.timing import gpstime
    from core.trajectory.writers import write_rtklib_pos
    from tests.trajectory.conftest import straight_drive

    ntp = 2208988800
    expiry = calendar.timegm((2028, 6, 28, 0, 0, 0)) + ntp
    listing = io.StringIO()
    listing.write("#\tFile expires on 28 June 2028\n#@\t%d\n" % expiry)
    for (y, m, d), gps_minus_utc in gpstime._LEAP_SECONDS:
        listing.write(f"{calendar.timegm((y, m, d, 0, 0, 0)) + ntp}\t{gps_minus_utc + 19}\t# {d} {m} {y}\n")
    leap_file = tmp_path / "leap-seconds.list"
    leap_file.write_text(listing.getvalue())
    monkeypatch.setattr(gpstime, "LEAP_SECOND_FILES", (str(leap_file),))
    gpstime.leap_table.cache_clear()
    request.addfinalizer(gpstime.leap_table.cache_clear)
    table = gpstime.leap_table()
    assert table.source == str(leap_file) and table.valid_until_utc == expiry - ntp
    assert gpstime.gps_minus_utc_s(calendar.timegm((2027, 3, 1, 0, 0, 0))) == 18
    pos = write_rtklib_pos(tmp_path / "late.pos", straight_drive(calendar.timegm((2027, 3, 1, 0, 0, 0)), n=50))
    run = georig("trajectory", pos)
    assert run.status == 0 and "leap" not in run.err, run.err


def test_a_key_given_twice_is_an_error_naming_its_line(own_survey):
    text = own_survey.rig.read_text()
    own_survey.rig.write_text(text.replace('"time_offset_s"', '"time_offset_s": 0.5, "time_offset_s"', 1))
    run = georig("budget", "--rig", own_survey.rig, "--trajectory", own_survey.pos, "--video", own_survey.video)
    assert_one_line_error(run, str(own_survey.rig), "'time_offset_s' appears twice")


@pytest.mark.parametrize("key, value, needle", [
    ("model", '"pinhol"', "did you mean 'pinhole'"),
    ("image_size", "[640]", "image_size: must have 2 values"),
    ("K", '[[0, 0, 80], [0, 100, 60], [0, 0, 1]]', "focal lengths"),
])
def test_a_damaged_calibration_is_one_line_naming_it(own_survey, tmp_path, key, value, needle):
    document = json.loads(own_survey.calib.read_text())
    document[key] = json.loads(value)
    own_survey.calib.write_text(json.dumps(document, indent=1))
    run = georig("pnp", "--calib", own_survey.calib, "--gcps", own_survey.gcps, "--marks", own_survey.marks, "-o",
                 tmp_path / "p.json")
    assert_one_line_error(run, str(own_survey.calib), needle)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.15, 0.97))
def test_a_video_cut_anywhere_keeps_the_clock_of_the_whole_recording(survey, tmp_path_factory, fraction):
    """Wherever the copy was cut, the clip's span (budget) is the whole recording's, with one warning naming it."""
    import os

    from core.video.writer import faststart_copy

    folder = tmp_path_factory.mktemp("cut")
    whole = faststart_copy(survey.video, folder / "whole.mp4")
    cut = folder / "cut.mp4"
    data = whole.read_bytes()
    cut.write_bytes(data[: int(len(data) * fraction)])
    mtime = survey.video.stat().st_mtime
    for video in (whole, cut):
        os.utime(video, (mtime, mtime))
    runs = [georig("budget", "--rig", survey.rig, "--trajectory", survey.pos, "--video", v) for v in (whole, cut)]
    if runs[1].status == 2:  # cut inside the first frames: nothing to read, one line naming the clip
        assert_one_line_error(runs[1], str(cut))
        return
    assert runs[0].status == 0 and runs[1].status == 0, runs[1].err
    span = [re.search(r"combined ([\d.]+-[\d.]+) cm", r.out).group(1) for r in runs]
    assert span[0] == span[1]
    warnings = [line for line in runs[1].err.splitlines() if "truncated" in line]
    assert len(warnings) == 1 and str(cut) in warnings[0]


@pytest.mark.parametrize("suffix", [".mp4", ".mov", ".mkv"])
@pytest.mark.parametrize("fraction", [0.3, 0.7])
def test_truncation_is_found_in_every_indexed_container(survey, tmp_path, suffix, fraction):
    """Frames readable against the container's own index: MP4/MOV frame counts, Matroska's duration."""
    from core.video.reader import probe
    from core.video.writer import faststart_copy

    whole = faststart_copy(survey.video, tmp_path / f"whole{suffix}")
    cut = tmp_path / f"cut{suffix}"
    data = whole.read_bytes()
    cut.write_bytes(data[: int(len(data) * fraction)])
    full, damaged = probe(whole), probe(cut)
    assert full.damage is None
    assert damaged.damage and "truncated" in damaged.damage
    assert damaged.frame_count < full.frame_count
    assert damaged.duration_s == pytest.approx(full.duration_s, abs=0.002)  # the recording's, for the mtime rule
    assert damaged.readable_duration_s < full.duration_s


def test_what_georig_writes_passes_its_own_schemas(survey, real_data, tmp_path):
    """The schemas are not stricter than the writers: every JSON file a command writes is read back whole."""
    from core.accuracy.report import ACCURACY_SCHEMA
    from core.calibration.pipeline import reopen_calibration
    from core.camera import CameraModel
    from core.fileio import read_json
    from core.pose.poses_io import read_poses
    from core.project.io import load_project, save_project
    from core.project.model import Project
    from core.rig import Rig

    images = sorted((real_data / "opencv_left").glob("left*.jpg"))
    calib = tmp_path / "left.json"
    run = georig("calibrate", *images, "--board", "9x6", "--square", "0.025", "-o", calib, "--quiet")
    assert run.status == 0, run.err
    assert CameraModel.load(calib).image_size == (640, 480)
    assert reopen_calibration(calib).camera.fx == pytest.approx(CameraModel.load(calib).fx, rel=1e-3)
    spec = tmp_path / "spec.json"
    assert georig("calibrate", "--spec-sheet", "4", "6.17", "4.55", "4000", "3000", "-o", spec).status == 0
    CameraModel.load(spec)
    poses = tmp_path / "poses.json"
    run = georig("pnp", "--calib", survey.calib, "--gcps", survey.gcps, "--marks", survey.marks, "-o", poses)
    assert run.status == 0, run.err
    assert read_poses(poses)["images"]
    solved = tmp_path / "solved.json"
    run = georig("rig", "solve", "--rig", survey.rig, "--trajectory", survey.pos, "--frames", survey.frames,
                 "--gcps", survey.gcps, "--marks", survey.marks, "-o", solved)
    assert run.status == 0, run.err
    assert "std" in Rig.load(solved).cameras[0].extra
    report = tmp_path / "report"
    assert georig("accuracy", "--measured", survey.points, "--truth", survey.gcps, "-o", report).status == 0
    read_json(report / "accuracy.json", "georig-accuracy", 1, ACCURACY_SCHEMA)
    project = Project(name="careless")
    project.rig = survey.rig
    load_project(save_project(project, tmp_path / "p.georig.json"))
