"""Random and mutated GCP, marks and frames.csv files never raise anything but GeorigInputError."""
from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import GeorigInputError
from core.records.frames_csv import index_by_image, read_frames_csv
from core.pose.gcps import read_gcps
from core.records.marks import group_by_image, read_marks
from core.pose.rig_solve import collect_observations

GOOD = {
    read_gcps: "id,easting,northing,height\nA,330000.1,4430000.2,221.3\nB,330010,4430005,222\n",
    read_marks: "image,id,u,v\na.jpg,A,10.5,20.25\na.jpg,B,30,40\n",
    read_frames_csv: "image,camera,utc\na.jpg,front,2026-05-01T14:03:07.200Z\nb.jpg,front,2026-05-01T14:03:07.400Z\n",
}


def _mutate(text: str, data) -> str:
    chars = list(text)
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        pos = data.draw(st.integers(0, max(len(chars) - 1, 0)))
        if op == "delete" and chars:
            del chars[pos]
        elif op == "insert":
            chars.insert(pos, data.draw(st.sampled_from(list(',\n"x9.-#\x00é e'))))
        elif chars:
            chars[pos] = data.draw(st.sampled_from(list(',\n"x9.-\x00 nan inf')))
    return "".join(chars)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_files_raise_only_input_errors(tmp_path, data):
    reader = data.draw(st.sampled_from(list(GOOD)))
    path = tmp_path / "input.csv"
    path.write_text(_mutate(GOOD[reader], data), encoding="utf-8")
    try:
        result = reader(path)
    except GeorigInputError as exc:
        assert str(exc).startswith(str(path))
        return
    if reader is read_gcps:
        assert all(all(math.isfinite(v) for v in xyz) for xyz in result.points.values())
    elif reader is read_marks:
        assert all(math.isfinite(m.u) and math.isfinite(m.v) for m in result)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=st.binary(max_size=300))
def test_binary_garbage_raises_input_errors(tmp_path, raw):
    path = tmp_path / "garbage.csv"
    path.write_bytes(raw)
    for reader in GOOD:
        try:
            reader(path)
        except GeorigInputError as exc:  # the expected outcome; any other exception fails the test
            assert str(exc).startswith(str(path))


def test_rig_marks_naming_unknown_gcps_are_named_in_a_warning(tmp_path):
    (tmp_path / "f.csv").write_text(GOOD[read_frames_csv])
    (tmp_path / "m.csv").write_text("image,id,u,v\na.jpg,A,1,2\na.jpg,ZZ-404,3,4\nc.jpg,A,1,1\n")
    frames = index_by_image(read_frames_csv(tmp_path / "f.csv"))
    observations, warnings = collect_observations(frames, group_by_image(read_marks(tmp_path / "m.csv")),
                                                  {"A": (330000.0, 4430000.0, 220.0)})
    assert any("ZZ-404" in w for w in warnings)
    assert any("c.jpg" in w and "not in frames.csv" in w for w in warnings)
    assert observations["front"].ids == ["A"]
