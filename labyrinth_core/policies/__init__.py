"""Built-in policies and the parser for `--policy` specifications."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..errors import PolicyError
from ..sim.game import Observation, Policy

MAX_TILT = 0.14


class ConstantPolicy:
    """Holds the board at one commanded tilt."""

    def __init__(self, bx: float, by: float) -> None:
        self.command = (float(bx), float(by))

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, obs: Observation) -> tuple[float, float]:
        return self.command


class RandomPolicy:
    """A seeded random walk of the commanded tilt (smooth, like an aimless player)."""

    def __init__(self, step: float = 0.01, seed: int | None = None) -> None:
        self.step_size = step
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)
        self._cmd = np.zeros(2)

    def act(self, obs: Observation) -> tuple[float, float]:
        self._cmd = np.clip(self._cmd + self._rng.normal(0.0, self.step_size, 2), -MAX_TILT, MAX_TILT)
        return float(self._cmd[0]), float(self._cmd[1])


PolicyFactory = Callable[[str], Policy]
_FACTORIES: dict[str, tuple[PolicyFactory, str]] = {}


def register_policy(name: str, help_text: str) -> Callable[[PolicyFactory], PolicyFactory]:
    """Register a `--policy NAME[:ARGS]` factory (the teacher and learners add theirs)."""

    def deco(factory: PolicyFactory) -> PolicyFactory:
        _FACTORIES[name] = (factory, help_text)
        return factory

    return deco


@register_policy("constant", "constant:BX,BY  hold a fixed tilt command (radians, |B| <= 0.14)")
def _constant(args: str) -> Policy:
    try:
        bx, by = (float(v) for v in args.split(","))
    except ValueError:
        raise PolicyError(f"constant policy needs two numbers, e.g. constant:0.02,-0.01 (got {args!r})") from None
    for v in (bx, by):
        if not math.isfinite(v) or abs(v) > MAX_TILT:
            raise PolicyError(f"constant policy tilt {v} is out of range: use -{MAX_TILT}..{MAX_TILT} rad")
    return ConstantPolicy(bx, by)


@register_policy("random", "random  a seeded random walk of the tilt command")
def _random(args: str) -> Policy:
    if args:
        raise PolicyError("random takes no arguments (its seed is --seed)")
    return RandomPolicy()


# Modules that register more policies when imported (imported lazily: they import this module).
PLUGIN_MODULES = ("labyrinth_core.learning.policy",)


def _load_plugins() -> None:
    import importlib

    for name in PLUGIN_MODULES:
        importlib.import_module(name)


def policy_help() -> str:
    _load_plugins()
    return "; ".join(text for _, text in _FACTORIES.values())


def make_policy(spec: str) -> Policy:
    """Build a policy from `NAME` or `NAME:ARGS`."""
    _load_plugins()
    name, _, args = spec.partition(":")
    if name not in _FACTORIES:
        known = ", ".join(sorted(_FACTORIES))
        raise PolicyError(f"unknown policy {name!r}; known: {known}")
    return _FACTORIES[name][0](args)
