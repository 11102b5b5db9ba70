"""LabyrinthEnv: a real gymnasium.Env with the paper's direct Q-learning reward."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from labyrinth_core.sim.env import ENV_ID, REWARD_HOLE, LabyrinthEnv, step_reward
from labyrinth_core.sim.game import Event, GameRules
from labyrinth_core.sim.physics import BoardState
from labyrinth_core.sim.raster import BALL, HOLE
from tests.helpers import corridor


def test_passes_the_gymnasium_checker_without_a_warning():
    env = LabyrinthEnv()
    assert isinstance(env, gym.Env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)  # rendering: checked through gymnasium.make below
    assert env.observation_space.shape == (6,) and env.action_space.shape == (2,)
    assert env.action_space.high.tolist() == [0.14, 0.14]


def test_rgb_array_renders_the_board_from_above_with_the_ball_where_it_is():
    env = gym.make(ENV_ID, maze="brio-easy", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)  # rendering checked too
    assert env.metadata["render_fps"] == 60
    env.reset(seed=0)
    first = env.render()
    maze = env.unwrapped.maze
    assert first.dtype == np.uint8 and first.shape == (
        round(maze.field_size[1] * 1600),
        round(maze.field_size[0] * 1600),
        3,
    )
    x, y = env.unwrapped.game.sim.position
    row, col = int((maze.field_size[1] - y) * 1600), int(x * 1600)
    assert tuple(first[row, col]) == BALL
    for _ in range(60):
        env.step(np.array([0.05, 0.05]))
    moved = env.render()
    assert tuple(moved[row, col]) != BALL and (moved == np.array(BALL)).all(axis=2).sum() > 20
    hole = maze.holes[0].centre
    assert tuple(first[int((maze.field_size[1] - hole[1]) * 1600), int(hole[0] * 1600)]) == HOLE
    assert LabyrinthEnv("brio-easy").render() is None  # no render_mode: nothing drawn
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        LabyrinthEnv("brio-easy", render_mode="human")


def test_registered_with_gymnasium():
    env = gym.make(ENV_ID, maze="brio-easy")
    obs, _info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, _info = env.step(np.array([0.02, 0.0]))
    assert isinstance(reward, float) and not terminated and not truncated
    env.close()


def test_rewards_are_distance_in_cm_times_ten_minus_one():
    env = LabyrinthEnv(corridor())
    obs, info = env.reset(options={"start": {"position": (0.05, 0.1), "tilt": (0.05, 0.0)}})
    assert info["progress_m"] == pytest.approx(0.02)
    for _ in range(30):
        before = env.game.progress.arc_length(obs[0], obs[1])
        obs, reward, terminated, truncated, info = env.step(np.array([0.05, 0.0]))
        after = env.game.progress.arc_length(obs[0], obs[1])
        assert reward == pytest.approx((after - before) * 100 * 10 - 1, abs=1e-9)
        assert info["events"] == 0 and not (terminated or truncated)
    assert after > 0.03  # it did roll forward, so some rewards were above -1
    back = [env.step(np.array([-0.14, 0.0]))[1] for _ in range(40)]
    assert min(back) < -4  # rolling back along the path is paid for


def test_a_hole_costs_1000_and_the_game_goes_on():
    env = LabyrinthEnv(corridor())
    aim = np.array([0.07, 0.03])
    env.reset(options={"start": BoardState(position=(0.03, 0.1), tilt=(0.07, 0.03))})
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(aim)
        if info["events"] & Event.HOLE:
            break
    assert reward == REWARD_HOLE and info["hole_falls"] == 1 and info["clock"] == pytest.approx(info["time"] + 10)
    assert not terminated and not truncated
    # The next step counts progress from where the ball was put, not from the hole.
    before = info["progress_m"]
    assert before == pytest.approx(env.game.progress.arc_length(obs[0], obs[1]))
    obs, reward, *_ = env.step(np.array([0.0, 0.0]))
    assert reward == pytest.approx(-1.0, abs=1e-6)


def test_the_goal_terminates_with_reward_zero():
    env = LabyrinthEnv(corridor())
    env.reset(options={"start": {"position": (0.22, 0.1), "tilt": (0.05, 0.0)}})
    for _ in range(600):
        _obs, reward, terminated, truncated, info = env.step(np.array([0.05, 0.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated and reward == 0.0
    assert info["result"]["completed"] and info["to_go_m"] < 0.02
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0, 0.0]))


def test_the_game_cap_truncates():
    env = LabyrinthEnv(corridor(), rules=GameRules(max_game_seconds=1.0))
    env.reset()
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 60 and not info["result"]["completed"]
    obs, info = env.reset()  # a new game
    assert info["time"] == 0.0 and obs.tolist() == [0.03, 0.1, 0.0, 0.0, 0.0, 0.0]


def test_same_actions_same_episode_and_seeded_np_random():
    actions = np.clip(np.cumsum(np.random.default_rng(2).normal(0, 0.01, (400, 2)), axis=0), -0.14, 0.14)

    def episode() -> list:
        env = LabyrinthEnv()
        obs, _ = env.reset(seed=7)
        out = [(obs.tobytes(), float(env.np_random.random()))]
        for a in actions:
            obs, r, _term, _trunc, info = env.step(a)
            out.append((obs.tobytes(), r, info["events"]))
        return out

    assert episode() == episode()


@pytest.mark.parametrize(
    "options, match",
    [
        ({"colour": 1}, "unknown reset option"),
        ({"start": {"velocity": (0, 0)}}, '"position"'),
        ({"start": {"position": (0.1, 0.1), "spin": 1}}, "unknown key"),
        ({"start": {"position": (1.1, 0.1)}}, "outside"),
        ({"start": {"position": (0.1, float("nan"))}}, "finite"),
        ({"start": {"position": (0.1, 0.1), "tilt": (0.3, 0)}}, "tilt limit"),
    ],
)
def test_bad_reset_options_are_refused(options, match):
    with pytest.raises(ValueError, match=match):
        LabyrinthEnv(corridor()).reset(options=options)


def test_bad_actions_are_refused():
    env = LabyrinthEnv(corridor())
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))


def test_step_reward_cases():
    assert step_reward(Event(0), 0.01) == pytest.approx(9.0)
    assert step_reward(Event(0), -0.002) == pytest.approx(-3.0)
    assert step_reward(Event.HOLE, 0.05) == -1000.0
    assert step_reward(Event.GOAL, 0.05) == 0.0
    assert step_reward(Event.RESET, 0.0) == -1.0


_WITHOUT_GYM = """
import sys
sys.modules["gymnasium"] = None  # as if the optional extra were not installed
import numpy as np
from labyrinth_core.sim.env import Box, LabyrinthEnv
env = LabyrinthEnv()
assert type(env.observation_space) is Box and type(env.action_space) is Box
obs, info = env.reset(seed=1)
assert env.observation_space.contains(obs)
a = env.action_space.sample(env.np_random)
assert env.action_space.contains(a)
obs, reward, terminated, truncated, info = env.step(a)
assert env.observation_space.contains(obs) and isinstance(reward, float)
print("ok", type(env).__mro__[1].__name__)
"""


def test_works_without_gymnasium():
    out = subprocess.run([sys.executable, "-c", _WITHOUT_GYM], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ok", "object"]
