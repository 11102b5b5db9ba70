"""Commands that agree: a flag means one thing in every command that has it, and `--maze` takes a file everywhere.

The argparse tree from `build_parser()` is walked; each leaf command's visible options are compared flag by flag.
Hidden options (help=SUPPRESS) are the deprecated old spellings, checked separately: each still works and says so.
"""

from __future__ import annotations

import argparse
import shutil
from collections import defaultdict
from pathlib import Path

import pytest

from labyrinth_core.cli.main import build_parser, main
from labyrinth_core.cli.options import MAZE_HELP, DeprecatedAlias, maze_name_or_file

ROOT = Path(__file__).resolve().parents[2]
MAZE_FILE = ROOT / "labyrinth_core" / "sim" / "mazes" / "brio-easy.json"

# What every help text of a shared flag says (in any case): the noun that names the one thing the flag is.
NOUNS = {
    "--demos": "demonstrations",
    "--demos-dir": "demonstration database",
    "--executor": "where trials run",
    "--figure-demos": "k whose first trial",
    "--games": "games",
    "--jobs": "worker processes",
    "--json": "JSON",
    "--learner-settings": "learner settings",
    "--lockstep": "learn together on one batched simulator",
    "--max-seconds": "clock",
    "--maze": MAZE_HELP,
    "--no-progress": "progress bar",
    "--noise-mm": "noise",
    "--out": "folder",
    "--player": "player",
    "--png": "picture",
    "--policy": "policy to play",
    "--practice": "practice settings",
    "--practice-games": "practice games",
    "--preset": "settings preset",
    "--q": "Q is held",
    "--ray-address": "Ray cluster",
    "--rounds": "timed rounds",
    "--restart": "start again",
    "--reward": "reward",
    "--scale": "Q scales",
    "--seed": "seed",
    "--sessions-db": "database",
    "--test-games": "test games",
    "--trials": "trials per",
    "--wall-clock": "wall clock",
}

# Flags whose default is each command's own size or choice (the meaning is the same), and why.
OWN_DEFAULTS = {
    "--demos": "an experiment over k sweeps 1..5; a command that runs one k takes 5",
    "--games": "teacher keeps 50 games; bench agent times 10",
    "--practice-games": "compare's curves default per learner (20000 direct, 2000 primitive); the rest 300",
    "--q": "an experiment compares both Q representations; a session runs one",
    "--maze": "a command reading stored games defaults to the maze each game names",
    "--trials": "the paper's figures run 30 per k; issue 28's ablation 10 per variant",
}


