"""`labyrinth demos list|show|validate|stats|delete|replay`: the demonstration database."""

from __future__ import annotations

import argparse
import hashlib
import statistics
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from ..demos.gamefile import load_game
from ..demos.store import BadFile, DemoEntry, DemoStore
from ..errors import GameFileError, LabyrinthError
from ..sim.game import Event
from ..sim.maze import Maze, builtin_maze_names, load_maze
from .open_game import asking_for_maze, maze_of, open_game
from .options import (
    add_demos_dir,
    add_json,
    add_maze,
    check_output,
    command_group,
    default_demos_help,
    maze_help,
    picture_file,
    print_json,
    print_skipped,
    writing,
)

VALIDATE_HINT = "run `labyrinth demos validate` for why"


def add_commands(sub: argparse._SubParsersAction) -> None:
    dsub = command_group(
        sub,
        "demos",
        "list, inspect, check, replay and delete recorded games",
        "The demonstration database: one game per .npz file under DEMOS_DIR/<maze>/<id>.npz "
        "(the shipped database is the repository's demos/ folder).",
        "ACTION",
    )
    common = argparse.ArgumentParser(add_help=False)  # every action's first option
    add_demos_dir(common, default_demos_help("root of the demonstration database"), metavar="D")

    lp = dsub.add_parser(
        "list",
        parents=[common],
        help="list the stored games",
        description="List the usable games, sorted by maze and id. Unreadable files are "
        "skipped (and counted on stderr); `demos validate` says why.",
    )
    add_maze(lp, maze_help("every maze", ": only its games"), default=None, metavar="M")
    lp.add_argument(
        "--player",
        metavar="P",
        help="only this player: a whole id (teacher:7), a kind (human, teacher, agent, policy) "
        "or a prefix ending in ':'",
    )
    add_json(lp, "print a JSON list of games")
    lp.set_defaults(func=run_list)

    sp = dsub.add_parser(
        "show",
        parents=[common],
        help="describe one game and draw its trajectory",
        description="Describe one game (by store id, or a path to a .npz file) and "
        "optionally draw the trajectory on the maze, hole falls and resets marked.",
    )
    sp.add_argument("game", metavar="ID", help="store id, or the path of a .npz game file")
    add_maze(sp, maze_help("the maze the game names"), default=None, metavar="M")
    sp.add_argument(
        "--png", metavar="OUT.png", type=picture_file, help="write a top-view picture of the trajectory on the maze"
    )
    add_json(sp, "print the metadata as JSON")
    sp.set_defaults(func=run_show)

    vp = dsub.add_parser(
        "validate",
        parents=[common],
        help="check game files; exit 1 listing the bad ones",
        description="Check game files: readable, complete, consistent and played on the "
        "maze's current geometry. Without PATHs, every file in the database. Exits 1 "
        "and lists each bad file with the reason if any is bad.",
    )
    vp.add_argument("paths", nargs="*", metavar="PATH", type=Path, help="game files or folders of them")
    add_maze(
        vp, maze_help("the built-in maze each game names", ": check the games against it"), default=None, metavar="M"
    )
    add_json(vp, "print {checked, ok, bad: [{path, reason}]} as JSON")
    vp.set_defaults(func=run_validate)

    tp = dsub.add_parser(
        "stats",
        parents=[common],
        help="counts, completions, falls and times of a maze's games",
        description="Summarise the stored games of one maze. Times are on the game clock "
        "(play time plus the penalties), in seconds.",
    )
    add_maze(tp, metavar="M")
    tp.add_argument("--player", metavar="P", help="only this player (as for `demos list`)")
    add_json(
        tp,
        "print flat JSON: games, completed, hole_falls, resets, time_mean, time_std (over the games), time_min, "
        "time_median, time_max, the same for play_time, ...",
    )
    tp.set_defaults(func=run_stats)

    xp = dsub.add_parser(
        "delete",
        parents=[common],
        help="delete one stored game",
        description="Delete one stored game by id (asks first unless --yes).",
    )
    xp.add_argument("game", metavar="ID", help="store id")
    add_maze(xp, maze_help("any maze", ": look the id up under it only"), default=None, metavar="M")
    xp.add_argument("--yes", "-y", action="store_true", help="do not ask for confirmation")
    add_json(xp, "print {id, maze, path, deleted} as JSON (the question, if asked, goes to stderr)")
    xp.set_defaults(func=run_delete)

    rp = dsub.add_parser(
        "replay",
        parents=[common],
        help="write a 3D replay page that plays offline",
        description="Write a self-contained HTML page that plays the game back in 3D "
        "(viser's offline player: pause, scrub, speed). Open it from disk in a browser.",
    )
    rp.add_argument("game", metavar="ID", help="store id, or the path of a .npz game file")
    rp.add_argument("--html", metavar="OUT.html", required=True, type=Path, help="the page to write")
    add_maze(rp, maze_help("the maze the game names"), default=None, metavar="M")
    rp.add_argument("--fps", type=float, default=30.0, help="frames per second in the page (default: %(default)s)")
    add_json(rp, "print {path, frames, seconds, bytes, fps} as JSON")
    rp.set_defaults(func=run_replay)


