"""The predictor pool (learning/lwpr/pool.py): many models' folded fields in one matrix, refolded after
each change, predicting exactly as `LWPR.predict`."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.learning.lwpr import LWPR, LWPRConfig
from labyrinth_core.learning.lwpr.batch import update_models
from labyrinth_core.learning.lwpr.pool import PredictorPool

CONFIG = LWPRConfig(init_D=8.0, init_alpha=50.0, w_gen=0.2, trust_after=3.0, norm_out=100.0, default=100.0)


@pytest.mark.parametrize("diag_only", [False, True])
def test_the_pool_predicts_as_each_model_alone_through_growth_moves_and_compaction(diag_only: bool) -> None:
    config = CONFIG.model_copy(update={"diag_only": diag_only})
    rng = np.random.default_rng(3)
    keys = [2, 7, 11, 40, 41, 90]  # sparse keys, as experiences' indices are
    models = {k: LWPR(6, 1, config) for k in keys}
    pool = PredictorPool(LWPR(6, 1, config))
    pool.changed(keys)
    moved = set()
    for step in range(400):
        pick = rng.choice(keys, rng.integers(1, len(keys) + 1), replace=False)
        X = rng.normal(0.0, 0.3, (len(pick), 6))
        y = 100.0 * np.sin(3 * X[:, 0]) + 20.0 * X[:, 1]
        update_models([models[k] for k in pick], X, y)
        pool.changed(pick.tolist())
        if step % 7 == 0:  # ask every model, learned or not since it was last asked
            ask = np.array(keys)
            Q = rng.normal(0.0, 0.3, (len(ask), 6))
            got = pool.predict(models, ask, Q)
            want = np.array([models[k].predict(Q[j])[0] for j, k in enumerate(keys)])
            assert np.array_equal(got, want), step  # bit for bit
            moved.add(tuple(pool._start[ask].tolist()))
    fields = sum(int(m._fields[0].trusted.sum()) for m in models.values())
    assert fields > 40 and len(pool._matrix) > 256  # the fields outgrew the first matrix
    assert len(moved) > 5  # and slots moved as models gained fields


def test_slots_left_behind_are_reclaimed_and_every_model_keeps_its_numbers() -> None:
    rng = np.random.default_rng(0)
    keys = list(range(12))
    models = {k: LWPR(6, 1, CONFIG) for k in keys}
    pool = PredictorPool(LWPR(6, 1, CONFIG))
    pool.changed(keys)
    ask = np.array(keys)
    for step in range(600):  # each model gains fields one at a time, so its slot moves again and again
        k = int(rng.integers(len(keys)))
        update_models([models[k]], rng.normal(0.0, 0.3, (1, 6)), rng.normal(100.0, 10.0, 1))
        pool.changed([k])
        Q = rng.normal(0.0, 0.3, (len(ask), 6))
        got = pool.predict(models, ask, Q)
        if step % 25 == 0:
            assert np.array_equal(got, [models[k].predict(Q[j])[0] for j, k in enumerate(keys)]), step
    live = sum(max(2 * int(m._fields[0].trusted.sum()), 4) for m in models.values())
    assert pool.compactions > 0 and pool._end <= len(pool._matrix) <= max(256, 4 * live)


def test_the_pool_refuses_inputs_that_are_not_finite() -> None:
    pool = PredictorPool(LWPR(6, 1, CONFIG))
    models = {0: LWPR(6, 1, CONFIG)}
    pool.changed([0])
    with pytest.raises(ValueError, match="finite"):
        pool.predict(models, np.array([0]), np.full((1, 6), np.nan))
    assert pool.predict(models, np.array([0]), np.zeros((1, 6)))[0] == 100.0  # no trusted field: the default
