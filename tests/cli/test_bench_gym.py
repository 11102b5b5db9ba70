"""`labyrinth bench gym`: the native vector env beside SyncVectorEnv, its --json contract and user mistakes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.experiments import bench_gym
from labyrinth_core.sim.vector_env import LabyrinthVectorEnv
from tests.helpers import corridor

pytest.importorskip("gymnasium", reason="gymnasium is not installed (pip install 'labyrinth[gym]')")

TINY = ("--maze", "brio-easy", "--envs", "2", "--round-steps", "5", "--rounds", "2", "--seed", "3")


def test_json_contract_at_a_tiny_size(capsys):
    assert main(["bench", "gym", "--json", *TINY]) == 0
    f = json.loads(capsys.readouterr().out)
    assert {k: f[k] for k in ("maze", "num_envs", "steps_per_round", "rounds", "seed", "clock")} == {
        "maze": "brio-easy",
        "num_envs": 2,
        "steps_per_round": 5,
        "rounds": 2,
        "seed": 3,
        "clock": "process",
    }
    for key in ("native_steps_per_s", "sync_steps_per_s"):
        assert isinstance(f[key], int) and f[key] > 0
    assert f["ratio"] == pytest.approx(f["native_steps_per_s"] / f["sync_steps_per_s"], rel=1e-2)
    assert f["target_ratio"] == 3.0 and f["same_observations"] is True and f["gymnasium"]


def test_text_output(capsys):
    assert main(["bench", "gym", *TINY, "--wall-clock"]) == 0
    text = capsys.readouterr().out
    assert "brio-easy: N = 2 sub-environments" in text and "wall time" in text
    assert "native (vector_entry_point)" in text and "ratio" in text and "the same" in text


def test_it_times_the_native_env_and_the_sync_one(monkeypatch):
    seen = []
    real = bench_gym._timed_steps
    monkeypatch.setattr(bench_gym, "_timed_steps", lambda envs, *a: seen.append(type(envs).__name__) or real(envs, *a))
    bench_gym.bench_gym("brio-easy", num_envs=2, round_steps=3, rounds=2)
    assert seen == [LabyrinthVectorEnv.__name__, "SyncVectorEnv"] * 3  # warm-up, then each round in turn


def test_a_maze_file_or_a_one_line_error(capsys, tmp_path):
    path = tmp_path / "corridor.json"
    path.write_text(corridor().model_dump_json())
    tiny = ("--envs", "2", "--round-steps", "3", "--rounds", "1")
    assert main(["bench", "gym", "--json", "--maze", str(path), *tiny]) == 0
    assert json.loads(capsys.readouterr().out)["maze"] == "corridor"
    assert main(["bench", "gym", "--maze", "no-such-maze", *tiny]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and "no maze 'no-such-maze'" in err


@pytest.mark.parametrize("flag", ["--envs", "--round-steps", "--rounds"])
def test_counts_below_one_are_one_line_errors(capsys, flag):
    assert main(["bench", "gym", flag, "0"]) == 2
    _, err = capsys.readouterr()
    assert err.strip() == f"labyrinth: error: {flag} must be at least 1, got 0"


_WITHOUT_GYM = """
import sys
sys.modules["gymnasium"] = None  # as if the optional extra were not installed
from labyrinth_core.cli.main import main
sys.exit(main(["bench", "gym", "--envs", "2", "--round-steps", "2", "--rounds", "1"]))
"""


def test_without_gymnasium_a_one_line_error():
    out = subprocess.run([sys.executable, "-c", _WITHOUT_GYM], capture_output=True, text=True)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip() == "labyrinth: error: bench gym needs gymnasium: pip install 'labyrinth[gym]'"
