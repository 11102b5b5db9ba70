"""The `agent` policy (see labyrinth_core.policies): the agent that learned from observation.

Its arguments are comma-separated key=value pairs, all optional:
  k=N         learn from N demonstrations picked at random (default 5)
  seed=S      seed of that pick (default 0)
  demos=A+B   learn from these demonstration ids instead
  maze=NAME   the maze whose demonstrations to use (default brio-medium): use the maze you play
  dir=PATH    the demonstration database (default: the shipped demos/)

Unreadable files in the database are skipped; the agent's `skipped_files` lists them (each a
`BadFile`, with the reason) for the caller to report.
"""

from __future__ import annotations

import numpy as np

from ..demos.store import BadFile, DemoStore
from ..errors import PolicyError
from ..sim.maze import DEFAULT_MAZE, load_maze
from ..sim.physics import PhysicsConfig
from .build import agent_from_games, database_listing, pick_demos

KEYS = ("k", "seed", "demos", "maze", "dir")


def parse_spec(args: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for part in filter(None, (p.strip() for p in args.split(","))):
        key, eq, value = part.partition("=")
        if not eq or key not in KEYS or not value:
            raise PolicyError(f"agent policy takes key=value pairs with keys {', '.join(KEYS)} (got {part!r})")
        out[key] = value
    return out


def make_agent_policy(args: str):
    """`agent[:ARGS]`, as POLICIES names it."""
    spec = parse_spec(args)
    maze = load_maze(spec.get("maze", DEFAULT_MAZE))
    store = DemoStore(spec.get("dir"))
    skipped: list[BadFile] = []  # named ids are loaded as named: a bad one is an error, not a skip
    if "demos" in spec:
        if "k" in spec:
            raise PolicyError("give either k= or demos=, not both")
        ids = spec["demos"].split("+")
        games = [store.load(i, maze) for i in ids]
    else:
        try:
            k, seed = int(spec.get("k", 5)), int(spec.get("seed", 0))
        except ValueError:
            raise PolicyError("agent k= and seed= must be integers") from None
        if seed < 0:  # numpy's SeedSequence takes non-negative integers only
            raise PolicyError(f"agent seed= must be 0 or more, got {seed}")
        usable, skipped = database_listing(store, maze)
        entries = pick_demos(usable, k, np.random.default_rng(seed))
        ids = [e.id for e in entries]
        games = [store.load(e.id, maze) for e in entries]
    # A policy is made from its spec alone, before any game exists, so it cannot know the game's
    # physics; the games it is made for (`labyrinth play`, `run_game`) run on the default
    # PhysicsConfig, so that is the agent's, said here rather than left to the agent's own default.
    agent = agent_from_games(maze, games, name="agent:observe", physics=PhysicsConfig())
    agent.check_start = True
    agent.skipped_files = skipped
    return agent
