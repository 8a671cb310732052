"""Contracts between the core's packages (import-linter style, checked on the source): each layer imports only
what it may, so a change in one cannot leak into another."""
import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

# (package, forbidden imports, why)
CONTRACTS = [
    ("core/trajectory", ("core.tesla", "core.telemetry"),
     "GNSS readers do not know video telemetry (core.trajectory_input joins them)"),
    ("core/measure", ("core.pose",), "point measurement reads marks and frames (core.records), not pose internals"),
    ("core/records", ("core.pose", "core.measure", "core.export", "core.workflows"),
     "the file formats are the lowest layer"),
    ("core", ("app", "PySide6", "pyqtgraph", "shiboken6"), "the core is headless"),
    ("core", ("cli",), "the core does not call its shells"),
    ("cli/commands", ("app",), "commands reach the app only through cli/commands/gui.py"),
]
ALLOWED = {("cli/commands", "app"): {"cli/commands/gui.py"}}


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names


def test_package_contracts_hold():
    broken = []
    for package, forbidden, why in CONTRACTS:
        allowed = set().union(*(ALLOWED.get((package, f), set()) for f in forbidden))
        for path in sorted((REPO / package).rglob("*.py")):
            relative = str(path.relative_to(REPO))
            if relative in allowed:
                continue
            for name in _imports(path):
                if any(name == f or name.startswith(f + ".") for f in forbidden):
                    broken.append(f"{relative} imports {name} ({why})")
    assert not broken, "\n".join(broken)
