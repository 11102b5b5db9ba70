"""Learning from observation: the memory's metric, selection, subgoals, canonical frames, actions."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.learning.actions import ActionGenerator, LocalLinearModel, features, instance_frame, training_pairs
from labyrinth_core.learning.config import ActionConfig, MetricConfig
from labyrinth_core.learning.frames import frame_matrix, to_board, to_canonical
from labyrinth_core.learning.memory import PrimitiveMemory
from labyrinth_core.learning.selection import select_primitive
from labyrinth_core.learning.subgoal import (
    decide,
    kernel_regression,
    kernel_weights,
    nearest_of_each_kind,
    nearest_of_kind,
)
from labyrinth_core.segmentation.primitives import PrimitiveInstance, PrimitiveType

KINDS = list(PrimitiveType)
LO = np.array([0.0, 0.0, -0.3, -0.3, -0.14, -0.14])
HI = np.array([0.276, 0.231, 0.3, 0.3, 0.14, 0.14])


def random_instances(n: int, rng: np.random.Generator) -> list[PrimitiveInstance]:
    out = []
    for i in range(n):
        s = rng.uniform(LO, HI)
        g = rng.uniform(LO, HI)
        kind = KINDS[int(rng.integers(len(KINDS)))]
        out.append(PrimitiveInstance(kind, i, i + 2, s, g, np.stack([s, g]), np.zeros((2, 2)), game_id=f"g{i % 3}"))
    return out


def brute_force_distance(states: np.ndarray, q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Eq. 1 written out: scale each dimension to -1..1 over the data, then the weighted sum of squares."""
    lo, hi = states.min(0), states.max(0)
    scaled = [[2 * (x[j] - lo[j]) / (hi[j] - lo[j]) - 1 for j in range(6)] for x in states]
    qs = [2 * (q[j] - lo[j]) / (hi[j] - lo[j]) - 1 for j in range(6)]
    return np.array([sum(w[j] * (x[j] - qs[j]) ** 2 for j in range(6)) for x in scaled])


def test_memory_scales_every_dimension_to_minus_one_one() -> None:
    mem = PrimitiveMemory(random_instances(200, np.random.default_rng(0)))
    scaled = mem.scaled(mem.states)
    assert np.allclose(scaled.min(0), -1) and np.allclose(scaled.max(0), 1)
    assert mem.weights.tolist() == [100, 100, 10, 10, 1, 1]


@pytest.mark.parametrize("weights", [MetricConfig(), MetricConfig(position=1, velocity=50, tilt=7)])
def test_selection_is_the_type_of_the_true_nearest_neighbour(weights: MetricConfig) -> None:
    rng = np.random.default_rng(1)
    insts = random_instances(300, rng)
    mem = PrimitiveMemory(insts, weights)
    w = np.array(weights.weights())
    for _ in range(200):
        q = rng.uniform(LO - 0.02, HI + 0.02)
        ref = brute_force_distance(mem.states, q, w)
        assert np.allclose(mem.distances(q), ref, rtol=1e-9, atol=1e-12)
        sel = select_primitive(mem, q)
        assert sel.nearest == int(np.argmin(ref))
        assert sel.kind == insts[int(np.argmin(ref))].kind


def test_scale_factors_move_experiences_away() -> None:
    rng = np.random.default_rng(2)
    insts = random_instances(100, rng)
    mem = PrimitiveMemory(insts)
    q = insts[17].state + 1e-4
    assert select_primitive(mem, q).nearest == 17
    scale = np.ones(len(mem))
    scale[17] = 1e9  # practice found this experience leads to a fall: it now looks far away
    mem.set_scale(scale)
    ref = brute_force_distance(mem.states, q, mem.weights) * scale
    assert select_primitive(mem, q).nearest == int(np.argmin(ref)) != 17
    with pytest.raises(ValueError):
        mem.set_scale(np.zeros(len(mem)))


def test_subgoal_uses_the_n_nearest_of_the_selected_type() -> None:
    rng = np.random.default_rng(3)
    insts = random_instances(400, rng)
    mem = PrimitiveMemory(insts)
    for n in (2, 4, 6):
        for _ in range(50):
            q = rng.uniform(LO, HI)
            dec = decide(mem, q, neighbours=n, kernel_width=2.0)
            d = brute_force_distance(mem.states, q, mem.weights)
            same = [i for i in range(len(insts)) if insts[i].kind == dec.kind]
            expect = sorted(same, key=lambda i: d[i])[:n]
            assert dec.used.tolist() == expect
            k = np.exp(-(d[expect] ** 2) / 2.0)
            assert np.allclose(dec.subgoal, (k[:, None] * mem.subgoals[expect]).sum(0) / k.sum())
            assert np.allclose(nearest_of_kind(mem, mem.distances(q), dec.kind, n), expect)


