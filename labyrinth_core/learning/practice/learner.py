"""The practice learner: Q values on every stored experience scale its distance (Eq. 3 or 4),
and are updated after every primitive by the paper's modified Q-learning (Eq. 5 and 6).

After a primitive performed from query q_t ends with reward r, every experience x_m that was
averaged into its subgoal is updated at its cell of q_t:

    Q(q_t, x_m) <- Q(q_t, x_m) + alpha [r + gamma Q_hat - Q(q_t, x_m)]

with Q_hat the kernel-weighted mean (the subgoal kernel's weights) of the Q values of the
experiences the next decision uses, at the next query; Q_hat = 0 where learning stops and
restarts: after a hole or a reset, in a corner, at the goal.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..memory import PrimitiveMemory
from .config import PracticeLearnerConfig
from .errors import PracticeError
from .q_function import QFunction
from .q_tables import TableQ
from .reward import Outcome, RewardModel, Scored
from .scaling import distance_scale

CHECKPOINT_FORMAT = 1

if TYPE_CHECKING:
    from ..agent import PrimitiveAgent, PrimitiveRecord


def make_q(config: PracticeLearnerConfig) -> QFunction:
    if config.q == "tables":
        return TableQ(config.c, config.edges)
    from .q_lwpr import LwprQ  # lazy: LWPR's compiled kernels load at import (~1.5 s); tables never need them

    return LwprQ(config.c, config.lwpr)


class PracticeLearner:
    """Learns from practice on one memory; `learning = False` freezes Q (test games)."""

    def __init__(
        self,
        memory: PrimitiveMemory,
        reward: RewardModel,
        config: PracticeLearnerConfig | None = None,
        q: QFunction | None = None,
    ) -> None:
        self.config = config or PracticeLearnerConfig()
        self.memory = memory
        # q - x_i in the memory's -1..1 units: 2 (q - x_i) / span (the offset lo cancels).
        self._unit = 2.0 / memory.span
        self._states = memory.states * self._unit
        self.q = q if q is not None else make_q(self.config)
        self._learned = np.zeros(len(memory), dtype=bool)  # experiences whose Q may differ from C
        self._learned[self.q.learned()] = True
        # The last two decisions' queries and Q values (every experience's, C where unlearned): the next
        # update's Q_hat comes from the newest, and the Q it moves from from the one it was decided at. An
        # update marks what it changed NaN in both: not known any more.
        self._decided: list[tuple[np.ndarray, np.ndarray]] = []
        self.reward = reward
        self.learning = True
        self.updates = 0

    @classmethod
    def attach(
        cls, agent: PrimitiveAgent, config: PracticeLearnerConfig | None = None, q: QFunction | None = None
    ) -> PracticeLearner:
        """A learner on the agent's memory, seeing the agent's board; the agent consults it from now on."""
        config = config or PracticeLearnerConfig()
        reward = RewardModel(
            agent.maze, agent.path, config.reward, agent.dt, agent.config.termination.contact_tolerance
        )
        learner = cls(agent.memory, reward, config, q)
        agent.practice = learner
        return learner

    def relative(self, query: np.ndarray, experiences: np.ndarray) -> np.ndarray:
        return np.asarray(query, dtype=float) * self._unit - self._states[experiences]

    def q_values(self, query: np.ndarray, experiences: np.ndarray) -> np.ndarray:
        return self.q.values(self.relative(query, experiences), experiences)

    # --- the agent's hooks --------------------------------------------------------------------
    def new_game(self) -> None:
        self.reward.new_game()

    @property
    def candidates(self) -> int | None:
        return self.config.candidates

    def scale(self, query: np.ndarray, experiences: np.ndarray) -> np.ndarray:
        out = np.ones(len(experiences))  # Q = C: scale 1 (v1: C/C; v2: exp(0))
        mask = self._learned[experiences]
        learned = experiences[mask]
        q = np.full(len(self.memory), self.config.c)
        if len(learned):
            q_learned = self.q_values(query, learned)
            q[learned] = q_learned
            out[mask] = distance_scale(q_learned, self.config)
        self._decided = [*self._decided[-1:], (query, q)]
        return out

    def _decided_at(self, query: np.ndarray) -> np.ndarray | None:
        """The Q values of the decision taken at `query` (the same array), if it is one of the last two."""
        for at, q in self._decided:
            if at is query:
                return q
        return None

    def primitive_ended(self, record: PrimitiveRecord, outcome: Outcome, next_record: PrimitiveRecord | None) -> Scored:
        scored = self.reward.score(outcome)
        if self.learning and len(record.used):
            if scored.restart or next_record is None or not len(next_record.used):
                q_hat = 0.0
            else:  # Eq. 6
                q = self._decided_at(next_record.start_state)
                used_q = q[next_record.used] if q is not None else None
                if used_q is None or np.isnan(used_q).any():
                    used_q = self.q_values(next_record.start_state, next_record.used)
                q_hat = float(next_record.weights @ used_q)
            target = scored.reward + self.config.gamma * q_hat
            if not np.isfinite(target):  # a NaN or infinite Q at the next query: nothing sensible to learn
                raise PracticeError(
                    f"the target of update {self.updates + 1} is {target} (Q_hat {q_hat}): "
                    f"the {self.config.q} learner diverged"
                )
            used = np.asarray(record.used, dtype=np.int64)
            q = self._decided_at(record.start_state)
            self.q.update(
                self.relative(record.start_state, used),
                used,
                np.full(len(used), target),
                self.config.alpha,
                None if q is None else q[used],
            )  # Eq. 5
            for _, q in self._decided:
                q[used] = np.nan
            self._learned[used] = True
            self.updates += 1
        return scored

    # --- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> tuple[dict[str, np.ndarray], dict]:
        """(arrays, JSON-able meta): the Q representation and the memory's scale factors."""
        q_arrays, q_meta = self.q.state()
        arrays = {f"q.{k}": v for k, v in q_arrays.items()}
        arrays["memory_scale"] = self.memory.scale.copy()
        meta = {
            "format": CHECKPOINT_FORMAT,
            "config": self.config.model_dump(mode="json"),
            "q": q_meta,
            "updates": self.updates,
            "experiences": len(self.memory),
        }
        return arrays, meta

    @classmethod
    def from_state(cls, agent: PrimitiveAgent, arrays: dict[str, np.ndarray], meta: dict) -> PracticeLearner:
        """A learner on `agent` (built from the same demonstrations) with the saved state."""
        if meta.get("format") != CHECKPOINT_FORMAT:
            raise PracticeError(f"checkpoint format {meta.get('format')!r} is not {CHECKPOINT_FORMAT}")
        if meta["experiences"] != len(agent.memory):
            raise PracticeError(
                f"the checkpoint has {meta['experiences']} experiences, the agent's memory "
                f"{len(agent.memory)}: load it on an agent built from the same demonstrations"
            )
        config = PracticeLearnerConfig.model_validate(meta["config"])
        q_arrays = {k[2:]: v for k, v in arrays.items() if k.startswith("q.")}
        if config.q == "tables":
            q: QFunction = TableQ.load(q_arrays, meta["q"])
        else:
            from .q_lwpr import LwprQ  # lazy: LWPR's compiled kernels load at import (~1.5 s); tables never need them

            q = LwprQ.load(q_arrays, meta["q"])
        agent.memory.set_scale(arrays["memory_scale"])
        learner = cls.attach(agent, config, q)
        learner.updates = int(meta["updates"])
        return learner
