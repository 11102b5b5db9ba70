"""The library's layers point only down, and nothing in it imports the app.

Ranks follow docs/architecture.md: a module may import its own room and the
rooms below it, at module level or inside a function alike. Only `cli.serve` may import `app`
(lazily, when the user asks for the web app).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "labyrinth_core"
RANKS = {
    "errors": 0,
    "files": 0,
    "strict_json": 0,
    "settings_history": 0,
    "npz_bytes": 0,
    "sim": 1,
    "demos": 2,
    "policies": 3,
    "segmentation": 4,
    "learning": 5,
    "experiments": 6,
    "sessions": 7,
    "viz": 8,
    "cli": 9,
}
APP_IMPORTERS = {"labyrinth_core.cli.serve"}


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((".".join(parts), path))
    return out


def _imports(module: str, path: Path) -> list[str]:
    """Absolute names of every module `module` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found.append(target)
            found += [f"{target}.{alias.name}" for alias in node.names]  # `from . import sub`
    return found


def _room(name: str) -> str | None:
    parts = name.split(".")
    if parts[0] != "labyrinth_core" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in RANKS else None


def test_every_room_has_a_rank():
    rooms = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    rooms |= {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert rooms == set(RANKS)


@pytest.mark.parametrize("module,path", _modules(), ids=[m for m, _ in _modules()])
def test_imports_point_only_down(module, path):
    own = _room(module)
    for target in _imports(module, path):
        if target.split(".")[0] == "app":
            assert module in APP_IMPORTERS, f"{module} imports the app ({target})"
            continue
        room = _room(target)
        if own is None or room is None:  # the package root re-exports; third-party imports
            continue
        assert RANKS[room] <= RANKS[own], f"{module} ({own}) imports {target} ({room}), a higher layer"


def test_learning_and_segmentation_load_no_matplotlib():
    code = "import sys, labyrinth_core.learning, labyrinth_core.segmentation; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
