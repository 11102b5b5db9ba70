"""The built-in policies that need no learning: a constant tilt and a seeded random walk."""

from __future__ import annotations

import math

import numpy as np

from ..errors import PolicyError
from ..sim.game import Observation, Policy
from ..sim.physics import PhysicsConfig

# The board's mechanical limit, as the simulator defines it.
MAX_TILT = PhysicsConfig().max_tilt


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


def make_constant(args: str) -> Policy:
    """`constant:BX,BY`."""
    try:
        bx, by = (float(v) for v in args.split(","))
    except ValueError:
        raise PolicyError(f"constant policy needs two numbers, e.g. constant:0.02,-0.01 (got {args!r})") from None
    for v in (bx, by):
        if not math.isfinite(v) or abs(v) > MAX_TILT:
            raise PolicyError(f"constant policy tilt {v} is out of range: use -{MAX_TILT}..{MAX_TILT} rad")
    return ConstantPolicy(bx, by)


def make_random(args: str) -> Policy:
    """`random`: seeded by the game (run_game's seed resets it)."""
    if args:
        raise PolicyError("random takes no arguments (each game seeds it)")
    return RandomPolicy()
