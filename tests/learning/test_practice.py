"""Learning from practice: the Q tables, the distance scaling, the reward's terms, Eq. 5 and 6 by
hand on a tiny memory, and checkpoints."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.learning.agent import PrimitiveRecord
from labyrinth_core.learning.build import agent_from_games
from labyrinth_core.learning.config import LearnerConfig
from labyrinth_core.learning.memory import PrimitiveMemory
from labyrinth_core.learning.practice.checkpoint import load_checkpoint, save_checkpoint
from labyrinth_core.learning.practice.config import CellEdges, PracticeLearnerConfig, RewardConfig
from labyrinth_core.learning.practice.errors import PracticeError
from labyrinth_core.learning.practice.learner import PracticeLearner
from labyrinth_core.learning.practice.loop import play_game
from labyrinth_core.learning.practice.q_tables import CELLS, TableQ
from labyrinth_core.learning.practice.reward import Outcome, RewardModel
from labyrinth_core.learning.practice.scaling import distance_scale
from labyrinth_core.segmentation.primitives import PrimitiveInstance, PrimitiveType
from labyrinth_core.sim.progress import PathProgress
from tests.helpers import CORRIDOR_HOLE, MEDIUM, R, corridor

CORRIDOR = corridor()
DT = 0.02


def _instance(state: tuple[float, ...], subgoal_x: float) -> PrimitiveInstance:
    s = np.array(state, dtype=float)
    g = s.copy()
    g[0] = subgoal_x
    return PrimitiveInstance(PrimitiveType.GUIDE, 0, 2, s, g, np.stack([s, g]), np.zeros((2, 2)))


def _tiny(config: PracticeLearnerConfig | None = None, kind: str = "paper") -> PracticeLearner:
    """Three experiences along the corridor's path; the memory spans 0.04 m in x and y."""
    memory = PrimitiveMemory(
        [
            _instance((0.05, 0.10, 0.0, 0.0, 0.0, 0.0), 0.08),
            _instance((0.07, 0.12, 0.1, 0.0, 0.01, 0.0), 0.10),
            _instance((0.09, 0.08, 0.2, 0.1, 0.02, 0.01), 0.12),
        ]
    )
    reward = RewardModel(CORRIDOR, PathProgress(CORRIDOR), RewardConfig(kind=kind), DT)
    return PracticeLearner(memory, reward, config or PracticeLearnerConfig(alpha=0.5, gamma=0.8, c=50_000.0))


def _record(state: tuple[float, ...], used: list[int], weights: list[float]) -> PrimitiveRecord:
    return PrimitiveRecord(
        PrimitiveType.GUIDE,
        0,
        np.array(state, dtype=float),
        np.zeros(6),
        used[0],
        np.array(used),
        np.array(weights),
        np.eye(2),
    )


# --- tables -------------------------------------------------------------------------------------


def test_tables_create_a_cell_on_its_first_update_and_start_it_from_c() -> None:
    table = TableQ(1000.0, CellEdges())
    rel = np.zeros((2, 6))
    assert len(table.learned()) == 0
    assert np.array_equal(table.values(rel, np.array([0, 1])), [1000.0, 1000.0])
    table.update(rel[:1], np.array([0]), np.array([0.0]), 0.5)
    assert table.cell_count() == 1 and table.cell_count(0) == 1 and table.cell_count(1) == 0
    assert list(table.learned()) == [0]
    assert np.array_equal(table.values(rel, np.array([0, 1])), [500.0, 1000.0])  # C + 0.5 (0 - C)
    table.update(rel[:1] + 1e-3, np.array([0]), np.array([0.0]), 0.5)  # the same (centre) cell
    assert table.cell_count() == 1 and table.values(rel[:1], np.array([0]))[0] == 250.0
    far = np.full((1, 6), 0.3)  # another cell of the same experience
    table.update(far, np.array([0]), np.array([2000.0]), 0.5)
    assert table.cell_count(0) == 2 and table.values(far, np.array([0]))[0] == 1500.0
    assert table.values(rel[:1], np.array([0]))[0] == 250.0


