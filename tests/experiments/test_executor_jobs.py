"""Long-running jobs (the practice service's): a local job is a spawn process that reports its result or
its exception on one line, a killed one says its exit code, Ctrl-C on the parent's group does not reach it;
a Ray job says the same things."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from labyrinth_core.experiments.executors import Job, LocalExecutor, RayExecutor, worker_died


def _square_after_a_file(spec: tuple[str, int]) -> int:
    """Says it started (the file `spec[0]` + ".started"), waits (up to 20 s) until the file `spec[0]` exists,
    then returns spec[1] squared."""
    gate, n = Path(spec[0]), spec[1]
    Path(f"{gate}.started").touch()
    deadline = time.monotonic() + 20
    while not gate.exists():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{gate} never appeared")
        time.sleep(0.02)
    return n * n


def _raise(spec: str) -> None:
    raise ValueError(f"bad spec\n{spec}")


def _start_method_and_pid(spec: int) -> tuple[str, int]:
    import multiprocessing as mp

    return mp.get_start_method(), os.getpid()


def _wait(job: Job, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not job.done():
        assert time.monotonic() < deadline, "the job did not end"
        time.sleep(0.02)


def test_a_local_job_runs_in_a_spawned_process_and_reports_its_result(tmp_path: Path) -> None:
    executor = LocalExecutor(1)
    job = executor.start(_start_method_and_pid, 0)
    _wait(job)
    method, pid = job.result()
    assert method == "spawn" and pid == job.pid != os.getpid()
    assert job.failure() is None

    gate = tmp_path / "gate"
    job = executor.start(_square_after_a_file, (str(gate), 7))
    time.sleep(0.3)
    assert not job.done() and job.failure() is None and job.result() is None  # still waiting for the gate
    gate.touch()
    _wait(job)
    assert job.result() == 49 and job.failure() is None


def test_a_failing_job_says_its_exception_on_one_line() -> None:
    job = LocalExecutor(1).start(_raise, "second line")
    _wait(job)
    assert job.failure() == "ValueError: bad spec second line"
    assert job.result() is None


def test_a_killed_job_says_its_exit_code_and_sigint_does_not_reach_it(tmp_path: Path) -> None:
    gate = tmp_path / "never"
    job = LocalExecutor(1).start(_square_after_a_file, (str(gate), 3))
    deadline = time.monotonic() + 30
    while not Path(f"{gate}.started").exists():  # past the spawn's start-up: the work runs, SIGINT ignored
        assert time.monotonic() < deadline and not job.done(), job.failure()
        time.sleep(0.02)
    os.kill(job.pid, signal.SIGINT)  # what Ctrl-C on a server sends to its process group
    time.sleep(0.3)
    assert not job.done()
    os.kill(job.pid, signal.SIGKILL)
    _wait(job)
    assert job.failure() == worker_died(-9) == "the worker stopped unexpectedly (exit code -9)"

    job = LocalExecutor(1).start(_square_after_a_file, (str(gate), 3))
    job.kill()
    assert job.done() and job.failure() == worker_died(-9)
    job.kill()  # twice is harmless


def test_a_ray_job_reports_its_result_its_exception_and_a_kill(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="ray is not installed (pip install 'labyrinth[cluster]')")
    executor = RayExecutor(num_cpus=2)
    try:
        gate = tmp_path / "gate"
        waiting = executor.start(_square_after_a_file, (str(gate), 5))
        failing = executor.start(_raise, "x")
        _wait(failing, 60)
        assert failing.failure() == "ValueError: bad spec x"
        assert not waiting.done()
        gate.touch()
        _wait(waiting, 30)
        assert waiting.result() == 25 and waiting.failure() is None
        killed = executor.start(_square_after_a_file, (str(tmp_path / "never"), 1))
        killed.kill()
        assert killed.done() and killed.failure() is not None
    finally:
        executor.close()
