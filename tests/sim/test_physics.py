"""The single-board simulator against the physics it models."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from pydantic import ValidationError

from labyrinth_core.sim.maze import Maze, load_maze
from labyrinth_core.sim.physics import (
    BoardSim,
    BoardState,
    HoleLookup,
    PhysicsConfig,
    WallContact,
    tilt_accelerations,
    tilt_coefficients,
)

G57 = 5.0 / 7.0 * 9.81


def open_board(size: float = 1.0, walls: list | None = None, holes: list | None = None) -> Maze:
    """A large board with only the walls and holes asked for (the frame is always there)."""
    return Maze.model_validate(
        {
            "name": "open",
            "field_size": [size, size],
            "walls": walls or [],
            "holes": holes or [],
            "path": [[0.05, 0.05], [size - 0.05, 0.05], [size - 0.05, size - 0.05]],
            "start": [0.05, 0.05],
            "goal": {"centre": [size - 0.05, size - 0.05], "radius": 0.01},
        }
    )


def placed(maze: Maze, cfg: PhysicsConfig | None = None, **state) -> BoardSim:
    """A simulator on `maze` with the ball put at BoardState(**state)."""
    sim = BoardSim(maze, cfg)
    sim.reset(BoardState(**state))
    return sim


@pytest.mark.parametrize("theta", [0.02, 0.07, 0.14])
@pytest.mark.parametrize("axis, sign", [(0, 1), (1, 1), (0, -1), (1, -1)])
def test_free_roll_covers_the_rolling_ball_distance(theta, axis, sign):
    """From rest on a board held at θ: ½·(5/7)·g·(sin θ − μ_rr·cos θ)·t², within 3 %."""
    cfg = PhysicsConfig()
    sim = BoardSim(open_board(), cfg)
    start = [0.5, 0.5]
    start[axis] = 0.5 - sign * 0.4
    tilt = [0.0, 0.0]
    tilt[axis] = sign * theta
    sim.reset(BoardState(position=tuple(start), tilt=tuple(tilt)))
    steps = 48  # 0.8 s
    for _ in range(steps):
        assert sim.step(*tilt) == -1
    t = steps * cfg.dt
    travelled = sign * (sim.position[axis] - start[axis])
    expected = 0.5 * G57 * (math.sin(theta) - cfg.rolling_resistance * math.cos(theta)) * t * t
    assert travelled == pytest.approx(expected, rel=0.03)
    assert sim.position[1 - axis] == start[1 - axis]  # no drift across the slope
    assert sim.contacts() == []


def test_free_roll_without_rolling_resistance_is_the_textbook_formula():
    cfg = PhysicsConfig(rolling_resistance=0.0)
    sim = placed(open_board(), cfg, position=(0.1, 0.5), tilt=(0.1, 0.0))
    for _ in range(60):
        sim.step(0.1, 0.0)
    expected = 0.5 * G57 * math.sin(0.1) * 1.0**2
    assert sim.position[0] - 0.1 == pytest.approx(expected, rel=0.01)
    assert sim.velocity[0] == pytest.approx(G57 * math.sin(0.1) * 1.0, rel=1e-9)


def test_rolling_resistance_slows_and_stops_a_ball_on_a_level_board():
    cfg = PhysicsConfig(rolling_resistance=0.01)
    sim = BoardSim(open_board(), cfg)
    v0 = 0.2
    sim.reset(BoardState(position=(0.2, 0.5), velocity=(v0, 0.0)))
    decel = G57 * 0.01
    for _ in range(60):
        sim.step(0.0, 0.0)
    assert sim.velocity[0] == pytest.approx(v0 - decel * 1.0, rel=1e-6)
    for _ in range(int(v0 / decel / cfg.dt) + 10):
        sim.step(0.0, 0.0)
    assert sim.velocity == (0.0, 0.0)
    stop = sim.position
    assert stop[0] - 0.2 == pytest.approx(v0 * v0 / (2 * decel), rel=0.02)
    sim.step(0.0, 0.0)
    assert sim.position == stop  # and it stays put


def test_rolling_resistance_holds_a_ball_on_a_very_small_tilt():
    cfg = PhysicsConfig()
    theta = 0.5 * math.atan(cfg.rolling_resistance)  # sin θ < μ_rr·cos θ
    sim = placed(open_board(), cfg, position=(0.5, 0.5), tilt=(theta, theta / 2))
    for _ in range(120):
        sim.step(theta, theta / 2)
    assert sim.position == (0.5, 0.5) and sim.velocity == (0.0, 0.0)


def head_on_wall() -> Maze:
    return open_board(walls=[{"a": [0.6, 0.3], "b": [0.6, 0.7], "thickness": 0.005}])


@pytest.mark.parametrize("restitution", [0.11, 0.2, 0.4])
@pytest.mark.parametrize("speed", [0.05, 0.3])
def test_head_on_bounce_comes_back_with_the_configured_restitution(restitution, speed):
    cfg = PhysicsConfig(wall_restitution=restitution, rolling_resistance=0.0)
    sim = placed(head_on_wall(), cfg, position=(0.5, 0.5), velocity=(speed, 0.0))
    for _ in range(600):
        sim.step(0.0, 0.0)
        if sim.velocity[0] < 0:
            break
    vx, vy = sim.velocity
    assert vx == pytest.approx(-restitution * speed, rel=0.02)
    assert abs(vy) < 1e-9
    assert sim.position[0] < 0.6 - 0.0025 - sim.maze.ball_radius + 1e-4  # never inside the wall


def test_oblique_bounce_keeps_most_of_the_tangential_speed():
    cfg = PhysicsConfig(rolling_resistance=0.0)
    sim = placed(head_on_wall(), cfg, position=(0.5, 0.45), velocity=(0.2, 0.1))
    for _ in range(600):
        sim.step(0.0, 0.0)
        if sim.velocity[0] < 0:
            break
    vx, vy = sim.velocity
    assert vx == pytest.approx(-cfg.wall_restitution * 0.2, rel=0.02)
    assert 0.08 < vy <= 0.1  # rubbing friction takes a little of it, never adds


def test_wall_contacts_name_the_wall_and_the_normal():
    maze = head_on_wall()
    sim = placed(maze, position=(0.55, 0.5), tilt=(0.05, 0.0))
    for _ in range(120):
        sim.step(0.05, 0.0)
    contacts = sim.contacts()
    assert len(contacts) == 1
    (c,) = contacts
    assert isinstance(c, WallContact) and c.wall == 0
    assert c.normal == pytest.approx((-1.0, 0.0), abs=1e-9)  # from the wall towards the ball
    # Pressed into the frame's corner: two frame walls (indices after the maze's own walls).
    sim.reset(BoardState(position=(0.9, 0.1), tilt=(0.1, -0.1)))
    for _ in range(120):
        sim.step(0.1, -0.1)
    walls = {c.wall: c.normal for c in sim.contacts()}
    n = len(maze.walls)
    assert set(walls) == {n + 0, n + 3}  # bottom (y = 0) and right (x = width) edges
    assert walls[n + 0] == pytest.approx((0.0, 1.0), abs=1e-9)
    assert walls[n + 3] == pytest.approx((-1.0, 0.0), abs=1e-9)


def hole_board() -> Maze:
    return open_board(holes=[{"centre": [0.5, 0.5], "radius": 0.0075}])


def test_a_ball_rolled_over_a_hole_falls_in_and_stays():
    sim = placed(hole_board(), position=(0.3, 0.5), tilt=(0.05, 0.0))
    fell_at = None
    for k in range(300):
        hole = sim.step(0.05, 0.0)
        if hole >= 0:
            fell_at = k
            break
        assert math.dist(sim.position, (0.5, 0.5)) >= 0.0075
    assert fell_at is not None and hole == 0 and sim.hole == 0
    assert math.dist(sim.position, (0.5, 0.5)) < 0.0075
    assert sim.velocity == (0.0, 0.0)
    where = sim.position
    for _ in range(30):  # the board still tilted: a fallen ball does not roll on
        assert sim.step(0.14, 0.14) == 0
    assert sim.position == where and sim.velocity == (0.0, 0.0)
    sim.reset()  # the game moves it on
    assert sim.hole == -1


def test_a_ball_passing_beside_a_hole_does_not_fall():
    sim = BoardSim(hole_board())
    offset = 0.0075 + 0.0005  # the ball overlaps the hole, its centre stays outside the radius
    sim.reset(BoardState(position=(0.3, 0.5 + offset), velocity=(0.3, 0.0)))
    closest = 1.0
    for _ in range(120):
        assert sim.step(0.0, 0.0) == -1
        closest = min(closest, math.dist(sim.position, (0.5, 0.5)))
    assert 0.0075 <= closest < 0.0075 + 0.001


def test_a_ball_starting_in_a_hole_is_in_it():
    sim = placed(hole_board(), position=(0.501, 0.5))
    assert sim.hole == 0


@pytest.mark.parametrize("cfg", [PhysicsConfig(), PhysicsConfig(max_tilt=0.1, max_tilt_rate=0.3)])
def test_tilt_never_exceeds_the_limit_or_the_rate(cfg):
    sim = BoardSim(load_maze(), cfg)
    rng = np.random.default_rng(4)
    rate = cfg.max_tilt_rate * cfg.dt
    prev = sim.tilt
    reached_limit = False
    for k in range(1500):
        cmd = rng.normal(0.0, 0.5, 2) if k % 300 < 200 else np.array([10.0, -10.0])
        if sim.step(float(cmd[0]), float(cmd[1])) >= 0:
            sim.reset(BoardState(position=sim.maze.start, tilt=sim.tilt))
        tx, ty = sim.tilt
        assert abs(tx) <= cfg.max_tilt and abs(ty) <= cfg.max_tilt
        assert abs(tx - prev[0]) <= rate * (1 + 1e-12) and abs(ty - prev[1]) <= rate * (1 + 1e-12)
        reached_limit |= abs(tx) == cfg.max_tilt
        prev = (tx, ty)
    assert reached_limit


def test_tilt_follows_a_reachable_command():
    cfg = PhysicsConfig()
    sim = placed(open_board(), cfg, position=(0.5, 0.5))
    steps = math.ceil(0.05 / (cfg.max_tilt_rate * cfg.dt))
    for _ in range(steps - 1):
        sim.step(0.05, -0.02)
    assert sim.tilt[0] < 0.05
    sim.step(0.05, -0.02)
    assert sim.tilt == pytest.approx((0.05, -0.02), abs=1e-15)


@pytest.mark.parametrize("max_tilt", [0.14, 0.5])
def test_tilt_polynomials_match_sin_and_cos(max_tilt):
    cfg = PhysicsConfig(max_tilt=max_tilt)
    rows = tilt_coefficients(cfg)[::-1].tolist()
    for tx in np.linspace(-max_tilt, max_tilt, 41):
        gx, gy, rr = tilt_accelerations(float(tx), 0.03, rows)
        assert gx == pytest.approx(G57 * math.sin(tx), rel=1e-9, abs=1e-15)
        assert gy == pytest.approx(G57 * math.sin(0.03), rel=1e-12)
        assert rr == pytest.approx(G57 * cfg.rolling_resistance * math.cos(tx) * math.cos(0.03), rel=1e-9)


def commands(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(np.cumsum(rng.normal(0.0, 0.02, (n, 2)), axis=0), -0.2, 0.2)


def trajectory(sim: BoardSim, cmds: np.ndarray) -> list:
    out = []
    for bx, by in cmds:
        hole = sim.step(float(bx), float(by))
        out.append((sim.position, sim.velocity, sim.tilt, hole, tuple(sim.contacts())))
        if hole >= 0:
            sim.reset()
    return out


def test_same_inputs_give_the_same_trajectory_to_the_last_bit():
    maze = load_maze()
    cmds = commands(900, 1)
    first = trajectory(BoardSim(maze), cmds)
    assert first == trajectory(BoardSim(maze), cmds)
    reused = BoardSim(maze)
    trajectory(reused, commands(300, 2))  # some other history first
    reused.reset()
    assert trajectory(reused, cmds) == first
    assert sum(1 for row in first if row[4]) > 50 and any(row[3] >= 0 for row in first)  # walls and holes met


_SCRIPT = """
import hashlib, numpy as np
from labyrinth_core.sim.maze import load_maze
from labyrinth_core.sim.physics import BoardSim
rng = np.random.default_rng(1)
cmds = np.clip(np.cumsum(rng.normal(0.0, 0.02, (600, 2)), axis=0), -0.2, 0.2)
sim = BoardSim(load_maze("brio-hard"))
h = hashlib.sha256()
for bx, by in cmds:
    if sim.step(float(bx), float(by)) >= 0:
        sim.reset()
    h.update(np.array([*sim.position, *sim.velocity, *sim.tilt]).tobytes())
