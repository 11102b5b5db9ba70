"""Where a serving app's memory goes while practice sessions run: the server process and each worker.

    python -m tools.server_memory [--learner direct] [--q lwpr] [--games 200] [--seconds 60]

Starts `labyrinth serve` on a fresh sessions database in a temporary folder, queues one session
through `labyrinth practice start --detach` (the server's practice service runs it in a worker
process), and samples the resident memory (VmRSS) of the server and of every process under it.
Sessions run in workers, not in the server: the server's own figure is what a page's tab costs.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LABYRINTH = [sys.executable, "-m", "labyrinth_core.cli"]


def rss_mib(pid: int) -> int | None:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    return int(status.split("VmRSS:")[1].split()[0]) // 1024 if "VmRSS:" in status else None


def children(pid: int) -> list[int]:
    """Every process whose parent is `pid` (read from /proc/*/stat: its 4th field)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.5)
    raise SystemExit(f"the server did not listen on port {port} within {seconds:g} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--learner", default="primitives")
    parser.add_argument("--q", default="tables")
    parser.add_argument("--maze", default="brio-medium")
    parser.add_argument("--games", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=60.0, help="how long to sample (default: 60)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        db = str(Path(tmp) / "sessions.sqlite")
        port = free_port()
        server = subprocess.Popen(
            [*LABYRINTH, "serve", "--port", str(port), "--sessions-db", db],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            wait_for_port(port, 120)
            idle = rss_mib(server.pid)
            start = [*LABYRINTH, "practice", "start", "--sessions-db", db, "--maze", args.maze]
            start += ["--learner", args.learner, "--q", args.q, "--games", str(args.games), "--detach"]
            subprocess.run(start, check=True, stdout=subprocess.DEVNULL)
            peak_server, peak_worker = idle or 0, 0
            deadline = time.monotonic() + args.seconds
            while time.monotonic() < deadline:
                time.sleep(1)
                peak_server = max(peak_server, rss_mib(server.pid) or 0)
                workers = [rss_mib(c) or 0 for c in children(server.pid)]
                peak_worker = max([peak_worker, *workers])
        finally:
            server.terminate()
            server.wait(30)
    print(f"server, idle before the session:  {idle} MiB")
    print(f"server, peak while it ran:        {peak_server} MiB")
    print(f"largest worker process, peak:     {peak_worker} MiB")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    raise SystemExit(main())
