"""`labyrinth bench sim|agent|lwpr|qlearn|gym`: throughput benchmarks that print the figures the project quotes.

The measuring is the library's (experiments.bench_sim, experiments.bench_agent, experiments.bench_lwpr,
experiments.bench_qlearn, experiments.bench_gym); this module
declares the commands, checks their options and prints the figures.
"""

from __future__ import annotations

import argparse
import math
import sys

from ..demos.store import BadFile
from ..errors import LabyrinthError
from ..sim.maze import load_maze
from .options import (
    add_demos_dir,
    add_deprecated,
    add_json,
    add_lockstep,
    add_maze,
    add_seed,
    command_group,
    demo_counts,
    one_count,
    print_json,
    print_skipped,
    require_at_least_one,
)

SIM_DESCRIPTION = (
    "Measure, in one run: control steps per second of the single board (BoardSim) under a constant "
    "policy, of the same inside the game protocol, and board-steps per second of the batched "
    "simulator at B=30 and B=256 under a random policy, with each batched rate as a ratio to the "
    "single board's, and how much of each step is Chipmunk's own work. Each figure is the best of "
    "--rounds short rounds, taken in turn, timed by this process's CPU time unless --wall-clock. Takes 10-20 s."
)
AGENT_HELP = (
    "learner speed: one primitive selection with subgoal over 1,500 stored instances, "
    "one action step, a whole headless agent game (x real time), and a practice game's cost (local tables, "
    "and LWPR; learning on) as a ratio to an observation-only game of the same agent, measured in turn in the same run"
)

LWPR_HELP = "LWPR on the 2-D cross benchmark, with its update and predict costs"
LWPR_DESCRIPTION = (
    "Train LWPR (learning/lwpr.py) on the classic cross function, y = max(exp(-10 x1^2), exp(-50 x2^2), "
    "1.25 exp(-5 (x1^2 + x2^2))), with 20 passes of 1,000 fresh noisy samples (D = 50 I, alpha = 250, "
    "w_gen = 0.2), then print its test MSE on the 41 x 41 grid and its receptive fields (the reference C "
    "implementation: 0.0026-0.0031 with 54-57), and the cost of an update and of a prediction, each as a "
    "ratio to a numpy matrix-vector product of the same size measured in the same run. Takes about 10 s."
)


def add_commands(sub: argparse._SubParsersAction) -> None:
    bsub = command_group(
        sub,
        "bench",
        "measure throughput (simulators, learners) on this machine",
        "Throughput benchmarks. Each prints its figures, or JSON with --json.",
        "BENCHMARK",
    )
    sim = bsub.add_parser(
        "sim", help="simulator throughput: single board vs batched at B=30 and B=256", description=SIM_DESCRIPTION
    )
    _add_sim_options(sim)
    sim.set_defaults(func=run_sim)
    agent = bsub.add_parser("agent", help=AGENT_HELP, description=AGENT_HELP)
    _add_agent_options(agent)
    agent.set_defaults(func=run_agent)
    lwpr = bsub.add_parser("lwpr", help=LWPR_HELP, description=LWPR_DESCRIPTION)
    add_seed(lwpr, "seed of the training samples (default: %(default)s)")
    add_json(lwpr, "print the figures as one JSON object")
    lwpr.set_defaults(func=run_lwpr)
    _add_qlearn(bsub)
    _add_gym(bsub)


# -- bench sim -----------------------------------------------------------------------------
def tilt_pair(text: str) -> tuple[float, float]:
    """`--constant BX,BY`: two finite numbers."""
    try:
        bx, by = (float(v) for v in text.split(","))
    except ValueError:
        raise LabyrinthError(f"--constant needs two numbers like 0.02,0.01 (got {text!r})") from None
    if not (math.isfinite(bx) and math.isfinite(by)):
        raise LabyrinthError(f"--constant must be finite (got {text!r})")
    return bx, by


