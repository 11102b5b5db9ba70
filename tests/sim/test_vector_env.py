"""LabyrinthVectorEnv: gymnasium's vector protocol on the batched game, equal to N single envs to the bit."""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from labyrinth_core.sim.env import ENV_ID, LabyrinthEnv
from labyrinth_core.sim.game import Event, GameRules
from labyrinth_core.sim.vector_env import LabyrinthVectorEnv
from tests.helpers import corridor

gym = pytest.importorskip("gymnasium", reason="gymnasium is not installed (pip install 'labyrinth[gym]')")


def _sync(n: int, **kwargs: Any) -> Any:
    return gym.vector.SyncVectorEnv([lambda: LabyrinthEnv(**kwargs) for _ in range(n)])


def _assert_infos_equal(native: dict[str, Any], sync: dict[str, Any], where: str) -> None:
    assert sorted(native) == sorted(sync), where
    for key, value in sync.items():
        if isinstance(value, dict):
            _assert_infos_equal(native[key], value, f"{where} {key}")
        else:
            mine = native[key]
            assert mine.dtype == value.dtype and np.array_equal(mine, value), f"{where} info[{key!r}]"


def _drive(n: int, steps: int, actions: Any, native: Any = None, sync: Any = None, **kwargs: Any) -> dict[str, int]:
    """Step the native env and SyncVectorEnv of single envs (by default made with `kwargs`) with the same
    seed and actions; every array bit-equal at every step. Returns how many terminations, truncations,
    holes, resets and autoresets were crossed."""
    native = native or LabyrinthVectorEnv(n, **kwargs)
    sync = sync or _sync(n, **kwargs)
    obs, info = native.reset(seed=11)
    obs_s, info_s = sync.reset(seed=11)
    assert np.array_equal(obs, obs_s)
    _assert_infos_equal(info, info_s, "reset")
    counts = {"terminated": 0, "truncated": 0, "holes": 0, "resets": 0, "autoresets": 0}
    done = np.zeros(n, dtype=bool)
    for t in range(steps):
        a = actions(t)
        mine, theirs = native.step(a), sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), mine[:4], theirs[:4]):
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), f"step {t}: {name}"
        _assert_infos_equal(mine[4], theirs[4], f"step {t}")
        obs, reward, terminated, truncated, info = mine
        assert native.observation_space.contains(obs)
        # NEXT_STEP: the boards that ended last step start again, reward 0, clock 0
        counts["autoresets"] += int(done.sum())
        assert (
            (reward[done] == 0).all() and (info["time"][done] == 0).all() and not (terminated | truncated)[done].any()
        )
        done = terminated | truncated
        counts["terminated"] += int(terminated.sum())
        counts["truncated"] += int(truncated.sum())
        counts["holes"] += int(np.count_nonzero(info["events"] & Event.HOLE))
        counts["resets"] += int(np.count_nonzero(info["events"] & Event.RESET))
    counts["pending"] = int(done.sum())
    assert [r.random() for r in native.np_random] == [e.np_random.random() for e in sync.envs]
    return counts


def test_equals_sync_vector_env_of_single_envs_through_every_kind_of_ending():
    # Six boards on the corridor, each pushed towards the goal at its own strength, with noise: goals,
    # holes, no-progress resets and clock caps, and dozens of autoresets, within a few thousand steps.
    n = 6
    rng = np.random.default_rng(0)
    bias = np.stack([np.linspace(-0.02, 0.1, n), np.zeros(n)], axis=1)
    actions = np.clip(rng.normal(0.0, 0.05, (1500, n, 2)) + bias, -0.14, 0.14)
    rules = GameRules(no_progress_seconds=1.0, max_game_seconds=14.0, penalty_seconds=5.0)
    counts = _drive(n, len(actions), actions.__getitem__, maze=corridor(), rules=rules)
    assert counts["terminated"] >= 20 and counts["truncated"] >= 5 and counts["holes"] >= 2 and counts["resets"] >= 20
    # every ended game but those of the last step was restarted by the step after it
    assert counts["autoresets"] == counts["terminated"] + counts["truncated"] - counts["pending"]


def test_equals_sync_vector_env_on_a_shipped_maze():
    n = 4
    # a random walk of the tilt rolls the balls far enough to find holes
    actions = np.clip(np.cumsum(np.random.default_rng(5).normal(0.0, 0.01, (600, n, 2)), axis=0), -0.14, 0.14)
    counts = _drive(n, len(actions), actions.__getitem__, maze="brio-hard", rules=GameRules(max_game_seconds=3.0))
    assert counts["truncated"] >= 3 * n and counts["holes"] >= 1


def test_max_episode_steps_as_make_vec_sync_with_time_limits():
    n, limit = 4, 100
    kwargs = {"maze": corridor(), "rules": GameRules(no_progress_seconds=0.5), "max_episode_steps": limit}
    native = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", **kwargs)
    assert native.max_episode_steps == limit
    bias = np.stack([np.linspace(0.0, 0.12, n), np.zeros(n)], axis=1)
    actions = np.clip(np.random.default_rng(3).normal(0.0, 0.04, (800, n, 2)) + bias, -0.14, 0.14)
    counts = _drive(n, len(actions), actions.__getitem__, native, sync)
    # games cut off at the limit and games that reached the goal before it
    # (the game cap, 180 s, is far: every truncation is the limit's, its game unfinished)
    assert counts["truncated"] >= 8 and counts["terminated"] >= 8 and counts["resets"] >= 5
    with pytest.raises(ValueError, match="max_episode_steps"):
        LabyrinthVectorEnv(2, maze=corridor(), max_episode_steps=0)


