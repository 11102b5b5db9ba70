"""No import circle among the modules of labyrinth_core or of the app.

The graph has an arrow from a module to every module of its own tree it imports: at module level,
under `if TYPE_CHECKING:` and inside functions alike (deferring an import hides a circle from
Python, not from the design). `from pkg import name` points at `pkg.name` when that is a module and
at the package (its `__init__`) when `name` is defined there, its own package included. Importing a
module also points at the packages it is in, whose `__init__` runs first, but not at the importer's
own packages: Python has those half-initialised already when it gets there.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREES = ("labyrinth_core", "app")


def modules(root: Path, trees: tuple[str, ...]) -> dict[str, Path]:
    """Dotted name -> file of every module in the packages `trees` under `root`."""
    out = {}
    for tree in trees:
        for path in sorted((root / tree).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _import_nodes(tree: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node


def imported(module: str, path: Path, known: Mapping[str, Path]) -> set[str]:
    """The modules of `known` that `module` imports."""
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    for node in _import_nodes(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
            found |= {name for name in names if name in known}
            continue
        if node.level:
            base = module.split(".") if is_package else module.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            target = ".".join([*base, *([node.module] if node.module else [])])
        else:
            target = node.module or ""
        for alias in node.names:
            sub = f"{target}.{alias.name}"
            found.add(sub if sub in known else target)  # a submodule, or a name from the package's __init__
    # the packages of what it imports run first, except its own (half-initialised by then)
    parents = {".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 1)}
    found |= {".".join(t.split(".")[:i]) for t in found for i in range(1, t.count(".") + 1)} - parents
    return {t for t in found if t in known and t != module}


def import_graph(root: Path, trees: tuple[str, ...]) -> dict[str, set[str]]:
    known = modules(root, trees)
    return {m: imported(m, p, known) for m, p in known.items()}


def cycles(graph: Mapping[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, targets = work[-1]
            step = next(targets, None)
            if step is not None:
                if step not in index:
                    index[step] = low[step] = len(index)
                    stack.append(step)
                    on_stack.add(step)
                    work.append((step, iter(sorted(graph[step]))))
                elif step in on_stack:
                    low[node] = min(low[node], index[step])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(frozenset(component))
    return found


def test_no_import_circle_in_the_library_or_the_app() -> None:
    found = cycles(import_graph(ROOT, TREES))
    assert not found, f"import circles: {[sorted(c) for c in found]}"


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


@pytest.mark.parametrize(
    "files,circle",
    [
        (  # module level, relative
            {"pkg/a.py": "from .b import f\n", "pkg/b.py": "from .a import g\n"},
            {"pkg.a", "pkg.b"},
        ),
        (  # one side under TYPE_CHECKING, the other inside a function, absolute
            {
                "pkg/a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.b import B\n",
                "pkg/b.py": "def f():\n    import pkg.a\n",
            },
            {"pkg.a", "pkg.b"},
        ),
        (  # a name from a package's __init__, which imports the module back
            {"pkg/sub/__init__.py": "from .c import C\nX = 1\n", "pkg/sub/c.py": "from . import X\n"},
            {"pkg.sub", "pkg.sub.c"},
        ),
        (  # three modules round
            {"pkg/a.py": "from . import b\n", "pkg/b.py": "from pkg import c\n", "pkg/c.py": "from .a import x\n"},
            {"pkg.a", "pkg.b", "pkg.c"},
        ),
    ],
)
def test_the_detector_finds_a_made_circle(tmp_path: Path, files: dict[str, str], circle: set[str]) -> None:
    _write(tmp_path, {"pkg/__init__.py": "", **files})
    assert cycles(import_graph(tmp_path, ("pkg",))) == [frozenset(circle)]


def test_the_detector_passes_a_tree_without_circles(tmp_path: Path) -> None:
    """A package's __init__ importing its modules, which import a sibling submodule (not the
    __init__'s names): no circle."""
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "from .a import f\nfrom .b import g\n",
            "pkg/a.py": "from .b import g\nfrom pkg.errors import E\nimport numpy\n",
            "pkg/b.py": "from . import errors\n",
            "pkg/errors.py": "class E(Exception): ...\n",
        },
    )
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.a"] == {"pkg.b", "pkg.errors"} and graph["pkg.b"] == {"pkg.errors"}
    assert cycles(graph) == []
