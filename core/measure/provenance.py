"""What measured points came from, to tell when they are stale: the rig file and the export's `frames.csv`
(the camera poses the rays were cast from), each by its content's SHA-256 (a re-export or a rig edit that
writes the same bytes leaves them current; any other change makes them stale).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path


def _digest(path: Path | None) -> str:
    if path is None:
        return ""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return "missing"


@dataclass(frozen=True)
class Provenance:
    rig: Path | None
    rig_sha256: str
    frames_csv: Path | None
    frames_sha256: str

    @classmethod
    def of(cls, rig: Path | None, frames_csv: Path | None) -> "Provenance":
        return cls(rig, _digest(rig), frames_csv, _digest(frames_csv))


def stale_reasons(measured: Provenance, now: Provenance) -> list[str]:
    """Why points measured under `measured` no longer match `now` (empty: they are current)."""
    reasons = []
    if measured.rig != now.rig:
        reasons.append(f"the project's rig is now {now.rig.name if now.rig else 'none'} (the points were measured "
                       f"with {measured.rig.name if measured.rig else 'none'})")
    elif measured.rig_sha256 != now.rig_sha256:
        reasons.append(f"the rig {now.rig.name if now.rig else ''} was edited since the points were measured")
    if measured.frames_csv != now.frames_csv or measured.frames_sha256 != now.frames_sha256:
        reasons.append("the export the marked frames come from was written again (its frames.csv changed): "
                       "its poses differ from those the rays were cast from")
    return reasons
