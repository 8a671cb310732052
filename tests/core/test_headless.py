"""`pip install georig` without Qt: the core and the CLI work, `georig gui` says in one line how to get the app."""
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
QT = ("PySide6", "shiboken6", "pyqtgraph")

BLOCK_QT = f"""
import sys
class BlockQt:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {QT!r}:
            raise ImportError('Qt is not installed here: ' + name)
sys.meta_path.insert(0, BlockQt())
sys.path.insert(0, {str(REPO)!r})
"""


def _georig(*args: str) -> subprocess.CompletedProcess:
    script = BLOCK_QT + f"import cli.main\nsys.exit(cli.main.main({list(args)!r}))\n"
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)


def test_cli_works_without_qt(tmp_path):
    csv = tmp_path / "track.csv"
    csv.write_text("utc,lat,lon,height_m\n" + "".join(
        f"2026-05-01T12:00:{k:02d}.000Z,40.0{k:03d},-83.0,220.0\n" for k in range(20)))
    result = _georig("trajectory", str(csv), "--csv", str(tmp_path / "out.csv"))
    assert result.returncode == 0, result.stderr
    assert "trajectory: 20 epochs" in result.stdout
    assert (tmp_path / "out.csv").read_text().count("\n") == 21
    assert _georig("--help").returncode == 0


def test_gui_without_qt_says_how_to_install_it():
    result = _georig("gui")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'georig[gui]'" in lines[0]


def test_workflows_and_commands_import_without_qt():
    script = BLOCK_QT + """
import importlib, pkgutil
import cli.commands, core.workflows
names = [info.name for package in (cli.commands, core.workflows)
         for info in pkgutil.walk_packages(package.__path__, package.__name__ + '.')]
for name in names:
    importlib.import_module(name)
print(len(names))
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout) >= 20


def test_pyproject_keeps_qt_in_the_gui_extra():
    import tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert not [d for d in project["dependencies"] if d.split(">")[0].split("=")[0].strip() in
                ("PySide6", "PySide6-Essentials", "pyqtgraph")]
    gui = " ".join(project["optional-dependencies"]["gui"])
    assert "PySide6" in gui and "pyqtgraph" in gui
