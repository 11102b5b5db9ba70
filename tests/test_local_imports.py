"""Imports sit at the top of their module; one inside a function is for a heavy or optional
dependency only (Ray, matplotlib, playwright, gymnasium, modules whose import compiles or loads
numba kernels, viser and scipy.signal where the CLI's --help must stay fast), and says why on
its line: `# lazy: <reason>`.
"""

from __future__ import annotations

import ast
import io
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREES = ("labyrinth_core", "app")


def local_imports(source: str) -> list[tuple[int, int]]:
    """(first line, last line) of every import statement inside a function (or a lambda)."""
    found: list[tuple[int, int]] = []

    def walk(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                walk(child, True)
            elif isinstance(child, (ast.Import, ast.ImportFrom)) and in_function:
                found.append((child.lineno, child.end_lineno or child.lineno))
            else:
                walk(child, in_function)

    walk(ast.parse(source), False)
    return found


def comments(source: str) -> dict[int, str]:
    """Line number -> the comment on that line (real comments, not text in strings)."""
    tokens = tokenize.generate_tokens(io.StringIO(source).readline)
    return {t.start[0]: t.string for t in tokens if t.type == tokenize.COMMENT}


def unexplained(source: str) -> list[int]:
    """The first lines of the function-local imports with no `# lazy: <reason>` on any of their lines."""
    said = comments(source)
    bad = []
    for first, last in local_imports(source):
        reasons = [
            said[n].partition("# lazy:")[2].strip() for n in range(first, last + 1) if "# lazy:" in said.get(n, "")
        ]
        if not any(reasons):
            bad.append(first)
    return bad


def _files() -> list[Path]:
    return [path for tree in TREES for path in sorted((ROOT / tree).rglob("*.py"))]


@pytest.mark.parametrize("path", _files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_function_local_import_says_why(path: Path) -> None:
    lines = unexplained(path.read_text())
    assert not lines, (
        f"{path.relative_to(ROOT)}: function-local import on line(s) {lines} without `# lazy: <reason>`; "
        "move it to the top unless it is a heavy or optional dependency"
    )


def test_the_check_tells_explained_from_unexplained_imports() -> None:
    source = """
import os


def heavy():
    import ray  # lazy: optional, slow to import
    from matplotlib import (  # lazy: matplotlib, only for pictures
        pyplot,
    )


def plain():
    import json
    from .sibling import x  # a comment, but no reason
    text = "import csv  # lazy: inside a string, not a comment"


def empty_reason():
    import csv  # lazy:


f = lambda: __import__("x")
g = lambda: [0 for _ in ()]


class A:
    import re  # a class body runs at import, as the module does

    def method(self):
        import sys
"""
    assert [first for first, _ in local_imports(source)] == [6, 7, 13, 14, 19, 30]
    assert unexplained(source) == [13, 14, 19, 30]
