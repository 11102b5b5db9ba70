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

from ..cli.subcommands import Configure, Func, SubcommandGroup

EXPERIMENTS = SubcommandGroup(
    "experiment",
    help="run one of the paper's experiments",
    description="Run one of the paper's experiments; each writes a results table, summary.json and its figures into --out.",
    dest="experiment",
    metavar="EXPERIMENT",
)


def add_experiment_command(name: str, help: str, func: Func, configure: Configure | None = None,
                           description: str = "") -> None:
    """Register `labyrinth experiment NAME`: `configure(parser)` adds its options, `func(args)` runs it."""
    EXPERIMENTS.add(name, help, func, configure, description or None)


def add_experiment_parser(sub: argparse._SubParsersAction) -> None:
    """The `experiment` command with every registered experiment (called once, by cli_learning)."""
    EXPERIMENTS.build(sub)
