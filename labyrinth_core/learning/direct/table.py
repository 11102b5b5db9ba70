"""The sparse Q table of many learners, with soft-max selection and the Q update (numba functions).

Every learner's cells live in one index (`cellindex.CellIndex`, a hash table), keyed by
`learner * n_cells + cell key`, whose values are rows of one growing (rows, 9) array of Q
values. Row 0 is not a cell: it holds Qinit for every action and stands for all the cells not
created yet. A cell is created when it is first updated. The choice, the target and the update
are numba functions of one learner's step (`choose`, `td_target`, `update`), called by the
learners' kernels (`lockstep`, `observed`) and, over arrays, by the functions below.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .cellindex import CellIndex
from .config import DirectQConfig

N_ACTIONS = 9
# Where `QTable.policy_stats` bins Q - Qinit of the actions tried (and the two open ends beyond).
Q_SPREAD_EDGES = (-1000.0, -100.0, -10.0, -1.0, 1.0, 10.0, 100.0, 1000.0)


def action_deltas(step: float) -> np.ndarray:
    """(9, 2): action a changes tilt x by (a // 3 - 1)·step and tilt y by (a % 3 - 1)·step."""
    return np.array([[(a // 3 - 1) * step, (a % 3 - 1) * step] for a in range(N_ACTIONS)])


def nearest_actions(tilt_change: np.ndarray, step: float) -> np.ndarray:
    """The action whose tilt change is nearest to each recorded one (N, 2) -> (N,)."""
    k = np.clip(np.rint(np.asarray(tilt_change, dtype=float) / step), -1, 1).astype(np.int64) + 1
    return k[:, 0] * 3 + k[:, 1]


@numba.njit(cache=True, nogil=True)
def choose(q: np.ndarray, row: int, u: float, q_init: float, tau: float, cum: np.ndarray) -> int:
    """The soft-max action of Q row `row` for the uniform u in [0, 1): the first action whose
    cumulative weight exp((Q(a) - Qinit) / τ) exceeds u times the total (sequential sums).

    The exponent stays far inside float range: Q lies between the worst penalties (a hole,
    -1,000, and -1 per step) and the whole path's progress reward (≈ 10 per cm), so
    |Q - Qinit| / τ < 700. `math.exp` is libm's (correctly rounded but for rare last-bit
    cases); numpy's own vectorised exp (AVX-512) differs from it in the last bit for ≈ 5 % of
    arguments, which moves a draw only if u lands within that bit of a cumulative weight.
    `cum` is scratch room for the 9 cumulative weights."""
    total = 0.0
    for a in range(N_ACTIONS):
        total += math.exp((q[row, a] - q_init) / tau)
        cum[a] = total
    threshold = u * total
    action = 0
    for a in range(N_ACTIONS - 1):  # counting the first 8 cumulative weights below u·total
        if cum[a] < threshold:
            action += 1
    return action


@numba.njit(cache=True, nogil=True)
def td_target(reward: float, lookahead: float, terminal: bool) -> float:
    """The update's target: r + γ·max_a Q(s', a) (`lookahead`), or just r where the step ended the
    chain (a hole, the goal)."""
    return reward if terminal else lookahead


@numba.njit(cache=True, nogil=True)
def row_max(q: np.ndarray, row: int) -> float:
    best = q[row, 0]
    for a in range(1, N_ACTIONS):
        if q[row, a] > best:
            best = q[row, a]
    return best


@numba.njit(cache=True, nogil=True)
def update(q: np.ndarray, row: int, action: int, target: float, alpha: float) -> None:
    """Q(s, a) += α (target - Q(s, a)), as q + (target - q)·α."""
    q_sa = q[row, action]
    q[row, action] = q_sa + (target - q_sa) * alpha


@numba.njit(cache=True, nogil=True)
def _choose_many(q: np.ndarray, u: np.ndarray, q_init: float, tau: float, out: np.ndarray) -> None:
    cum = np.empty(N_ACTIONS)
    for b in range(len(u)):
        out[b] = choose(q, b, u[b], q_init, tau, cum)


@numba.njit(cache=True, nogil=True)
def _targets_many(reward: np.ndarray, lookahead: np.ndarray, terminal: np.ndarray, out: np.ndarray) -> None:
    for b in range(len(reward)):
        out[b] = td_target(reward[b], lookahead[b], terminal[b])


@numba.njit(cache=True, nogil=True)
def _update_many(q: np.ndarray, rows: np.ndarray, actions: np.ndarray, targets: np.ndarray, alpha: float) -> None:
    for b in range(len(rows)):
        update(q, rows[b], actions[b], targets[b], alpha)


def softmax_choice(q: np.ndarray, u: np.ndarray, q_init: float, tau: float) -> np.ndarray:
    """Actions (B,) drawn with P(a) ∝ exp((Q(a) - Qinit) / τ), one uniform in [0, 1) per row of q (B, 9)."""
    out = np.empty(len(q), dtype=np.intp)
    _choose_many(
        np.ascontiguousarray(q, dtype=np.float64),
        np.ascontiguousarray(u, dtype=np.float64),
        float(q_init),
        float(tau),
        out,
    )
    return out


def td_targets(reward: np.ndarray, lookahead: np.ndarray, terminal: np.ndarray) -> np.ndarray:
    """`td_target` of B steps."""
    out = np.empty(len(reward))
    _targets_many(
        np.asarray(reward, dtype=np.float64),
        np.asarray(lookahead, dtype=np.float64),
        np.asarray(terminal, dtype=np.bool_),
        out,
    )
    return out


class QTable:
    """The Q values of `n_learners` learners over `n_cells` cells each."""

    def __init__(self, cfg: DirectQConfig, n_learners: int, n_cells: int, capacity: int = 1 << 16) -> None:
        self.cfg = cfg
        self.n_learners = n_learners
        self.n_cells = n_cells
        self.index = CellIndex()  # global key -> row
        self.q = np.full((max(capacity, 2), N_ACTIONS), cfg.q_init)
        self._offsets = np.arange(n_learners, dtype=np.int64) * n_cells

    def global_keys(self, keys: np.ndarray) -> np.ndarray:
        """Learner b's cell key for board b, as the index's keys."""
        return keys + self._offsets

    def lookup(self, gkeys: np.ndarray) -> np.ndarray:
        """Rows of the cells (0 for cells not created yet)."""
        return self.index.rows_of(gkeys)

    def reserve(self, n: int) -> bool:
        """Room for `n` more cells (index and Q rows) without growing; whether any array was replaced."""
        grown = self.index.reserve(n)
        end = self.cells + n + 1
        if end > len(self.q):  # grown by a quarter: a copy per cell every few growths, little unused room
            old, size = len(self.q), max(end, len(self.q) + len(self.q) // 4)
            try:  # in place (realloc: the old and the new array are not both in memory at once) ...
                self.q.resize((size, N_ACTIONS), refcheck=True)
                self.q[old:] = self.cfg.q_init
            except ValueError:  # ... unless something else holds the array or a view of it
                q = np.full((size, N_ACTIONS), self.cfg.q_init)
                q[:old] = self.q
                self.q = q
            grown = True
        return grown

    def create(self, gkeys: list[int] | np.ndarray) -> np.ndarray:
        """New cells for these distinct keys (all actions at Qinit); their rows."""
        self.reserve(len(gkeys))
        return self.index.add(gkeys)

    def update(self, rows: np.ndarray, actions: np.ndarray, targets: np.ndarray) -> None:
        """Q(s, a) += α (target - Q(s, a)) on distinct created rows."""
        _update_many(
            self.q,
            np.asarray(rows, dtype=np.intp),
            np.asarray(actions, dtype=np.intp),
            np.asarray(targets, dtype=np.float64),
            self.cfg.alpha,
        )

    # -- size ------------------------------------------------------------------------------
    @property
    def cells(self) -> int:
        return len(self.index)

    def cells_of(self) -> np.ndarray:
        """Cells created, per learner."""
        return np.bincount(self.index.keys_by_row() // self.n_cells, minlength=self.n_learners)

    def bytes_per_cell(self) -> float:
        """Memory per created cell: its Q row and its share of the index (unused room of the Q array aside)."""
        if not self.cells:
            return 0.0
        return N_ACTIONS * self.q.itemsize + self.index.nbytes() / self.cells

    def nbytes(self) -> int:
        """Memory the table holds: the whole Q array (its unused room included) and the index."""
        return self.q.nbytes + self.index.slots.nbytes + self.index.keys.nbytes

    # -- what learning has done to the table -----------------------------------------------
    def policy_stats(self, chunk: int = 1 << 18) -> dict:
        """How far learning has moved Q from Qinit, and how decided the soft-max has become, over
        every created cell: `cells`; `actions_tried` (entries no longer at Qinit);
        `q_minus_init_counts` (those entries binned by Q - Qinit at `Q_SPREAD_EDGES`, the first bin
        below the first edge, the last above the last); `decided_cells` (cells whose soft-max picks
        their best action with probability at least 1/2). Counts, so groups of learners add up."""
        tau, q_init = self.cfg.tau, self.cfg.q_init
        edges = np.array(Q_SPREAD_EDGES)
        counts = np.zeros(len(edges) + 1, dtype=np.int64)
        tried = decided = 0
        for lo in range(1, self.cells + 1, chunk):
            q = self.q[lo : min(lo + chunk, self.cells + 1)]
            moved = q != q_init
            tried += int(np.count_nonzero(moved))
            counts += np.bincount(np.searchsorted(edges, q[moved] - q_init), minlength=len(edges) + 1)
            p_best = 1.0 / np.exp((q - q.max(axis=1, keepdims=True)) / tau).sum(axis=1)
            decided += int(np.count_nonzero(p_best >= 0.5))
        return {
            "cells": self.cells,
            "actions_tried": tried,
            "q_minus_init_edges": list(Q_SPREAD_EDGES),
            "q_minus_init_counts": counts.tolist(),
            "decided_cells": decided,
        }

    # -- the cells as plain arrays, for checkpoints (no pickle) ---------------------------
    def export(self, copy: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Every created cell's global key (learner * n_cells + cell key) and its Q row, in creation order
        (views of the table's own arrays if not `copy`: valid until the table changes)."""
        keys, q = self.index.keys_by_row(), self.q[1 : self.cells + 1]
        return (keys.copy(), q.copy()) if copy else (keys, q)

    def load(self, keys: np.ndarray, q: np.ndarray) -> None:
        """Cells as `export` gave them, into an empty table."""
        if self.cells:
            raise ValueError("the table already has cells")
        if len(keys) != len(q) or keys.size and not 0 <= keys.min() <= keys.max() < self.n_learners * self.n_cells:
            raise ValueError("cell keys and Q rows do not fit this table")
        if len(np.unique(keys)) != len(keys):
            raise ValueError("cell keys repeat")
        self.q = np.full((max(len(keys) + len(keys) // 4 + 2, len(self.q)), N_ACTIONS), self.cfg.q_init)
        self.index.load(keys)
        self.q[1 : len(keys) + 1] = q
