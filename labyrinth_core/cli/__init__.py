"""The `labyrinth` command line: `main()` and its parser tree (one module per command group)."""

from .main import main

__all__ = ["main"]
