"""LWPR practice, pinned: a short practice run's games, decisions and Q values, computed with the
code before the LWPR learner was batched across experiences (commit f54a891). Speed work on
learning/lwpr*.py and practice/q_lwpr.py must keep them exactly (the batched code is bit-identical on
one machine; across CPUs the floats are compared to 8 significant digits, see below)."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.learning.build import agent_from_games
from labyrinth_core.learning.config import ActionConfig, LearnerConfig
from labyrinth_core.learning.practice.config import LwprQConfig, PracticeLearnerConfig
from labyrinth_core.learning.practice.learner import PracticeLearner
from labyrinth_core.learning.practice.loop import play_game
from labyrinth_core.segmentation import SegmenterConfig
from labyrinth_core.sim.game import GameRules
from tests.helpers import MEDIUM


def _practise(demos: list[GameFile], lwpr: LwprQConfig, games: int) -> dict:
    # the action generator and the subgoals as they were when these numbers were printed (a scale per input
    # component, no clip; the subgoal's velocity after a wall's rebound; a Corner let go when the board left
    # the level band): the pin is of the LWPR learner's numbers, not of the observation learner's defaults
    pinned = ActionConfig(scaling="component", clip_inputs=False)
    subgoals = SegmenterConfig(subgoal_velocity="next_start", corner_hold="level")
    agent = agent_from_games(MEDIUM, demos, LearnerConfig(failure_scale=None, action=pinned, segmenter=subgoals))
    learner = PracticeLearner.attach(agent, PracticeLearnerConfig(q="lwpr", lwpr=lwpr))
    results, used, weights = [], [], []
    for seed in range(games):
        game = play_game(MEDIUM, agent, seed=seed, rules=GameRules(max_game_seconds=120))
        r = game.result()
        results.append((round(r.time, 6), game.steps, r.completed, r.hole_falls, r.resets))
        used += [int(i) for rec in agent.log.records for i in rec.used]
        weights += [float(w) for rec in agent.log.records for w in rec.weights]
    learned = learner.q.learned()
    # Q of every learned experience at each decision of the last game (where the models are trained)
    q = np.array([learner.q_values(rec.start_state, learned) for rec in agent.log.records])
    return {
        "results": results,
        "updates": learner.updates,
        "fields": sum(m.n_rfs for m in learner.q.models.values()),
        "models": len(learner.q.models),
        "used_sum": sum(used),
        "used_weighted": float(np.dot(used, weights)),
        "q_not_c": int(np.sum(q != learner.config.c)),
        "q_sum": float(q.sum()),
        "q_far": float(np.abs(q - learner.config.c).max()),
    }


# Printed by `_practise` on commit f54a891 (before the batching), the shipped first two demonstrations;
# printed again when the action generator's inputs and the game protocol changed (the batched code,
# bit-identical to f54a891's on the old defaults); "trusted_early" again when a model's Q was held
# within the values it was trained toward (its early-trusted fields extrapolated beyond them).
CASES: dict[str, tuple[LwprQConfig, int, dict]] = {
    "default": (
        LwprQConfig(),
        6,
        {
            "results": [
                (30.2, 1212, True, 1, 0),
                (30.05, 1203, True, 1, 0),
                (20.316667, 1219, True, 0, 0),
                (29.916667, 1195, True, 1, 0),
                (30.083333, 1205, True, 1, 0),
                (20.383333, 1223, True, 0, 0),
            ],
            "updates": 515,
            "fields": 388,
            "models": 160,
            "used_sum": 142290,
            "used_weighted": 33360.117674830035,
            "q_not_c": 113,
            "q_sum": 271736459.8328215,
            "q_far": 4132.310082324626,
        },
    ),
    # fields trusted after 2 updates: the models predict from the second game on, and change the games
    "trusted_early": (
        LwprQConfig(trust_after=2.0),
        4,
        {
            "results": [
                (30.2, 1212, True, 1, 0),
                (30.566667, 1234, True, 1, 0),
                (41.333333, 1280, True, 2, 0),
                (20.483333, 1229, True, 0, 0),
            ],
            "updates": 343,
            "fields": 416,
            "models": 162,
            "used_sum": 94929,
            "used_weighted": 22067.784509328143,
            "q_not_c": 195,
            "q_sum": 278052475.0377699,
            "q_far": 5433.327853157756,
        },
    ),
}


@pytest.mark.parametrize("name", ["default", "trusted_early"])
def test_a_short_lwpr_practice_run_plays_and_learns_as_pinned(name: str, shipped_demos: list[GameFile]) -> None:
    lwpr, games, expected = CASES[name]
    got = _practise(shipped_demos[:2], lwpr, games)
    for key, want in expected.items():
        if isinstance(want, float):
            # 8 significant digits, not bits: OpenBLAS picks its kernels by CPU, and an AVX-512
            # machine's products round differently from an AVX2 one's in the last bits, which 6 games
            # of updates carry up to 5e-10 relative (measured on q_far). Any change to what the
            # learner computes moves the games themselves, or these by far more.
            assert got[key] == pytest.approx(want, rel=1e-8, abs=0), key
        else:
            assert got[key] == want, key  # games, counts, sums of indices: exactly