def test_a_partial_reset_as_sync_vector_env():
    n = 3
    native, sync = LabyrinthVectorEnv(n, maze=corridor()), _sync(n, maze=corridor())
    actions = np.clip(np.random.default_rng(1).normal(0.03, 0.05, (120, n, 2)), -0.14, 0.14)
    for envs in (native, sync):
        envs.reset(seed=0)
        for a in actions[:60]:
            envs.step(a)
    mask = np.array([True, False, True])
    (obs, info), (obs_s, info_s) = (e.reset(seed=[5, 6, 7], options={"reset_mask": mask}) for e in (native, sync))
    assert np.array_equal(obs, obs_s) and native.np_random_seed == sync.np_random_seed == (5, 1, 7)
    _assert_infos_equal(info, info_s, "partial reset")
    assert info["_time"].tolist() == [True, False, True] and obs[0].tolist() == [0.03, 0.1, 0.0, 0.0, 0.0, 0.0]
    assert obs[1, 0] > 0.04  # the middle board plays on
    for t, a in enumerate(actions[60:]):
        mine, theirs = native.step(a), sync.step(a)
        for x, y in zip(mine[:4], theirs[:4]):
            assert np.array_equal(x, y), f"step {t}"
        _assert_infos_equal(mine[4], theirs[4], f"step {t}")
    for bad in (np.array([1, 0, 1]), np.array([True, False]), np.zeros(3, dtype=bool)):
        with pytest.raises(ValueError, match="reset_mask"):
            native.reset(options={"reset_mask": bad})


def test_make_vec_returns_it_with_batched_and_single_spaces():
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", maze="brio-easy")
    assert isinstance(envs, LabyrinthVectorEnv) and isinstance(envs, gym.vector.VectorEnv) and envs.num_envs == 3
    assert isinstance(gym.make_vec(ENV_ID, num_envs=2), LabyrinthVectorEnv)  # the default mode picks it too
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    single = LabyrinthEnv("brio-easy")
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, 3)
    assert envs.action_space.shape == (3, 2) and envs.observation_space.shape == (3, 6)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, 6) and envs.observation_space.contains(obs)
    obs, reward, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert reward.shape == terminated.shape == truncated.shape == (3,) and reward.dtype == np.float64
    envs.close()
    assert envs.closed


def test_seeds_per_sub_environment_as_sync_vector_env():
    envs, sync = LabyrinthVectorEnv(3, maze=corridor()), _sync(3, maze=corridor())
    envs.reset(seed=40)
    sync.reset(seed=40)
    assert envs.np_random_seed == sync.np_random_seed == (40, 41, 42)
    envs.reset(seed=[7, None, 9])  # None keeps that sub-environment's generator
    assert envs.np_random_seed == (7, 41, 9)
    envs.reset()
    assert envs.np_random_seed == (7, 41, 9)
    with pytest.raises(ValueError, match="one per sub-environment"):
        envs.reset(seed=[1, 2])


def test_user_mistakes_are_refused():
    with pytest.raises(ValueError, match="num_envs"):
        LabyrinthVectorEnv(0, maze=corridor())
    envs = LabyrinthVectorEnv(2, maze=corridor())
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros((2, 2)))
    envs.reset()
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        envs.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="reset options"):
        envs.reset(options={"start": {"position": (0.1, 0.1)}})
    with pytest.raises(gym.error.ResetNeeded):
        LabyrinthVectorEnv(2, maze=corridor()).reset(options={"reset_mask": np.array([True, False])})


_WITHOUT_GYM = """
import sys
sys.modules["gymnasium"] = None  # as if the optional extra were not installed
import numpy as np
from labyrinth_core.sim.env import Box
from labyrinth_core.sim.vector_env import LabyrinthVectorEnv
envs = LabyrinthVectorEnv(2, maze="brio-easy")
assert type(envs.action_space) is Box and envs.action_space.shape == (2, 2)
obs, info = envs.reset(seed=1)
assert envs.np_random_seed == (1, 2) and envs.observation_space.contains(obs)
obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample(envs.np_random[0]))
assert envs.observation_space.contains(obs) and reward.shape == (2,)
envs.close()
assert envs.closed
print("ok", type(envs).__mro__[1].__name__)
"""


def test_works_without_gymnasium():
    out = subprocess.run([sys.executable, "-c", _WITHOUT_GYM], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ok", "object"]


def test_gymnasium_vector_wrappers_see_the_same_episodes():
    kwargs = {"maze": corridor(), "rules": GameRules(no_progress_seconds=0.5, max_game_seconds=5.0)}
    episodes = []
    for mode in ("vector_entry_point", "sync"):
        envs = gym.wrappers.vector.RecordEpisodeStatistics(
            gym.make_vec(ENV_ID, num_envs=3, vectorization_mode=mode, **kwargs)
        )
        envs.reset(seed=0)
        rng = np.random.default_rng(0)
        seen = []
        for t in range(400):
            *_, info = envs.step(np.clip(rng.normal(0.05, 0.05, (3, 2)), -0.14, 0.14))
            if "episode" in info:
                done = info["_episode"]
                seen.append((t, info["episode"]["r"][done].tolist(), info["episode"]["l"][done].tolist()))
        episodes.append(seen)
    assert len(episodes[0]) >= 5 and episodes[0] == episodes[1]