# -- helpers -----------------------------------------------------------------------------
def _n(count: int, noun: str) -> str:
    return f"{count} {noun}{'s' * (count != 1)}"


def _row(entry: DemoEntry) -> dict:
    m, r = entry.meta, entry.meta.result
    return {
        "id": entry.id,
        "maze": m.maze,
        "player": m.player,
        "completed": r.completed,
        "time": r.time,
        "play_time": r.play_time,
        "hole_falls": r.hole_falls,
        "resets": r.resets,
        "steps": r.steps,
        "created": m.created,
        "path": str(entry.path),
    }


# -- list --------------------------------------------------------------------------------
def run_list(args: argparse.Namespace) -> int:
    store = DemoStore(args.demos_dir)
    if not store.root.exists():  # most likely a mistyped --demos-dir: say so rather than list nothing
        raise LabyrinthError(f"no demonstration database at {store.root}")
    maze = load_maze(args.maze) if args.maze else None  # a name or a file: the games filed under its name
    if maze is not None:
        store.folder(maze.name)  # a bad name is a user mistake, not an empty list
    good, skipped = store.scan(maze, args.player)
    rows = [_row(e) for e in good]
    if args.json:
        print_json(rows)
    elif not rows:
        what = f" for maze {maze.name!r}" if maze else ""
        who = f" by {args.player}" if args.player else ""
        print(f"no games{what}{who} in {store.root}")
    else:
        width = max(len(r["id"]) for r in rows)
        print(
            f"{'ID':<{width}}  {'MAZE':<12} {'PLAYER':<16} {'RESULT':<9} {'TIME':>8} {'FALLS':>5} {'RESETS':>6}  CREATED"
        )
        for r in rows:
            result = "completed" if r["completed"] else "gave up"
            print(
                f"{r['id']:<{width}}  {r['maze']:<12} {r['player']:<16} {result:<9} {r['time']:>6.2f} s "
                f"{r['hole_falls']:>5} {r['resets']:>6}  {r['created']}"
            )
        print(f"{len(rows)} game{'s' * (len(rows) != 1)}")
    print_skipped(skipped, VALIDATE_HINT)
    return 0


