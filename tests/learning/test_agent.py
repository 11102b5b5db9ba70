"""The agent learned from observation, end to end: from the shipped demonstrations to a game,
the `agent` policy spec, the observe experiment's CLI and the agent benchmark."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.errors import LabyrinthError, PolicyError
from labyrinth_core.learning.build import agent_from_games, observed_instances
from labyrinth_core.learning.pieces import continuations, split_instance
from labyrinth_core.policies import make_policy
from labyrinth_core.segmentation import SegmenterConfig
from labyrinth_core.segmentation.primitives import PrimitiveInstance, PrimitiveType
from labyrinth_core.sim.game import Game, GameRules, Observation, run_game
from labyrinth_core.sim.maze import load_maze
from tests.helpers import MEDIUM


def test_agent_from_shipped_demos_completes_the_default_maze(shipped_demos: list[GameFile]) -> None:
    agent = agent_from_games(MEDIUM, shipped_demos)
    game = run_game(MEDIUM, agent, seed=3)
    result = game.result()
    assert result.completed, result
    assert result.time < 60.0, result  # the teacher takes about 23 s
    # the per-step log: every step names the primitive that ran, its subgoal and the experiences used
    log = agent.log
    assert len(log.step_primitive) == result.steps
    kinds = {r.kind for r in log.records}
    assert len(kinds) >= 3
    for k in (0, result.steps // 2, result.steps - 1):
        rec = log.per_step(k)
        assert rec.start_step <= k and len(rec.used) >= 1 and rec.subgoal.shape == (6,)
        assert all(agent.memory.kind_of(int(i)) == rec.kind for i in rec.used)
        assert np.isclose(rec.weights.sum(), 1.0)


def test_the_learner_never_reads_the_teachers_intent_labels(shipped_demos: list[GameFile]) -> None:
    assert any(g.meta.intent for g in shipped_demos)
    blind = [
        GameFile(meta=g.meta.model_copy(update={"intent": None}), arrays=g.arrays, path=g.path) for g in shipped_demos
    ]
    a = observed_instances(shipped_demos[:2], MEDIUM)
    b = observed_instances(blind[:2], MEDIUM)
    assert [(p.kind, p.start, p.end) for p in a] == [(p.kind, p.start, p.end) for p in b]
    r1 = run_game(MEDIUM, agent_from_games(MEDIUM, shipped_demos[:2]), seed=5).result()
    r2 = run_game(MEDIUM, agent_from_games(MEDIUM, blind[:2]), seed=5).result()
    assert r1 == r2


def test_a_fall_makes_the_experiences_behind_it_look_farther_for_the_rest_of_the_game(
    shipped_demos: list[GameFile],
) -> None:
    agent = agent_from_games(MEDIUM, shipped_demos[:1])
    agent.reset(0)
    x, y = MEDIUM.start
    agent.act(Observation((x, y), (0.0, 0.0), (0.0, 0.0), 0.0))
    first = agent.log.records[0]
    for k in range(1, 4):  # rolling on a little
        agent.act(Observation((x, y), (0.0, 0.0), (0.0, 0.0), k / 60))
    # the ball is put back elsewhere with the board level: an observer sees a jump
    agent.act(Observation((0.1, 0.1), (0.0, 0.0), (0.0, 0.0), 4 / 60))
    assert agent.log.records[0].reason == "moved"
    assert np.all(agent._avoid[first.used] > 1.0)
    # each experience behind the fall once: x10 (failure_scale), the nearest too (it is also in `used`)
    behind = np.union1d(first.used, [first.nearest])
    assert np.all(agent._avoid[behind] == agent.config.failure_scale)
    assert np.all(np.delete(agent._avoid, behind) == 1.0)
    agent.reset(1)
    assert np.all(agent._avoid == 1.0)  # a new game starts with the memory as observed


def test_curved_primitives_become_chains_of_straight_pieces() -> None:
    t = np.linspace(0, np.pi / 2, 61)
    pos = np.stack([0.1 + 0.05 * np.sin(t), 0.1 + 0.05 * (1 - np.cos(t))], axis=1)  # a quarter circle
    states = np.concatenate([pos, np.zeros((61, 4))], axis=1)
    inst = PrimitiveInstance(PrimitiveType.GUIDE, 100, 160, states[0], states[60], states[:60], np.zeros((60, 2)))
    pieces = split_instance(inst, 0.003, 6)
    assert len(pieces) >= 3
    assert pieces[0].start == 100 and pieces[-1].end == 160
    for a, b in zip(pieces, pieces[1:]):
        assert a.end == b.start and np.allclose(a.subgoal, b.state)
    for p in pieces:
        chord = p.subgoal[:2] - p.state[:2]
        rel = p.states[:, :2] - p.state[:2]
        off = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / np.linalg.norm(chord)
        assert off.max() <= 0.003 + 1e-9
    rest = continuations([inst], every=10, min_remaining=12, min_distance=0.0)
    assert [c.start for c in rest] == [110, 120, 130, 140]
    assert all(np.allclose(c.subgoal, inst.subgoal) for c in rest)


def test_agent_policy_spec() -> None:
    agent = make_policy("agent:k=2,seed=4")
    game = Game(MEDIUM, record=False)
    run_game(MEDIUM, agent, seed=0, game=game)
    assert game.steps > 0
    for bad in (
        "agent:k=x",
        "agent:k=2,demos=a",
        "agent:colour=red",
        "agent:k=0",
        "agent:maze=nowhere",
        "agent:demos=no-such-game",
        "agent:k=51",
        "agent:seed=-1",
    ):
        with pytest.raises(LabyrinthError):
            make_policy(bad)
    easy = load_maze("brio-easy")
    with pytest.raises(PolicyError, match="learned on maze"):
        run_game(easy, make_policy("agent:k=1"), seed=0)


def test_observe_experiment_cli_writes_summary_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "obs"
    args = [
        "experiment",
        "observe",
        "--demos",
        "1..2",
        "--trials",
        "2",
        "--test-games",
        "1",
        "--seed",
        "3",
        "--out",
        str(out),
        "--no-progress",
        "--json",
        "--max-seconds",
        "60",
    ]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary["by_demos"]) == {"1", "2"}
    for s in summary["by_demos"].values():
        assert {"mean_time", "std_time", "mean_falls", "mean_resets", "capped_games"} <= set(s)
        assert s["games"] == 2
    assert summary["teacher_mean_time"] > 0 and summary["config"]["trials"] == 2
    for name in ("results.csv", "summary.json", "observe_bars.png", "observe_games.png"):
        assert (out / name).stat().st_size > 0
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 4
    # run again: every trial is already there, the same summary comes out
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["by_demos"] == summary["by_demos"]
    # more trials grow the folder: the two kept, one more per k played
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json")}
    grown = [*args[:4], "--trials", "3", *args[6:]]
    assert main(grown) == 0
    assert json.loads(capsys.readouterr().out)["config"]["trials"] == 3
    assert len(list((out / "trials").glob("*.json"))) == 6
    assert {n: t for n, t in stamps.items()} == {
        p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json") if p.name in stamps
    }
    # so do more numbers of demonstrations: k = 1 and 2 kept, k = 3 played, the summary of all three
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json")}
    assert main([*grown[:2], "--demos", "1..3", *grown[4:]]) == 0
    assert set(json.loads(capsys.readouterr().out)["by_demos"]) == {"1", "2", "3"}
    assert len(list((out / "trials").glob("*.json"))) == 9
    assert stamps == {p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json") if p.name in stamps}
    # other settings in the same folder are refused, with one line
    assert main([*args[:-2], "--games", "2"]) == 2
    assert "other settings" in capsys.readouterr().err
    assert main(["experiment", "observe", "--demos", "0..2", "--out", str(out)]) == 2


def test_bench_agent_reports_the_contract_keys() -> None:
    from labyrinth_core.experiments.bench_agent import bench_agent

    f = bench_agent(demos=2, games=1, memory_size=300, queries=200, database_games=4, warm_games=2)
    for key in ("selection_us", "action_us", "realtime_factor", "practice_cost_ratio", "practice_cost_ratio_lwpr"):
        assert f[key] > 0
    assert f["memory_instances"] == 300 and f["practice_warm_games"] == 2
    assert set(f["decisions_per_game_s"]) == {"observe", "tables", "lwpr"}
    assert all(0 < v < 60 for v in f["decisions_per_game_s"].values())  # at most one a 60 Hz step
    for part in ("tables", "lwpr"):  # the updates were timed, and taking them out leaves less than the whole
        assert f["practice_update_us"][part] > 0
        assert (
            0
            < f["practice_cost_ratio_without_update"][part]
            < f[f"practice_cost_ratio{'' if part == 'tables' else '_lwpr'}"]
        )
    assert set(f["targets"]) == {
        "selection_us",
        "action_us",
        "realtime_factor",
        "practice_cost_ratio",
        "practice_cost_ratio_lwpr",
    }


def test_live_agent_run_for_the_app() -> None:
    from labyrinth_core.learning.live import AgentRun

    run = AgentRun.start(MEDIUM, k=2, seed=1)
    first = run.step(1)
    assert first.step == 1 and first.primitive and len(first.memory_points) >= 1
    assert np.isclose(sum(first.memory_weights), 1.0)
    json.dumps(first.to_dict())  # plain data the app can send to a browser
    frame = first
    while not run.done and frame.step < 600:
        frame = run.step(4)
    assert frame.step > first.step and frame.clock >= frame.step / 60 - 1e-9
    again = run.restart(2)
    assert again.step == 0 and not run.done


def test_an_agent_given_the_mazes_path_progress_shares_it(shipped_demos: list[GameFile]) -> None:
    from labyrinth_core.learning.build import agent_from_instances
    from labyrinth_core.sim.progress import PathProgress

    instances = observed_instances(shipped_demos[:1], MEDIUM)
    shared = PathProgress(MEDIUM)
    agent = agent_from_instances(MEDIUM, instances, progress=shared)
    own = agent_from_instances(MEDIUM, instances)
    assert agent.path is shared and own.path is not shared
    assert np.array_equal(agent.memory.progress, own.memory.progress)


def test_learners_and_segmenter_see_only_what_an_observer_sees() -> None:
    """Source check: no learner or segmenter module reads the teacher's intent labels (only the
    segmenter's scoring does) or the simulator (BoardSim, pymunk, its contact reports)."""
    import ast

    import labyrinth_core

    root = Path(labyrinth_core.__file__).parent
    files = [*root.glob("learning/*.py"), *root.glob("segmentation/*.py"), *root.glob("experiments/*.py")]
    files.remove(root / "experiments" / "bench_sim.py")  # times the simulator itself; it learns nothing
    files.remove(root / "experiments" / "bench_qlearn.py")  # times the simulator's share of a learning run
    assert len(files) > 15
    for f in files:
        tree = ast.parse(f.read_text())
        names = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
        names |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        modules |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
        rel = f.relative_to(root).as_posix()
        if rel != "segmentation/stats.py":  # the agreement score compares with the labels
            assert "intent" not in names and "IntentSpan" not in imported, rel
        assert not any("pymunk" in m for m in modules), rel
        assert not ({"BoardSim", "WallContact"} & (names | imported)), rel
        assert "sim" not in names or rel == "learning/live.py", rel  # live.py reads the ball to draw it


