"""Every edit a user makes, as a Qt-free command object with `redo` and `undo` (glue's command pattern).

The app wraps each one in a `QUndoCommand`; tests and scripts can use `EditHistory`, the same stack without Qt.
A command records what it needs to undo itself the first time it runs.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from core.project.model import Mark, Project


class EditCommand:
    """One undoable edit of a `Project`. `text` is what Edit > Undo shows."""

    text: str = "edit"

    def redo(self, project: Project) -> None:
        raise NotImplementedError

    def undo(self, project: Project) -> None:
        raise NotImplementedError


@dataclass
class SetMark(EditCommand):
    """Place a new mark or move an existing one (same image, same GCP)."""

    mark: Mark
    previous: Mark | None = field(default=None, init=False)

    @property
    def text(self) -> str:
        return f"mark {self.mark.point_id} in {self.mark.image}"

    def redo(self, project: Project) -> None:
        self.previous = project.find_mark(self.mark.image, self.mark.point_id)
        project.put_mark(self.mark)

    def undo(self, project: Project) -> None:
        if self.previous is None:
            project.remove_mark(self.mark.image, self.mark.point_id)
        else:
            project.put_mark(self.previous)


@dataclass
class DeleteMark(EditCommand):
    image: str
    point_id: str
    removed: Mark | None = field(default=None, init=False)

    @property
    def text(self) -> str:
        return f"delete mark {self.point_id} in {self.image}"

    def redo(self, project: Project) -> None:
        self.removed = project.remove_mark(self.image, self.point_id)

    def undo(self, project: Project) -> None:
        if self.removed is not None:
            project.put_mark(self.removed)


@dataclass
class SetViewExcluded(EditCommand):
    """Exclude a calibration view from the solve, or restore it."""

    source: str
    excluded: bool
    was_excluded: bool = field(default=False, init=False)

    @property
    def text(self) -> str:
        return f"{'exclude' if self.excluded else 'restore'} view {self.source}"

    def redo(self, project: Project) -> None:
        self.was_excluded = self.source in project.calibration.excluded_views
        project.set_view_excluded(self.source, self.excluded)

    def undo(self, project: Project) -> None:
        project.set_view_excluded(self.source, self.was_excluded)


@dataclass
class SetSetting(EditCommand):
    """Change one setting, `section.name` (for example `export.fps`)."""

    section: str
    name: str
    value: object
    previous: object = field(default=None, init=False)

    @property
    def text(self) -> str:
        return f"set {self.section}.{self.name}"

    def redo(self, project: Project) -> None:
        self.previous = project.get_setting(self.section, self.name)
        project.set_setting(self.section, self.name, self.value)

    def undo(self, project: Project) -> None:
        project.set_setting(self.section, self.name, self.previous)


class EditHistory:
    """A plain undo/redo stack over `EditCommand`s, for use without Qt."""

    def __init__(self, project: Project):
        self.project = project
        self._done: list[EditCommand] = []
        self._undone: list[EditCommand] = []

    def push(self, command: EditCommand) -> None:
        command.redo(self.project)
        self._done.append(command)
        self._undone.clear()

    def undo(self) -> None:
        if self._done:
            command = self._done.pop()
            command.undo(self.project)
            self._undone.append(command)

    def redo(self) -> None:
        if self._undone:
            command = self._undone.pop()
            command.redo(self.project)
            self._done.append(command)

    @property
    def can_undo(self) -> bool:
        return bool(self._done)

    @property
    def can_redo(self) -> bool:
        return bool(self._undone)


@dataclass
class ReplaceMarks(EditCommand):
    """Replace the marks of the given images (a marks CSV imported, say); other images keep theirs."""

    marks: list[Mark]
    previous: list[Mark] = field(default_factory=list, init=False)

    @property
    def text(self) -> str:
        return f"import {len(self.marks)} marks"

    def redo(self, project: Project) -> None:
        self.previous = list(project.control_points.marks)
        images = {m.image for m in self.marks}
        project.control_points.marks = [m for m in self.previous if m.image not in images] + list(self.marks)
        project.notify("marks")

    def undo(self, project: Project) -> None:
        project.control_points.marks = list(self.previous)
        project.notify("marks")


@dataclass
class SetRig(EditCommand):
    """Choose the rig file (`rig.json`) the export and the rig solve use."""

    path: object  # Path | None
    previous: object = field(default=None, init=False)
    text = "set the rig"

    def redo(self, project: Project) -> None:
        self.previous = project.rig
        project.rig = self.path
        project.notify("rig")

    def undo(self, project: Project) -> None:
        project.rig = self.previous
        project.notify("rig")