def test_tables_grow_in_key_order_with_new_cells_at_c_and_old_ones_kept() -> None:
    rng = np.random.default_rng(0)
    table = TableQ(5.0, CellEdges())
    keys, q = np.empty(0, dtype=np.int64), np.empty(0)
    for _ in range(200):  # np.insert, the reference, against the table's own insertion
        new = np.setdiff1d(rng.integers(0, 10_000, rng.integers(1, 8)), keys)
        at = np.searchsorted(keys, new)
        keys, q = np.insert(keys, at, new), np.insert(q, at, 5.0)
        table._insert(new)
        assert np.array_equal(table.keys, keys) and np.array_equal(table.q, q)
        q = rng.normal(size=len(q))
        table.q = q.copy()


def test_table_cells_are_smaller_near_the_centre_and_cover_every_offset() -> None:
    table = TableQ(1.0, CellEdges(position=(-0.2, -0.05, 0.05, 0.2)))
    x = np.array([-5.0, -0.1, 0.0, 0.1, 5.0])
    rel = np.zeros((5, 6))
    rel[:, 0] = x
    centre = 2 * (5 + 25 + 125 + 625 + 3125)  # the other five dimensions in their centre cell
    assert list(table.cells(rel)) == [centre + i for i in range(5)]
    rel[:, 0] = 0.0
    rel[:, 5] = [-5.0, -0.3, 0.0, 0.3, 5.0]  # tilt: the default edges, -0.5, -0.15, 0.15, 0.5
    assert list(table.cells(rel) // 5**5) == [0, 1, 2, 3, 4]
    assert table.cells(np.full((1, 6), 9.0))[0] == CELLS - 1
    with pytest.raises(ValidationError, match="increase"):
        CellEdges(tilt=(0.1, 0.0, 0.2, 0.3))


# --- scaling ------------------------------------------------------------------------------------


def test_version_1_scales_by_c_over_q_with_a_floor() -> None:
    cfg = PracticeLearnerConfig(scale="v1", c=50_000.0, v1_floor=0.01)
    s = distance_scale(np.array([50_000.0, 100_000.0, 25_000.0, 0.0, -3e5]), cfg)
    assert np.allclose(s, [1.0, 0.5, 2.0, 100.0, 100.0])


def test_version_2_scales_by_exp_c_minus_q_over_beta() -> None:
    cfg = PracticeLearnerConfig(scale="v2", c=50_000.0, beta=20_000.0)
    s = distance_scale(np.array([50_000.0, 30_000.0, 70_000.0, 0.0, -1e12]), cfg)
    assert np.allclose(s[:4], [1.0, np.e, 1 / np.e, np.exp(2.5)])
    assert np.isfinite(s[4]) and s[4] > 1e100  # clipped: never inf


# --- the reward ---------------------------------------------------------------------------------


def _score(kind: str, start: tuple, last: tuple, steps: int = 50, model: RewardModel | None = None, **how):
    model = model or RewardModel(CORRIDOR, PathProgress(CORRIDOR), RewardConfig(kind=kind), DT)
    return model.score(Outcome(start, last, steps, **how))


STILL = (0.0, 0.0, 0.0, 0.0)


def test_paper_reward_progress_and_time() -> None:
    s = _score("paper", (0.05, 0.1, *STILL), (0.08, 0.1, *STILL), steps=50)  # 3 cm in 1 s
    assert s.terms == pytest.approx({"progress": 3.0, "time": -10.0})
    assert s.reward == pytest.approx(-7.0) and not s.restart


def test_paper_reward_no_progress_and_timeout() -> None:
    s = _score("paper", (0.05, 0.1, *STILL), (0.05, 0.1, *STILL), steps=200, timed_out=True)
    assert s.terms == pytest.approx({"progress": 0.0, "time": -40.0, "no_progress": -50_000.0, "timeout": -20_000.0})
    back = _score("paper", (0.08, 0.1, *STILL), (0.05, 0.1, *STILL), steps=50)
    assert back.terms["progress"] == pytest.approx(-3.0) and back.terms["no_progress"] == -50_000.0


def test_paper_reward_hole_and_reset_are_told_apart_by_where_the_ball_was_last_seen() -> None:
    hx, hy = CORRIDOR_HOLE
    hole = _score("paper", (0.09, 0.1, *STILL), (hx, hy - 0.007, 0.0, 0.2, 0.0, 0.0), steps=50, moved=True)
    assert hole.terms["hole"] == -50_000.0 and hole.restart
    reset = _score("paper", (0.05, 0.1, *STILL), (0.2, 0.1, *STILL), steps=50, moved=True)
    assert "hole" not in reset.terms and reset.restart


def test_paper_reward_corner_only_the_first_time_per_corner_per_game() -> None:
    model = RewardModel(CORRIDOR, PathProgress(CORRIDOR), RewardConfig(), DT)
    corner = (R, R, *STILL)  # against the frame's bottom and left walls
    first = _score("paper", (0.02, 0.02, *STILL), corner, model=model)
    assert first.terms["corner"] == 30_000.0 and first.restart
    again = _score("paper", (0.02, 0.02, *STILL), corner, model=model)
    assert "corner" not in again.terms and again.restart  # learning restarts there, without the reward
    rolling = _score("paper", (0.02, 0.02, *STILL), (R, R, 0.1, 0.0, 0.0, 0.0))
    assert "corner" not in rolling.terms and not rolling.restart  # not stable
    wall = _score("paper", (0.05, 0.1, *STILL), (0.1, R, *STILL))  # against one wall only
    assert "corner" not in wall.terms
    model.new_game()
    assert _score("paper", (0.02, 0.02, *STILL), corner, model=model).terms["corner"] == 30_000.0


def test_a_primitive_that_never_left_its_corner_did_not_roll_into_it() -> None:
    model = RewardModel(CORRIDOR, PathProgress(CORRIDOR), RewardConfig(), DT)
    corner = (R, R, *STILL)
    arrived = _score("paper", (0.02, 0.02, *STILL), corner, model=model)
    assert arrived.terms["corner"] == 30_000.0 and arrived.restart
    stalled = _score("paper", corner, corner, steps=200, model=model, timed_out=True)  # at rest there, 4 s
    assert stalled.terms == pytest.approx(
        {"progress": 0.0, "time": -40.0, "no_progress": -50_000.0, "timeout": -20_000.0}
    )
    assert not stalled.restart  # its look-ahead goes on: a stall repeated is penalised as often as it is chosen
    fresh = RewardModel(CORRIDOR, PathProgress(CORRIDOR), RewardConfig(), DT)
    assert "corner" not in _score("paper", corner, corner, model=fresh).terms  # never rewarded, even the first time


def test_paper_reward_goal() -> None:
    s = _score("paper", (0.25, 0.1, *STILL), (0.27, 0.1, *STILL), steps=25, goal=True)
    assert s.terms == pytest.approx({"progress": 2.0, "time": -5.0, "goal": 10_000.0}) and s.restart


def test_direct_reward_is_ten_per_cm_minus_one_per_step() -> None:
    s = _score("direct", (0.05, 0.1, *STILL), (0.08, 0.1, *STILL), steps=50)
    assert s.terms == pytest.approx({"progress": 30.0, "steps": -50.0})
    hx, hy = CORRIDOR_HOLE
    hole = _score("direct", (0.09, 0.1, *STILL), (hx, hy, *STILL), steps=10, moved=True)
    assert hole.terms["hole"] == -1_000.0
    goal = _score("direct", (0.25, 0.1, *STILL), (0.27, 0.1, *STILL), steps=25, goal=True)
    assert goal.terms["goal"] == 0.0 and goal.reward == pytest.approx(20.0 - 25.0)


# --- Eq. 5 and 6 by hand --------------------------------------------------------------------------


def test_q_update_follows_equations_5_and_6_to_the_digit() -> None:
    learner = _tiny()
    q_t = (0.05, 0.1, 0.0, 0.0, 0.0, 0.0)
    rec = _record(q_t, [0, 1], [0.75, 0.25])
    nxt = _record((0.08, 0.1, 0.0, 0.0, 0.0, 0.0), [2], [1.0])
    # 3 cm in 1 s: r = 3 - 10 = -7; the next experience has no cell: Q_hat = C = 50,000.
    scored = learner.primitive_ended(rec, Outcome(q_t, (0.08, 0.1, *STILL), 50), nxt)
    assert scored.reward == pytest.approx(-7.0)
    # Q <- 50,000 + 0.5 (-7 + 0.8 * 50,000 - 50,000) = 44,996.5 for both experiences used.
    assert learner.q_values(np.array(q_t), np.array([0, 1])) == pytest.approx([44_996.5, 44_996.5], abs=1e-9)
    assert learner.q_values(np.array(q_t), np.array([2]))[0] == 50_000.0
    # The next primitive uses 0 and 1 again from the same cells: Q_hat = 0.6 * 44,996.5 + 0.4 * 44,996.5.
    again = _record((0.0501, 0.1, 0.0, 0.0, 0.0, 0.0), [1, 0], [0.6, 0.4])
    learner.primitive_ended(nxt, Outcome(nxt.start_state, (0.09, 0.1, *STILL), 50), again)
    # experience 2: 50,000 + 0.5 (1 - 10 + 0.8 * 44,996.5 - 50,000) = 42,994.1
    assert learner.q_values(nxt.start_state, np.array([2]))[0] == pytest.approx(42_994.1, abs=1e-9)
    # A hole: Q_hat = 0, r = progress - time - 50,000 (and -50,000 for no progress if none was made).
    hx, hy = CORRIDOR_HOLE
    fell = learner.primitive_ended(
        again, Outcome(again.start_state, (hx, hy - 0.007, 0.0, 0.2, 0.0, 0.0), 50, moved=True), nxt
    )
    r = fell.reward
    assert "hole" in fell.terms and fell.restart
    assert learner.q_values(again.start_state, np.array([0]))[0] == pytest.approx(44_996.5 + 0.5 * (r - 44_996.5))
    assert learner.updates == 3


def test_a_frozen_learner_scores_but_does_not_learn() -> None:
    learner = _tiny()
    q = np.array([0.05, 0.1, 0.0, 0.0, 0.0, 0.0])
    every = np.array([0, 1, 2])
    assert np.array_equal(learner.scale(q, every), [1.0, 1.0, 1.0])  # every Q is C
    learner.learning = False
    learner.primitive_ended(_record(tuple(q), [0], [1.0]), Outcome(tuple(q), (0.05, 0.1, *STILL), 50), None)
    assert learner.updates == 0 and np.array_equal(learner.scale(q, every), [1.0, 1.0, 1.0])
    learner.learning = True
    learner.primitive_ended(_record(tuple(q), [0], [1.0]), Outcome(tuple(q), (0.05, 0.1, *STILL), 50), None)
    s = learner.scale(q, every)
    assert s[0] > 1.0 and np.array_equal(s[1:], [1.0, 1.0])  # no progress: pushed away
    assert learner.scale(q, np.array([2, 0]))[1] == s[0]


def test_practice_rescales_only_the_nearest_candidates_and_starts_neutral(shipped_demos: list[GameFile]) -> None:
    from labyrinth_core.learning.subgoal import decide

    agent = agent_from_games(MEDIUM, shipped_demos[:2], LearnerConfig(failure_scale=None))
    memory = agent.memory
    rng = np.random.default_rng(0)
    for i in rng.choice(len(memory), 20, replace=False):
        q = memory.states[i] + rng.normal(0, [0.005, 0.005, 0.02, 0.02, 0.005, 0.005])
        plain = decide(memory, q, 4, 4.0)
        seen: list[np.ndarray] = []
        ones = decide(memory, q, 4, 4.0, rescale=lambda idx: (seen.append(idx), np.ones(len(idx)))[1], candidates=4)
        assert plain.kind == ones.kind and plain.nearest == ones.nearest
        assert np.array_equal(plain.used, ones.used) and np.array_equal(plain.subgoal, ones.subgoal)
        assert len(seen[0]) <= 4 * len(memory.by_kind)  # only the candidates are looked up
        # pushing the nearest experience far away hands the choice to another candidate
        away = decide(memory, q, 4, 4.0, rescale=lambda idx: np.where(idx == plain.nearest, 1e9, 1.0))
        assert away.nearest != plain.nearest and plain.nearest not in away.used


def test_a_q_value_that_is_no_longer_a_number_is_a_clear_error() -> None:
    learner = _tiny()
    q = (0.05, 0.1, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(PracticeError, match="diverged"):
        learner.q.update(learner.relative(np.array(q), np.array([0])), np.array([0]), np.array([np.nan]), 0.5)
        learner.primitive_ended(_record(q, [1], [1.0]), Outcome(q, (0.06, 0.1, *STILL), 50), _record(q, [0], [1.0]))


def test_learner_settings_that_make_no_sense_are_refused() -> None:
    for bad in (
        {"alpha": 0.0},
        {"alpha": 1.5},
        {"gamma": -0.1},
        {"c": 0},
        {"beta": -1},
        {"q": "forest"},
        {"scale": "v3"},
        {"v1_floor": 1.0},
    ):
        with pytest.raises(ValidationError):
            PracticeLearnerConfig(**bad)


# --- with a real agent -----------------------------------------------------------------------------


def test_checkpoint_round_trip_is_exact(tmp_path: Path, shipped_demos: list[GameFile]) -> None:
    config = LearnerConfig(failure_scale=None)
    agent = agent_from_games(MEDIUM, shipped_demos[:1], config)
    learner = PracticeLearner.attach(agent)
    play_game(MEDIUM, agent, seed=0)
    assert learner.updates > 0 and len(learner.q.learned()) > 0
    save_checkpoint(learner, tmp_path / "learner")
    again = agent_from_games(MEDIUM, shipped_demos[:1], config)
    loaded = load_checkpoint(again, tmp_path / "learner")
    assert np.array_equal(loaded.q.keys, learner.q.keys) and np.array_equal(loaded.q.q, learner.q.q)
    assert np.array_equal(again.memory.scale, agent.memory.scale) and loaded.updates == learner.updates
    learner.learning = loaded.learning = False
    a = play_game(MEDIUM, agent, seed=7).result()
    b = play_game(MEDIUM, again, seed=7).result()
    assert a == b
    with np.load(tmp_path / "learner.npz", allow_pickle=False) as z:  # plain arrays, no pickled objects
        assert {"q.keys", "q.q", "memory_scale"} <= set(z.files)


@pytest.mark.parametrize("damage", ["fifo", "missing", "pickled", "not npz", "settings not json"])
def test_a_damaged_checkpoint_is_one_line_and_never_waits(
    tmp_path: Path, shipped_demos: list[GameFile], damage: str
) -> None:
    agent = agent_from_games(MEDIUM, shipped_demos[:1], LearnerConfig(failure_scale=None))
    save_checkpoint(PracticeLearner.attach(agent), tmp_path / "learner")
    npz, js = tmp_path / "learner.npz", tmp_path / "learner.json"
    if damage == "fifo":
        npz.unlink()
        os.mkfifo(npz)  # np.load would wait for a writer for ever
    elif damage == "missing":
        js.unlink()
    elif damage == "pickled":
        buf = io.BytesIO()
        np.savez(buf, q=np.array([{"a": 1}], dtype=object), allow_pickle=True)
        npz.write_bytes(buf.getvalue())
    elif damage == "not npz":
        npz.write_bytes(b"\x80\x04 a pickle, not a zip")
    else:
        js.write_text("{not json")
    fresh = agent_from_games(MEDIUM, shipped_demos[:1], LearnerConfig(failure_scale=None))
    with pytest.raises(PracticeError) as caught:
        load_checkpoint(fresh, tmp_path / "learner")
    message = str(caught.value)
    assert "\n" not in message and "allow_pickle" not in message and str(tmp_path) in message


def test_a_short_practice_run_improves_on_its_own_observation_run() -> None:
    """One demonstration the observing agent imitates badly (about 44 s a game, against the teacher's 23):
    15 practice games make the same agent, frozen, faster on the same test games."""
    from labyrinth_core.demos.store import DemoStore
    from labyrinth_core.learning.build import database, pick_demos
    from labyrinth_core.sim.game import GameRules

    store = DemoStore()
    picked = pick_demos(database(store, MEDIUM), 1, np.random.default_rng(6))
    agent = agent_from_games(MEDIUM, [store.load(e.id, MEDIUM) for e in picked], LearnerConfig(failure_scale=None))
    rules = GameRules(max_game_seconds=120)  # the observing agent needs minutes: its games stop at 120 s

    def test_games() -> list:
        return [play_game(MEDIUM, agent, seed=1000 + i, rules=rules).result() for i in range(3)]

    observed = test_games()
    learner = PracticeLearner.attach(agent)
    for i in range(15):
        play_game(MEDIUM, agent, seed=i, rules=rules)
    learner.learning = False
    practised = test_games()
    mean = lambda rs: float(np.mean([r.time for r in rs]))
    assert mean(practised) < 0.7 * mean(observed), (observed, practised)


def test_lwpr_q_starts_from_c_learns_toward_its_targets_and_round_trips() -> None:
    pytest.importorskip("labyrinth_core.learning.lwpr")  # learning/lwpr/ comes from the lwpr branch
    import json

    from labyrinth_core.learning.practice.q_lwpr import LwprQ

    q = LwprQ(50_000.0)
    rel = np.zeros((2, 6))
    rel[1] = 0.5
    both = np.array([0, 1])
    assert np.array_equal(q.values(rel, both), [50_000.0, 50_000.0]) and len(q.learned()) == 0
    for _ in range(20):  # a field predicts once it has 12 updates (the reference's 2 x inputs)
        q.update(rel[:1], np.array([0]), np.array([0.0]), 0.5)
    v = q.values(rel, both)
    assert v[0] < 25_000.0 and v[1] == 50_000.0  # experience 1 has no model: C
    assert list(q.learned()) == [0]
    arrays, meta = q.state()
    again = LwprQ.load(arrays, json.loads(json.dumps(meta)))
    assert np.array_equal(again.values(rel, both), v)
    assert again.bounds == q.bounds and q.bounds[0][1] == 50_000.0 and q.bounds[0][0] < v[0]


def test_an_lwpr_q_never_predicts_beyond_the_values_it_was_trained_toward() -> None:
    """A field's local model is linear in the query: trained on a slope near its experience, it runs on
    without bound further out. Q is held within the values the model was trained toward (C among them)."""
    import json

    from labyrinth_core.learning.practice.q_lwpr import LwprQ

    q = LwprQ(20_000.0)
    rng = np.random.default_rng(0)
    trained = []
    for _ in range(60):  # Q rising steeply along the first input, near the experience's own start
        x = np.zeros((1, 6))
        x[0, 0] = rng.uniform(-0.05, 0.05)
        target = 20_000.0 + 400_000.0 * x[0, 0]
        trained.append(float(q.values(x, np.array([0]))[0]) + 0.5 * (target - float(q.values(x, np.array([0]))[0])))
        q.update(x, np.array([0]), np.array([target]), 0.5)
    far = np.zeros((1, 6))
    far[0, 0] = 0.3  # six times the trained span away
    raw = q.models[0].predict(far[0])[0]
    lo, hi = q.bounds[0]
    assert raw > hi  # the model itself extrapolates past every value it was trained toward
    assert q.values(far, np.array([0]))[0] == hi == max(trained + [20_000.0])
    assert lo == min(trained + [20_000.0])
    # a checkpoint from before the bounds were kept loads unbounded, as it was saved
    arrays, meta = q.state()
    del arrays["bounds"]
    old = LwprQ.load(arrays, json.loads(json.dumps(meta)))
    assert old.values(far, np.array([0]))[0] == raw
