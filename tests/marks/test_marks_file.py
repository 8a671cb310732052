"""The marks file's optional `status` and `sigma_px` columns, and measure weighting each ray by its own sigma."""
from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import GeorigInputError
from core.marks.records import ProposedMark, write_proposed_marks
from core.measure import ErrorModel, measure_points
from core.records.marks import Mark, read_marks


def test_only_accepted_proposals_are_marks(tmp_path):
    path = write_proposed_marks(tmp_path / "m.csv", [
        ProposedMark("a.jpg", "P1", 10.0, 20.0, 0.9, "accepted", 0.2),
        ProposedMark("b.jpg", "P1", 11.0, 21.0, 0.6, "needs_review", 0.3, "weak match"),
        ProposedMark("c.jpg", "P1", math.nan, math.nan, 0.2, "rejected", math.nan, "not found"),
    ])
    marks = read_marks(path)
    assert [(m.image, m.sigma_px) for m in marks] == [("a.jpg", pytest.approx(0.2))]


def test_plain_marks_read_as_before(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("image,id,u,v\na.jpg,P1,1.5,2.5\n", encoding="utf-8")
    (mark,) = read_marks(path)
    assert (mark.u, mark.v) == (1.5, 2.5) and math.isnan(mark.sigma_px)


def test_a_file_of_proposals_none_accepted_says_so(tmp_path):
    path = write_proposed_marks(tmp_path / "m.csv", [ProposedMark("a.jpg", "P1", 1.0, 2.0, 0.5, "needs_review")])
    with pytest.raises(GeorigInputError, match="no accepted marks"):
        read_marks(path)


def test_bad_sigma_names_the_line(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("image,id,u,v,sigma_px\na.jpg,P1,1,2,0.3\na.jpg,P2,1,2,-1\n", encoding="utf-8")
    with pytest.raises(GeorigInputError, match=r"m.csv:3"):
        read_marks(path)


def test_measure_uses_each_marks_own_sigma(exported):
    """A mark's own sigma weighs its ray exactly as the model's sigma would; marks without one take the model's."""
    point = exported.seeds[-1].point_id
    base = []
    for frame in exported.table.frames:
        uv, visible, _ = exported.drive.truth_marks(frame.frame_index)[point]
        if visible:
            base.append((frame.image, uv))
    assert len(base) >= 3

    def cov(marks_sigma, model_sigma):
        marks = [Mark(image, point, float(uv[0]), float(uv[1]), None, marks_sigma) for image, uv in base]
        (measured,) = measure_points(marks, exported.table, exported.camera, ErrorModel(sigma_mark_px=model_sigma))
        return measured.cov

    own = cov(0.4, 5.0)
    assert np.allclose(own, cov(math.nan, 0.4), rtol=1e-9)
    assert np.trace(cov(0.2, 5.0)) < 0.7 * np.trace(own)
