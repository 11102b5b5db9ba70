"""Many LWPR models at once (learning/lwpr/batch.py): the same numbers as one model at a time."""

from __future__ import annotations

import json

import numpy as np
import pytest

from labyrinth_core.learning.lwpr import LWPR, LWPRConfig
from labyrinth_core.learning.lwpr.batch import ModelDivergedError, predict_models, update_models
from labyrinth_core.learning.lwpr.fields import fold_predictors

# small fields and early trust, so a few dozen samples make models with several trusted fields
CONFIG = LWPRConfig(init_D=8.0, init_alpha=50.0, w_gen=0.2, trust_after=3.0, norm_out=100.0, default=100.0)


def _twins(
    models: int, steps: int, seed: int, config: LWPRConfig = CONFIG, validate: bool = True
) -> tuple[list[LWPR], list[LWPR]]:
    """The same models twice, taught the same samples: one model at a time, and all at once."""
    rng = np.random.default_rng(seed)
    alone = [LWPR(6, 1, config) for _ in range(models)]
    together = [LWPR(6, 1, config) for _ in range(models)]
    for _ in range(steps):
        pick = rng.choice(models, rng.integers(1, models + 1), replace=False)  # distinct, in any order
        X = rng.normal(0.0, 0.3, (len(pick), 6))
        y = 100.0 * np.sin(3 * X[:, 0]) + 20.0 * X[:, 1] + rng.normal(0.0, 1.0, len(pick))
        for j, i in enumerate(pick):
            alone[i].update(X[j], y[j])
        update_models([together[i] for i in pick], X, y, validate=validate)
    return alone, together


@pytest.mark.parametrize("seed, validate", [(0, True), (1, True), (2, False)])
def test_models_learning_together_end_exactly_as_learning_one_by_one(seed: int, validate: bool) -> None:
    alone, together = _twins(models=6, steps=150, seed=seed, validate=validate)
    assert sum(m.n_rfs for m in alone) > 12 and any(m._fields[0].trusted.any() for m in alone)
    for a, b in zip(alone, together):
        assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())  # every number, bit for bit


def test_a_full_metric_learns_together_exactly_as_one_by_one() -> None:
    config = CONFIG.model_copy(update={"diag_only": False, "meta": True})
    alone, together = _twins(models=3, steps=60, seed=2, config=config)
    for a, b in zip(alone, together):
        assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())


def test_models_predicting_together_predict_exactly_as_each_alone() -> None:
    alone, together = _twins(models=6, steps=150, seed=3)
    rng = np.random.default_rng(4)
    for _ in range(50):
        X = rng.normal(0.0, 0.3, (6, 6))
        one_by_one = np.array([m.predict(x)[0] for m, x in zip(alone, X)])
        batched = predict_models(together, X)
        assert np.array_equal(batched, one_by_one)  # bit for bit
    assert np.array_equal(predict_models(together[:0], np.zeros((0, 6))), [])


def test_predictors_folded_together_are_those_each_model_folds_itself() -> None:
    alone, together = _twins(models=5, steps=120, seed=5)
    folded = fold_predictors([m._fields[0] for m in together], True)
    for a, p in zip(alone, folded):
        assert np.array_equal(a._fields[0].predictor(True).matrix, p.matrix)


def test_a_model_with_no_trusted_field_predicts_its_default_among_others() -> None:
    _, trained = _twins(models=2, steps=100, seed=6)
    fresh = LWPR(6, 1, CONFIG)
    out = predict_models([trained[0], fresh, trained[1]], np.zeros((3, 6)))
    assert out[1] == 100.0 and np.isfinite(out).all()


def test_bad_input_is_refused_and_changes_no_model() -> None:
    _, models = _twins(models=2, steps=30, seed=7)
    before = [json.dumps(m.to_dict()) for m in models]
    with pytest.raises(ValueError, match="finite"):
        update_models(models, np.array([[0.0] * 6, [np.nan] * 6]), np.zeros(2))
    with pytest.raises(ValueError, match="targets"):
        update_models(models, np.zeros((2, 6)), np.array([0.0, np.inf]))
    with pytest.raises(ValueError, match="shape"):
        update_models(models, np.zeros((2, 5)), np.zeros(2))
    with pytest.raises(ValueError, match="finite"):  # unchecked shapes, still finite numbers only
        update_models(models, np.array([[0.0] * 6, [np.nan] * 6]), np.zeros(2), validate=False)
    with pytest.raises(ValueError, match="finite"):
        update_models(models, np.zeros((2, 6)), np.array([0.0, np.nan]), validate=False)
    with pytest.raises(ValueError, match="one sample"):
        update_models([models[0], models[0]], np.zeros((2, 6)), np.zeros(2))
    with pytest.raises(ValueError, match="share one config"):
        predict_models([models[0], LWPR(6, 1, LWPRConfig())], np.zeros((2, 6)))
    assert [json.dumps(m.to_dict()) for m in models] == before


def test_an_update_that_would_diverge_names_the_model_and_changes_none() -> None:
    _, models = _twins(models=3, steps=60, seed=8)
    for x in np.random.default_rng(9).uniform(-0.05, 0.05, (300, 6)):  # enough for the field's error statistics
        models[1].update(x, x[0])
    before = [json.dumps(m.to_dict()) for m in models]
    X = np.zeros((3, 6))
    with pytest.raises(ModelDivergedError, match="no model was changed") as caught:
        update_models(models, X, np.array([0.0, 1e200, 0.0]))  # finite, but its squared error overflows
    assert caught.value.model == 1
    assert [json.dumps(m.to_dict()) for m in models] == before
    update_models(models, X, np.zeros(3))  # and they still learn
    assert [m.n_updates for m in models] == [json.loads(b)["n_updates"] + 1 for b in before]


def test_a_diverging_q_model_is_a_practice_error_naming_its_experience() -> None:
    from labyrinth_core.learning.practice.errors import PracticeError
    from labyrinth_core.learning.practice.q_lwpr import LwprQ

    q = LwprQ(100.0)
    rng = np.random.default_rng(10)
    both = np.array([3, 5])
    for _ in range(300):  # enough for the fields' error statistics
        q.update(rng.uniform(-0.02, 0.02, (2, 6)), both, np.array([50.0, 80.0]), 0.5)
    before = json.dumps(q.state()[1])
    with pytest.raises(PracticeError, match="experience 5 diverged"):
        q.update(np.zeros((2, 6)), both, np.array([50.0, 1e200]), 0.5)
    assert json.dumps(q.state()[1]) == before
