"""Executors: local processes and Ray give the same records; a Ray address that does not answer
is a clear error within seconds, not Ray's two-minute wait."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from labyrinth_core.experiments.compare import CompareConfig, run_compare
from labyrinth_core.experiments.errors import ExperimentError
from labyrinth_core.experiments.executors import LocalExecutor, RayExecutor, check_ray_address, make_executor
from labyrinth_core.experiments.trials import run_trials


def _cube(spec: int) -> int:
    return spec**3


def test_the_local_executor_runs_every_spec_in_processes_or_in_line() -> None:
    for jobs in (1, 2):
        got: list[int] = []
        run_trials(list(range(6)), _cube, got.append, progress=False, executor=LocalExecutor(jobs))
        assert sorted(got) == [k**3 for k in range(6)]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens once the socket is closed


def test_a_ray_address_that_does_not_answer_fails_in_seconds() -> None:
    address = f"127.0.0.1:{_closed_port()}"
    t0 = time.monotonic()
    with pytest.raises(ExperimentError, match=f"--ray-address {address} does not answer"):
        make_executor("ray", 2, address)
    assert time.monotonic() - t0 < 10
    with pytest.raises(ExperimentError, match="HOST:PORT"):
        check_ray_address("no-port-here")
    with pytest.raises(ExperimentError, match="needs --executor ray"):
        make_executor("local", 2, address)


def test_ray_gives_the_same_results_as_local_processes(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="ray is not installed (pip install 'labyrinth[cluster]')")
    cfg = CompareConfig(
        learners=["direct-observed"], trials=2, games={"direct-observed": 2}, lockstep=1, max_game_seconds=6.0
    )
    local = run_compare(cfg, tmp_path / "local", jobs=2, progress=False, executor=LocalExecutor(2))
    on_ray = run_compare(cfg, tmp_path / "ray", jobs=2, progress=False, executor=RayExecutor(num_cpus=2))
    assert on_ray["learners"] == local["learners"]
