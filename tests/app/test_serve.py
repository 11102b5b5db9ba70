"""`labyrinth serve` as a process: prints its URL, serves the page, stops cleanly on SIGTERM and Ctrl-C."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
import urllib.request

import pytest


def start(tmp_path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "labyrinth_core.cli",
            "serve",
            "--port",
            "0",
            "--demos-dir",
            str(tmp_path / "demos"),
            "--sessions-db",
            str(tmp_path / "sessions.sqlite"),
            *args,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def read_url(proc: subprocess.Popen, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        m = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
        if m:
            return m.group(1)
    proc.kill()
    raise AssertionError(f"no URL printed; stderr: {proc.stderr.read()}")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_serve_prints_its_url_serves_the_app_and_stops_cleanly(tmp_path, sig):
    proc = start(tmp_path)
    try:
        url = read_url(proc)
        with urllib.request.urlopen(url, timeout=10) as resp:
            assert resp.status == 200 and b"<html" in resp.read(2000).lower()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Labyrinth stopped." in out
    assert "Traceback" not in err


def test_serve_reports_bad_options_in_one_line(tmp_path):
    for args, message in [
        (["--maze", str(tmp_path / "nope.json")], "no maze"),
        (["--mazes-dir", str(tmp_path / "missing")], "does not exist"),
        (["--allow-origin", "evil.example"], "--allow-origin 'evil.example': give an origin"),
    ]:
        proc = start(tmp_path, *args)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 2, (out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("labyrinth: error:") and message in lines[0], err
