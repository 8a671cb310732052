"""The project file: round trip with relative paths, sorted output, newer/damaged files refused and never
overwritten, undo/redo of every edit, and random or mutated input raising only the project's own error."""
import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import GeorigInputError
from core.project import (
    PROJECT_VERSION, DeleteMark, EditHistory, Mark, Project, SetMark, SetSetting, SetViewExcluded, load_project,
    save_project)


def _sample_project(folder):
    project = Project(name="Survey A")
    project.calibration.sources = [folder / "data" / "board.mp4"]
    project.calibration.excluded_views = ["frame 12", "frame 3"]
    project.calibration.result = folder / "data" / "calib.json"
    project.control_points.gcps = folder / "data" / "gcps.csv"
    project.control_points.crs = "EPSG:32617"
    project.control_points.images = [folder / "frames" / "f0001.jpg"]
    project.control_points.marks = [Mark("f0001.jpg", "G2", 10.5, 20.25), Mark("f0001.jpg", "G1", 1.0, 2.0)]
    project.trajectory.path = folder / "data" / "drive.pos"
    project.rig = folder / "data" / "rig.json"
    project.export.videos = [folder / "data" / "drive.mp4"]
    project.export.fps = 2.5
    project.export.time_zone, project.export.time_offset_auto = "America/New_York", True
    project.export.output_dir = folder / "out"
    return project


def test_round_trip_keeps_everything_and_paths_are_relative(tmp_path):
    project = _sample_project(tmp_path)
    path = save_project(project, tmp_path / "survey.georig.json")
    document = json.loads(path.read_text())
    assert document["format"] == "georig-project" and document["version"] == PROJECT_VERSION
    assert document["trajectory"]["path"] == "data/drive.pos"
    assert document["control_points"]["images"] == ["frames/f0001.jpg"]
    assert [m["id"] for m in document["control_points"]["marks"]] == ["G1", "G2"]  # sorted output
    loaded = load_project(path)
    assert loaded.trajectory.path == tmp_path / "data" / "drive.pos"
    assert loaded.calibration.excluded_views == ["frame 12", "frame 3"]
    assert sorted(loaded.control_points.marks, key=lambda m: m.point_id) == sorted(
        project.control_points.marks, key=lambda m: m.point_id)
    assert loaded.export.fps == 2.5 and loaded.export.output_dir == tmp_path / "out"
    assert loaded.export.time_zone == "America/New_York" and loaded.export.time_offset_auto
    # a moved project folder still finds its files
    moved = tmp_path.parent / (tmp_path.name + "_moved")
    tmp_path.rename(moved)
    assert load_project(moved / "survey.georig.json").rig == moved / "data" / "rig.json"


def test_saving_twice_gives_the_same_bytes(tmp_path):
    project = _sample_project(tmp_path)
    first = save_project(project, tmp_path / "a.georig.json").read_bytes()
    second = save_project(load_project(tmp_path / "a.georig.json")).read_bytes()
    assert first == second


def test_newer_version_is_refused_and_not_overwritten(tmp_path):
    path = tmp_path / "future.georig.json"
    original = json.dumps({"format": "georig-project", "version": PROJECT_VERSION + 1, "name": "from the future"})
    path.write_text(original)
    with pytest.raises(GeorigInputError, match="newer Georig") as info:
        load_project(path)
    assert str(path) in str(info.value)
    with pytest.raises(GeorigInputError, match="refusing to overwrite"):
        save_project(Project(), path)
    assert path.read_text() == original


@pytest.mark.parametrize("text, words", [
    ('{"format": "georig-project", "version": 1, "export": {"fps": "fast"}}', "export.fps"),
    ('{"format": "georig-project", "version": 1, "control_points": {"marks": [{"image": "a.jpg"}]}}',
     "marks[0].id"),
    ('{"format": "georig-project", "version": 1, "calibration": []}', "calibration"),
    ('{"format": "georig-project", "version": 1, "export": {"jpeg_quality": 400}}', "jpeg_quality"),
    ('{"format": "georig-project", "ver', "not valid JSON"),
    ('{"format": "georig-calibration", "version": 1}', "expected 'georig-project'"),
    ('[1, 2]', "JSON object"),
])
def test_damaged_file_is_refused_with_the_key_named(tmp_path, text, words):
    path = tmp_path / "bad.georig.json"
    path.write_text(text)
    with pytest.raises(GeorigInputError) as info:
        load_project(path)
    assert words in str(info.value) and str(path) in str(info.value)


def test_damaged_file_is_not_overwritten(tmp_path):
    path = tmp_path / "bad.georig.json"
    path.write_bytes(b"\x00\xffgarbage")
    with pytest.raises(GeorigInputError, match="refusing to overwrite"):
        save_project(Project(), path)
    assert path.read_bytes() == b"\x00\xffgarbage"


def test_every_edit_undoes_and_redoes():
    project = Project()
    topics = []
    project.subscribe(topics.append)
    history = EditHistory(project)
    history.push(SetMark(Mark("a.jpg", "G1", 1.0, 2.0)))
    history.push(SetMark(Mark("a.jpg", "G1", 5.0, 6.0)))  # a move
    assert project.find_mark("a.jpg", "G1").u == 5.0
    history.undo()
    assert project.find_mark("a.jpg", "G1").u == 1.0
    history.push(DeleteMark("a.jpg", "G1"))
    assert project.find_mark("a.jpg", "G1") is None
    history.undo()
    assert project.find_mark("a.jpg", "G1") == Mark("a.jpg", "G1", 1.0, 2.0)
    history.push(SetViewExcluded("frame 7", True))
    assert project.calibration.excluded_views == ["frame 7"]
    history.undo()
    assert project.calibration.excluded_views == []
    history.redo()
    assert project.calibration.excluded_views == ["frame 7"]
    history.push(SetSetting("export", "fps", 10.0))
    assert project.export.fps == 10.0
    history.undo()
    assert project.export.fps == 5.0
    assert "marks" in topics and "calibration.excluded_views" in topics and "export.fps" in topics
    with pytest.raises(KeyError):
        project.set_setting("export", "no_such_setting", 1)


_json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=12), children, max_size=5),
    max_leaves=25)
_keys = st.sampled_from(["calibration", "control_points", "trajectory", "export", "rig", "name", "marks", "fps",
                         "sources", "images", "path", "gnss_time", "model", "board_cols", "version"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(body=st.dictionaries(_keys, _json_values, max_size=6))
def test_random_documents_raise_only_georig_errors(tmp_path, body):
    body = {"format": "georig-project", "version": 1, **{k: v for k, v in body.items() if k != "version"}}
    path = tmp_path / "random.georig.json"
    path.write_text(json.dumps(body))
    try:
        load_project(path)
    except GeorigInputError:
        pass


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(min_value=0, max_value=4000), flip=st.integers(min_value=0, max_value=4000),
       byte=st.integers(min_value=0, max_value=255))
def test_mutated_files_raise_only_georig_errors(tmp_path, cut, flip, byte):
    source = tmp_path / "good.georig.json"
    if not source.exists():
        save_project(_sample_project(tmp_path), source)
    data = bytearray(source.read_bytes())
    if data:
        data[flip % len(data)] = byte
    path = tmp_path / "mutated.georig.json"
    path.write_bytes(bytes(data[: max(1, cut % (len(data) + 1))]))
    try:
        project = load_project(path)
    except GeorigInputError:
        return
    assert all(math.isfinite(m.u) and math.isfinite(m.v) for m in project.control_points.marks)