def _nearest_of_each_kind_by_sorting(memory: PrimitiveMemory, d: np.ndarray, n: int) -> set[int]:
    out: set[int] = set()
    for idx in memory.by_kind.values():
        order = idx[np.argsort(np.where(np.isnan(d[idx]), np.inf, d[idx]), kind="stable")]
        out.update(int(i) for i in order[:n] if np.isfinite(d[i]))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_the_candidates_of_each_type_are_its_n_nearest_with_a_finite_distance(seed: int) -> None:
    rng = np.random.default_rng(seed)
    memory = PrimitiveMemory(random_instances(300, rng))
    d = rng.random(300)
    d[rng.random(300) < 0.3] = np.inf  # outside the progress window
    d[rng.random(300) < 0.02] = np.nan
    for n in (1, 4, 8, 200):
        assert set(nearest_of_each_kind(memory, d, n).tolist()) == _nearest_of_each_kind_by_sorting(memory, d, n)
    # a tie for the n-th place: one of the two, as numpy's argpartition picks it
    kind = next(iter(memory.by_kind.values()))
    d = rng.random(300)
    five = kind[np.argsort(d[kind])[:5]]
    d[five[4]] = d[kind[np.argsort(d[kind])[5]]]
    got = set(nearest_of_each_kind(memory, d, 5).tolist()) & set(kind.tolist())
    assert len(got) == 5 and set(five[:4].tolist()) <= got


def test_kernel_regression_reproduces_a_known_function() -> None:
    """Dense experiences whose subgoal is a smooth function of the start state: the estimate
    at new queries matches the function, and a constant is reproduced exactly."""
    rng = np.random.default_rng(4)

    def f(s: np.ndarray) -> np.ndarray:
        x, y = s[..., 0], s[..., 1]
        return np.stack([0.05 + 0.3 * x, 0.2 - 0.5 * y, np.sin(20 * x), 0.1 * y, 0 * x, 0 * x], axis=-1)

    xs, ys = np.meshgrid(np.linspace(0, 0.276, 60), np.linspace(0, 0.231, 50))
    starts = np.zeros((xs.size, 6))
    starts[:, 0], starts[:, 1] = xs.ravel(), ys.ravel()
    insts = [PrimitiveInstance(PrimitiveType.GUIDE, 0, 1, s, f(s), s[None], np.zeros((1, 2))) for s in starts]
    mem = PrimitiveMemory(insts)
    errs = []
    for _ in range(100):
        q = np.zeros(6)
        q[:2] = rng.uniform([0.02, 0.02], [0.25, 0.21])
        dec = decide(mem, q, neighbours=4, kernel_width=1.0)
        errs.append(np.abs(dec.subgoal - f(q)).max())
    assert max(errs) < 0.05  # grid spacing ~4.7 mm; sin(20x) moves 0.094 per grid step
    assert np.mean(errs) < 0.02
    # exactly reproduced: a constant, and the weights' definition
    d = np.array([0.3, 1.2, 0.7])
    assert np.allclose(kernel_regression(np.full((3, 6), 2.5), d, 1.0), 2.5)
    k = np.exp(-(d**2) / 0.8)
    assert np.allclose(kernel_weights(d, 0.8), k / k.sum())
    assert np.allclose(kernel_weights(np.array([1e3, 1e3 + 1]), 1.0).sum(), 1.0)  # far away: no 0/0


# --- canonical frames and action generation ---------------------------------------------------

# The board's symmetries that map axis-aligned walls onto each other: rotations by 90° and mirrors.
SYMMETRIES = [
    np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]).round() @ m
    for a in (0, np.pi / 2, np.pi, 3 * np.pi / 2)
    for m in (np.eye(2), np.diag([1.0, -1.0]))
]


