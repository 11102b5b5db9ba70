"""Executors: local processes and Ray give the same records; a Ray address that does not answer
is a clear error within seconds, not Ray's two-minute wait."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest

from labyrinth_core.experiments.compare import CompareConfig, run_compare
from labyrinth_core.experiments.errors import ExperimentError
from labyrinth_core.experiments.executors import (
    LocalExecutor,
    RayExecutor,
    _init_ray_within,
    check_ray_address,
    make_executor,
)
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


def _listener(answer: bytes | None) -> tuple[socket.socket, int]:
    """A loopback listener that answers every connection with `answer` (None: accepts and stays silent)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()

    def serve() -> None:
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            if answer is not None:
                conn.recv(1024)
                conn.sendall(answer)
                conn.close()

    threading.Thread(target=serve, daemon=True).start()
    return server, server.getsockname()[1]


@pytest.mark.parametrize(
    "answer",
    [b"HTTP/1.0 400 Bad request version\r\n\r\n", b"", None],
    ids=["an HTTP server", "closes at once", "stays silent"],
)
def test_a_listener_that_is_not_ray_fails_in_one_line_within_seconds(answer: bytes | None) -> None:
    server, port = _listener(answer)
    try:
        t0 = time.monotonic()
        with pytest.raises(ExperimentError, match="answers, but not as a Ray cluster's head"):
            make_executor("ray", 2, f"127.0.0.1:{port}")
        assert time.monotonic() - t0 < 10
    finally:
        server.close()


class _FakeRay:
    """Stands for the ray module: its init blocks (a listener that speaks HTTP/2 but is not Ray) or raises."""

    def __init__(self, error: BaseException | None) -> None:
        self.error = error
        self.release = threading.Event()

    def init(self, **kwargs: object) -> None:
        if self.error is not None:
            raise self.error
        self.release.wait(30)


def test_ray_init_is_given_a_deadline_and_its_errors_become_one_line() -> None:
    hanging = _FakeRay(None)
    t0 = time.monotonic()
    with pytest.raises(ExperimentError, match=r"could not connect to the Ray cluster at 1\.2\.3\.4:5 within 0\.5 s"):
        _init_ray_within(hanging, 0.5, "1.2.3.4:5")
    assert time.monotonic() - t0 < 5
    hanging.release.set()
    with pytest.raises(
        ExperimentError,
        match=r"could not connect to the Ray cluster at 1\.2\.3\.4:5: ConnectionError: no GCS second line$",
    ):
        _init_ray_within(_FakeRay(ConnectionError("no GCS\nsecond line")), 5, "1.2.3.4:5")
