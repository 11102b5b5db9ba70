"""No import circle among a package's modules: each module's imports of its siblings (at module
level or inside a function; `if TYPE_CHECKING:` blocks aside, they never run) form no cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ["labyrinth_core/sessions"]  # issue 26: every package, once the other circles are gone


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """The tree's nodes outside `if TYPE_CHECKING:` blocks."""
    out, todo = [], [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and getattr(child.test, "id", None) == "TYPE_CHECKING":
                todo.extend(child.orelse)
                continue
            todo.append(child)
    return out


def sibling_imports(package: Path) -> dict[str, set[str]]:
    """module name -> the modules of the same package it imports."""
    names = {p.stem for p in package.glob("*.py") if p.stem != "__init__"}
    dotted = ".".join(package.relative_to(ROOT).parts)
    graph: dict[str, set[str]] = {}
    for name in names:
        found: set[str] = set()
        for node in _runtime_nodes(ast.parse((package / f"{name}.py").read_text())):
            if isinstance(node, ast.ImportFrom):
                target = node.module or ""
                if node.level == 1:
                    found |= {target.split(".")[0]} if target else {a.name for a in node.names}
                elif target.startswith(dotted + "."):
                    found.add(target[len(dotted) + 1 :].split(".")[0])
            elif isinstance(node, ast.Import):
                found |= {
                    a.name[len(dotted) + 1 :].split(".")[0] for a in node.names if a.name.startswith(dotted + ".")
                }
        graph[name] = found & names - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return [*path[path.index(m) :], m]
            if m not in state and (cycle := visit(m)):
                return cycle
        state[n] = 2
        path.pop()
        return None

    for n in sorted(graph):
        if n not in state and (cycle := visit(n)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_circle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_circle_within_the_package(package: str):
    graph = sibling_imports(ROOT / package)
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph) or [])


def test_the_session_learners_share_their_world_instead_of_importing_each_other():
    graph = sibling_imports(ROOT / "labyrinth_core/sessions")
    assert graph["learners"] >= {"direct", "world"} and graph["direct"] >= {"world"}
    assert "learners" not in graph["direct"]
