"""`labyrinth practice`: practice sessions kept in the sessions database, from the command line.

`start` and `resume` run a session in this process, in the foreground, with a progress bar: the
first Ctrl-C lets the game in progress finish, checkpoints and pauses; a second one stops at once
(paused: it goes on from its newest checkpoint). `list`, `show`, `stop` and `export` read or ask.
They share the database with a running `labyrinth serve` safely: a session started here shows in
the app, and the other way round; the store's atomic claim keeps one runner per session.
"""

from __future__ import annotations

import argparse
import csv
import io
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import closing, contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

from tqdm import tqdm

from ..demos.atomic import atomic_write_text
from ..errors import LabyrinthError, interruption_reason, one_line
from ..learning.registry import learners_help
from ..sessions.config import LEARNERS, SessionConfig, preset_fields, session_config
from ..sessions.errors import SessionDatabaseError
from ..sessions.runner import new_session, run_session
from ..sessions.service import gone_owner, mark_orphans
from ..sessions.store import GameRow, SessionRow, SessionStore, default_sessions_db
from ..sim.maze import builtin_maze_names
from .experiment_options import add_preset, one_of
from .options import (
    DemoCounts,
    DemoIds,
    add_demos_dir,
    add_deprecated,
    add_game_cap,
    add_json,
    add_maze,
    add_no_progress,
    add_practice_games,
    add_seed,
    check_output,
    command_group,
    default_demos_help,
    demo_ids,
    one_count,
    one_game_count,
    print_json,
    sessions_db,
    writing,
)

RECENT_GAMES = 10  # `list`'s mean is over the last this many games
SESSION_JSON = "id, state, reason, maze, learner, q, games_done, games, recent_mean, capped_games, created, demo_ids"
GAME_FIELDS = ("game", "time", "completed", "hole_falls", "resets", "primitives", "wall_s")

DESCRIPTION = (
    "Practice sessions: one learner practising on one maze, every game's result and a checkpoint of the "
    "learner every few games kept in a SQLite database (--sessions-db). `start` and `resume` run a session "
    "here in the foreground (Ctrl-C pauses it after the game in progress; a second Ctrl-C stops at once); "
    "a running `labyrinth serve` on the same database shows the same sessions and runs queued ones."
)


# -- options ---------------------------------------------------------------------------------
def _add_db(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--sessions-db",
        type=sessions_db,
        default=None,
        metavar="FILE",
        help=f"the sessions database (default: {default_sessions_db()})",
    )


