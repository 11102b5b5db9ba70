"""The session learners: one game per call, state saved and loaded back to the same numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.demos.store import DemoStore
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.learning.practice.scaling import distance_scale
from labyrinth_core.sessions.config import SessionConfig, SessionConfigError
from labyrinth_core.sessions.direct import DirectSessionLearner, GreedyTablePolicy
from labyrinth_core.sessions.learners import PrimitiveSessionLearner, game_seed, make_learner
from labyrinth_core.sessions.runner import pick_demo_ids
from labyrinth_core.sessions.world import SessionWorld, session_world
from labyrinth_core.sim.game import GameRules, Observation, Policy, run_game
from labyrinth_core.sim.maze import load_maze

MAZE = "brio-easy"
LEARNERS = ["primitives", "primitives2", "direct", "direct-observed"]
TRAJECTORY_KEYS = {"t", "x", "y", "tilt_x", "tilt_y"}


@pytest.fixture(scope="module")
def demo_ids() -> list[str]:
    return [e.id for e in DemoStore().list(MAZE)[:3]]


@pytest.fixture(scope="module")
def worlds() -> dict[float, SessionWorld]:
    """The maze's world per game cap, made once (its path progress takes a while)."""
    return {}


def world_of(cfg: SessionConfig, worlds: dict[float, SessionWorld]) -> SessionWorld:
    return worlds.setdefault(cfg.max_game_seconds, session_world(cfg))


def learner_of(cfg: SessionConfig, demo_ids: list[str], worlds: dict[float, SessionWorld]):
    return make_learner(cfg, demo_ids, world_of(cfg, worlds))


def config(learner: str, games: int = 4, **kw) -> SessionConfig:
    # Direct games are capped short: the untrained learner wanders for minutes of game time.
    cap = 600.0 if learner.startswith("primitives") else 20.0
    return SessionConfig(
        **{"maze": MAZE, "learner": learner, "demos": 3, "games": games, "max_game_seconds": cap, **kw}
    )


def without_wall(rows) -> list[dict]:
    return [r.model_dump(exclude={"wall_s"}) for r in rows]


@pytest.mark.parametrize(("learner", "q"), [*((n, "tables") for n in LEARNERS), ("primitives", "lwpr")])
def test_a_loaded_learner_plays_on_as_one_that_never_stopped(
    learner: str, q: str, demo_ids: list[str], worlds: dict
) -> None:
    cfg = config(learner, q=q)
    straight = learner_of(cfg, demo_ids, worlds)
    rows = [straight.play(g)[0] for g in range(4)]
    first = learner_of(cfg, demo_ids, worlds)
    before = [first.play(g)[0] for g in range(2)]
    arrays, meta = first.state()
    assert all(a.dtype != object for a in arrays.values())
    resumed = learner_of(cfg, demo_ids, worlds)
    resumed.load({k: v.copy() for k, v in arrays.items()}, meta)
    after = [resumed.play(g)[0] for g in (2, 3)]
    assert without_wall(before + after) == without_wall(rows)
    end_a, end_b = straight.state()[0], resumed.state()[0]
    assert end_a.keys() == end_b.keys()
    for k in end_a:
        np.testing.assert_array_equal(end_a[k], end_b[k], err_msg=k)


@pytest.mark.parametrize("learner", LEARNERS)
def test_a_game_gives_its_row_and_trajectory(learner: str, demo_ids: list[str], worlds: dict) -> None:
    row, path = learner_of(config(learner), demo_ids, worlds).play(0)
    assert row.game == 0 and row.wall_s > 0
    assert (row.primitives is None) == learner.startswith("direct")
    assert set(path) == TRAJECTORY_KEYS
    assert all(a.dtype == np.float32 and a.shape == path["t"].shape for a in path.values())
    # the last step's time is the play time: the row's time less 10 s per fall or reset
    assert path["t"][-1] + 10.0 * (row.hole_falls + row.resets) == pytest.approx(row.time, abs=1e-3)
    maze = load_maze(MAZE)
    assert np.all((path["x"] >= 0) & (path["x"] <= maze.field_size[0]))


def test_game_seeds_are_a_stream_of_the_seed_and_the_number_of_demonstrations() -> None:
    seeds = [game_seed(config("primitives", seed=s, demos=k), g) for s in (0, 1) for k in (2, 3) for g in range(3)]
    assert len(set(seeds)) == 12
    assert game_seed(config("primitives"), 1) == game_seed(config("primitives", games=9), 1)
    by_ids = config("primitives", demos=None, demo_ids=["a", "b"])
    assert game_seed(by_ids, 1) == game_seed(config("primitives", demos=2), 1)


def test_a_primitive_session_plays_trial_0_of_experiment_practice(tmp_path: Path, worlds: dict) -> None:
    from labyrinth_core.experiments.practice import PracticeConfig, PracticeTrial, run_part

    cfg = config("primitives", games=3, demos=2, seed=5)
    pcfg = PracticeConfig(
        maze=MAZE,
        demos=[2],
        trials=1,
        practice_games=3,
        test_games=1,
        q=["tables"],
        seed=5,
        max_game_seconds=cfg.max_game_seconds,
    )
    rec = run_part(pcfg, PracticeTrial(2, 0, "tables", tmp_path, False))
    assert pick_demo_ids(cfg, load_maze(MAZE)) == rec["demo_ids"]
    learner = learner_of(cfg, rec["demo_ids"], worlds)
    rows = [learner.play(g)[0] for g in range(3)]
    assert [(r.time, r.hole_falls, r.resets) for r in rows] == [
        (g["time"], g["hole_falls"], g["resets"]) for g in rec["practice"]
    ]


