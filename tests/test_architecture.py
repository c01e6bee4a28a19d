"""The package's shape: no import circles (counting imports inside functions), no module over 500
lines (no CLI module over 300), every command's ``--help``, and the deprecated aliases of moved modules
warn and resolve to their new places."""

import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import grimp
import pytest

from delta_gym.cli import build_parser

PACKAGE = Path(__file__).resolve().parents[1] / "delta_gym"
#: old path -> new path of every module that moved (the old one is a deprecated alias).
MOVED = {
    "delta_gym.device.servo": "delta_gym.firmware.servo",
    "delta_gym.device.observer": "delta_gym.firmware.observer",
    "delta_gym.device.gate": "delta_gym.firmware.gate",
    "delta_gym.device.safety": "delta_gym.firmware.safety",
    "delta_gym.device.dynamics_law": "delta_gym.firmware.dynamics_law",
    "delta_gym.device.calibration": "delta_gym.firmware.calibration",
    "delta_gym.device.identification": "delta_gym.firmware.identification",
    "delta_gym.device.validation": "delta_gym.checks.validation",
    "delta_gym.device.comparison": "delta_gym.checks.comparison",
    "delta_gym.device.mujoco_model": "delta_gym.checks.mujoco_model",
    "delta_gym.cli_args": "delta_gym.cli.args",
}


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    # Imports inside functions count, and so do those under ``if TYPE_CHECKING:``.
    return grimp.build_graph("delta_gym")


def _cycle(graph: grimp.ImportGraph) -> list[str] | None:
    """One import circle between the package's modules, or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in sorted(graph.modules):
        if root in state:
            continue
        path = [root]
        todo = [iter(sorted(graph.find_modules_directly_imported_by(root)))]
        state[root] = 1
        while todo:
            nxt = next(todo[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                todo.pop()
            elif state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                todo.append(iter(sorted(graph.find_modules_directly_imported_by(nxt))))
    return None


def test_no_import_circles(graph):
    assert _cycle(graph) is None, " -> ".join(_cycle(graph) or [])


def test_the_circle_search_finds_a_circle():
    g = grimp.ImportGraph()
    for name in ("a", "a.x", "a.y", "a.z"):
        g.add_module(name)
    g.add_import(importer="a.x", imported="a.y")
    g.add_import(importer="a.y", imported="a.z")
    assert _cycle(g) is None
    g.add_import(importer="a.z", imported="a.x")
    assert _cycle(g) == ["a.x", "a.y", "a.z", "a.x"]


def test_nothing_in_the_package_imports_a_deprecated_alias(graph):
    for old in MOVED:
        assert graph.find_modules_that_directly_import(old) == set(), old


def _line_counts(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(PACKAGE)): len(p.read_text().splitlines()) for p in folder.rglob("*.py")}


def test_no_module_is_over_500_lines():
    assert {name: n for name, n in _line_counts(PACKAGE).items() if n > 500} == {}


def test_no_cli_module_is_over_300_lines():
    assert {name: n for name, n in _line_counts(PACKAGE / "cli").items() if n > 300} == {}


@pytest.mark.parametrize("command", [None, *build_parser().commands])
def test_every_commands_help_exits_0(command, capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(["--help"] if command is None else [command, "--help"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.startswith("usage: delta-gym")


def test_the_command_runs_as_a_module():
    done = subprocess.run([sys.executable, "-m", "delta_gym.cli", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.startswith("usage: delta-gym")


@pytest.mark.parametrize("old", sorted(MOVED))
def test_a_deprecated_alias_warns_and_resolves_to_the_new_place(old):
    new = importlib.import_module(MOVED[old])
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=MOVED[old].replace(".", r"\.")):
        alias = importlib.import_module(old)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in alias.__all__:
            getattr(alias, name)
    public = [n for n in vars(new) if not n.startswith("_")]
    assert all(getattr(alias, n) is getattr(new, n) for n in public if n not in vars(alias))
