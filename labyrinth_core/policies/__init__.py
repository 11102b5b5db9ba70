"""Policies by name: `make_policy("constant:0.02,0")` builds one from a `NAME[:ARGS]` specification.

`POLICIES` is the whole table, like Gymnasium's registry: each name points at a factory as a
"module:function" string, imported only when that policy is made. So a policy may live in a
higher layer (`agent` is learned, in labyrinth_core.learning) without this package importing
it, and listing the policies imports none of them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import NamedTuple

from ..errors import PolicyError
from ..sim.game import Policy
from .basic import MAX_TILT, ConstantPolicy, RandomPolicy

__all__ = ["POLICIES", "ConstantPolicy", "PolicyEntry", "RandomPolicy", "make_policy", "policy_help"]


class PolicyEntry(NamedTuple):
    factory: str  # "module:function"; the function takes the text after "NAME:" and returns a Policy
    help: str  # "SYNTAX  what it does", as `play --help` lists it


POLICIES: dict[str, PolicyEntry] = {
    "constant": PolicyEntry(
        "labyrinth_core.policies.basic:make_constant",
        f"constant:BX,BY  hold a fixed tilt command (radians, |B| <= {MAX_TILT:g})",
    ),
    "random": PolicyEntry(
        "labyrinth_core.policies.basic:make_random",
        "random  a seeded random walk of the tilt command",
    ),
    "agent": PolicyEntry(
        "labyrinth_core.learning.policy:make_agent_policy",
        "agent[:k=N,seed=S,demos=ID+ID,maze=M,dir=D]  the agent learned from N demonstrations",
    ),
    "session": PolicyEntry(
        "labyrinth_core.sessions.policy:make_session_policy",
        "session:N[,db=FILE]  practice session N's player at its newest checkpoint, learning frozen",
    ),
}


def policy_help() -> str:
    return "; ".join(entry.help for entry in POLICIES.values())


def make_policy(spec: str) -> Policy:
    """Build a policy from `NAME` or `NAME:ARGS`."""
    name, _, args = spec.partition(":")
    if name not in POLICIES:
        raise PolicyError(f"unknown policy {name!r}; known: {', '.join(sorted(POLICIES))}")
    module, _, function = POLICIES[name].factory.partition(":")
    factory: Callable[[str], Policy] = getattr(importlib.import_module(module), function)
    return factory(args)
