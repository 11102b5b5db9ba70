"""`labyrinth segment` and `labyrinth segment-stats`: primitives found in observed games."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from tqdm import tqdm

from ..demos.store import DemoStore
from ..errors import LabyrinthError
from ..sim.maze import load_maze
from .open_game import open_game
from .options import (
    add_demos_dir,
    add_json,
    add_maze,
    add_no_progress,
    add_seed,
    check_output,
    default_demos_help,
    file_on_the_path,
    maze_help,
    picture_file,
    print_json,
    print_skipped,
    writing,
)


def add_commands(sub: argparse._SubParsersAction) -> None:
    # Both commands lead with the same options: --demos-dir, then the camera noise and its seed.
    demos_dir = argparse.ArgumentParser(add_help=False)
    add_demos_dir(demos_dir, default_demos_help("root of the demonstration database"), metavar="D")
    noise = argparse.ArgumentParser(add_help=False)
    noise.add_argument(
        "--noise-mm",
        type=float,
        default=0.0,
        metavar="MM",
        help="observe the ball as a camera would: add Gaussian noise of this many mm to each "
        "position coordinate and re-estimate velocities from the noisy positions (default: 0)",
    )
    add_seed(noise, "seed of the noise (default: %(default)s)")

    p = sub.add_parser(
        "segment",
        parents=[demos_dir, noise],
        help="find the primitives in one game and draw the paper's Figure 3",
        description="Segment one observed game into primitive instances (Roll To Corner, Corner, Roll Off "
        "Wall, Roll From Wall, Guide) from what an observer sees: ball position and velocity, board tilt and "
        "the maze's walls. Prints the instances with their start, end and subgoal; --png draws the raw "
        "trajectory, the wall contacts as thick segments, and a symbol where each primitive starts.",
    )
    p.add_argument("game", metavar="GAME_OR_ID", help="a store id, or the path of a .npz game file")
    add_maze(p, maze_help("the maze the game names"), default=None, metavar="M")
    p.add_argument("--png", metavar="OUT.png", type=picture_file, help="write the Figure-3 picture here")
    add_json(p, "print the segmentation as JSON")
    p.add_argument("--full", action="store_true", help="with --json: include each instance's states and commands")
    p.set_defaults(func=run_segment)

    sp = sub.add_parser(
        "segment-stats",
        parents=[demos_dir, noise],
        help="segment every stored game of a maze and measure the result",
        description="Segment every stored game of one maze and print the instances per primitive type, the "
        "fraction of game time covered by primitives, the per-step agreement with the teacher's intent labels "
        "(teacher games only; see labyrinth_core/segmentation/stats.py for the label mapping) and the time "
        "to segment one game.",
    )
    add_maze(sp, metavar="M")
    sp.add_argument("--player", metavar="P", help="only this player's games (teacher:7, teacher, human, ...)")
    add_no_progress(sp)
    add_json(sp, "print JSON: instances_per_type, coverage, agreement, agreement_one_to_one, ms_per_game, ...")
    sp.set_defaults(func=run_stats)


def _noise_m(args: argparse.Namespace) -> float:
    if not (math.isfinite(args.noise_mm) and 0 <= args.noise_mm <= 10):
        raise LabyrinthError(f"--noise-mm must be between 0 and 10, got {args.noise_mm}")
    return args.noise_mm / 1000.0


def _check_png(path: str | None, demos_dir: Path | None) -> None:
    """Fail before segmenting when --png cannot be written (a folder, under a file, in the database)."""
    if not path:
        return
    out = Path(path)
    if out.is_dir():
        raise LabyrinthError(f"--png {out} is a folder: give a file name such as {out / 'segments.png'}")
    blocker = file_on_the_path(out)
    if blocker is not None:
        raise LabyrinthError(f"--png {out}: {blocker} is a file, not a folder")
    check_output("--png", out, demos_dir)


def run_segment(args: argparse.Namespace) -> int:
    from ..segmentation import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        observe_with_noise,
        segment_game,
    )

    noise = _noise_m(args)
    _check_png(args.png, args.demos_dir)
    game, maze = open_game(args.game, args.maze, DemoStore(args.demos_dir))
    arrays = observe_with_noise(game.arrays, noise, args.seed) if noise > 0 else game
    seg = segment_game(arrays, maze, game_id=game.id)
    out = None
    if args.png:
        from ..viz.figure3 import save_figure3  # lazy: matplotlib loads only to draw

        title = f"{game.id or Path(args.game).name} on {maze.name}" + (f", {args.noise_mm:g} mm noise" if noise else "")
        with writing("--png", args.png):
            out = save_figure3(maze, seg, args.png, title=title)
    if args.json:
        print_json(seg.to_dict(full=args.full))
        return 0
    print(
        f"{game.id or args.game}: {seg.steps} steps ({seg.steps * seg.dt:.2f} s), {len(seg.contacts)} wall contacts, "
        f"{len(seg.instances)} primitives covering {seg.coverage:.1%} of the game "
        f"(measured position noise {seg.noise * 1000:.2f} mm; {seg.elapsed_ms:.1f} ms)"
    )
    print(
        f"  {'#':>3} {'primitive':<15} {'start':>6} {'end':>6} {'time s':>7} {'dur s':>6}  "
        f"{'from (cm)':>13}  {'subgoal (cm)':>13}  {'v goal (cm/s)':>13}  walls"
    )
    for k, inst in enumerate(seg.instances):
        x, y = inst.state[:2] * 100
        gx, gy, gvx, gvy = inst.subgoal[:4] * 100
        walls = ",".join(str(w) for w in inst.walls) or "-"
        print(
            f"  {k:>3} {inst.kind.title:<15} {inst.start:>6} {inst.end:>6} {inst.start * seg.dt:>7.2f} "
            f"{inst.duration_steps * seg.dt:>6.2f}  ({x:5.1f},{y:5.1f})  ({gx:5.1f},{gy:5.1f})  ({gvx:5.1f},{gvy:5.1f})  {walls}"
        )
    if seg.gaps:
        print("  gaps: " + ", ".join(f"{a}-{b}" for a, b in seg.gaps))
    counts = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in seg.counts().items())
    print(f"  per type: {counts}")
    if out:
        print(f"wrote {out}")
    return 0


def run_stats(args: argparse.Namespace) -> int:

    from ..segmentation.stats import (
        segment_many,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    noise = _noise_m(args)
    maze = load_maze(args.maze)
    store = DemoStore(args.demos_dir)
    games, skipped = store.load_games(maze, args.player)
    print_skipped(skipped, f"run `labyrinth demos validate --maze {maze.name}` for why")
    if not games:
        who = f" by {args.player}" if args.player else ""
        raise LabyrinthError(f"no games for maze {maze.name!r}{who} in {store.root}")
    bar = tqdm(games, desc="segmenting", unit="game", disable=True if args.no_progress else None, leave=False)
    stats = segment_many(games, maze, noise, args.seed, progress=bar)
    if args.json:
        print_json(stats.model_dump())
        return 0
    print(
        f"{stats.games} games on {stats.maze} ({stats.seconds_per_game:.1f} s each on average), "
        f"noise {stats.noise_mm:g} mm (seed {stats.seed})"
    )
    print(
        "  instances per type: " + ", ".join(f"{k.replace('_', ' ')} {n}" for k, n in stats.instances_per_type.items())
    )
    print(f"  coverage {stats.coverage:.1%} of game time (gaps {stats.gap_fraction:.1%})")
    if stats.agreement is None:
        print("  agreement: no game carries the teacher's intent labels")
    else:
        print(
            f"  agreement with the teacher's labels ({stats.labelled_games} games): {stats.agreement:.1%} "
            f"(label for label: {stats.agreement_one_to_one:.1%})"
        )
    print(
        f"  {stats.ms_per_game:.1f} ms per game (median {stats.ms_median:.1f}, max {stats.ms_max:.1f}; "
        f"CPU {stats.cpu_ms_per_game:.1f} ms)"
    )
    return 0
