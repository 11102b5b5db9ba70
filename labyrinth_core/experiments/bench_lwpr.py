"""LWPR on the classic 2-D "cross" benchmark, and what an update and a prediction cost.

The protocol is that of the LWPR papers and the reference library's example: y = max(e^(-10 x1^2),
e^(-50 x2^2), 1.25 e^(-5 (x1^2 + x2^2))); training inputs uniform on [-1, 1]^2, targets plus
uniform noise in +-0.05; 20 passes of 1,000 fresh samples; init_D = 50 I, init_alpha = 250,
w_gen = 0.2, every other setting the reference's default; then the noise-free targets on the
41 x 41 grid of step 0.05. The reference C implementation reaches a test MSE of 0.0026-0.0031
with 54-57 receptive fields.

Costs are measured in the same run on the trained model, each next to a numpy matrix-vector
product of the same size (the fields' slopes times an input), so a ratio, not a bare wall time,
is the claim. A second prediction cost is that of the learning-from-practice case: a 6-D model
with a handful of fields.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..learning.lwpr import LWPR, LWPRConfig

CROSS_PASSES = 20
CROSS_SAMPLES = 1000
CROSS_NOISE = 0.05


def cross(X: np.ndarray) -> np.ndarray:
    """The cross function at each row of X (shape (m, 2))."""
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce([np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))])


def cross_config() -> LWPRConfig:
    return LWPRConfig(init_D=50.0, init_alpha=250.0, w_gen=0.2)


def cross_grid() -> np.ndarray:
    """The 41 x 41 test inputs, step 0.05 over [-1, 1]^2."""
    axis = np.linspace(-1.0, 1.0, 41)
    return np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)


def train_cross(
    seed: int, passes: int = CROSS_PASSES, samples: int = CROSS_SAMPLES, config: LWPRConfig | None = None
) -> LWPR:
    """An LWPR model trained on `passes` passes of `samples` fresh noisy samples of the cross."""
    rng = np.random.default_rng(seed)
    model = LWPR(2, 1, config or cross_config())
    for _ in range(passes):
        X = rng.uniform(-1.0, 1.0, (samples, 2))
        Y = cross(X) + rng.uniform(-CROSS_NOISE, CROSS_NOISE, samples)
        for x, y in zip(X, Y):
            model.update(x, y)
    return model


def cross_test_mse(model: LWPR) -> float:
    grid = cross_grid()
    return float(np.mean((model.predict_many(grid)[:, 0] - cross(grid)) ** 2))


def _us_per_call(call: Callable[[np.ndarray], object], inputs: np.ndarray, repeats: int = 3) -> float:
    """µs per call over the inputs (the fastest of `repeats` runs: the least disturbed by other load)."""
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for x in inputs:
            call(x)
        runs.append((time.perf_counter() - t0) / len(inputs) * 1e6)
    return min(runs)


def small_6d_model(seed: int, samples: int = 200) -> LWPR:
    """A 6-D model with a handful of fields, like one experience's Q function in learning from practice."""
    rng = np.random.default_rng(seed)
    model = LWPR(6, 1, LWPRConfig(init_D=4.0, w_gen=0.1, default=-1.0))
    for x in rng.uniform(-0.5, 0.5, (samples, 6)):
        model.update(x, float(x.sum() - x[0] * x[1]))
    return model


def bench_lwpr(seed: int = 0) -> dict[str, float | int]:
    """The cross benchmark's test MSE and field count, and update and predict costs on the trained model."""
    t0 = time.perf_counter()
    model = train_cross(seed)
    train_s = time.perf_counter() - t0
    grid = cross_grid()
    mse = cross_test_mse(model)

    rng = np.random.default_rng(seed + 1)
    slopes = rng.normal(size=(model.n_rfs, 2))
    dot_us = _us_per_call(slopes.__matmul__, grid)
    predict_us = _us_per_call(model.predict, grid)

    # updates on a copy, so the measured model stays the trained one
    learner = LWPR.from_dict(model.to_dict())
    X = rng.uniform(-1.0, 1.0, (CROSS_SAMPLES, 2))
    Y = cross(X) + rng.uniform(-CROSS_NOISE, CROSS_NOISE, CROSS_SAMPLES)
    t0 = time.perf_counter()
    for x, y in zip(X, Y):
        learner.update(x, y)
    update_us = (time.perf_counter() - t0) / CROSS_SAMPLES * 1e6

    small = small_6d_model(seed)
    queries = rng.uniform(-0.5, 0.5, (1000, 6))
    small_dot_us = _us_per_call(rng.normal(size=(small.n_rfs, 6)).__matmul__, queries)
    small_predict_us = _us_per_call(small.predict, queries)
    return {
        "seed": seed,
        "cross_test_mse": mse,
        "cross_rfs": model.n_rfs,
        "train_s": train_s,
        "updates_per_s": 1e6 / update_us,
        "update_us": update_us,
        "predict_us": predict_us,
        "dot_us": dot_us,
        "predict_per_dot": predict_us / dot_us,
        "update_per_dot": update_us / dot_us,
        "small6d_rfs": small.n_rfs,
        "small6d_predict_us": small_predict_us,
        "small6d_predict_per_dot": small_predict_us / small_dot_us,
    }