# -- show --------------------------------------------------------------------------------
def run_show(args: argparse.Namespace) -> int:
    if args.png:
        check_output("--png", args.png, args.demos_dir)
    game, maze = open_game(args.game, args.maze, DemoStore(args.demos_dir))
    m, r = game.meta, game.meta.result
    if args.png:
        from ..viz.game_picture import draw_game_png  # lazy: matplotlib loads only to draw

        with writing("--png", args.png):
            out = draw_game_png(game, maze, args.png)
    if args.json:
        print_json({"id": game.id, "path": str(game.path), "steps": game.steps, **m.model_dump(mode="json")})
    else:
        status = "completed" if r.completed else "gave up"
        print(f"{game.id} ({game.path})")
        print(
            f"  maze {m.maze} (geometry {m.maze_hash}), played by {m.player} on {m.created}, "
            f"software {m.software_version}, format {m.format_version}"
        )
        print(
            f"  {status} in {r.time:.2f} s: {r.play_time:.2f} s of play + {r.penalties} x "
            f"{m.rules.penalty_seconds:g} s penalties ({_n(r.hole_falls, 'hole fall')}, {_n(r.resets, 'reset')}); "
            f"{r.steps} steps at {m.control_hz} Hz"
        )
        for kind, ev in (("hole fall", Event.HOLE), ("reset", Event.RESET)):
            for k in game.steps_with(ev):
                x, y = game.position[k]
                print(f"  {kind} at {game.time[k]:.2f} s (step {k}) at ({x * 100:.1f}, {y * 100:.1f}) cm")
        if m.intent:
            counts = Counter(s.label for s in m.intent)
            print("  intended manoeuvres: " + ", ".join(f"{label} x{n}" for label, n in sorted(counts.items())))
        if m.notes:
            print("  notes: " + "; ".join(f"{k}: {v}" for k, v in m.notes.items()))
        if args.png:
            print(f"wrote {out}")
    return 0


# -- validate ----------------------------------------------------------------------------
def _check_file(path: Path, maze: Maze | None) -> str | None:
    """None if the file is good, else the reason."""
    try:
        game = load_game(path, maze)
        if maze is None and game.meta.maze in builtin_maze_names():
            maze_of(game.meta, None)
    except LabyrinthError as exc:
        text = str(exc)
        return text if text.startswith(str(path)) else f"{path}: {text}"
    return None


def run_validate(args: argparse.Namespace) -> int:
    maze = load_maze(args.maze) if args.maze else None
    bad: list[tuple[str, str]] = []
    checked = 0
    if not args.paths:
        store = DemoStore(args.demos_dir)
        name = maze.name if maze else None
        if name:
            store.folder(name)
        good, bad_files = store.scan(name)
        checked = len(good) + len(bad_files)
        bad = [(str(b.path), b.reason) for b in bad_files]
        if maze is not None:  # a custom maze file: also check each good game against it
            for e in good:
                reason = _check_file(e.path, maze)
                if reason:
                    bad.append((str(e.path), reason))
        where = str(store.root if name is None else store.folder(name))
    else:
        files: list[Path] = []
        for p in args.paths:
            if p.is_dir():
                files.extend(sorted(p.rglob("*.npz")))
            else:
                files.append(p)
        for f in files:
            reason = _check_file(f, maze)
            if reason:
                bad.append((str(f), reason))
        checked = len(files)
        where = ", ".join(str(p) for p in args.paths)
    if args.json:
        print_json({"checked": checked, "ok": checked - len(bad), "bad": [{"path": p, "reason": r} for p, r in bad]})
    else:
        for _, reason in bad:
            print(f"BAD {reason}")
        if checked == 0:
            print(f"no game files in {where}")
        else:
            print(f"{checked - len(bad)} of {checked} game file{'s' * (checked != 1)} ok in {where}")
    return 1 if bad else 0


# -- stats -------------------------------------------------------------------------------
def demo_stats(store: DemoStore, maze: Maze, player: str | None = None) -> tuple[dict, list[BadFile]]:
    """The summary `demos stats` prints (flat; times on the game clock in seconds), and the files skipped
    (games not played on `maze`'s geometry among them)."""
    games, skipped = store.load_games(maze, player)
    if not games:
        who = f" by {player}" if player else ""
        raise LabyrinthError(f"no usable games{who} for maze {maze.name!r} in {store.root}")
    results = [g.meta.result for g in games]
    times = [r.time for r in results]
    play = [r.play_time for r in results]
    digests = set()
    for g in games:
        h = hashlib.sha256()
        for key in ("command", "position"):
            h.update(np.ascontiguousarray(g.arrays[key]).tobytes())
        digests.add(h.hexdigest())
    summary = {
        "maze": maze.name,
        "maze_hash": games[0].meta.maze_hash,
        "games": len(games),
        "completed": sum(r.completed for r in results),
        "hole_falls": sum(r.hole_falls for r in results),
        "resets": sum(r.resets for r in results),
        "games_without_failure": sum(r.penalties == 0 for r in results),
        "time_mean": statistics.fmean(times),
        "time_std": statistics.pstdev(times),  # over the games, as the experiments' teacher_std_time
        "time_min": min(times),
        "time_median": statistics.median(times),
        "time_max": max(times),
        "play_time_mean": statistics.fmean(play),
        "play_time_std": statistics.pstdev(play),
        "play_time_min": min(play),
        "play_time_median": statistics.median(play),
        "play_time_max": max(play),
        "distinct_games": len(digests),
        "players": len({g.meta.player for g in games}),
        "bad_files": len(skipped),
        "demos_dir": str(store.root),
    }
    return summary, skipped


