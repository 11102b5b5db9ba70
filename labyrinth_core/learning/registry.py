"""The learners by name: the one table that `experiment compare`, practice sessions, the app and
`labyrinth play` read (issue 26).

Each entry says what a learner is (primitive: observation, then practice with a practice learner;
direct: the tabular Q-learning baseline; observation: the agent learned from watching alone), the
key that names it in its trials' random numbers, its default number of games in `experiment
compare`, and how its learner's settings are made. What a layer above needs on top (how compare
runs a group, how a session plays a game) stays in that layer, keyed by the entry's `kind`.

The keys and default games are part of stored results: a learner's key picks its random numbers
(compare's trials, sessions), so a key once given is never changed or reused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from .practice.config import PracticeLearnerConfig, RewardConfig

LearnerKind = Literal["primitive", "direct", "observation"]
QMethod = Literal["tables", "lwpr"]
Q_METHODS: tuple[str, ...] = get_args(QMethod)


@dataclass(frozen=True)
class LearnerEntry:
    name: str
    label: str  # what it is, in a few words (help texts)
    kind: LearnerKind
    key: int | None = None  # names the learner in its trials' seeds; None: it does not practise
    default_games: int | None = None  # games of an `experiment compare` trial
    q: tuple[str, ...] = ("tables",)  # the Q representations it can practise with
    reward: Literal["paper", "direct"] | None = None  # a primitive learner's practice reward
    observed: bool = False  # a direct learner first trained on the demonstrations
    policy: str | None = None  # the `labyrinth play` policy (policies.POLICIES) that plays it

    @property
    def practises(self) -> bool:
        return self.kind != "observation"

    @property
    def is_primitive(self) -> bool:
        return self.kind == "primitive"

    def practice_config(self, base: PracticeLearnerConfig | None, q: str) -> PracticeLearnerConfig:
        """A primitive learner's practice settings: `base` (default: the defaults) with its Q
        representation `q` and this learner's reward."""
        if self.reward is None or q not in self.q:
            raise ValueError(f"the {self.name} learner does not practise with {q!r} Q values")
        return practice_settings(base, q, self.reward)


def practice_settings(base: PracticeLearnerConfig | None, q: str, reward: str) -> PracticeLearnerConfig:
    """`base` (default: the defaults) with Q representation `q` and reward kind `reward`."""
    base = base or PracticeLearnerConfig()
    kind = RewardConfig.model_validate({**base.reward.model_dump(), "kind": reward})
    return PracticeLearnerConfig.model_validate({**base.model_dump(), "q": q, "reward": kind.model_dump()})


# The order is the order menus and help texts list them in.
REGISTRY: dict[str, LearnerEntry] = {
    e.name: e
    for e in (
        LearnerEntry(
            "primitives", "the paper's practice (its reward)", "primitive", 2, 2_000, Q_METHODS, reward="paper"
        ),
        LearnerEntry(
            "primitives2", "the same with the direct learner's reward", "primitive", 3, 2_000, Q_METHODS, "direct"
        ),
        LearnerEntry("direct", "tabular Q-learning from scratch", "direct", 0, 20_000),
        LearnerEntry(
            "direct-observed", "the same, first trained on the demonstrations", "direct", 1, 20_000, observed=True
        ),
        LearnerEntry("agent", "learned from observation", "observation", policy="agent"),
    )
}

PRACTICE_LEARNERS: tuple[str, ...] = tuple(n for n, e in REGISTRY.items() if e.practises)
PRIMITIVE_LEARNERS: tuple[str, ...] = tuple(n for n, e in REGISTRY.items() if e.is_primitive)
DIRECT_LEARNERS: tuple[str, ...] = tuple(n for n, e in REGISTRY.items() if e.kind == "direct")
PLAYABLE: dict[str, str] = {e.policy: n for n, e in REGISTRY.items() if e.policy is not None}
"""policy name -> learner: the learners `labyrinth play` plays (a row of policies.POLICIES each)."""


def learner(name: str) -> LearnerEntry:
    """The entry of `name`; ValueError naming the known ones if there is none."""
    if name not in REGISTRY:
        raise ValueError(f"unknown learner {name!r}: choose from {', '.join(PRACTICE_LEARNERS)}")
    return REGISTRY[name]


def learners_help() -> str:
    """`name: label; ...` for the learners that practise, as the commands' --learner help lists them."""
    return "; ".join(f"{n}: {REGISTRY[n].label}" for n in PRACTICE_LEARNERS)