def test_a_direct_session_plays_trial_0_of_experiment_compare(tmp_path: Path, worlds: dict) -> None:
    from labyrinth_core.experiments.compare import CompareConfig, run_compare

    cfg = config("direct", games=3, seed=2)
    summary = run_compare(
        CompareConfig(
            maze=MAZE,
            learners=["direct"],
            trials=1,
            games={"direct": 3},
            lockstep=1,
            seed=2,
            max_game_seconds=cfg.max_game_seconds,
        ),
        tmp_path,
        jobs=1,
        progress=False,
        log=lambda m: None,
    )
    learner = learner_of(cfg, [], worlds)
    assert [learner.play(g)[0].time for g in range(3)] == summary["learners"]["direct"]["mean_time"]


def test_the_direct_learner_refuses_a_game_out_of_turn(demo_ids: list[str], worlds: dict) -> None:
    learner = learner_of(config("direct"), demo_ids, worlds)
    with pytest.raises(ValueError, match="stands at game 0"):
        learner.play(1)


def test_direct_observed_starts_from_the_demonstrations(demo_ids: list[str], worlds: dict) -> None:
    plain, observed = (
        DirectSessionLearner(config(n), demo_ids, world_of(config(n), worlds)) for n in ("direct", "direct-observed")
    )
    assert len(plain.state()[0]["keys"]) == 0
    assert len(observed.state()[0]["keys"]) > 100  # cells the demonstrations visited


def test_a_checkpoint_of_another_learner_is_refused(demo_ids: list[str], worlds: dict) -> None:
    arrays, meta = learner_of(config("direct"), demo_ids, worlds).state()
    with pytest.raises(SessionConfigError, match="direct-observed"):
        learner_of(config("direct-observed"), demo_ids, worlds).load(arrays, meta)
    with pytest.raises(SessionConfigError, match="learner 'direct'"):
        learner_of(config("primitives"), demo_ids, worlds).load(arrays, meta)


def test_the_practised_agent_plays_with_learning_frozen(demo_ids: list[str], worlds: dict) -> None:
    learner = PrimitiveSessionLearner(config("primitives"), demo_ids, world_of(config("primitives"), worlds))
    learner.play(0)
    agent = learner.practised()
    assert isinstance(agent, PrimitiveAgent)
    updates = learner.learner.updates
    game = run_game(agent.maze, agent, seed=3, rules=GameRules(max_game_seconds=120))
    assert game.steps > 0 and learner.learner.updates == updates


def test_the_greedy_table_policy_follows_the_best_action(demo_ids: list[str], worlds: dict) -> None:
    learner = DirectSessionLearner(config("direct-observed"), demo_ids, world_of(config("direct-observed"), worlds))
    learner.play(0)
    policy = learner.practised()
    assert isinstance(policy, GreedyTablePolicy) and isinstance(policy, Policy)
    game = run_game(learner.world.maze, policy, rules=GameRules(max_game_seconds=10))
    assert game.steps > 0
    # At the start (a cell every demonstration visits) the command is the tilt plus the best action's step.
    table, cells, maze = learner.table, learner.cells, learner.world.maze
    obs = Observation(maze.start, (0.0, 0.0), (0.0, 0.0), 0.0)
    row = table.index.get(int(table.global_keys(cells.keys(np.array([[*maze.start, 0, 0, 0, 0]], dtype=float).T))[0]))
    assert row  # the start cell is in the table
    best = int(np.argmax(table.q[row]))
    step = learner.config.direct.tilt_step
    assert policy.act(obs) == pytest.approx(((best // 3 - 1) * step, (best % 3 - 1) * step))


def test_experience_scales_are_practice_at_each_experience_own_state(demo_ids: list[str], worlds: dict) -> None:
    learner = PrimitiveSessionLearner(config("primitives"), demo_ids, world_of(config("primitives"), worlds))
    positions, scales = learner.experience_scales()
    assert positions.shape == (len(learner.agent.memory), 2) and np.all(scales == 1.0)
    for g in range(2):
        learner.play(g)
    positions, scales = learner.experience_scales()
    assert np.any(scales != 1.0)
    i = int(np.flatnonzero(scales != 1.0)[0])
    q = learner.learner.q_values(learner.agent.memory.states[i], np.array([i]))
    assert scales[i] == pytest.approx(distance_scale(q, learner.learner.config)[0])
    np.testing.assert_array_equal(positions, learner.agent.memory.states[:, :2])


@pytest.mark.parametrize("learner", ["direct", "direct-observed"])
def test_a_direct_sessions_checkpoint_in_the_old_format_still_loads(
    learner: str, demo_ids: list[str], worlds: dict
) -> None:
    """Before the direct learner had one checkpoint format, a session saved its one learner's games
    as `time`, `completed`, `steps` (no index, no falls or resets): such a checkpoint plays on."""
    cfg = config(learner)
    straight = learner_of(cfg, demo_ids, worlds)
    rows = [straight.play(g)[0] for g in range(3)]
    first = learner_of(cfg, demo_ids, worlds)
    first.play(0)
    first.play(1)
    arrays, meta = first.state()
    assert {"time0", "falls0", "resets0"} <= arrays.keys()  # the one format keeps falls and resets
    old = {"keys": arrays["keys"], "q": arrays["q"], **{n: arrays[f"{n}0"] for n in ("time", "completed", "steps")}}
    resumed = learner_of(cfg, demo_ids, worlds)
    resumed.load(old, meta)
    assert [(g.time, g.falls) for g in resumed.run.played] == [(r.time, None) for r in rows[:2]]
    assert without_wall([resumed.play(2)[0]]) == without_wall(rows[2:])
    with pytest.raises(SessionConfigError, match="does not fit"):
        learner_of(cfg, demo_ids, worlds).load(old, {**meta, "games": 5})
