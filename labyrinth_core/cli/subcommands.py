"""Command groups (`labyrinth bench ...`, `labyrinth experiment ...`) that other modules extend.

A feature module registers its subcommand from its own `add_commands(sub)`, before or after
the group's parser is built: registration order and CLI module order do not matter.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

Func = Callable[[argparse.Namespace], int]
Configure = Callable[[argparse.ArgumentParser], None]


@dataclass(frozen=True)
class _Subcommand:
    name: str
    help: str
    func: Func
    configure: Configure | None
    description: str


class SubcommandGroup:
    def __init__(self, name: str, help: str, description: str, dest: str, metavar: str) -> None:
        self.name, self.help, self.description, self.dest, self.metavar = name, help, description, dest, metavar
        self._registry: dict[str, _Subcommand] = {}
        self._sub: argparse._SubParsersAction | None = None  # the group's parser, once built
        self._added: set[str] = set()

    def add(
        self, name: str, help: str, func: Func, configure: Configure | None = None, description: str | None = None
    ) -> None:
        """Register `labyrinth GROUP NAME`: `configure(parser)` adds its options, `func(args)` runs it.

        `help` is the one-line summary in the group's `--help`; `description` (default: help)
        heads `labyrinth GROUP NAME --help`.
        """
        self._registry[name] = _Subcommand(name, help, func, configure, description or help)
        if self._sub is not None and name not in self._added:  # the group's parser is already built
            self._add_parser(self._registry[name])

    def build(self, sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
        """Add the group's parser with every subcommand registered so far (later ones join it)."""
        p = sub.add_parser(self.name, help=self.help, description=self.description)
        gsub = p.add_subparsers(dest=self.dest, metavar=self.metavar)
        gsub.required = True
        self._sub, self._added = gsub, set()
        for cmd in list(self._registry.values()):
            self._add_parser(cmd)
        return p

    def _add_parser(self, cmd: _Subcommand) -> None:
        assert self._sub is not None
        p = self._sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        if cmd.configure:
            cmd.configure(p)
        p.set_defaults(func=cmd.func)
        self._added.add(cmd.name)