def run_stats(args: argparse.Namespace) -> int:
    store = DemoStore(args.demos_dir)
    maze = load_maze(args.maze)
    folder = store.folder(maze.name)
    s, skipped = demo_stats(store, maze, args.player)
    if args.json:
        print_json(s)
    else:
        print(
            f"{s['maze']}: {s['games']} games ({s['players']} player{'s' * (s['players'] != 1)}, "
            f"{s['distinct_games']} distinct) in {folder}"
        )
        print(
            f"  {s['completed']} completed, {s['games_without_failure']} without a fall or reset; "
            f"{s['hole_falls']} hole falls, {s['resets']} resets in all"
        )
        for key, what in (("time", "time (penalties included)"), ("play_time", "play time")):
            print(
                f"  {what}: mean {s[key + '_mean']:.2f} ± {s[key + '_std']:.2f} s (std over the games), "
                f"min {s[key + '_min']:.2f} s, median {s[key + '_median']:.2f} s, max {s[key + '_max']:.2f} s"
            )
    print_skipped(skipped, f"run `labyrinth demos validate --maze {args.maze}` for why")
    return 0


# -- delete ------------------------------------------------------------------------------
def run_delete(args: argparse.Namespace) -> int:
    store = DemoStore(args.demos_dir)
    maze_name = load_maze(args.maze).name if args.maze else None
    with asking_for_maze():
        path = store.path_of(args.game, maze_name)
    if not args.yes:
        try:
            meta = load_game(path).meta
            what = f"{meta.player}, {meta.result.time:.2f} s, {meta.created}"
        except GameFileError:
            what = "unreadable file"
        question = f"delete {path} ({what})? [y/N] "
        try:
            if args.json:  # stdout is the JSON's
                print(question, end="", file=sys.stderr, flush=True)
                question = ""
            answer = input(question)
        except EOFError:
            answer = ""
        if answer.strip().lower() not in ("y", "yes"):
            _say_deleted(args, path, False)
            return 1
    store.delete(args.game, path.parent.name)
    _say_deleted(args, path, True)
    return 0


def _say_deleted(args: argparse.Namespace, path: Path, deleted: bool) -> None:
    if args.json:
        print_json({"id": args.game, "maze": path.parent.name, "path": str(path), "deleted": deleted})
    else:
        print(f"deleted {path}" if deleted else "not deleted")


# -- replay ------------------------------------------------------------------------------
def run_replay(args: argparse.Namespace) -> int:
    from ..viz.replay import write_replay_html  # lazy: matplotlib loads only to draw

    if not args.fps > 0 or args.fps > 240:
        raise LabyrinthError(f"--fps must be in (0, 240], got {args.fps}")
    if args.html.is_dir():
        raise LabyrinthError(f"--html {args.html} is a folder; give the page's file name")
    check_output("--html", args.html, args.demos_dir)
    game, maze = open_game(args.game, args.maze, DemoStore(args.demos_dir))
    info = write_replay_html(game, maze, args.html, fps=args.fps)
    if args.json:
        print_json(
            {
                "path": str(info.path),
                "frames": info.frames,
                "seconds": info.seconds,
                "bytes": info.bytes,
                "fps": args.fps,
            }
        )
        return 0
    print(
        f"wrote {info.path}: {info.frames} frames, {info.seconds:.1f} s of play, {info.bytes / 1024:.0f} KiB "
        f"(open it in a browser; it plays offline)"
    )
    return 0
