"""The settings every experiment shares, defined once (issue 26): the maze, the number of
trials, the seed, the demonstration database and player, and the cap on a game's clock, with
one set of bounds. `ObserveConfig`, `PracticeConfig`, `CompareConfig` and `WeightsConfig` are
`ExperimentConfig`s; what only one of them has stays with it.

The field names are those of the folders and summaries already saved (fingerprints, config.json,
summary.json), and each config keeps the order its saved files list the fields in
(`dump_order`), so a summary written now reads as one written before.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, model_serializer

from ..sim.maze import DEFAULT_MAZE
from .errors import ExperimentError

# The paper's games have no time cap: the experiments' cap is one no game should come near (the
# summaries count the games that reached it all the same).
UNCAPPED_GAME_SECONDS = 3600.0
DEFAULT_TRIALS = 30
DEFAULT_JOBS = 2

DemoCounts = Annotated[list[int], Field(min_length=1, description="the numbers of demonstrations k to learn from")]
"""`demos` of the experiments that try several k (observe, practice)."""


# The saved key order of the experiments that practise (practice, weights, ablation): as the files
# written before the shared base had them.
PRACTICE_DUMP_ORDER = (
    "maze",
    "demos",
    "trials",
    "practice_games",
    "test_games",
    "q",
    "seed",
    "player",
    "demos_dir",
    "max_game_seconds",
)


class ExperimentConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    # the order of the fields in the config's saved files (model_dump), as before this base existed
    dump_order: ClassVar[tuple[str, ...]] = ()  # the saved keys that come first, in this order

    maze: str = Field(DEFAULT_MAZE, description="a built-in maze name or a maze file path")
    trials: int = Field(DEFAULT_TRIALS, ge=1, description="trials per setting")
    seed: int = Field(0, ge=0, description="the seed every trial's random numbers derive from")
    player: str | None = Field(None, description="use only this player's demonstrations (e.g. 'teacher')")
    demos_dir: str | None = Field(None, description="the demonstration database (default: the shipped demos/)")
    max_game_seconds: float = Field(UNCAPPED_GAME_SECONDS, gt=0, description="cap on a game's clock (s)")

    @model_serializer(mode="wrap")
    def _in_saved_order(self, handler: SerializerFunctionWrapHandler) -> Any:
        data = handler(self)
        if not isinstance(data, dict):
            return data
        first = {k: data[k] for k in self.dump_order if k in data}
        return first | {k: v for k, v in data.items() if k not in first}


def check_jobs(jobs: int) -> None:
    """The worker processes an experiment runs on (its `jobs`): at least one."""
    if jobs < 1:
        raise ExperimentError(f"jobs must be at least 1, got {jobs}")
