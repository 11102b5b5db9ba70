"""Where an experiment's trials run: worker processes on this machine, or tasks on a Ray cluster.

An executor's `map_unordered(work, specs)` is a context manager giving the records of
`work(spec)` as they finish (in any order) and stopping whatever still runs when the block is
left early. Records are the same on either: a trial's randomness comes from its spec (its seed),
never from the worker it lands on. Ray is imported only by `RayExecutor`.

`start(work, spec)` runs one long job (a practice session) and returns a `Job` at once, to be
polled (`done`, `failure`) and, if need be, killed. A local job is a "spawn" process, never a
fork: the web app's process has threads, and a forked copy of a thread-holding process can
inherit a lock held at the moment of the fork and hang.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import signal
import socket
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from multiprocessing.connection import Connection
from typing import Any, Protocol, TypeVar

from ..errors import one_line
from .errors import ExperimentError

Spec = TypeVar("Spec")
Record = TypeVar("Record")

CONNECT_TIMEOUT_S = 3.0  # a cluster's port answers at once; Ray itself would retry for ~2 minutes
RAY_INIT_TIMEOUT_S = 20.0  # ray.init at a live head returns in ~2 s; a listener that is not Ray never does
# The HTTP/2 client preface and an empty SETTINGS frame: a Ray head's GCS is a gRPC (HTTP/2) server, which
# answers with a SETTINGS frame of its own before any authentication; an HTTP server, a database or a
# listener that never speaks does not.
_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"
_HTTP2_SETTINGS = 0x04


class Executor(Protocol):
    def map_unordered(
        self, work: Callable[[Spec], Record], specs: Sequence[Spec]
    ) -> AbstractContextManager[Iterator[Record]]: ...


class Job(Protocol):
    """One long-running `work(spec)` on an executor, polled by its owner."""

    def done(self) -> bool:
        """True once the work has ended, however it ended (never blocks)."""
        ...

    def failure(self) -> str | None:
        """Why a finished job failed, one line (its exception, or its process's exit code); None if it succeeded
        or still runs."""
        ...

    def result(self) -> Any:
        """What `work(spec)` returned (None while it runs or if it failed)."""
        ...

    def kill(self) -> None:
        """End the work at once (nothing of it runs after this returns, for a local job)."""
        ...


def worker_died(exit_code: int | None) -> str:
    """The failure of a worker that ended without reporting (killed, crashed, out of memory)."""
    return f"the worker stopped unexpectedly (exit code {exit_code})"


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops them (finished trials are already saved). SIGTERM,
    which a forked worker inherits as the command line's "stop like Ctrl-C" handler, is how the pool
    stops a worker: it must simply end it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run_job(work: Callable[[Spec], Record], spec: Spec, report: Connection) -> None:
    """A local job's process: run the work, send back ("ok", result) or ("error", one line)."""
    _ignore_sigint()  # Ctrl-C on a server reaches its whole process group: the server pauses its jobs itself
    try:
        outcome: tuple[str, Any] = ("ok", work(spec))
    except BaseException as exc:  # noqa: BLE001 - every way the work ends is reported to the parent
        outcome = ("error", f"{type(exc).__name__}: {one_line(exc)}")
    try:
        report.send(outcome)
    except Exception as exc:  # noqa: BLE001 - a result that cannot be pickled is a failure, not a hang
        report.send(("error", f"the job's result could not be sent back ({type(exc).__name__}: {one_line(exc)})"))
    report.close()


class LocalJob:
    """A job in its own "spawn" process. `pid` is the worker's process id."""

    def __init__(self, work: Callable[[Spec], Record], spec: Spec) -> None:
        context = mp.get_context("spawn")
        self._reader, writer = context.Pipe(duplex=False)
        self._process = context.Process(target=_run_job, args=(work, spec, writer), daemon=True)
        self._process.start()
        writer.close()  # the child holds the only writer: its end closing is the end of its report
        self.pid: int = self._process.pid  # type: ignore[assignment]
        self._outcome: tuple[str, Any] | None = None

    def _collect(self) -> None:
        if self._outcome is None and self._reader.poll():
            try:
                self._outcome = self._reader.recv()
            except (EOFError, OSError):  # the process ended without reporting
                self._outcome = ("died", None)

    def done(self) -> bool:
        self._collect()
        if self._outcome is not None and self._outcome[0] != "died":
            self._process.join(timeout=5)  # it has reported: it is exiting
            return True
        if self._process.is_alive():
            return False
        self._collect()
        return True

    @property
    def exit_code(self) -> int | None:
        return self._process.exitcode

    def failure(self) -> str | None:
        if not self.done():
            return None
        if self._outcome is None or self._outcome[0] == "died":
            return worker_died(self._process.exitcode)
        return self._outcome[1] if self._outcome[0] == "error" else None

    def result(self) -> Any:
        return self._outcome[1] if self.done() and self._outcome and self._outcome[0] == "ok" else None

    def kill(self) -> None:
        if self._process.is_alive():
            self._process.kill()
        self._process.join()
        self._collect()
        self._reader.close()


class LocalExecutor:
    """`jobs` forked processes (in this process when jobs is 1 or there is one spec)."""

    def __init__(self, jobs: int = 2) -> None:
        if jobs < 1:
            raise ExperimentError(f"jobs must be at least 1, got {jobs}")
        self.jobs = jobs

    def start(self, work: Callable[[Spec], Record], spec: Spec) -> LocalJob:
        """`work(spec)` in a new "spawn" process (whatever `jobs` says: the caller counts its jobs)."""
        return LocalJob(work, spec)

    def close(self) -> None:
        """Nothing to release: each job's process is its own."""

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
    """Fail in seconds, with a clear message, if nothing accepts connections at the address, or if what
    answers does not speak HTTP/2 as a Ray head's GCS does (Ray itself would retry or wait for minutes)."""
    host, port = _split_address(address)
    try:
        conn = socket.create_connection((host, port), timeout=timeout)
    except OSError as exc:
        raise ExperimentError(
            f"--ray-address {address} does not answer ({exc.strerror or exc}): start the "
            "cluster's head with `ray start --head`, or give its address"
        ) from None
    with conn:
        try:
            conn.settimeout(timeout)
            conn.sendall(_HTTP2_PREFACE)
            header = _read_upto(conn, 9)  # a frame header: length (3), type (1), flags (1), stream (4)
        except OSError:  # it accepted and then stayed silent, or reset the connection
            header = b""
    if len(header) < 9 or header[3] != _HTTP2_SETTINGS:
        raise ExperimentError(
            f"--ray-address {address} answers, but not as a Ray cluster's head (its GCS port, 6379 unless "
            "`ray start --head --port` chose another)"
        )


def _read_upto(conn: socket.socket, n: int) -> bytes:
    """Up to n bytes, fewer if the peer closes; socket.timeout (TimeoutError) if it stays silent."""
    data = b""
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def _call(work: Callable[[Spec], Record], spec: Spec) -> Record:
    return work(spec)


def _import_ray() -> Any:
    try:
        import ray  # lazy: Ray is optional (the cluster extra) and slow to import
    except ImportError:
        raise ExperimentError("--executor ray needs Ray: pip install 'labyrinth[cluster]'") from None
    return ray


class _NoSigtermWarning(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return "SIGTERM handler is not set" not in record.getMessage()


def _init_ray_within(ray: Any, timeout: float, address: str, **kwargs: Any) -> None:
    """`ray.init(address, **kwargs)` for a running cluster, as one ExperimentError line if it raises or has not returned within `timeout`
    seconds (a listener that is not Ray can hold it for minutes; the thread left waiting is a daemon)."""
    outcome: list[BaseException | None] = []

    def connect() -> None:
        try:
            ray.init(address=address, **kwargs)
            outcome.append(None)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread below
            outcome.append(exc)

    # Off the main thread Ray sets no SIGTERM handler of its own (the command line's stays: finished work is
    # kept) and warns that it did not; that warning says nothing to our user.
    logging.getLogger("ray._private.worker").addFilter(_NoSigtermWarning())
    thread = threading.Thread(target=connect, name="ray-init", daemon=True)
    thread.start()
    thread.join(timeout)
    where = f"the Ray cluster at {address}"
    if not outcome:
        raise ExperimentError(f"could not connect to {where} within {timeout:g} s")
    error = outcome[0]
    if isinstance(error, KeyboardInterrupt):
        raise error
    if error is not None:
        raise ExperimentError(f"could not connect to {where}: {type(error).__name__}: {one_line(error)}") from None


def _ignoring_sigint(work: Callable[[Spec], Record], spec: Spec) -> Record:
    """A Ray job's task: Ctrl-C on the server is the server's to handle (it pauses its jobs)."""
    _ignore_sigint()
    return work(spec)


class RayJob:
    """A job as one Ray task (`pid` is None: the worker may be on another machine)."""

    pid: int | None = None

    def __init__(self, ray: Any, work: Callable[[Spec], Record], spec: Spec) -> None:
        self._ray = ray
        # max_retries=0: a session whose worker died is marked failed and resumed by a person, never replayed
        # behind the owner's back
        self._ref = ray.remote(max_retries=0)(_ignoring_sigint).remote(work, spec)
        self._outcome: tuple[str, Any] | None = None

    def done(self) -> bool:
        if self._outcome is None:
            ready, _ = self._ray.wait([self._ref], num_returns=1, timeout=0)
            if not ready:
                return False
            self._outcome = self._fetch()
        return True

    def _fetch(self) -> tuple[str, Any]:
        ray = self._ray
        try:
            return ("ok", ray.get(self._ref))
        except ray.exceptions.TaskCancelledError:
            return ("error", "the job was cancelled")
        except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError) as exc:
            return ("error", f"the worker stopped unexpectedly ({type(exc).__name__})")
        except ray.exceptions.RayTaskError as exc:  # the work raised: say its own exception, not Ray's wrapper
            cause = getattr(exc, "cause", None)
            if isinstance(cause, BaseException):
                return ("error", f"{type(cause).__name__}: {one_line(cause)}")
            lines = str(exc).strip().splitlines()
            return ("error", one_line(lines[-1] if lines else exc))
        except Exception as exc:  # noqa: BLE001 - any other way Ray says the task did not finish
            return ("error", f"{type(exc).__name__}: {one_line(exc)}")

    def failure(self) -> str | None:
        if not self.done():
            return None
        assert self._outcome is not None
        return self._outcome[1] if self._outcome[0] == "error" else None

    def result(self) -> Any:
        return self._outcome[1] if self.done() and self._outcome and self._outcome[0] == "ok" else None

    def kill(self) -> None:
        if not self.done():
            self._ray.cancel(self._ref, force=True)
            try:
                self._ray.wait([self._ref], num_returns=1, timeout=10)
            finally:
                self._outcome = ("error", "the job was cancelled")


class RayExecutor:
    """Each spec a Ray task. Without an address, `ray.init` starts a local cluster (num_cpus of them)."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        if address is not None:
            check_ray_address(address)
        self.address = address
        self.num_cpus = num_cpus
        self._started_ray = False  # by `start`: `close` shuts it down

    def _init(self, ray: Any) -> bool:
        """Connect (or start a local cluster) unless this process already has; True if this call did."""
        if ray.is_initialized():
            return False
        if self.address is None:
            # A local cluster starts on this thread: Ray ties the processes it spawns to the spawning thread's
            # life (PR_SET_PDEATHSIG), so a helper thread's exit would kill the cluster it just started.
            ray.init(num_cpus=self.num_cpus, include_dashboard=False, log_to_driver=False)
        else:
            _init_ray_within(ray, RAY_INIT_TIMEOUT_S, self.address, include_dashboard=False, log_to_driver=False)
        return True

    def start(self, work: Callable[[Spec], Record], spec: Spec) -> RayJob:
        """`work(spec)` as one Ray task; the first call connects to the cluster (`close` disconnects)."""
        ray = _import_ray()
        self._started_ray = self._init(ray) or self._started_ray
        return RayJob(ray, work, spec)

    def close(self) -> None:
        """Disconnect from Ray if `start` connected (a local cluster it started stops)."""
        if self._started_ray:
            _import_ray().shutdown()
            self._started_ray = False

    @contextmanager
    def map_unordered(self, work: Callable[[Spec], Record], specs: Sequence[Spec]) -> Iterator[Iterator[Record]]:
        ray = _import_ray()
        started = self._init(ray)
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
