"""Where an experiment's trials run: worker processes on this machine, or tasks on a Ray cluster.

An executor's `map_unordered(work, specs)` is a context manager giving the records of
`work(spec)` as they finish (in any order) and stopping whatever still runs when the block is
left early. Records are the same on either: a trial's randomness comes from its spec (its seed),
never from the worker it lands on. Ray is imported only by `RayExecutor`.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import socket
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from typing import Protocol, TypeVar

from .trials import ExperimentError

Spec = TypeVar("Spec")
Record = TypeVar("Record")

CONNECT_TIMEOUT_S = 3.0  # a cluster's port answers at once; Ray itself would retry for ~2 minutes


class Executor(Protocol):
    def map_unordered(
        self, work: Callable[[Spec], Record], specs: Sequence[Spec]
    ) -> AbstractContextManager[Iterator[Record]]: ...


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops them (finished trials are already saved)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """`jobs` forked processes (in this process when jobs is 1 or there is one spec)."""

    def __init__(self, jobs: int = 2) -> None:
        if jobs < 1:
            raise ExperimentError(f"jobs must be at least 1, got {jobs}")
        self.jobs = jobs

    @contextmanager
    def map_unordered(self, work: Callable[[Spec], Record], specs: Sequence[Spec]) -> Iterator[Iterator[Record]]:
        if self.jobs == 1 or len(specs) <= 1:
            yield map(work, specs)
            return
        pool = mp.get_context("fork").Pool(min(self.jobs, len(specs)), initializer=_ignore_sigint)
        try:
            yield pool.imap_unordered(work, specs)
        except BaseException:
            pool.terminate()
            pool.join()
            raise
        pool.close()
        pool.join()


def _split_address(address: str) -> tuple[str, int]:
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ExperimentError(f"--ray-address must be HOST:PORT (e.g. 127.0.0.1:6379), got {address!r}")
    return host, int(port)


def check_ray_address(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Fail in seconds, with a clear message, if nothing accepts connections at the address."""
    host, port = _split_address(address)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ExperimentError(f"--ray-address {address} does not answer ({exc.strerror or exc}): start the "
                              "cluster's head with `ray start --head`, or give its address") from None


def _call(work: Callable[[Spec], Record], spec: Spec) -> Record:
    return work(spec)


class RayExecutor:
    """Each spec a Ray task. Without an address, `ray.init` starts a local cluster (num_cpus of them)."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        if address is not None:
            check_ray_address(address)
        self.address = address
        self.num_cpus = num_cpus

    @contextmanager
    def map_unordered(self, work: Callable[[Spec], Record], specs: Sequence[Spec]) -> Iterator[Iterator[Record]]:
        try:
            import ray
        except ImportError:
            raise ExperimentError("--executor ray needs Ray: pip install 'labyrinth[cluster]'") from None
        started = not ray.is_initialized()
        if started:
            ray.init(address=self.address, num_cpus=None if self.address else self.num_cpus,
                     include_dashboard=False, log_to_driver=False)
        task = ray.remote(_call)
        refs = [task.remote(work, spec) for spec in specs]

        def results() -> Iterator[Record]:
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                yield ray.get(done[0])

        try:
            yield results()
        except BaseException:
            for ref in refs:
                ray.cancel(ref, force=True)
            raise
        finally:
            if started:
                ray.shutdown()


def make_executor(kind: str, jobs: int = 2, ray_address: str | None = None) -> LocalExecutor | RayExecutor:
    """The executor the command line names: 'local' (jobs processes) or 'ray' (at ray_address, or a local cluster)."""
    if kind == "local":
        if ray_address is not None:
            raise ExperimentError("--ray-address needs --executor ray")
        return LocalExecutor(jobs)
    if kind == "ray":
        return RayExecutor(ray_address, num_cpus=jobs)
    raise ExperimentError(f"unknown executor {kind!r}: local or ray")