print(h.hexdigest())
"""


def test_trajectories_are_identical_across_processes():
    digests = set()
    for hashseed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=hashseed)
        out = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, env=env, check=True)
        digests.add(out.stdout.strip())
    sim = BoardSim(load_maze("brio-hard"))
    h = hashlib.sha256()
    for bx, by in commands(600, 1):
        if sim.step(float(bx), float(by)) >= 0:
            sim.reset()
        h.update(np.array([*sim.position, *sim.velocity, *sim.tilt]).tobytes())
    digests.add(h.hexdigest())
    assert len(digests) == 1


def test_hole_lookup_agrees_with_the_brute_force_test():
    maze = load_maze("brio-hard")
    lookup = HoleLookup(maze)
    rng = np.random.default_rng(0)
    centres = maze.hole_centres[rng.integers(len(maze.holes), size=3000)]
    pts = np.concatenate([centres + rng.normal(0, 0.006, centres.shape), rng.uniform(0, 0.23, (2000, 2))])
    found = [lookup.find(float(x), float(y)) for x, y in pts]
    assert found == lookup.find_many(pts, maze.hole_centres, maze.hole_radii).tolist()
    assert sum(k >= 0 for k in found) > 500


def test_physics_config_rejects_bad_values():
    with pytest.raises(ValidationError):
        PhysicsConfig(max_tilt=0.0)
    with pytest.raises(ValidationError):
        PhysicsConfig(wall_restitution=1.5)
    with pytest.raises(ValidationError):
        PhysicsConfig(gravity=float("nan"))
    with pytest.raises(ValidationError):
        PhysicsConfig(substep=4)  # a typo is not silently ignored
