"""LWPR: learning, field creation and pruning, the default prediction, serialisation, bad input, divergence."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import ValidationError

from labyrinth_core.experiments.bench_lwpr import cross_config, cross_test_mse, train_cross
from labyrinth_core.learning.lwpr import LWPR, LWPRConfig, LWPRDivergedError, kernel
from labyrinth_core.learning.lwpr.update import Settings


def sine_model(samples: int = 1500, **settings: object) -> LWPR:
    rng = np.random.default_rng(1)
    model = LWPR(1, 1, LWPRConfig(init_D=20.0, **settings))
    for x in rng.uniform(-np.pi, np.pi, (samples, 1)):
        model.update(x, np.sin(2 * x[0]))
    return model


def sine_mse(model: LWPR) -> float:
    grid = np.linspace(-np.pi, np.pi, 201)[:, None]
    return float(np.mean((model.predict_many(grid)[:, 0] - np.sin(2 * grid[:, 0])) ** 2))


@pytest.mark.parametrize("settings", [{}, {"kernel": "bisquare"}, {"meta": True}])
def test_a_sine_is_learned_to_a_small_error(settings: dict) -> None:
    model = sine_model(**settings)
    assert sine_mse(model) < 0.005
    assert 3 <= model.n_rfs <= 20


def test_a_short_cross_run_is_below_a_loose_bound() -> None:
    model = train_cross(seed=0, passes=2)
    assert cross_test_mse(model) < 0.01
    assert model.n_rfs <= 80


def test_a_short_cross_run_with_a_full_metric_and_meta_learning_is_below_a_loose_bound() -> None:
    config = cross_config().model_copy(update={"diag_only": False, "meta": True})
    model = train_cross(seed=0, passes=1, config=config)
    assert cross_test_mse(model) < 0.02
    full = model.to_dict()["outputs"][0]["M"]
    assert any(abs(m[0][1]) > 0 for m in full), "the off-diagonal of M is learned"


def test_a_field_is_made_only_where_no_field_is_activated_above_w_gen() -> None:
    model = LWPR(1, 1, LWPRConfig(init_D=25.0, w_gen=0.1, update_D=False))
    model.update([0.0], 1.0)
    assert model.n_rfs == 1
    model.update([0.2], 1.0)  # activation exp(-12.5 * 0.04) = 0.61 > w_gen
    assert model.n_rfs == 1
    model.update([0.7], 1.0)  # activation at most exp(-12.5 * 0.25) = 0.04 < w_gen
    assert model.n_rfs == 2
    centres = sorted(c[0] for c in model.to_dict()["outputs"][0]["c"])
    assert centres == [0.0, 0.7]


def test_of_two_fields_overlapping_above_w_prune_the_one_with_the_larger_error_goes() -> None:
    model = LWPR(1, 1, LWPRConfig(init_D=25.0, w_gen=0.1, w_prune=0.35, update_D=False))
    rng = np.random.default_rng(0)
    for x in rng.uniform(-0.1, 0.1, 300):  # one field at 0, with error statistics
        model.update([x], x)
    assert model.n_rfs == 1
    model.update([0.5], 0.5)  # a young field: no error statistics yet
    assert model.n_rfs == 2
    model.update([0.3], 0.3)  # both activated above w_prune, the young field the more (0.61 against 0.39)
    assert model.n_rfs == 1
    [[centre]] = model.to_dict()["outputs"][0]["c"]
    assert abs(centre) <= 0.1, "the field with error statistics stays"


def test_nothing_prunes_with_the_reference_default_w_prune() -> None:
    model = LWPR(1, 1, LWPRConfig(init_D=25.0, update_D=False))
    for x in (0.0, 0.7, 0.35, 0.3, 0.4):
        model.update([x], x)
    assert model.n_rfs == 2


def test_the_default_is_predicted_until_a_field_there_is_trusted() -> None:
    model = LWPR(2, 1, LWPRConfig(default=7.5, init_D=4.0))
    assert model.predict([0.0, 0.0])[0] == 7.5
    model.update([0.0, 0.0], 1.0)
    assert model.n_rfs == 1
    assert model.predict([0.0, 0.0])[0] == 7.5, "one sample does not make a field trusted"
    for _ in range(5):  # a field is trusted once it has had more than 2 * n_in = 4 updates
        model.update([0.0, 0.0], 1.0)
    assert model.predict([0.0, 0.0])[0] == 7.5
    model.update([0.0, 0.0], 1.0)
    y, activation = model.predict_with_activation([0.0, 0.0])
    assert y[0] == pytest.approx(1.0)
    assert activation == pytest.approx(1.0)
    assert model.predict_with_activation([30.0, 30.0]) == (np.array([7.5]), 0.0)


def test_trust_after_lets_a_field_predict_after_fewer_updates() -> None:
    model = LWPR(2, 1, LWPRConfig(default=7.5, init_D=4.0, trust_after=1.5))
    for _ in range(3):  # the field's own updates: 0, 1, 2 before each
        model.update([0.0, 0.0], 1.0)
    assert model.predict([0.0, 0.0])[0] == 7.5
    model.update([0.0, 0.0], 1.0)
    assert model.predict([0.0, 0.0])[0] == pytest.approx(1.0)


def test_each_output_learns_its_own_function() -> None:
    rng = np.random.default_rng(2)
    model = LWPR(1, 2, LWPRConfig(init_D=25.0, norm_out=2.0))
    for x in rng.uniform(-1, 1, 1000):
        model.update([x], [x, 1.0 - x * x])
    assert len(model.rfs_per_output()) == 2
    np.testing.assert_allclose(model.predict([0.5]), [0.5, 0.75], atol=0.05)


def test_a_round_trip_through_json_predicts_and_learns_exactly_the_same() -> None:
    model = train_cross(seed=3, passes=1, samples=400, config=cross_config().model_copy(update={"meta": True}))
    copy = LWPR.from_dict(json.loads(json.dumps(model.to_dict())))
    grid = np.random.default_rng(4).uniform(-1, 1, (200, 2))
    assert np.array_equal(copy.predict_many(grid), model.predict_many(grid))
    assert all(np.array_equal(copy.predict(x), model.predict(x)) for x in grid[:20])
    for x in grid[:50]:
        assert np.array_equal(copy.update(x, x.sum()), model.update(x, x.sum()))
    assert copy.to_dict() == model.to_dict()


def test_a_state_that_does_not_fit_is_refused() -> None:
    state = sine_model(samples=100).to_dict()
    with pytest.raises(ValueError, match="shape"):
        LWPR.from_dict({**state, "n_in": 2})
    with pytest.raises(ValueError, match="format"):
        LWPR.from_dict({**state, "format": "pickle"})
    with pytest.raises(ValueError, match="lacks"):
        LWPR.from_dict({k: v for k, v in state.items() if k != "outputs"})
    fields = state["outputs"][0]
    with pytest.raises(ValueError, match="non-finite"):
        LWPR.from_dict({**state, "outputs": [{**fields, "beta0": [float("nan")] * len(fields["beta0"])}]})


def test_predict_many_agrees_with_predict() -> None:
    model = train_cross(seed=5, passes=1, samples=500)
    grid = np.random.default_rng(6).uniform(-1.2, 1.2, (100, 2))
    rows = np.array([model.predict(x) for x in grid])
    np.testing.assert_allclose(model.predict_many(grid), rows, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(
    ("x", "y", "message"),
    [
        ([np.nan, 0.0], 1.0, "finite"),
        ([np.inf, 0.0], 1.0, "finite"),
        ([0.0, 0.0], np.nan, "finite"),
        ([0.0, 0.0], -np.inf, "finite"),
        ([0.0, 0.0, 0.0], 1.0, "shape"),
        ([[0.0, 0.0]], 1.0, "shape"),
        ([0.0, 0.0], [1.0, 2.0], "target"),
    ],
)
def test_bad_input_is_a_clear_error_and_leaves_the_model_unchanged(x: list, y: object, message: str) -> None:
    model = train_cross(seed=7, passes=1, samples=200)
    before = model.to_dict()
    with pytest.raises(ValueError, match=message):
        model.update(x, y)
    assert model.to_dict() == before
    if np.isfinite(np.asarray(y, dtype=float)).all() and np.ndim(y) == 0:
        with pytest.raises(ValueError, match=message):
            model.predict(x)


@pytest.mark.parametrize(
    "settings",
    [
        {"w_gen": 0.5, "w_prune": 0.4},
        {"init_D": -1.0},
        {"init_D": (1.0, 0.0)},
        {"init_alpha": 0.0},
        {"init_lambda": 0.9999, "final_lambda": 0.999},
        {"norm_in": float("nan")},
        {"kernel": "triangle"},
        {"unknown": 1},
    ],
)
def test_a_config_that_makes_no_sense_is_refused(settings: dict) -> None:
    with pytest.raises(ValidationError):
        LWPRConfig(**settings)


def test_per_input_settings_must_fit_the_inputs() -> None:
    with pytest.raises(ValueError, match="init_D has 3 values for 2 inputs"):
        LWPR(2, 1, LWPRConfig(init_D=(1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match="at least one input"):
        LWPR(0, 1)


def test_an_update_that_would_diverge_raises_and_leaves_the_model_unchanged() -> None:
    model = LWPR(1, 1, LWPRConfig(init_D=25.0))
    for x in np.random.default_rng(8).uniform(-0.1, 0.1, 300):  # enough for the field's error statistics
        model.update([x], x)
    before = model.to_dict()
    grid = np.linspace(-0.2, 0.2, 9)[:, None]
    predictions = model.predict_many(grid)
    with pytest.raises(LWPRDivergedError, match="unchanged"):
        model.update([0.0], 1e200)  # finite, but its squared error overflows
    assert model.to_dict() == before
    assert np.array_equal(model.predict_many(grid), predictions)
    model.update([0.0], 0.0)  # and it still learns
    assert model.n_updates == 301


def test_the_kernels_read_each_setting_at_its_named_index() -> None:
    fields = kernel.KernelParams._fields
    assert [getattr(kernel, f.upper()) for f in fields] == list(range(len(fields)))
    config = LWPRConfig(penalty=1e-4, init_S2=3e-10, meta=True)
    params = Settings.of(config, 4, 0.001).params
    assert not params.flags.writeable  # the type the compiled kernels were loaded for
    assert params[kernel.PENALTY] == 1e-4 / 4 and params[kernel.INIT_S2] == 3e-10 and params[kernel.META] == 1.0
    assert params[kernel.MIN_W] == 0.001 and params[kernel.TRUST_AFTER] == 8.0  # 2 n_in by default