def _add_id(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("id", type=int, metavar="ID", help=f"the session {what} (its number in `practice list`)")


def add_commands(sub: argparse._SubParsersAction) -> None:
    psub = command_group(
        sub, "practice", "practice sessions kept in a database (start, list, show, resume, ...)", DESCRIPTION, "ACTION"
    )
    start = psub.add_parser(
        "start",
        help="create a practice session and run it here, with a progress bar",
        description="Create a session (its maze and demonstrations checked first; nothing is made if they do not "
        "fit) and run it in the foreground. Ctrl-C pauses it after the game in progress (a second Ctrl-C: at "
        "once); `practice resume ID` goes on from its newest checkpoint.",
    )
    add_maze(start)
    start.add_argument(
        "--learner",
        choices=LEARNERS,
        default="primitives",
        help=f"{learners_help()} (default: %(default)s)",
    )
    start.add_argument(
        "--q",
        type=one_of("--q", ("tables", "lwpr")),
        default="tables",
        metavar="tables|lwpr",
        help="how each experience's Q is held, for the primitive learners: local tables or LWPR (direct "
        "learners: tables) (default: %(default)s)",
    )
    start.add_argument(
        "--demos",
        type=DemoCounts(old_ids=True),
        default=None,
        metavar="K",
        help="number of demonstrations, picked at random (seeded by --seed) (default: 5)",
    )
    start.add_argument(
        "--demo-ids", type=demo_ids, default=None, metavar="ID,ID,...", help="exactly these demonstrations"
    )
    add_practice_games(start, "practice games (default: %(default)s)")
    add_deprecated(start, "--games", "--practice-games")
    add_preset(start)
    add_seed(start, "seed of the demonstrations' pick and of every game (default: %(default)s)")
    add_demos_dir(start, default_demos_help("demonstration database"))
    start.add_argument("--player", default=None, help="pick only this player's demonstrations (e.g. teacher)")
    start.add_argument(
        "--checkpoint-games",
        type=int,
        default=5,
        metavar="N",
        help="games between checkpoints of the learner (default: %(default)s)",
    )
    add_deprecated(start, "--checkpoint-every", "--checkpoint-games")
    add_game_cap(start)
    start.add_argument(
        "--detach",
        action="store_true",
        help="only queue the session: a running `labyrinth serve` on the database starts it",
    )
    add_no_progress(start)
    add_json(start, f"print the session as JSON when it stops or is queued: {SESSION_JSON}")
    _add_db(start)
    start.set_defaults(func=run_start)

    lst = psub.add_parser(
        "list",
        help="every session: state, maze, learner, games, recent mean",
        description="Every session in the database, by id: its state, maze, learner, Q, games "
        "done of those asked, the mean game time of its last 10 games and when it was created.",
    )
    add_json(lst, "print the list as JSON")
    _add_db(lst)
    lst.set_defaults(func=run_list)

    show = psub.add_parser(
        "show",
        help="a session's config, state and every game's result",
        description="A session's settings, state (and why, if failed or stopped) and each "
        "practice game's time with penalties, hole falls, resets and primitives used.",
    )
    _add_id(show, "to show")
    add_json(show, "print as JSON: id, state, reason, config, games (each game's time, hole_falls, resets, ...)")
    _add_db(show)
    show.set_defaults(func=run_show)

    resume = psub.add_parser(
        "resume",
        help="go on with a paused or failed session here, from its newest checkpoint",
        description="Run a paused or failed session in the foreground from its newest "
        "checkpoint (games after it are played again, with the same seeds). A session "
        "running elsewhere, or done, is refused. Ctrl-C pauses as in `start`.",
    )
    _add_id(resume, "to resume")
    add_no_progress(resume)
    add_json(resume, f"print the session as JSON when it stops: {SESSION_JSON}")
    _add_db(resume)
    resume.set_defaults(func=run_resume)

    stop = psub.add_parser(
        "stop",
        help="end a session for good (a running one after its game)",
        description="End a session: it becomes done (reason: stopped). A running one, here or "
        "in a server, stops after the game in progress, checkpointed.",
    )
    _add_id(stop, "to stop")
    add_json(stop, f"print the session as JSON: {SESSION_JSON}, stopping (true while its game finishes)")
    _add_db(stop)
    stop.set_defaults(func=run_stop)

    export = psub.add_parser(
        "export",
        help="write a session's games as CSV",
        description="Write one CSV row per practice game: " + ", ".join(GAME_FIELDS) + ".",
    )
    _add_id(export, "to export")
    export.add_argument("--csv", required=True, metavar="OUT", help="the CSV file to write (atomically)")
    add_json(export, "print {id, csv, games} as JSON")
    _add_db(export)
    export.set_defaults(func=run_export)


# -- helpers ----------------------------------------------------------------------------------
def _db(args: argparse.Namespace) -> Path:
    return args.sessions_db if args.sessions_db is not None else default_sessions_db()


def _existing(db: Path) -> SessionStore:
    """The sessions database at `db`, opened only if it exists: a command that reads never creates one."""
    if not db.exists() and not db.is_symlink():
        raise LabyrinthError(f"no sessions database at {db}: `labyrinth practice start` makes one")
    return SessionStore(db)


def _db_flag(db: Path) -> str:
    """What to add to a suggested command so it names the same database."""
    return "" if db == default_sessions_db() else f" --sessions-db {db}"


def _absolute_maze(maze: str) -> str:
    """A maze file as an absolute path: a server started in another folder resumes the session too."""
    if maze in builtin_maze_names() or not Path(maze).is_file():
        return maze  # a name, or a mistake that new_session will name
    return str(Path(maze).resolve())


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def _recent_mean(store: SessionStore, row: SessionRow) -> float | None:
    return _mean([g.time for g in store.games(row.id, since=max(0, row.games_done - RECENT_GAMES))])


def _fmt(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _say(args: argparse.Namespace) -> Callable[[str], None]:
    """Where a running session's lines go: stdout, or stderr when stdout is --json."""
    out = sys.stderr if args.json else sys.stdout
    return lambda line: print(line, file=out, flush=True)


def _describe(sid: int, config: SessionConfig, demo_ids: list[str]) -> str:
    games = f"{config.games} game{'s' if config.games != 1 else ''}"
    return (
        f"session {sid}: {config.learner} ({config.q}) on {config.maze}, {games}, seed {config.seed}, "
        f"demonstrations {', '.join(demo_ids)}"
    )


class _CtrlC:
    """The first Ctrl-C asks the runner to pause after its game; the second interrupts at once."""

    def __init__(self, say: Callable[[str], None]) -> None:
        self.pressed = 0
        self._say = say

    def should_pause(self) -> bool:
        return self.pressed > 0

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.pressed += 1
        if self.pressed > 1:
            raise KeyboardInterrupt
        self._say("pausing after the game in progress (Ctrl-C again to stop at once)")

    @contextmanager
    def installed(self) -> Iterator[None]:
        previous = signal.signal(signal.SIGINT, self._handle)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)


def _run_here(store: SessionStore, sid: int, progress: bool, db: Path) -> SessionRow:
    """Run the session in this process with a progress bar; Ctrl-C as the module says."""
    row = store.get(sid)
    times = [g.time for g in store.games(sid)]
    with tqdm(
        total=row.config.games,
        initial=row.games_done,
        desc=f"session {sid}",
        unit="game",
        disable=not progress,
        file=sys.stderr,
        dynamic_ncols=True,
    ) as bar:
        ctrl_c = _CtrlC(lambda text: bar.write(text, file=sys.stderr))  # tqdm.write defaults to stdout

        def on_game(game: GameRow) -> None:
            times[game.game :] = [game.time]  # a game played again after a resume replaces its old time
            bar.n = len(times)
            bar.set_postfix_str(f"last {game.time:.1f} s, mean {_mean(times):.1f} s", refresh=False)
            bar.refresh()

        try:
            with ctrl_c.installed():
                return run_session(store, sid, should_pause=ctrl_c.should_pause, on_game=on_game)
        except KeyboardInterrupt as exc:  # Ctrl-C twice, or SIGTERM (the command line's `Terminated`)
            now = store.get(sid)
            if now.state == "running":  # interrupted before the runner could say so: the checkpoint stands
                store.set_state(sid, "paused", interruption_reason(exc), if_owner=now.owner)
            return store.get(sid)
        except LabyrinthError:
            raise
        except Exception as exc:  # noqa: BLE001 - the runner marked it failed; say so in one line
            raise LabyrinthError(
                f"session {sid} failed ({type(exc).__name__}: {one_line(exc)}); its finished "
                f"games are kept: labyrinth practice resume {sid}{_db_flag(db)}"
            ) from None


def _capped(store: SessionStore, row: SessionRow) -> int:
    """Games that reached the --max-seconds cap (a game ends at the goal or there)."""
    return sum(not g.completed for g in store.games(row.id))


def _session_json(store: SessionStore, row: SessionRow) -> dict[str, Any]:
    return {**_summary(store, row), "capped_games": _capped(store, row), "demo_ids": row.demo_ids}


def _report(store: SessionStore, row: SessionRow, db: Path, as_json: bool) -> None:
    """The session after it ran here: as JSON, or one line (and one more if games reached the cap)."""
    if as_json:
        print_json(_session_json(store, row))
        return
    capped = _capped(store, row)
    if capped:
        print(
            f"{capped} game{'s' * (capped != 1)} reached the --max-seconds cap of {row.config.max_game_seconds:g} s "
            "without reaching the goal"
        )
    games = f"{row.games_done} of {row.config.games} games"
    if row.state == "done":
        print(f"session {row.id} {'stopped' if row.reason == 'stopped' else 'done'}: {games}")
    elif row.state in ("paused", "failed"):
        why = f" ({row.reason})" if row.reason else ""
        print(
            f"session {row.id} {row.state} after {games}{why}; go on with: "
            f"labyrinth practice resume {row.id}{_db_flag(db)}"
        )
    else:
        print(f"session {row.id} is {row.state}: {games}")


# -- the commands -------------------------------------------------------------------------------
def run_start(args: argparse.Namespace) -> None:
    fields: dict[str, Any] = {
        "maze": _absolute_maze(args.maze),
        "learner": args.learner,
        "q": args.q,
        "games": one_game_count(args.practice_games),
        "seed": args.seed,
        "checkpoint_every": args.checkpoint_games,
        "player": args.player,
        "demos_dir": None if args.demos_dir is None else str(args.demos_dir.resolve()),
        **preset_fields(args.preset),
    }
    demos, ids = args.demos, args.demo_ids
    if isinstance(demos, DemoIds) and ids is None:  # the old `--demos a,b,c`
        demos, ids = None, demos
    if ids is not None and demos is not None:
        raise LabyrinthError("give --demos (a number picked at random) or --demo-ids, not both")
    if ids is not None:
        fields["demo_ids"] = ids
    elif demos is not None:
        fields["demos"] = one_count(demos)
    if args.max_seconds is not None:
        fields["max_game_seconds"] = args.max_seconds
    config = session_config(**fields)
    db = _db(args)
    with closing(SessionStore(db)) as store:
        sid = new_session(store, config)
        row = store.get(sid)
        say = _say(args)
        say(_describe(sid, config, row.demo_ids))
        if args.detach:
            if args.json:
                print_json(_session_json(store, row))
                return
            print(
                f"queued: a running `labyrinth serve{_db_flag(db)}` starts it (or: labyrinth practice resume "
                f"{sid}{_db_flag(db)})"
            )
            return
        _report(store, _run_here(store, sid, not args.no_progress, db), db, args.json)


def run_resume(args: argparse.Namespace) -> None:
    db = _db(args)
    with closing(_existing(db)) as store:
        mark_orphans(store)
        row = store.get(args.id)
        if row.state == "running":
            raise LabyrinthError(
                f"session {row.id} is running (in {row.owner}): `labyrinth practice stop {row.id}` to end it, or wait"
            )
        if row.state == "done":
            raise LabyrinthError(f"session {row.id} is done ({row.games_done} games): nothing to resume")
        _say(args)(_describe(row.id, row.config, row.demo_ids))
        _report(store, _run_here(store, row.id, not args.no_progress, db), db, args.json)


def run_stop(args: argparse.Namespace) -> None:
    db = _db(args)
    with closing(_existing(db)) as store:
        before = store.get(args.id)
        if before.state == "running" and gone_owner(before.owner) is not None:
            mark_orphans(store)
        row = store.request(args.id, "stop")
        if args.json:
            print_json({**_session_json(store, row), "stopping": row.state == "running"})
            return
    if row.state == "running":
        print(f"session {row.id} stops after the game in progress ({row.owner} runs it)")
    else:
        print(f"session {row.id} stopped after {row.games_done} of {row.config.games} games")


def _summary(store: SessionStore, row: SessionRow) -> dict[str, Any]:
    """The list's line of a session; SessionDatabaseError if one of its recent game rows does not load."""
    return {**_summary_of_row(row), "recent_mean": _recent_mean(store, row)}


def _summary_of_row(row: SessionRow) -> dict[str, Any]:
    return {
        "id": row.id,
        "state": row.state,
        "reason": row.reason,
        "maze": row.config.maze,
        "learner": row.config.learner,
        "q": row.config.q,
        "games_done": row.games_done,
        "games": row.config.games,
        "recent_mean": None,
        "created": row.created,
    }


def run_list(args: argparse.Namespace) -> None:
    if not _db(args).exists() and not _db(args).is_symlink():  # nothing to list, and nothing made
        if args.json:
            print_json([])
        else:
            print(f"no practice sessions in {_db(args)} (no database yet)")
        return
    with closing(SessionStore(_db(args))) as store:
        mark_orphans(store)
        listing = store.scan()  # the rows that load, and each one that does not with why
        rows, damaged = [], []
        for row in listing.rows:
            try:
                rows.append(_summary(store, row))
            except SessionDatabaseError as exc:  # a game row that does not load: listed without its mean
                damaged.append(str(exc))
                rows.append({**_summary_of_row(row), "recent_mean": None})
    for bad in [*map(str, listing.unreadable), *damaged]:
        print(f"labyrinth: {bad}", file=sys.stderr)
    if args.json:
        print_json(rows)
        return
    if not rows:
        print(f"no practice sessions in {_db(args)}" + (" that can be read" if listing.unreadable else ""))
        return
    head = f"{'id':>4}  {'state':<7}  {'maze':<14}  {'learner':<15}  {'q':<6}  {'games':>9}  {'last10':>6}  created"
    print(head)
    for r in rows:
        print(
            f"{r['id']:>4}  {r['state']:<7}  {r['maze']:<14}  {r['learner']:<15}  {r['q']:<6}  "
            f"{str(r['games_done']) + '/' + str(r['games']):>9}  {_fmt(r['recent_mean']):>6}  {r['created']}"
        )


def _game_dict(game: GameRow) -> dict[str, Any]:
    return {name: getattr(game, name) for name in GAME_FIELDS}


def run_show(args: argparse.Namespace) -> None:
    with closing(_existing(_db(args))) as store:
        mark_orphans(store)
        row = store.get(args.id)
        games = store.games(row.id)
    if args.json:
        print_json(
            {
                "id": row.id,
                "state": row.state,
                "reason": row.reason,
                "created": row.created,
                "config": row.config.model_dump(mode="json"),
                "demo_ids": row.demo_ids,
                "teacher_mean": row.teacher_mean,
                "games_done": row.games_done,
                "games": [_game_dict(g) for g in games],
            }
        )
        return
    c = row.config
    print(_describe(row.id, c, row.demo_ids))
    print(f"state: {row.state}" + (f" ({row.reason})" if row.reason else "") + f"; created {row.created}")
    print(
        f"games: {row.games_done} of {c.games}; a checkpoint every {c.checkpoint_every} games; teacher's mean "
        f"{_fmt(row.teacher_mean)} s"
    )
    if games:
        print(f"{'game':>5}  {'time (s)':>8}  {'done':<4}  {'falls':>5}  {'resets':>6}  {'prims':>5}")
        for g in games:  # numbered from 1, as the app numbers them (the JSON and CSV keep the 0-based field)
            print(
                f"{g.game + 1:>5}  {g.time:>8.1f}  {'yes' if g.completed else 'no':<4}  {g.hole_falls:>5}  "
                f"{g.resets:>6}  {'-' if g.primitives is None else g.primitives:>5}"
            )
        print(f"mean {_mean([g.time for g in games]):.1f} s over {len(games)} games")


def run_export(args: argparse.Namespace) -> None:
    check_output("--csv", args.csv)
    with closing(_existing(_db(args))) as store:
        row = store.get(args.id)
        games = store.games(row.id)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=GAME_FIELDS, lineterminator="\n")
    writer.writeheader()
    for g in games:
        writer.writerow({k: ("" if v is None else v) for k, v in _game_dict(g).items()})
    with writing("--csv", args.csv):
        atomic_write_text(args.csv, buf.getvalue())
    if args.json:
        print_json({"id": row.id, "csv": str(args.csv), "games": len(games)})
    else:
        print(f"wrote {args.csv}: {len(games)} games of session {row.id}")