def _leaves(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> list[tuple[str, argparse.ArgumentParser]]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [(" ".join(path), parser)]
    return [leaf for name, sub in subs[0].choices.items() for leaf in _leaves(sub, (*path, name))]


def _options(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions if a.option_strings and not isinstance(a, argparse._HelpAction)]


def _type_name(action: argparse.Action) -> str | None:
    kind = action.type
    if kind is None:
        return None
    return getattr(kind, "__qualname__", None) or type(kind).__qualname__


def _meaning(action: argparse.Action, with_default: bool) -> tuple:
    return (
        type(action).__name__,
        _type_name(action),
        action.nargs,
        None if action.choices is None else tuple(action.choices),
        action.const,
        action.default if with_default else "(own)",
    )


LEAVES = _leaves(build_parser())


def _shared() -> dict[str, list[tuple[str, argparse.Action]]]:
    by_flag: dict[str, list[tuple[str, argparse.Action]]] = defaultdict(list)
    for command, parser in LEAVES:
        for action in _options(parser):
            if action.help != argparse.SUPPRESS:
                for flag in action.option_strings:
                    by_flag[flag].append((command, action))
    return {flag: uses for flag, uses in by_flag.items() if len(uses) > 1}


def test_the_walk_sees_every_command() -> None:
    commands = {command for command, _ in LEAVES}
    assert {"play", "demos stats", "experiment compare", "practice stop", "serve", "segment-stats"} <= commands
    assert len(commands) >= 28


def test_a_shared_flag_has_one_meaning_in_every_command() -> None:
    problems = []
    for flag, uses in sorted(_shared().items()):
        meanings = {_meaning(a, flag not in OWN_DEFAULTS): [] for _, a in uses}
        for command, action in uses:
            meanings[_meaning(action, flag not in OWN_DEFAULTS)].append(command)
        if len(meanings) > 1:
            problems.append(f"{flag}: " + "; ".join(f"{m} in {', '.join(c)}" for m, c in meanings.items()))
        noun = NOUNS.get(flag)
        if noun is None:
            problems.append(f"{flag} is in {len(uses)} commands: say in NOUNS what it names")
            continue
        problems += [
            f"{flag} in {c}: help {a.help!r} does not say {noun!r}"
            for c, a in uses
            if noun.lower() not in a.help.lower()
        ]
    assert not problems, "\n".join(problems)


def test_the_tables_above_name_only_real_flags() -> None:
    shared = _shared()
    assert set(NOUNS) <= set(shared) and set(OWN_DEFAULTS) <= set(shared)


def test_the_old_meanings_of_the_issue_are_gone() -> None:
    """The disagreements issue 26 names: --games for tests and practice, --out a file, two checkpoint names."""
    for command, parser in LEAVES:
        visible = {f: a for a in _options(parser) if a.help != argparse.SUPPRESS for f in a.option_strings}
        if "--games" in visible:
            assert command in ("teacher", "bench agent"), command  # games to keep or time, not to test or practise
        if "--out" in visible:
            assert command.startswith("experiment "), command
        assert "--checkpoint-every" not in visible and "--fresh" not in visible, command
        if command.startswith("experiment "):
            assert "--restart" in visible, command


def test_every_command_that_reports_takes_json() -> None:
    without = [c for c, p in LEAVES if not any("--json" in a.option_strings for a in _options(p))]
    assert without == ["serve"]  # the web app: it serves pages, it reports nothing


def test_every_maze_option_takes_a_name_or_a_file() -> None:
    mazes = [(c, a) for c, p in LEAVES for a in _options(p) if "--maze" in a.option_strings]
    assert len(mazes) >= 19
    for command, action in mazes:
        assert action.type is maze_name_or_file and action.help.startswith(MAZE_HELP), command
    assert maze_name_or_file(str(MAZE_FILE)) == str(MAZE_FILE) and maze_name_or_file("brio-easy") == "brio-easy"


def test_every_deprecated_spelling_is_hidden_and_says_what_replaced_it() -> None:
    aliases = [(c, a) for c, p in LEAVES for a in _options(p) if isinstance(a, DeprecatedAlias)]
    assert len(aliases) >= 10
    for command, alias in aliases:
        assert alias.help == argparse.SUPPRESS, command
        new = next(a for a in _options(dict(LEAVES)[command]) if alias.new in a.option_strings)
        assert new.dest == alias.dest and new.help != argparse.SUPPRESS, (command, alias.option_strings)


def test_a_deprecated_spelling_sets_the_new_flag_and_warns_once(capsys: pytest.CaptureFixture) -> None:
    parser = build_parser()
    cases = [
        (["experiment", "observe", "--out", "o", "--games", "3"], "test_games", 3, "--games", "--test-games"),
        (["experiment", "observe", "--out", "o", "--fresh"], "restart", True, "--fresh", "--restart"),
        (["experiment", "compare", "--out", "o", "--fresh"], "restart", True, "--fresh", "--restart"),
        (
            ["experiment", "compare", "--out", "o", "--games", "direct=4"],
            "practice_games",
            {"direct": 4},
            "--games",
            "--practice-games",
        ),
        (["practice", "start", "--games", "7"], "practice_games", 7, "--games", "--practice-games"),
        (
            ["practice", "start", "--checkpoint-every", "2"],
            "checkpoint_games",
            2,
            "--checkpoint-every",
            "--checkpoint-games",
        ),
        (
            ["experiment", "weights", "--out", "o", "--learner", "{}"],
            "learner_settings",
            "{}",
            "--learner",
            "--learner-settings",
        ),
        (["play", "--out", "g.npz"], "npz", "g.npz", "--out", "--npz"),
        (["bench", "qlearn", "--learners", "3"], "lockstep", 3, "--learners", "--lockstep"),
    ]
    for argv, dest, value, old, new in cases:
        args = parser.parse_args(argv)
        assert getattr(args, dest) == value, argv
        assert capsys.readouterr().err == f"labyrinth: warning: {old} is deprecated, use {new}\n", argv
    args = parser.parse_args(["practice", "start", "--demos", "teacher-0-000,teacher-0-001"])  # ids, as --demos took
    assert args.demos == ["teacher-0-000", "teacher-0-001"] and args.demo_ids is None
    assert capsys.readouterr().err == "labyrinth: warning: --demos with ids is deprecated, use --demo-ids a,b,c\n"


def test_help_hides_the_old_spellings(capsys: pytest.CaptureFixture) -> None:
    for argv, old in ((["experiment", "observe"], "--games"), (["practice", "start"], "--checkpoint-every")):
        with pytest.raises(SystemExit):
            main([*argv, "--help"])
        text = capsys.readouterr().out
        assert old not in text and "--fresh" not in text


def test_maze_files_work_where_they_used_to_fail(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    # a copy under another file name: the games are filed under the name inside the file
    maze = tmp_path / "my-easy.json"
    shutil.copy(MAZE_FILE, maze)
    for argv in (["demos", "stats", "--maze", str(maze)], ["demos", "list", "--maze", str(maze), "--json"]):
        assert main(argv) == 0, argv
        out, err = capsys.readouterr()
        assert "brio-easy" in out and err == "", (argv, err)
    assert main(["check-maze", str(maze), "--json"]) == 0
    capsys.readouterr()
    assert main(["play", "--maze", str(maze), "--max-seconds", "1", "--json"]) == 0
    assert '"maze": "brio-easy"' in capsys.readouterr().out


def test_old_demo_ids_and_new_ones_together_are_refused(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    db = tmp_path / "s.sqlite"
    argv = ["practice", "start", "--demos", "teacher-0-000", "--demo-ids", "teacher-0-001", "--sessions-db", str(db)]
    assert main(argv) == 2
    assert capsys.readouterr().err.splitlines() == [
        "labyrinth: warning: --demos with ids is deprecated, use --demo-ids a,b,c",
        "labyrinth: error: give --demos (a number picked at random) or --demo-ids, not both",
    ]
    assert not db.exists()
