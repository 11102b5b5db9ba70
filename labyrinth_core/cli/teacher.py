"""`labyrinth teacher`: the scripted teacher plays games and keeps the clean ones as demonstrations.

Like the paper's database (50 human games with no failures), it may play more games than it
keeps: it keeps the first N that reach the goal without a hole fall or a no-progress reset,
and says how many it played (its success rate).

Reproducible by construction: game k is played with a seed derived from (SEED, k), and a
teacher game's `created` time is synthetic, `TEACHER_EPOCH` plus k seconds, so running the
same command again writes byte-identical files.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from datetime import datetime, timedelta, timezone

import numpy as np
from tqdm import tqdm

from ..demos.gamefile import GameMeta, IntentSpan
from ..demos.store import DemoStore
from ..demos.teacher import Teacher
from ..errors import LabyrinthError
from ..sim.game import Game, run_game
from ..sim.maze import Maze, load_maze
from ..sim.progress import PathProgress
from .options import (
    add_demos_dir,
    add_json,
    add_maze,
    add_no_progress,
    add_seed,
    default_demos_help,
    print_json,
    require_at_least_one,
)

# Teacher games are synthetic: they carry this fixed time (plus the attempt number in seconds)
# rather than the wall-clock time, so that regenerating them gives identical files.
TEACHER_EPOCH = datetime(2000, 1, 1, tzinfo=timezone.utc)


def game_seed(seed: int, attempt: int) -> int:
    """The seed of the teacher's game number `attempt` in a run with `--seed seed`."""
    return int(np.random.SeedSequence([seed, attempt]).generate_state(1, dtype=np.uint32)[0])


def teacher_id(seed: int, kept: int) -> str:
    return f"teacher-{seed}-{kept:03d}"


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "teacher",
        help="the scripted teacher plays games and stores the clean ones as demonstrations",
        description="The scripted teacher plays the maze as a person does (follows the marked path, rolls the "
        "ball along walls, settles it in corners, guides it between holes; reaction delay, tilt noise and "
        "boldness vary with each game's seed). It keeps the first N games that reach the goal without a "
        "hole fall or reset, writes them as DEMOS_DIR/<maze>/teacher-SEED-<k>.npz (k = 000, 001, ...; existing "
        "files with those ids are replaced) and prints how many it played and kept. The same seed gives "
        "byte-identical files.",
    )
    add_maze(p)
    p.add_argument("--games", type=int, default=50, metavar="N", help="games to keep (default: %(default)s)")
    add_seed(
        p, "seed of the whole run; game k is played with a seed derived from (S, k) (default: %(default)s)", metavar="S"
    )
    add_demos_dir(p, default_demos_help("root of the demonstration database"), metavar="D")
    p.add_argument(
        "--max-attempts",
        type=int,
        default=None,
        metavar="K",
        help="stop after playing K games even if fewer than N were kept (default: 10 x N)",
    )
    add_no_progress(p)
    add_json(p, "print the summary as JSON")
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> int:
    require_at_least_one(args, "games")
    if args.seed >= 10**9:  # --seed's own type has checked it is not negative
        raise LabyrinthError(f"--seed must be between 0 and 999999999, got {args.seed}")
    attempts = args.max_attempts if args.max_attempts is not None else 10 * args.games
    if attempts < 1:
        raise LabyrinthError(f"--max-attempts must be at least 1, got {attempts}")
    return attempts


def _meta(game: Game, teacher: Teacher, seed: int, attempt: int, gseed: int) -> GameMeta:
    st = teacher.style
    return GameMeta.for_game(
        game,
        player=f"teacher:{gseed}",
        created=(TEACHER_EPOCH + timedelta(seconds=attempt)).isoformat(),
        intent=[IntentSpan(start=a, end=b, label=label) for a, b, label in teacher.intent_spans()],
        notes={
            "generator": f"labyrinth teacher --maze {game.maze.name} --seed {seed} (attempt {attempt})",
            "style": (
                f"delay {st.delay_steps} steps, anticipation {st.anticipation:.2f}, noise {st.noise:.4f} rad, "
                f"boldness {st.boldness:.2f}, cruise {st.cruise:.3f} m/s, press {st.press:.2f} m/s2, "
                f"corner pause {st.dwell:.2f} s"
            ),
        },
    )


def play(maze: Maze, games: int, seed: int, attempts: int, store: DemoStore, progress_bar: bool = True) -> dict:
    """Play until `games` clean games are kept (or `attempts` are played); save the kept ones."""
    teacher = Teacher(maze)
    progress = PathProgress(maze)
    kept_ids: list[str] = []
    times: list[float] = []
    played = 0
    start = time.perf_counter()
    with tqdm(
        total=games, desc=f"teacher on {maze.name}", unit="game", disable=not progress_bar, file=sys.stderr, leave=False
    ) as bar:
        for attempt in range(attempts):
            if len(kept_ids) == games:
                break
            gseed = game_seed(seed, attempt)
            game = run_game(maze, teacher, seed=gseed, game=Game(maze, progress=progress))
            played += 1
            bar.set_postfix(played=played, refresh=False)
            result = game.result()
            if result.completed and result.penalties == 0:
                entry = store.save(
                    game,
                    _meta(game, teacher, seed, attempt, gseed),
                    game_id=teacher_id(seed, len(kept_ids)),
                    overwrite=True,
                )
                kept_ids.append(entry.id)
                times.append(result.time)
                bar.update(1)
    return {
        "maze": maze.name,
        "seed": seed,
        "played": played,
        "kept": len(kept_ids),
        "wanted": games,
        "success_rate": len(kept_ids) / played if played else 0.0,
        "time_min": min(times) if times else None,
        "time_median": statistics.median(times) if times else None,
        "time_max": max(times) if times else None,
        "ids": kept_ids,
        "folder": str(store.folder(maze.name)),
        "seconds": round(time.perf_counter() - start, 2),
    }


def run(args: argparse.Namespace) -> int:
    attempts = _check_args(args)
    maze = load_maze(args.maze)
    store = DemoStore(args.demos_dir)
    store.folder(maze.name)  # a maze name that cannot be a folder fails here, before any play
    summary = play(maze, args.games, args.seed, attempts, store, progress_bar=not (args.json or args.no_progress))
    if args.json:
        print_json(summary)
    else:
        s = summary
        print(
            f"{s['maze']}: played {s['played']} games, kept {s['kept']} without a hole fall or reset "
            f"(success rate {s['success_rate']:.0%}) in {s['seconds']:.1f} s"
        )
        if s["kept"]:
            print(f"  times: min {s['time_min']:.2f} s, median {s['time_median']:.2f} s, max {s['time_max']:.2f} s")
            print(f"  wrote {s['ids'][0]} .. {s['ids'][-1]} to {s['folder']}")
    if summary["kept"] < args.games:
        print(
            f"labyrinth: kept only {summary['kept']} of the {args.games} games wanted after "
            f"{summary['played']} attempts (raise --max-attempts to try longer)",
            file=sys.stderr,
        )
        return 1
    return 0