def test_the_agent_runs_on_the_games_physics(shipped_demos: list[GameFile]) -> None:
    from labyrinth_core.sim.physics import PhysicsConfig

    slow = PhysicsConfig(control_hz=30, max_tilt=0.1)
    agent = agent_from_games(MEDIUM, shipped_demos[:1], physics=slow)
    assert agent.dt == slow.dt and agent.max_tilt == 0.1
    assert agent._timeout_steps == 120  # 4 s at 30 Hz
    game = run_game(MEDIUM, agent, seed=0, physics=slow, rules=GameRules(max_game_seconds=5))
    assert all(abs(c) <= 0.1 for cmd in game.recording.command for c in cmd)


def _starting_at_rest(instances: list[PrimitiveInstance], steps: int = 10) -> int:
    """Instances of the moving primitives whose ball stays at rest for their first `steps` steps."""
    moving = {
        PrimitiveType.ROLL_TO_CORNER,
        PrimitiveType.ROLL_FROM_WALL,
        PrimitiveType.ROLL_OFF_WALL,
        PrimitiveType.GUIDE,
    }
    n = 0
    for p in instances:
        st = np.asarray(p.states, dtype=float).reshape(-1, 6)
        if p.kind in moving and len(st) > steps and np.all(np.hypot(st[:steps, 2], st[:steps, 3]) < 0.01):
            n += 1
    return n


def test_the_learners_segmenter_settings_cut_its_demonstrations(shipped_demos: list[GameFile]) -> None:
    """The teacher holds the board in a corner leaning a little into it, sometimes more than the
    0.02 rad the segmenter calls level. Where only a level board holds the ball (`corner_hold` "level")
    that pause opens the next primitive, at rest; by default (and with `level_tilt` 0.03) it is the
    Corner's, and no moving primitive starts at rest."""
    from labyrinth_core.learning.config import LearnerConfig

    cfg = LearnerConfig.model_validate({"segmenter": {"corner_hold": "level"}})
    games = shipped_demos[:20]
    assert _starting_at_rest(observed_instances(games, MEDIUM, cfg.segmenter)) > 0
    assert _starting_at_rest(observed_instances(games, MEDIUM)) == 0
    wider_band = SegmenterConfig(corner_hold="level", level_tilt=0.03)
    assert _starting_at_rest(observed_instances(games, MEDIUM, wider_band)) == 0
    # the agent is built from the instances its settings cut
    default, level = agent_from_games(MEDIUM, games[:5]), agent_from_games(MEDIUM, games[:5], cfg)
    assert len(level.memory) != len(default.memory) or not np.array_equal(level.memory.states, default.memory.states)
