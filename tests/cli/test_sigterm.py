"""SIGTERM (kill, a batch scheduler, a container stop) ends an experiment as Ctrl-C does: its worker
processes are stopped with it, its finished trials are kept, and the same command resumes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from labyrinth_core.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT = 120


def _children(pid: int) -> list[int]:
    """The processes whose parent is `pid` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while we looked
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state == "Z"  # ended, not yet reaped


def test_sigterm_stops_an_experiment_and_its_workers_and_the_same_command_resumes(tmp_path: Path) -> None:
    out = tmp_path / "observe"
    args = [
        "experiment",
        "observe",
        "--maze",
        "brio-medium",
        "--demos",
        "1",
        "--trials",
        "10",
        "--test-games",
        "2",
        "--seed",
        "4",
        "--jobs",
        "2",
        "--no-progress",
        "--out",
        str(out),
    ]
    child = subprocess.Popen(
        [sys.executable, "-m", "labyrinth_core.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    deadline = time.monotonic() + TIMEOUT
    while not list((out / "trials").glob("*.json")):  # a trial finished: the workers are at work
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, "no trial finished"
        time.sleep(0.05)
    workers = _children(child.pid)
    assert workers
    child.send_signal(signal.SIGTERM)
    _, err = child.communicate(timeout=TIMEOUT)
    assert child.returncode == 143, err
    assert "labyrinth: terminated (SIGTERM)" in err and "Traceback" not in err
    deadline = time.monotonic() + 10
    while not all(_gone(pid) for pid in workers):  # none left running on, orphaned
        assert time.monotonic() < deadline, [pid for pid in workers if not _gone(pid)]
        time.sleep(0.05)
    kept = len(list((out / "trials").glob("*.json")))
    assert 1 <= kept < 10
    assert main(args) == 0  # resumed: the kept trials are not played again
    assert len(list((out / "trials").glob("*.json"))) == 10
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 10 * 2
