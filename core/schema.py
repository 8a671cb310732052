"""The shape of Georig's JSON files, checked when they are read: an unknown or misspelt key is an error naming the
key and the closest valid one (`lever_arm` -> `lever_arm_m`), a number must be finite and in range, a list must
have its length. `core.fileio.read_json(path, ..., schema=...)` applies a schema; each format module declares its
own (`core.rig.RIG_SCHEMA`, `core.camera.model.CALIBRATION_SCHEMA`, ...).

Hand-written rather than jsonschema: the files have a few dozen keys, and what the user needs (the closest
valid key, the line of the key in the file, numbers shown at a readable precision) is the part a generic
validator does not give.
"""
from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from core.checks import show
from core.errors import GeorigInputError


@dataclass(frozen=True)
class Spec:
    """One value: `kind` is number, integer, string, boolean, list, object or any.

    Objects: `keys` is the closed set of known keys (None: any key, e.g. free-form blocks). Lists: `items` and
    an exact `length`. Numbers: finite unless `allow_nan` (NaN/None mean "unknown" where Georig writes them),
    within [`low`, `high`]. `nullable`: JSON null is accepted.
    """

    kind: str = "any"
    keys: dict[str, "Spec"] | None = None
    items: "Spec | None" = None
    length: int | None = None
    low: float | None = None
    high: float | None = None
    allow_nan: bool = False
    nullable: bool = False
    required: tuple[str, ...] = field(default_factory=tuple)
    choices: tuple[str, ...] | None = None  # strings: the valid values


ANY = Spec()


def number(low: float | None = None, high: float | None = None, allow_nan: bool = False,
           nullable: bool = False) -> Spec:
    return Spec("number", low=low, high=high, allow_nan=allow_nan, nullable=nullable or allow_nan)


def integer(low: float | None = None, high: float | None = None, nullable: bool = False) -> Spec:
    return Spec("integer", low=low, high=high, nullable=nullable)


def string(nullable: bool = True) -> Spec:
    return Spec("string", nullable=nullable)


def choice(*values: str, nullable: bool = False) -> Spec:
    """Text that must be one of `values` (a slip names the closest)."""
    return Spec("string", nullable=nullable, choices=tuple(values))


def boolean(nullable: bool = False) -> Spec:
    return Spec("boolean", nullable=nullable)


def array(items: Spec = ANY, length: int | None = None, nullable: bool = False) -> Spec:
    return Spec("list", items=items, length=length, nullable=nullable)


def obj(keys: dict[str, Spec] | None = None, required: tuple[str, ...] = (), nullable: bool = False) -> Spec:
    return Spec("object", keys=keys, required=required, nullable=nullable)


def validate(document, spec: Spec, path: str | Path | None = None, text: str | None = None) -> None:
    """Raise `GeorigInputError` (naming `path`, the key and its line in `text`) where `document` breaks `spec`."""
    _check(document, spec, "", _Where(path, text))


@dataclass
class _Where:
    path: str | Path | None
    text: str | None

    def fail(self, key_path: str, message: str, key: str | None = None):
        line = _line_of(self.text, key) if key else None
        where = f"{key_path}: " if key_path else ""
        raise GeorigInputError(f"{where}{message}", self.path, line=line)


def _line_of(text: str | None, key: str) -> int | None:
    """1-based line of the first `"key":` in the file's text (the JSON parser keeps no positions)."""
    if not text:
        return None
    match = re.search(r'"' + re.escape(key) + r'"\s*:', text)
    return text.count("\n", 0, match.start()) + 1 if match else None


def _last_key(key_path: str) -> str | None:
    match = re.search(r"([^.\[\]]+)(?:\[\d+\])*$", key_path)
    return match.group(1) if match else None


def _join(base: str, key: str) -> str:
    return f"{base}.{key}" if base else key


def _check(value, spec: Spec, key_path: str, where: _Where) -> None:
    key = _last_key(key_path)
    if value is None:
        if spec.nullable or spec.kind == "any":
            return
        where.fail(key_path, f"must be {_kind_words(spec)}, not null", key)
    if spec.kind == "any":
        return
    if spec.kind in ("number", "integer"):
        _check_number(value, spec, key_path, where, key)
    elif spec.kind == "string":
        if not isinstance(value, str):
            where.fail(key_path, f"must be text, not {_json_type(value)}", key)
        if spec.choices is not None and value not in spec.choices:
            close = difflib.get_close_matches(value, list(spec.choices), n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            where.fail(key_path, f"{value[:40]!r} is not one of {', '.join(spec.choices)}{hint}", key)
    elif spec.kind == "boolean":
        if not isinstance(value, bool):
            where.fail(key_path, f"must be true or false, not {_json_type(value)}", key)
    elif spec.kind == "list":
        if not isinstance(value, list):
            where.fail(key_path, f"must be a list, not {_json_type(value)}", key)
        if spec.length is not None and len(value) != spec.length:
            where.fail(key_path, f"must have {spec.length} values, not {len(value)}", key)
        for index, item in enumerate(value):
            _check(item, spec.items or ANY, f"{key_path}[{index}]", where)
    elif spec.kind == "object":
        if not isinstance(value, dict):
            where.fail(key_path, f"must be an object, not {_json_type(value)}", key)
        if spec.keys is not None:  # unknown keys first: a misspelt required key is named as the slip it is
            for name in value:
                if name not in spec.keys:
                    where.fail(_join(key_path, name), unknown_key_message(name, spec.keys), name)
        for name in spec.required:
            if name not in value:
                where.fail(key_path, f"the key {name!r} is missing", key)
        if spec.keys is None:
            return
        for name, item in value.items():
            _check(item, spec.keys[name], _join(key_path, name), where)


def unknown_key_message(name: str, known) -> str:
    """'unknown key; did you mean 'lever_arm_m'?' (difflib's closest match), or the list of valid keys."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    if close:
        return f"unknown key {name!r}; did you mean {close[0]!r}?"
    return f"unknown key {name!r} (valid keys: {', '.join(sorted(known))})"


def _check_number(value, spec: Spec, key_path: str, where: _Where, key: str | None) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        where.fail(key_path, f"must be {_kind_words(spec)}, not {_json_type(value)}", key)
    if spec.kind == "integer" and not (isinstance(value, int) or float(value).is_integer()):
        where.fail(key_path, f"must be a whole number, not {show(value)}", key)
    if not math.isfinite(value):
        if math.isnan(value) and spec.allow_nan:
            return
        where.fail(key_path, f"must be a finite number, not {show(value)}", key)
    if (spec.low is not None and value < spec.low) or (spec.high is not None and value > spec.high):
        bounds = " and ".join(b for b in (f"at least {show(spec.low)}" if spec.low is not None else "",
                                          f"at most {show(spec.high)}" if spec.high is not None else "") if b)
        where.fail(key_path, f"must be {bounds}, not {show(value)}", key)


def _kind_words(spec: Spec) -> str:
    return {"number": "a number", "integer": "a whole number", "string": "text", "boolean": "true or false",
            "list": "a list", "object": "an object"}.get(spec.kind, "a value")


def _json_type(value) -> str:
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, (int, float)):
        return f"the number {show(value)}"
    if isinstance(value, str):
        return f"the text {value[:40]!r}"
    return {list: "a list", dict: "an object"}.get(type(value), type(value).__name__)
