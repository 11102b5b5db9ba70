"""Action generation learned from observation: per primitive type, how the commands relate to the
state and the subgoal, expressed in the canonical frame of the wall or corner involved.

Every observed instance of a type contributes one training pair per control step: the input is
(subgoal position - ball position, ball velocity, board tilt, subgoal velocity and tilt) in the instance's
canonical frame, the output is the tilt the player commanded next, in the same frame. The
regressor is locally weighted regression: a weighted linear fit around each of a set of centres
(chosen by k-means on the inputs), and a prediction that blends the local models with the same
Gaussian kernel (the receptive-field form LWPR uses). Fitting happens once per memory; one
prediction is a few small array operations, so it runs inside the 60 Hz loop.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..segmentation.primitives import PrimitiveInstance, PrimitiveType
from .config import ActionConfig
from .frames import frame_matrix, snap_to_axes, to_canonical

N_FEATURES = 10
# The types whose frame a wall sets (all but Guide, whose frame points at its subgoal): see
# `ActionConfig.scaling` for why their inputs are scaled as vectors.
WALL_FRAMED = frozenset(PrimitiveType) - {PrimitiveType.GUIDE}
_max = np.maximum.reduce  # ndarray.max() without its Python-level wrapper
# The input blocks (each an x, y pair in the canonical frame), in order.
FEATURE_BLOCKS = ("offset", "velocity", "tilt", "goal_velocity", "goal_tilt")


def instance_frame(inst: PrimitiveInstance) -> np.ndarray:
    """The canonical frame of an observed instance (from what the observer saw at its start)."""
    return primitive_frame(inst.normals, inst.state, inst.subgoal)


def primitive_frame(normals: Sequence[Sequence[float]], state: np.ndarray, subgoal: np.ndarray) -> np.ndarray:
    r = frame_matrix(normals, state[:2], subgoal[:2], state[2:4])
    return snap_to_axes(r) if len(normals) else r


def features(r: np.ndarray, states: np.ndarray, subgoal: np.ndarray) -> np.ndarray:
    """(n, 10) inputs of the action regressor for board-frame states (n, 6) and a subgoal (6,):
    subgoal position - ball position, ball velocity, board tilt, subgoal velocity, subgoal tilt."""
    states = np.atleast_2d(np.asarray(states, dtype=float))
    g = np.asarray(subgoal, dtype=float)
    rel = np.empty((len(states), N_FEATURES))
    rel[:, 0:2] = g[None, 0:2] - states[:, 0:2]
    rel[:, 2:6] = states[:, 2:6]
    rel[:, 6:10] = g[None, 2:6]
    return to_canonical(r, rel)


def training_pairs(instances: Iterable[PrimitiveInstance]) -> tuple[np.ndarray, np.ndarray]:
    """Inputs (n, 10) and canonical commands (n, 2): the state after step k with the command of step k+1."""
    xs, ys = [], []
    for inst in instances:
        states = np.asarray(inst.states, dtype=float).reshape(-1, 6)
        cmds = np.asarray(inst.commands, dtype=float).reshape(-1, 2)
        if len(states) < 2:
            continue
        r = instance_frame(inst)
        xs.append(features(r, states[:-1], inst.subgoal))
        ys.append(to_canonical(r, cmds[1:]))
    if not xs:
        return np.empty((0, N_FEATURES)), np.empty((0, 2))
    return np.concatenate(xs), np.concatenate(ys)


def _kmeans(z: np.ndarray, k: int, rng: np.random.Generator, iterations: int = 12) -> np.ndarray:
    if len(z) <= k:
        return z.copy()
    c = z[rng.choice(len(z), size=k, replace=False)]
    for _ in range(iterations):
        d2 = ((z[:, None, :] - c[None, :, :]) ** 2).sum(-1)
        lab = d2.argmin(1)
        for j in range(k):
            members = z[lab == j]
            if len(members):
                c[j] = members.mean(0)
    return c


@dataclass
class LocalLinearModel:
    """Blended local linear models: y(x) = sum_m w_m (b_m + H_m z) / sum_m w_m, z standardised x."""

    mean: np.ndarray  # (F,)
    inv_std: np.ndarray  # (F,)
    centres: np.ndarray  # (M, F) in standardised units
    offsets: np.ndarray  # (M, 2)
    gains: np.ndarray  # (2M, F)
    inv_two_h2: float
    samples: int
    # inputs are clipped to [low, high] before a prediction (None: the models extrapolate)
    low: np.ndarray | None = None
    high: np.ndarray | None = None

    @classmethod
    def fit(
        cls, x: np.ndarray, y: np.ndarray, config: ActionConfig, seed: int = 0, vector_scaling: bool | None = None
    ) -> LocalLinearModel:
        """Fit on the configured input blocks; inputs left out get a zero scale, so the model still
        takes the full input vector and ignores them at no cost. `vector_scaling`: one scale for both
        components of each 2-D input, else one per component (default: `config.scaling == "vector"`)."""
        if len(x) == 0:
            raise ValueError("no training pairs")
        used = np.zeros(x.shape[1], dtype=bool)
        for name in config.features:
            b = FEATURE_BLOCKS.index(name)
            used[2 * b : 2 * b + 2] = True
        mean = np.where(used, x.mean(0), 0.0)
        std = x.std(0)
        if vector_scaling is None:
            vector_scaling = config.scaling == "vector"
        if vector_scaling:
            std = np.repeat(np.sqrt((std.reshape(-1, 2) ** 2).mean(1)), 2)
        inv_std = np.where(used, 1.0 / np.where(std > 1e-9, std, 1.0), 0.0)
        z = (x - mean) * inv_std
        centres = _kmeans(z, config.centres, np.random.default_rng(seed))
        h2 = config.bandwidth**2
        m = len(centres)
        offsets = np.empty((m, 2))
        gains = np.empty((m, 2, N_FEATURES))
        design = np.concatenate([np.ones((len(z), 1)), z], axis=1)
        penalty = np.eye(N_FEATURES + 1)
        penalty[0, 0] = 0.0  # the intercept is not shrunk
        for j, c in enumerate(centres):
            w = np.exp(-((z - c) ** 2).sum(1) / (2 * h2))
            sw = w.sum()
            xtw = design.T * w
            a = xtw @ design + (config.ridge * sw + 1e-9) * penalty
            beta = np.linalg.solve(a, xtw @ y)  # (9, 2): y = beta0 + z @ beta[1:]
            offsets[j] = beta[0]
            gains[j] = beta[1:].T
        low, high = (x.min(0), x.max(0)) if config.clip_inputs else (None, None)
        return cls(mean, inv_std, centres, offsets, gains.reshape(2 * m, N_FEATURES), 1.0 / (2 * h2), len(x), low, high)

    def __post_init__(self) -> None:
        # One matrix product gives everything a prediction needs from the raw input x:
        # - the kernel's log-weights, -|z - c_m|^2 / 2h^2 up to a term common to all m,
        #   = z.c_m / h^2 - |c_m|^2 / 2h^2;
        # - each local model's output and a 1 (so the same product also sums the weights).
        m = len(self.centres)
        k = self.inv_two_h2
        logit_w = 2.0 * k * self.centres  # (M, F) acting on z
        logit_b = -k * np.einsum("ij,ij->i", self.centres, self.centres)
        local_w = np.zeros((m, 3, self.centres.shape[1]))
        local_w[:, :2, :] = self.gains.reshape(m, 2, -1)
        local_b = np.ones((m, 3))
        local_b[:, :2] = self.offsets
        w = np.concatenate([logit_w, local_w.reshape(3 * m, -1)])
        b = np.concatenate([logit_b, local_b.ravel()])
        # z = (x - mean) * inv_std, folded in
        self._big = w * self.inv_std
        self._bias = b - self._big @ self.mean
        self._m = m
        # Scratch arrays and views for `predict_pair`: a step in the 60 Hz loop allocates nothing.
        self._out = np.empty(len(self._bias))
        self._logits = self._out[:m]
        self._local = self._out[m:].reshape(m, 3)
        self._w = np.empty(m)
        self._x = np.empty(len(self.mean))

    def predict_pair(self, x: np.ndarray) -> tuple[float, float]:
        """Command (x, y) in the canonical frame for one input (F,), as Python floats: the numbers of
        `predict`, computed in the same order into preallocated arrays (it is not reentrant)."""
        out, w = self._out, self._w
        if self.low is not None:  # np.clip's wrapper costs twice these two ufunc calls
            x = np.minimum(np.maximum(x, self.low, out=self._x), self.high, out=self._x)
        np.matmul(self._big, x, out=out)
        np.add(out, self._bias, out=out)
        np.subtract(self._logits, _max(self._logits), out=w)
        np.exp(w, out=w)
        a, b, total = (w @ self._local).tolist()
        return a / total, b / total

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Command (2,) in the canonical frame for one input (F,)."""
        return np.array(self.predict_pair(x))

    def predict_many(self, x: np.ndarray) -> np.ndarray:
        """Predictions for many inputs (n, F) at once (the same numbers as `predict`)."""
        x = np.atleast_2d(x)
        if self.low is not None:
            x = np.clip(x, self.low, self.high)
        out = x @ self._big.T + self._bias
        m = self._m
        logits = out[:, :m]
        w = np.exp(logits - logits.max(axis=1, keepdims=True))
        r = np.einsum("nm,nmk->nk", w, out[:, m:].reshape(len(out), m, 3))
        return r[:, :2] / r[:, 2:3]

    def predict_reference(self, x: np.ndarray) -> np.ndarray:
        """The blend written out (for tests): sum_m w_m (b_m + H_m z) / sum_m w_m."""
        z = (np.asarray(x, dtype=float) - self.mean) * self.inv_std
        diff = self.centres - z
        d2 = np.einsum("ij,ij->i", diff, diff)
        w = np.exp((d2.min() - d2) * self.inv_two_h2)
        local = self.offsets + (self.gains @ z).reshape(-1, 2)
        return (w @ local) / w.sum()


class ActionGenerator:
    """One learned action model per primitive type present in the observed instances."""

    def __init__(self, instances: Sequence[PrimitiveInstance], config: ActionConfig | None = None, seed: int = 0):
        self.config = config or ActionConfig()
        self.models: dict[PrimitiveType, LocalLinearModel] = {}
        for kind in PrimitiveType:
            x, y = training_pairs(p for p in instances if PrimitiveType(p.kind) == kind)
            if len(x):
                scaling = self.config.scaling
                vector = scaling == "vector" or (scaling == "walls" and kind in WALL_FRAMED)
                self.models[kind] = LocalLinearModel.fit(x, y, self.config, seed, vector)

    def command(self, kind: PrimitiveType, r: np.ndarray, state: np.ndarray, subgoal: np.ndarray) -> np.ndarray:
        """The board-frame command for `state` (6,) running a `kind` primitive to `subgoal` in frame r."""
        c = self.models[kind].predict(features(r, state, subgoal)[0])
        return c @ r
