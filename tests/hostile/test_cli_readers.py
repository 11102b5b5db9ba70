"""Every command that reads the database skips a bad file, says on one stderr line how many and
which, and goes on (finding 3); `demos stats` and every --json stay standard (finding 7)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.demos.store import default_demos_dir

from .bad_files import DEEP_JSON, json_with, make_fifo, returns_within, write_game

GOOD = ("teacher-0-000", "teacher-0-001", "teacher-0-002")  # completed games of the shipped database
BAD = ("deep.npz", "fifo.npz", "nan.npz", "zero.npz")


@pytest.fixture
def hostile_db(tmp_path, arrays, meta_dict) -> Path:
    """Three good shipped games and four files that used to break readers, in brio-medium/."""
    root = tmp_path / "demos"
    folder = root / "brio-medium"
    folder.mkdir(parents=True)
    for gid in GOOD:
        shutil.copy(default_demos_dir() / "brio-medium" / f"{gid}.npz", folder)
    write_game(folder / "deep.npz", arrays, DEEP_JSON)
    write_game(folder / "nan.npz", arrays, json_with(meta_dict, ("result", "time"), "NaN"))
    make_fifo(folder / "fifo.npz")
    (folder / "zero.npz").symlink_to("/dev/zero")
    return root


def run(capsys, db: Path, *argv: str) -> tuple[int, str, str]:
    """The command, failing if it blocks (a FIFO opened for reading waits for a writer)."""
    code = returns_within(120, lambda: main(list(argv)), fifos=(db / "brio-medium" / "fifo.npz",))
    out, err = capsys.readouterr()
    return code, out, err


def skip_line(err: str) -> str:
    """The reader's one stderr line: the count and the first names."""
    lines = [line for line in err.splitlines() if "skipped" in line]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"labyrinth: skipped {len(BAD)} unreadable game files: "), lines[0]
    assert sum(name in lines[0] for name in BAD) == 3 and lines[0].count(" and 1 more") == 1, lines[0]
    assert "Traceback" not in err
    return lines[0]


def test_demos_list_names_what_it_skipped(capsys, hostile_db):
    code, out, err = run(capsys, hostile_db, "demos", "list", "--demos-dir", str(hostile_db), "--json")
    assert code == 0 and [r["id"] for r in json.loads(out)] == list(GOOD)
    assert "demos validate" in skip_line(err)


def test_demos_stats_skips_and_never_prints_nan(capsys, hostile_db):
    d = str(hostile_db)
    code, out, err = run(capsys, hostile_db, "demos", "stats", "--maze", "brio-medium", "--demos-dir", d, "--json")
    stats = json.loads(out, parse_constant=lambda name: pytest.fail(f"non-standard JSON {name}"))
    assert code == 0 and stats["games"] == len(GOOD) and stats["bad_files"] == len(BAD)
    skip_line(err)
    code, out, err = run(capsys, hostile_db, "demos", "stats", "--maze", "brio-medium", "--demos-dir", d)
    assert code == 0 and "3 games" in out and "nan" not in out.lower()
    skip_line(err)


def test_demos_validate_lists_each_bad_file_and_fails(capsys, hostile_db):
    code, out, err = run(capsys, hostile_db, "demos", "validate", "--demos-dir", str(hostile_db))
    bad = [line for line in out.splitlines() if line.startswith("BAD ")]
    assert code == 1 and err == "" and "3 of 7 game files ok" in out
    assert sorted(Path(line.split()[1].rstrip(":")).name for line in bad) == sorted(BAD)


def test_segment_stats_skips_and_says_so(capsys, hostile_db):
    code, out, err = run(
        capsys, hostile_db, "segment-stats", "--maze", "brio-medium", "--demos-dir", str(hostile_db), "--json"
    )
    assert code == 0 and json.loads(out)["games"] == len(GOOD)
    skip_line(err)


def test_observe_skips_and_records_the_skipped_files(capsys, hostile_db, tmp_path):
    code, out, err = run(
        capsys,
        hostile_db,
        "experiment",
        "observe",
        "--demos",
        "1",
        "--trials",
        "1",
        "--test-games",
        "1",
        "--max-seconds",
        "3",
        "--jobs",
        "1",
        "--no-progress",
        "--demos-dir",
        str(hostile_db),
        "--out",
        str(tmp_path / "results"),
        "--json",
    )
    assert code == 0
    skip_line(err)
    summary = json.loads((tmp_path / "results" / "summary.json").read_text())
    assert json.loads(out)["skipped_files"] == summary["skipped_files"]
    assert sorted(Path(b["path"]).name for b in summary["skipped_files"]) == sorted(BAD)
    assert all(b["reason"].startswith(b["path"]) for b in summary["skipped_files"])
    assert summary["database_games"] == len(GOOD) and len(summary["inputs_fingerprint"]) == 16


def test_the_agent_policy_and_bench_agent_skip_and_say_so(capsys, hostile_db):
    code, out, err = run(capsys, hostile_db, "play", "--policy", f"agent:k=1,dir={hostile_db}", "--max-seconds", "2")
    assert code == 0 and ("gave up" in out or "reached the goal" in out)
    skip_line(err)
    code, out, err = run(
        capsys,
        hostile_db,
        "bench",
        "agent",
        "--demos",
        "1",
        "--games",
        "1",
        "--memory",
        "50",
        "--warm-games",
        "1",
        "--demos-dir",
        str(hostile_db),
        "--json",
    )
    assert code == 0 and sorted(Path(b["path"]).name for b in json.loads(out)["skipped_files"]) == sorted(BAD)
    skip_line(err)
