"""The batched simulator gives exactly the single board's trajectories, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.sim.batched import BatchedBoardSim
from labyrinth_core.sim.maze import load_maze
from labyrinth_core.sim.physics import BoardSim, BoardState, PhysicsConfig


def board_row(sim: BoardSim) -> tuple:
    return sim.position, sim.velocity, sim.tilt, sim.hole, [(c.wall, c.normal) for c in sim.contacts()]


def batched_row(sim: BatchedBoardSim, b: int) -> tuple:
    st = sim.state(b)
    return st.position, st.velocity, st.tilt, int(sim.hole[b]), [(c.wall, c.normal) for c in sim.contacts(b)]


def mixed_commands(n_steps: int, n_boards: int, seed: int) -> np.ndarray:
    """Random walks (some beyond the tilt limit), boards held level, boards held in a corner."""
    rng = np.random.default_rng(seed)
    cmds = np.cumsum(rng.normal(0.0, 0.02, (n_steps, n_boards, 2)), axis=0)
    cmds[:, ::7] = 0.0  # level boards: balls come to rest and are held by rolling resistance
    cmds[:, 3::7] = (0.14, 0.14)  # pressed into a corner: slow balls that keep starting again
    cmds[:, 5::7] *= 20  # far beyond the limit: clamped
    return cmds


@pytest.mark.parametrize("maze_name, balls_per_space", [("brio-medium", 6), ("brio-hard", 32)])
def test_batched_equals_single_bit_for_bit(maze_name, balls_per_space):
    maze = load_maze(maze_name)
    n_boards, n_steps = 20, 400
    cmds = mixed_commands(n_steps, n_boards, seed=3)
    batched = BatchedBoardSim(maze, n_boards, balls_per_space=balls_per_space)
    assert len(batched.groups) == -(-n_boards // balls_per_space)  # several spaces when B > balls_per_space
    singles = [BoardSim(maze) for _ in range(n_boards)]
    rng = np.random.default_rng(5)
    falls = contacts = held = 0
    for t in range(n_steps):
        holes = batched.step(cmds[t]).copy()
        for b, sim in enumerate(singles):
            sim.step(float(cmds[t, b, 0]), float(cmds[t, b, 1]))
            row = board_row(sim)
            assert batched_row(batched, b) == row, f"board {b} differs at step {t}"
            assert holes[b] == row[3]
            contacts += bool(row[4])
            held += row[1] == (0.0, 0.0) and row[3] < 0
        # Fallen balls wait a few steps in their hole, then restart somewhere (as a game would).
        fallen = np.flatnonzero(holes >= 0)
        if t % 5 == 0 and len(fallen):
            falls += len(fallen)
            states = [
                BoardState(
                    position=maze.start, velocity=tuple(rng.normal(0, 0.05, 2)), tilt=tuple(rng.uniform(-0.1, 0.1, 2))
                )
                for _ in fallen
            ]
            batched.reset(states, boards=fallen)
            for b, st in zip(fallen, states):
                singles[b].reset(st)
    assert falls > 0 and contacts > 100 and held > 100  # the test did meet holes, walls and resting balls


def test_batched_equals_single_with_a_non_default_config():
    cfg = PhysicsConfig(max_tilt=0.3, max_tilt_rate=3.0, rolling_resistance=0.004, substeps=3, wall_restitution=0.35)
    maze = load_maze("brio-easy")
    cmds = mixed_commands(200, 9, seed=8)
    batched = BatchedBoardSim(maze, 9, cfg, balls_per_space=4)
    singles = [BoardSim(maze, cfg) for _ in range(9)]
    for t in range(200):
        batched.step(cmds[t])
        for b, sim in enumerate(singles):
            sim.step(float(cmds[t, b, 0]), float(cmds[t, b, 1]))
            assert batched_row(batched, b) == board_row(sim)


def test_arrays_are_views_updated_in_place_and_states_round_trip():
    maze = load_maze()
    sim = BatchedBoardSim(maze, 5, balls_per_space=2)
    pos = sim.position
    assert pos.shape == (5, 2) and sim.velocity.shape == (5, 2) and sim.tilt.shape == (5, 2)
    sim.step(np.full((5, 2), 0.05))
    assert pos is sim.position and np.all(sim.tilt == 0.05 * 0 + sim.config.max_tilt_rate * sim.config.dt)
    st = BoardState(position=(0.1, 0.2), velocity=(0.01, -0.02), tilt=(0.03, -0.04))
    sim.reset([st], boards=[3])
    assert sim.state(3) == st
    assert sim.state(2) != st


def test_bad_inputs_are_refused():
    maze = load_maze()
    with pytest.raises(ValueError, match="n_boards"):
        BatchedBoardSim(maze, 0)
    with pytest.raises(ValueError, match="balls_per_space"):
        BatchedBoardSim(maze, 3, balls_per_space=0)
    sim = BatchedBoardSim(maze, 3)
    with pytest.raises(ValueError):
        sim.step(np.zeros((4, 2)))
    cmd = np.zeros((3, 2))
    cmd[1, 0] = np.nan
    before = sim.tilt.copy()
    with pytest.raises(ValueError, match="NaN"):
        sim.step(cmd)
    assert np.array_equal(sim.tilt, before)  # nothing moved
    with pytest.raises(ValueError, match="2 states for 1 boards"):
        sim.reset([BoardState(position=maze.start)] * 2, boards=[0])
