"""Target prediction (paper 5.2.1): fits, degree choice, the extrapolation guard, the benchmark."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agents.hunting.prediction import (
    ConstantVelocityPredictor,
    PolynomialPredictor,
    PredictionConfig,
    select_fit,
)
from agents.hunting.prediction_eval import PredictionEvalConfig, compare_predictors
from swarm.lab.prediction import format_prediction_table, prediction_rmse_table


def _circle(t: np.ndarray, r: float = 50.0, w: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    return 100.0 + r * np.cos(w * t), 200.0 + r * np.sin(w * t)


def test_straight_line_is_exact_for_both_predictors() -> None:
    t = np.arange(0.0, 80.0)
    x, y = 10.0 + 0.8 * t, -5.0 - 0.6 * t
    tq = np.array([90.0, 120.0, 300.0])
    for model in (PolynomialPredictor().fit(t, x, y), ConstantVelocityPredictor().fit(t, x, y)):
        px, py = model.predict(tq)
        np.testing.assert_allclose(px, 10.0 + 0.8 * tq, atol=1e-6)
        np.testing.assert_allclose(py, -5.0 - 0.6 * tq, atol=1e-6)
        assert model.heading_at(100.0) == pytest.approx(np.arctan2(-0.6, 0.8))


# The predictor's capability with the paper's freedom of degree (up to a cubic); the
# project's default caps the degree at 2 for steadier base points in the hunt.
CUBIC = PredictionConfig(max_degree=3, degree_tolerance=0.1)


def test_noise_free_turn_chooses_a_curved_fit_and_beats_constant_velocity() -> None:
    t = np.arange(0.0, 100.0)
    x, y = _circle(t)
    poly = PolynomialPredictor(CUBIC).fit(t, x, y)
    cv = ConstantVelocityPredictor().fit(t, x, y)
    assert min(poly.degree) >= 2
    tq = np.array([109.0, 129.0])
    xt, yt = _circle(tq)
    ep = np.hypot(*(np.subtract(poly.predict(tq), (xt, yt))))
    ec = np.hypot(*(np.subtract(cv.predict(tq), (xt, yt))))
    assert np.all(ep < 0.5 * ec)


def test_degree_selection_prefers_a_line_on_noisy_straight_data() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 100.0)
    x = 3.0 + 1.0 * t + rng.normal(0, 1.0, t.size)
    y = 7.0 - 0.3 * t + rng.normal(0, 1.0, t.size)
    _, deg = select_fit(t, x, y, PredictionConfig())
    assert deg == 1


def test_guard_bounds_far_extrapolation_of_a_high_degree() -> None:
    """A cubic fitted to noise would fly off; the guarded track keeps a plausible speed."""
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 60.0)
    x = 0.5 * t + rng.normal(0, 3.0, t.size)
    y = rng.normal(0, 3.0, t.size)
    cfg = PredictionConfig(min_degree=3, max_degree=3)
    model = PolynomialPredictor(cfg).fit(t, x, y)
    assert model.degree == (3, 3)
    assert np.isfinite(model.v_cap)
    assert model.t_hi <= model.t_last + cfg.trust_factor * (model.t_last - model.t_lo) + 1e-9
    far = np.array([200.0, 1000.0, 5000.0])
    px, py = model.predict(far)
    x_end, y_end = model.predict(np.array([model.t_hi]))
    travelled = np.hypot(px - x_end, py - y_end)
    assert np.all(travelled <= model.v_cap * (far - model.t_hi) + 1e-6)
    vx, vy = model.velocity_at(far)
    assert np.all(np.hypot(vx, vy) <= model.v_cap + 1e-9)


def test_known_max_speed_caps_the_prediction() -> None:
    t = np.arange(0.0, 60.0)
    x, y = 0.01 * t**2, np.zeros_like(t)  # accelerating: 1.2 m/s at the end
    model = PolynomialPredictor().fit(t, x, y, max_speed=1.0)
    vx, vy = model.velocity_at(np.array([100.0, 500.0]))
    assert np.all(np.hypot(vx, vy) <= 1.0 + 1e-9)


def test_duplicates_few_samples_and_errors() -> None:
    model = PolynomialPredictor().fit([0.0, 1.0, 1.0, 2.0], [0.0, 1.0, 3.0, 4.0], [0.0] * 4)
    assert model.degree == (1, 1)  # below min_samples: constant velocity
    px, _ = model.predict(np.array([1.0]))
    assert px[0] == pytest.approx(2.0)  # duplicate t averaged to 2
    one = PolynomialPredictor().fit([5.0], [1.0], [2.0])
    px, py = one.predict(np.array([100.0]))
    assert (px[0], py[0]) == pytest.approx((1.0, 2.0))
    with pytest.raises(ValueError):
        PolynomialPredictor().fit([], [], [])
    with pytest.raises(ValueError):
        PolynomialPredictor().fit([0.0, 1.0], [0.0], [0.0, 1.0])


def test_only_the_window_is_used() -> None:
    """Old history that contradicts the recent motion must not matter."""
    cfg = PredictionConfig()
    t = np.arange(0.0, 400.0)
    x = np.where(t < 200.0, -t, t - 400.0)  # reversed direction at t = 200
    model = PolynomialPredictor(cfg).fit(t, x, np.zeros_like(t))
    assert model.t_lo >= t[-1] - cfg.history_s
    px, _ = model.predict(np.array([409.0]))
    assert px[0] == pytest.approx(9.0, abs=1e-6)


@pytest.fixture(scope="module")
def rmse() -> dict:
    return compare_predictors(seed=0, cfg=PredictionEvalConfig(prediction=CUBIC))


def test_polynomial_beats_or_matches_cv_on_turning_paths(rmse: dict) -> None:
    for h, e in rmse["turning"]["polynomial"].items():
        assert e <= 1.05 * rmse["turning"]["constant_velocity"][h]
    assert rmse["turning"]["polynomial"][60.0] < 0.9 * rmse["turning"]["constant_velocity"][60.0]


def test_polynomial_not_wildly_worse_on_straight_paths(rmse: dict) -> None:
    for h, e in rmse["straight"]["polynomial"].items():
        assert e <= 1.5 * rmse["straight"]["constant_velocity"][h] + 1.0
    assert rmse["straight"]["polynomial"][60.0] < 10.0  # 60 s at 1 m/s, 1 m noise


def test_evasive_paths_are_scored_and_bounded(rmse: dict) -> None:
    for name in ("polynomial", "constant_velocity"):
        errs = [rmse["evasive"][name][h] for h in (10.0, 30.0, 60.0)]
        assert errs == sorted(errs)  # further ahead is harder
        assert errs[-1] < 60.0 * 1.029  # better than the stand-still bound: 60 s of travel


def test_benchmark_is_deterministic_and_seed_dependent() -> None:
    cfg = dataclasses.replace(PredictionEvalConfig(), n_trials=2, n_origins=2)
    a = compare_predictors(7, cfg)
    assert a == compare_predictors(7, cfg)
    assert a != compare_predictors(8, cfg)


def test_report_table_and_markdown() -> None:
    cfg = dataclasses.replace(PredictionEvalConfig(), n_trials=1, n_origins=1)
    table = prediction_rmse_table(seed=3, config=cfg)
    assert table["seed"] == 3 and table["horizons_s"] == [10.0, 30.0, 60.0]
    md = format_prediction_table(table)
    lines = md.splitlines()
    assert lines[0].startswith("| path | predictor | RMSE 10 s (m)")
    assert len(lines) == 2 + 3 * 2
    assert f"{table['rmse']['turning']['polynomial'][30.0]:.2f}" in md
