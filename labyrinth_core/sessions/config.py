"""What a practice session is asked to do: one learner practising on one maze (issue 13).

The config is stored as JSON in the sessions database and read back by every process that runs,
lists or watches the session, so it is strict (frozen, no unknown keys, finite numbers) and
normalised at construction: the practice learner's `q` and reward kind follow `q` and `learner`,
so that the stored JSON is the whole truth and loads back equal.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import LabyrinthError
from ..experiments.config import UNCAPPED_GAME_SECONDS
from ..learning.config import LearnerConfig
from ..learning.direct.config import DirectQConfig
from ..learning.practice.config import PracticeLearnerConfig
from ..learning.presets import DEFAULT_PRESET, PresetName, preset
from ..learning.registry import PRACTICE_LEARNERS, Q_METHODS, REGISTRY, learners_help, practice_settings
from ..sim.maze import DEFAULT_MAZE

# the registry's learners that practise, as a type (the app's menu lists its values)
LearnerName = Literal[PRACTICE_LEARNERS]  # type: ignore[valid-type]
QName = Literal[Q_METHODS]  # type: ignore[valid-type]
SessionState = Literal["queued", "running", "paused", "done", "failed"]

LEARNERS: tuple[str, ...] = PRACTICE_LEARNERS
MAX_SESSION_GAMES = 100_000  # five times Figure 7's direct learner: more is a typo, not an experiment
SESSION_STATES: tuple[str, ...] = ("queued", "running", "paused", "done", "failed")


class SessionConfigError(LabyrinthError):
    """Session settings that cannot be used (no demonstrations, an unknown learner, ...)."""


class SessionConfig(BaseModel):
    """One session's settings. Exactly one of `demos` (k picked at random, seeded) and `demo_ids` is set."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    maze: str = Field(DEFAULT_MAZE, min_length=1, description="a built-in maze name or a maze file path")
    learner: LearnerName = Field("primitives", description=learners_help())
    q: QName = Field("tables", description="the primitive learners' Q representation (direct learners: tables)")
    demos: int | None = Field(5, ge=1, description="k demonstrations picked at random (seeded by `seed`)")
    demo_ids: list[str] | None = Field(None, description="exactly these demonstrations")
    games: int = Field(300, ge=1, le=MAX_SESSION_GAMES, description="practice games to play")
    seed: int = Field(0, ge=0)
    demos_dir: str | None = None
    player: str | None = Field(None, description="use only this player's demonstrations (e.g. 'teacher')")
    checkpoint_every: int = Field(5, ge=1, description="games between checkpoints of the learner")
    max_game_seconds: float = Field(UNCAPPED_GAME_SECONDS, gt=0, description="cap on a game's clock (s)")
    preset: PresetName = Field(
        DEFAULT_PRESET, description="the preset `observation` and `practice` started from (learning.presets)"
    )
    observation: LearnerConfig = Field(default_factory=lambda: LearnerConfig(failure_scale=None))
    practice: PracticeLearnerConfig = Field(default_factory=PracticeLearnerConfig)
    direct: DirectQConfig = Field(default_factory=DirectQConfig)

    @model_validator(mode="before")
    @classmethod
    def _normalise(cls, data: Any) -> Any:
        """Demonstrations: `demo_ids` given alone replaces the default k; none at all is refused
        in words. Practice: its q and reward kind are derived, never chosen apart from q/learner."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        if data.get("demo_ids") is not None and "demos" not in data:
            data["demos"] = None
        demos, ids = data.get("demos", 5), data.get("demo_ids")
        if (isinstance(ids, list) and not ids) or demos == 0:
            raise ValueError("no demonstrations: give demos (at least 1) or a non-empty demo_ids")
        if demos is not None and ids is not None:
            raise ValueError("give either demos (k at random) or demo_ids, not both")
        if demos is None and ids is None:
            raise ValueError("no demonstrations: give demos (at least 1) or demo_ids")
        learner, q = data.get("learner", "primitives"), data.get("q", "tables")
        entry = REGISTRY.get(learner) if learner in LEARNERS else None
        if entry is not None and entry.kind == "direct" and q not in entry.q:
            raise ValueError(f"the {learner} learner is tabular: q must be tables (got {q!r})")
        if entry is not None and q in Q_METHODS:
            # a direct learner's practice settings go unused: normalised as a primitive's, so stored configs stay as they were
            data["practice"] = _practice_for(data.get("practice"), q, entry.reward or "paper")
        return data

    @field_validator("demo_ids")
    @classmethod
    def _distinct_ids(cls, ids: list[str] | None) -> list[str] | None:
        if ids is None:
            return ids
        if any(not d for d in ids):
            raise ValueError("a demonstration id is empty")
        twice = next((d for i, d in enumerate(ids) if d in ids[:i]), None)
        if twice is not None:
            raise ValueError(f"demonstration {twice!r} is listed twice")
        return ids

    @property
    def is_primitive(self) -> bool:
        """A primitive learner (observation + practice) rather than the direct Q-learning baseline."""
        return REGISTRY[self.learner].is_primitive


def _practice_for(given: Any, q: str, reward_kind: str) -> Any:
    """`given` (None, a dict or a PracticeLearnerConfig) with q and reward.kind set (the registry's
    `practice_settings`); left alone if it does not validate, for the field's own validation to report."""
    try:
        base = (
            given
            if given is None or isinstance(given, PracticeLearnerConfig)
            else PracticeLearnerConfig.model_validate(given)
        )
    except ValidationError:
        return given
    return practice_settings(base, q, reward_kind)


def validation_message(err: ValidationError) -> str:
    """The first problem of a pydantic error as one line: `games: Input should be ...`."""
    first = err.errors()[0]
    loc = ".".join(str(x) for x in first["loc"])
    msg = first["msg"].removeprefix("Value error, ")
    more = f" (and {err.error_count() - 1} more)" if err.error_count() > 1 else ""
    return f"{loc}: {msg}{more}" if loc else f"{msg}{more}"


def session_config(**fields: Any) -> SessionConfig:
    """A SessionConfig from the CLI's or the page's fields; SessionConfigError with one line if they do not fit."""
    try:
        return SessionConfig.model_validate(fields)
    except ValidationError as err:
        raise SessionConfigError(f"session settings: {validation_message(err)}") from None


def preset_fields(name: str) -> dict[str, Any]:
    """The SessionConfig fields preset `name` sets: `preset`, `observation` (the preset's
    learner with within-game failure memory off, as every practice run has it) and `practice`.
    UnknownPreset (one line) for a name that is not a preset."""
    chosen = preset(name)
    return {
        "preset": chosen.name,
        "observation": chosen.learner.model_copy(update={"failure_scale": None}).model_dump(),
        "practice": chosen.practice.model_dump(),
    }