def _add_sim_options(p: argparse.ArgumentParser) -> None:
    add_maze(p)
    p.add_argument(
        "--rounds", type=int, default=15, help="timed rounds per figure; the best counts (default: %(default)s)"
    )
    p.add_argument(
        "--round-seconds", type=float, default=0.1, help="approximate length of one timed round (default: %(default)s)"
    )
    p.add_argument(
        "--constant",
        type=tilt_pair,
        default="0.02,0.01",
        metavar="BX,BY",
        help="the single board's constant tilt command in radians (default: %(default)s)",
    )
    p.add_argument(
        "--balls-per-space",
        type=int,
        default=None,
        help="batched simulator: balls per pymunk space (default: the simulator's)",
    )
    add_seed(p, "seed of the random policy (default: %(default)s)")
    p.add_argument(
        "--wall-clock",
        action="store_true",
        help="time by the wall clock instead of this process's CPU time (default: CPU time)",
    )
    add_json(p, "print the figures as one JSON object")


def run_sim(args: argparse.Namespace) -> int:
    from ..experiments.bench_sim import (
        measure_sim,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    require_at_least_one(args, "rounds")
    if not (args.round_seconds > 0 and math.isfinite(args.round_seconds)):
        raise LabyrinthError(f"--round-seconds must be a positive number, got {args.round_seconds}")
    if args.balls_per_space is not None:
        require_at_least_one(args, "balls_per_space")
    maze = load_maze(args.maze)
    f = measure_sim(
        maze,
        args.rounds,
        args.round_seconds,
        args.constant,
        args.balls_per_space,
        args.seed,
        progress=sys.stderr.isatty(),
        clock="wall" if args.wall_clock else "process",
    )
    if args.json:
        print_json(f)
        return 0
    print(f"{f['maze']}: best of {f['rounds']} rounds ({f['clock']} time), {f['substeps']} substeps per control step")
    print(
        f"  single board ({f['single_policy']}): {f['single_steps_per_s']:>10,} steps/s"
        f"   {f['single_us_per_step']:.2f} us/step, of which Chipmunk {f['single_chipmunk_us_per_step']:.2f}"
    )
    print(f"  the same in a Game (rules, recording): {f['game_steps_per_s']:>8,} steps/s")
    for key, b in (("b30", 30), ("b256", 256)):
        print(
            f"  batched B={b:<3} (random):  {f[f'{key}_board_steps_per_s']:>10,} board-steps/s"
            f"  = {f[f'{key}_ratio']:.2f}x single   {f[f'{key}_us_per_step']:.1f} us/step, of which Chipmunk "
            f"{f[f'{key}_chipmunk_us_per_step']:.1f} ({f[f'{key}_spaces']} spaces)"
        )
    return 0


# -- bench agent ---------------------------------------------------------------------------
def _add_agent_options(p: argparse.ArgumentParser) -> None:
    add_maze(p)
    p.add_argument(
        "--demos",
        type=demo_counts,
        default="5",
        help="number of demonstrations the timed agent learns from (default: %(default)s)",
    )
    p.add_argument(
        "--games",
        type=int,
        default=10,
        help="timed games of each kind (default: %(default)s; with 3 the practice cost ratios moved "
        "by up to 0.3 from run to run)",
    )
    p.add_argument(
        "--memory",
        type=int,
        default=1500,
        help="instances in the memory for the selection timing (default: %(default)s)",
    )
    p.add_argument(
        "--warm-games",
        type=int,
        default=100,
        help="untimed practice games before each practice timing, so the learner's cost is that of "
        "a practice run under way, not of a fresh learner (default: %(default)s)",
    )
    add_seed(p, "seed of the picks and games (default: %(default)s)")
    add_demos_dir(p, "demonstration database folder (default: the shipped demos/)")
    add_json(p, "print the figures as one JSON object")


def run_agent(args: argparse.Namespace) -> int:
    from ..experiments.bench_agent import (
        bench_agent,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    args.demos = one_count(args.demos)
    require_at_least_one(args, "games", "memory")
    if args.warm_games < 0:
        raise LabyrinthError(f"--warm-games must be 0 or more, got {args.warm_games}")
    demos_dir = None if args.demos_dir is None else str(args.demos_dir)
    f = bench_agent(args.maze, args.demos, args.games, args.seed, demos_dir, args.memory, warm_games=args.warm_games)
    print_skipped([BadFile.from_json(b) for b in f["skipped_files"]])
    if args.json:
        print_json(f)
        return 0
    print(
        f"{f['maze']}: agent learned from {f['agent_demos']} demonstrations ({f['agent_instances']} stored experiences)"
    )
    print(
        f"  selection + subgoal over {f['memory_instances']} instances: {f['selection_us']:8.1f} us   (target <= 100)"
    )
    print(f"  one action step:                          {f['action_us']:8.1f} us   (target <= 30)")
    print(
        f"  headless agent game:                      {f['realtime_factor']:8.1f} x real time (target >= 600), "
        f"{f['steps_per_s']:,} steps/s, {f['games_completed']}/{f['games']} games completed"
    )
    warm = f"after {f['practice_warm_games']} practice games"
    print(
        f"  practice game (local tables):             {f['practice_cost_ratio']:8.2f} x an observation-only game "
        f"(target <= 1.3), {warm}"
    )
    print(
        f"  practice game (LWPR):                     {f['practice_cost_ratio_lwpr']:8.2f} x an observation-only game "
        f"(target <= 1.3), {warm}"
    )
    d = f["decisions_per_game_s"]
    print(
        f"  decisions per game second:                {d['observe']:8.2f} observation-only, {d['tables']:.2f} practice "
        f"(local tables), {d['lwpr']:.2f} practice (LWPR)"
    )
    u, w = f["practice_update_us"], f["practice_cost_ratio_without_update"]
    print(
        f"  one Q update (after each primitive):      {u['tables']:8.1f} us local tables, {u['lwpr']:.1f} us LWPR; "
        f"without them the ratios would be {w['tables']:.2f} and {w['lwpr']:.2f}"
    )
    return 0


# -- bench lwpr ----------------------------------------------------------------------------
def run_lwpr(args: argparse.Namespace) -> int:
    from ..experiments.bench_lwpr import (
        bench_lwpr,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    f = bench_lwpr(args.seed)
    if args.json:
        print_json(f)
        return 0
    print(
        f"cross: test MSE {f['cross_test_mse']:.4f} with {f['cross_rfs']} receptive fields (seed {f['seed']}; "
        "the reference C LWPR: 0.0026-0.0031 with 54-57)"
    )
    print(
        f"  update:  {f['updates_per_s']:8,.0f} per s ({f['update_us']:.0f} us, {f['update_per_dot']:.0f}x a numpy "
        "dot of the same size)"
    )
    print(
        f"  predict: {f['predict_us']:8.1f} us ({f['predict_per_dot']:.0f}x that dot); a 6-D model with "
        f"{f['small6d_rfs']} fields: {f['small6d_predict_us']:.1f} us ({f['small6d_predict_per_dot']:.0f}x)"
    )
    return 0


# -- bench qlearn --------------------------------------------------------------------------
QLEARN_HELP = "the direct Q-learners: learner steps per second on the batched simulator, learning included"
QLEARN_DESCRIPTION = (
    "--lockstep direct Q-learners (learning/direct; default 30) play the first --steps control steps of a game in lockstep on the "
    "batched simulator, on one core. Prints learner steps per second (learning and game protocol included), "
    "the batched simulator's own board-steps per second timed within the same run, their ratio, the table's "
    "cells and bytes per cell, and (from a second run) the shares of a step's time: Chipmunk, the simulator's "
    "arithmetic around it, the game protocol, learning. Takes a few seconds."
)


def _add_qlearn(bsub: argparse._SubParsersAction) -> None:
    p = bsub.add_parser("qlearn", help=QLEARN_HELP, description=QLEARN_DESCRIPTION)
    add_maze(p)
    add_lockstep(p, "direct Q-learners that learn together on one batched simulator (default: %(default)s)")
    add_deprecated(p, "--learners", "--lockstep")
    p.add_argument("--steps", type=int, default=3600, help="control steps timed (default: %(default)s)")
    add_seed(p, "seed of the learners' random numbers (default: %(default)s)")
    add_json(p, "print the figures as one JSON object")
    p.set_defaults(func=run_qlearn)


def run_qlearn(args: argparse.Namespace) -> int:
    from ..experiments.bench_qlearn import (
        bench_qlearn,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    require_at_least_one(args, "lockstep", "steps")
    f = bench_qlearn(args.maze, args.lockstep, args.steps, args.seed)
    if args.json:
        print_json(f)
        return 0
    print(
        f"{f['maze']}: {f['learners']} direct Q-learners in lockstep, {f['learn_steps']:,} learner steps "
        f"({f['clock']} time)"
    )
    print(f"  learning included: {f['learn_steps_per_s']:>10,} steps/s   (target >= 200,000)")
    print(f"  simulator alone:   {f['sim_steps_per_s']:>10,} board-steps/s   ratio {f['ratio']:.2f}")
    print(f"  table: {f['table_cells']:,} cells, {f['bytes_per_cell']:.0f} bytes per cell")
    print("  time: " + ", ".join(f"{k.replace('_', ' ')} {v:.0%}" for k, v in f["time_shares"].items()))
    return 0


# -- bench gym -----------------------------------------------------------------------------
GYM_HELP = "the native Gymnasium vector env beside gymnasium's SyncVectorEnv of single envs, in steps per second"
GYM_DESCRIPTION = (
    "Step gymnasium.make_vec('labyrinth/Labyrinth-v0', num_envs=N) twice in one run: natively vectorised "
    "(vectorization_mode='vector_entry_point', the batched simulator) and as gymnasium's SyncVectorEnv of N "
    "single envs (vectorization_mode='sync'), reset with the same seed and driven by the same uniformly random "
    "actions from a seeded generator. Prints the sub-environment steps per second of each, the best of --rounds "
    "rounds taken in turn (this process's CPU time unless --wall-clock), and their ratio (target >= 3). Needs "
    "the extra `gym` (gymnasium). Takes a few seconds."
)


def _add_gym(bsub: argparse._SubParsersAction) -> None:
    p = bsub.add_parser("gym", help=GYM_HELP, description=GYM_DESCRIPTION)
    add_maze(p)
    p.add_argument("--envs", type=int, default=32, help="sub-environments N of each vector env (default: %(default)s)")
    p.add_argument(
        "--round-steps", type=int, default=300, help="vector steps in one timed round (default: %(default)s)"
    )
    p.add_argument(
        "--rounds", type=int, default=15, help="timed rounds per figure; the best counts (default: %(default)s)"
    )
    add_seed(p, "seed of the resets and of the random actions (default: %(default)s)")
    p.add_argument(
        "--wall-clock",
        action="store_true",
        help="time by the wall clock instead of this process's CPU time (default: CPU time)",
    )
    add_json(p, "print the figures as one JSON object")
    p.set_defaults(func=run_gym)


def run_gym(args: argparse.Namespace) -> int:
    from ..experiments.bench_gym import bench_gym  # lazy: it imports gymnasium, optional and slow to import

    require_at_least_one(args, "envs", "round_steps", "rounds")
    f = bench_gym(
        args.maze, args.envs, args.round_steps, args.rounds, args.seed, "wall" if args.wall_clock else "process"
    )
    if args.json:
        print_json(f)
        return 0
    print(
        f"{f['maze']}: N = {f['num_envs']} sub-environments, best of {f['rounds']} rounds of {f['steps_per_round']} "
        f"steps ({f['clock']} time), random actions (seed {f['seed']})"
    )
    print(f"  native (vector_entry_point): {f['native_steps_per_s']:>10,} steps/s")
    print(f"  sync (SyncVectorEnv):        {f['sync_steps_per_s']:>10,} steps/s")
    same = "the same" if f["same_observations"] else "DIFFERENT"
    print(f"  ratio {f['ratio']:.2f}x (target >= {f['target_ratio']:g}); last observations {same}")
    return 0
