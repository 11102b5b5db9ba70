"""The paper's experiments, each a `labyrinth experiment NAME` command that writes its table,
summary and figures.

`cli_learning` owns the `experiment` parser. Another feature adds its experiment from its own
`add_commands(sub)` (before or after cli_learning's), the way `bench` subcommands are added:

    from .experiments import add_experiment_command

    def add_commands(sub):
        add_experiment_command("practice", "learning from practice", run_practice, configure=add_options)
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass

Func = Callable[[argparse.Namespace], int]
Configure = Callable[[argparse.ArgumentParser], None]


@dataclass(frozen=True)
class _Experiment:
    name: str
    help: str
    description: str
    func: Func
    configure: Configure | None


_REGISTRY: dict[str, _Experiment] = {}
_current: dict[str, object] = {"sub": None, "added": set()}


def add_experiment_command(name: str, help: str, func: Func, configure: Configure | None = None,
                           description: str = "") -> None:
    """Register `labyrinth experiment NAME`: `configure(parser)` adds its options, `func(args)` runs it."""
    _REGISTRY[name] = _Experiment(name, help, description or help, func, configure)
    sub = _current["sub"]
    if sub is not None and name not in _current["added"]:
        _add_parser(sub, _REGISTRY[name])


def _add_parser(sub: argparse._SubParsersAction, exp: _Experiment) -> None:
    p = sub.add_parser(exp.name, help=exp.help, description=exp.description)
    if exp.configure:
        exp.configure(p)
    p.set_defaults(func=exp.func)
    _current["added"].add(exp.name)


def add_experiment_parser(sub: argparse._SubParsersAction) -> None:
    """The `experiment` command with every registered experiment (called once, by cli_learning)."""
    p = sub.add_parser("experiment", help="run one of the paper's experiments",
                       description="Run one of the paper's experiments; each writes a results table, "
                                   "summary.json and its figures into --out.")
    esub = p.add_subparsers(dest="experiment", metavar="EXPERIMENT")
    esub.required = True
    _current["sub"], _current["added"] = esub, set()
    for exp in list(_REGISTRY.values()):
        _add_parser(esub, exp)
