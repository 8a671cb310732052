"""`georig marks propagate` as a user runs it: the output file, the summary, and bad input."""
from __future__ import annotations

import csv

import pytest

from cli.main import main


def _args(exported, out, *extra):
    drive = exported.drive
    return ["marks", "propagate", "--frames", str(exported.frames_csv), "--calib", str(drive.calibration),
            "--marks", str(exported.seeds_csv), "-o", str(out), *extra]


def test_propagate_with_gcps_writes_scored_marks(exported, tmp_path, capsys):
    out = tmp_path / "marks.csv"
    assert main(_args(exported, out, "--gcps", str(exported.drive.gcps_csv))) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-1].startswith("marks propagate: ") and "accepted" in lines[-1] and "prediction error" in lines[-1]
    with out.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0])[:6] == ["image", "id", "u", "v", "score", "status"]
    assert {r["status"] for r in rows} <= {"accepted", "needs_review", "rejected"}
    assert sum(r["status"] == "accepted" for r in rows) >= 30


def test_propagate_tracks_through_the_video_and_feeds_measure(exported, tmp_path, capsys):
    out = tmp_path / "tracked.csv"
    assert main(_args(exported, out, "--video", str(exported.drive.video))) == 0
    points = tmp_path / "points.csv"
    assert main(["measure", "--frames", str(exported.frames_csv), "--calib", str(exported.drive.calibration),
                 "--marks", str(out), "-o", str(points)]) == 0
    with points.open(encoding="utf-8") as handle:
        measured = {row["id"]: row for row in csv.DictReader(handle)}
    assert set(measured) == {s.point_id for s in exported.seeds}


@pytest.mark.parametrize("case", ["missing_frames", "seed_not_exported", "output_is_input", "bad_calibration"])
def test_bad_input_is_one_line_and_exit_2(exported, tmp_path, capsys, case):
    out = tmp_path / "out.csv"
    out.write_text("kept\n", encoding="utf-8")
    args = _args(exported, out)
    if case == "missing_frames":
        args[args.index("--frames") + 1] = str(tmp_path / "nope.csv")
        named = "nope.csv"
    elif case == "seed_not_exported":
        seeds = tmp_path / "seeds.csv"
        seeds.write_text("image,id,u,v\nfront_999999.jpg,X1,10,10\n", encoding="utf-8")
        args[args.index("--marks") + 1] = str(seeds)
        named = "seeds.csv:2"
    elif case == "output_is_input":
        before = exported.seeds_csv.read_bytes()
        args[args.index("-o") + 1] = str(exported.seeds_csv)
        named = exported.seeds_csv.name
    else:
        args[args.index("--calib") + 1] = str(exported.drive.gcps_csv)
        named = "gcps.csv"
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0]
    if case == "output_is_input":
        assert exported.seeds_csv.read_bytes() == before
    else:
        assert out.read_text(encoding="utf-8") == "kept\n"
