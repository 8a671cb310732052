"""core.fileio.guards on its own: any spelling of an input's path (relative, `./`, `//`, `..`, symlinks to it or
to its folder, hard links) is the input; other paths beside it are not; and the staging folder appears whole or
not at all."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import GeorigOutputError
from core.fileio.guards import FOLDER, Output, check_outputs
from core.fileio.staging import StagedFolder


@pytest.fixture
def tree(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    (data / "run.pos").write_text("epochs\n")
    (tmp_path / "alias").symlink_to(data, target_is_directory=True)
    (tmp_path / "link.pos").symlink_to(data / "run.pos")
    os.link(data / "run.pos", tmp_path / "hard.pos")
    return tmp_path


SPELLINGS = st.sampled_from(["data", "alias", "data/../data", "alias/.", "./data", "alias/../data"])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(folder=SPELLINGS, slashes=st.integers(1, 3), relative=st.booleans())
def test_every_spelling_of_an_input_is_refused(tree, folder, slashes, relative, monkeypatch):
    monkeypatch.chdir(tree)
    name = f"{folder}{'/' * slashes}run.pos"
    out = Path(name) if relative else tree / name
    with pytest.raises(GeorigOutputError, match="names an input"):
        check_outputs([tree / "data" / "run.pos"], [Output(out)])


@pytest.mark.parametrize("name", ["link.pos", "hard.pos"])
def test_links_to_an_input_are_the_input(tree, name):
    with pytest.raises(GeorigOutputError, match="names an input"):
        check_outputs([tree / "data" / "run.pos"], [Output(tree / name)])


def test_a_new_file_beside_an_input_is_fine(tree):
    check_outputs([tree / "data" / "run.pos"], [Output(tree / "data" / "run.csv"), Output(tree / "out", FOLDER)])


def test_an_output_folder_that_is_a_link_to_the_inputs_folder_is_refused(tree):
    with pytest.raises(GeorigOutputError, match="holds an input"):
        check_outputs([tree / "data" / "run.pos"], [Output(tree / "alias", FOLDER)])


def test_the_staging_folder_appears_whole_or_not_at_all(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with StagedFolder(target) as stage:
            (stage.path / "new.txt").write_text("new")
            raise RuntimeError("bad luck")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"] and [p.name for p in target.iterdir()] == ["old.txt"]
    with StagedFolder(target) as stage:
        (stage.path / "new.txt").write_text("new")
        (stage.path / "old.txt").write_text("replaced")
        stage.commit()
    assert {p.name: p.read_text() for p in target.iterdir()} == {"new.txt": "new", "old.txt": "replaced"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