def transform_instance(inst: PrimitiveInstance, m: np.ndarray, origin: np.ndarray) -> PrimitiveInstance:
    """The same primitive on another wall: every board vector mapped by m about `origin`."""

    def st(a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        out = to_canonical(m, a)  # applies m to each (x, y) pair
        out[..., 0:2] += origin
        return out

    return PrimitiveInstance(
        inst.kind,
        inst.start,
        inst.end,
        st(inst.state),
        st(inst.subgoal),
        st(inst.states),
        to_canonical(m, inst.commands),
        inst.walls,
        tuple(tuple(m @ np.array(n)) for n in inst.normals),
        inst.game_id,
    )


def wall_roll(rng: np.random.Generator, i: int) -> PrimitiveInstance:
    """A ball rolling along a floor wall (normal +y) towards +x, with commands from a known law."""
    n = 40
    x0 = rng.uniform(0.02, 0.05)
    vx = rng.uniform(0.02, 0.2)
    goal = np.array([x0 + rng.uniform(0.05, 0.12), 0.0, rng.uniform(0.0, 0.1), 0.0, 0.0, 0.0])
    t = np.arange(n) / 60
    states = np.zeros((n, 6))
    states[:, 0] = x0 + vx * t
    states[:, 2] = vx + rng.normal(0, 0.02, n)
    states[:, 4] = rng.uniform(-0.05, 0.05, n)
    states[:, 5] = -0.02 + rng.normal(0, 0.005, n)
    cmds = np.zeros((n, 2))
    # the law the regressor must find: push along by the distance left, brake by speed, lean into the wall
    cmds[1:, 0] = 0.3 * (goal[0] - states[:-1, 0]) - 0.1 * states[:-1, 2] + 0.2 * goal[2]
    cmds[1:, 1] = -0.03 + 0.5 * states[:-1, 5]
    return PrimitiveInstance(
        PrimitiveType.ROLL_OFF_WALL, 0, n, states[0], goal, states, cmds, normals=((0.0, 1.0),), game_id=f"g{i}"
    )


def test_frames_are_orthogonal_and_put_the_wall_below() -> None:
    for m in SYMMETRIES:
        n = m @ np.array([0.0, 1.0])
        start = np.array([0.1, 0.1])
        goal = start + m @ np.array([0.05, 0.0])
        r = frame_matrix([n], start, goal, m @ np.array([0.1, 0.0]))
        assert np.allclose(r @ r.T, np.eye(2))
        assert np.allclose(r @ n, [0, 1])  # the wall's normal is canonical +y
        assert (r @ (goal - start))[0] > 0  # the motion is towards canonical +x
        v = np.array([0.3, -0.2, 0.1, 0.05])
        assert np.allclose(to_board(r, to_canonical(r, v)), v)
    # two walls: the floor is the wall the ball moves along, and +x is the way it moves ...
    walls = [(1.0, 0.0), (0.0, -1.0)]  # a left wall and a wall above: the top-left corner
    r = frame_matrix(walls, (0.1, 0.1), (0.1, 0.05), (0.0, -0.1))  # rolling down, out of the corner
    assert np.allclose(r @ np.array([1.0, 0.0]), [0, 1]) and np.allclose(r @ np.array([0.0, -1.0]), [1, 0])
    # ... unless it hardly moves (settling in a corner): then the other wall stands at +x
    r = frame_matrix(walls, (0.1, 0.1), (0.101, 0.102), (0.0, 0.05))
    assert np.allclose(r @ np.array([1.0, 0.0]), [0, 1]) and np.allclose(r @ np.array([0.0, -1.0]), [-1, 0])


def test_action_generation_is_the_same_on_a_mirrored_wall() -> None:
    rng = np.random.default_rng(5)
    insts = [wall_roll(rng, i) for i in range(40)]
    # the law below uses the board's tilt, an input the default feature set leaves out
    features_used = ("offset", "velocity", "tilt", "goal_velocity")
    gen = ActionGenerator(insts, ActionConfig(centres=16, bandwidth=1.5, ridge=1e-4, features=features_used))
    model = gen.models[PrimitiveType.ROLL_OFF_WALL]
    x, y = training_pairs(insts)
    fit = model.predict_many(x)
    assert np.abs(fit - y).max() < 2e-3  # the known law is linear: LWR recovers it
    # the folded one-product predictions equal the blend written out
    for xi, fi in zip(x[::37], fit[::37]):
        assert np.allclose(model.predict(xi), model.predict_reference(xi), atol=1e-12)
        assert np.allclose(model.predict(xi), fi, atol=1e-12)
    # predict_pair reuses its scratch arrays: a call in between changes nothing
    first = model.predict_pair(x[0])
    model.predict_pair(x[1])
    assert model.predict_pair(x[0]) == first == tuple(model.predict(x[0]))
    probe = wall_roll(np.random.default_rng(99), 0)
    r0 = instance_frame(probe)
    k = 10
    ref = gen.command(probe.kind, r0, probe.states[k], probe.subgoal)
    truth = np.array(
        [
            0.3 * (probe.subgoal[0] - probe.states[k, 0]) - 0.1 * probe.states[k, 2] + 0.2 * probe.subgoal[2],
            -0.03 + 0.5 * probe.states[k, 5],
        ]
    )
    assert np.allclose(ref, truth, atol=3e-3)
    for m in SYMMETRIES[1:]:
        other = transform_instance(probe, m, np.array([0.15, 0.12]))
        r = instance_frame(other)
        assert np.allclose(features(r, other.states[k], other.subgoal), features(r0, probe.states[k], probe.subgoal))
        cmd = gen.command(other.kind, r, other.states[k], other.subgoal)
        assert np.allclose(cmd, m @ ref, atol=1e-12)  # the same command, mirrored to the other wall


def test_vector_scaling_keeps_a_component_that_never_varied_from_dominating() -> None:
    """A wall-riding primitive's subgoal lies on its wall: in the demonstrations the offset's normal
    component stays within a fraction of a millimetre, and the press on the wall varies with it there.
    Scaled on its own, that component made 5 mm off the wall look like 50 standard deviations, and
    the local models' slope, fitted over 0.3 mm, sent commands no teacher gave (found on the spiral:
    the ball was tilted across its corridor). Scaled together with the offset's other component, the
    command stays among the demonstrated ones."""
    rng = np.random.default_rng(3)
    n = 3000
    x = np.zeros((n, 10))
    x[:, 0] = rng.uniform(0.0, 0.2, n)  # along the wall to the subgoal
    x[:, 1] = rng.normal(0.0, 1e-4, n)  # off the wall: hardly varied
    x[:, 2] = rng.uniform(0.0, 0.3, n)
    x[:, 3] = rng.normal(0.0, 2e-3, n)
    y = np.stack([0.1 * x[:, 0] - 0.05 * x[:, 2], -0.03 + 30.0 * x[:, 1] + rng.normal(0, 1e-3, n)], axis=1)
    lo, hi = y[:, 1].min(), y[:, 1].max()
    probe = np.zeros(10)
    probe[[0, 1, 2, 3]] = 0.1, -0.005, 0.15, 0.0
    press = {}
    for scaling in ("component", "vector"):
        model = LocalLinearModel.fit(x, y, ActionConfig(scaling=scaling, clip_inputs=False))  # scaling alone
        assert np.abs(model.predict_many(x[:200]) - y[:200]).max() < 0.02  # both fit the demonstrations
        press[scaling] = model.predict(probe)[1]
    assert lo <= press["vector"] <= hi
    assert press["component"] < lo - 0.05  # the slope carried 5 mm on: far past anything demonstrated


def test_the_default_scales_inputs_as_vectors_in_a_walls_frame_and_per_component_in_a_guides() -> None:
    rng = np.random.default_rng(5)
    wall = [wall_roll(rng, i) for i in range(10)]
    guide = [
        PrimitiveInstance(
            PrimitiveType.GUIDE, w.start, w.end, w.state, w.subgoal, w.states, w.commands, normals=(), game_id=w.game_id
        )
        for w in wall
    ]
    gen = ActionGenerator(wall + guide)
    for kind, shared in ((PrimitiveType.ROLL_OFF_WALL, True), (PrimitiveType.GUIDE, False)):
        scale = gen.models[kind].inv_std.reshape(-1, 2)[[0, 1, 3]]  # offset, velocity, goal velocity
        assert np.array_equal(scale[:, 0], scale[:, 1]) == shared, kind


def test_inputs_past_the_demonstrations_are_clipped_to_their_range() -> None:
    rng = np.random.default_rng(8)
    x = rng.uniform(-1.0, 1.0, (500, 10))
    y = np.stack([x[:, 0] + 0.5 * x[:, 2], x[:, 1] - x[:, 3]], axis=1)
    clipped = LocalLinearModel.fit(x, y, ActionConfig(centres=8))
    free = LocalLinearModel.fit(x, y, ActionConfig(centres=8, clip_inputs=False))
    far = np.zeros(10)
    far[0] = 5.0  # five times past the largest input shown
    edge = far.copy()
    edge[0] = x[:, 0].max()
    assert np.array_equal(clipped.predict(far), clipped.predict(edge))
    assert np.allclose(clipped.predict_many(np.stack([far, edge])), clipped.predict(edge), atol=1e-12)
    assert free.predict(far)[0] > 4.0 and clipped.predict(far)[0] < 1.5  # the linear law, carried on or not
