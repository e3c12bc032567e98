"""Synthetic target paths and the RMSE comparison of the two predictors.

Three kinds of path, as the issue asks: straight, turning (constant turn
rate) and evasive (a new random turn rate every few seconds, seeded). Each
is observed with Gaussian position noise; at several instants the
predictors are fitted on what has been observed so far and scored on the
true position 10, 30 and 60 s ahead. Everything is seeded, so the same seed
gives bit-identical tables.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from agents.hunting.prediction import (
    ConstantVelocityPredictor,
    PolynomialPredictor,
    PredictionConfig,
)
from world.params import param

Array = NDArray[np.float64]

PATH_KINDS = ("straight", "turning", "evasive")
PREDICTORS = ("polynomial", "constant_velocity")


@dataclass(frozen=True)
class PredictionEvalConfig:
    """The synthetic benchmark of paper 5.2.1's predictor (all values our choice)."""

    speed: float = param(1.029, min=0.0, unit="m/s", help="Target speed (2 kn, Table 1).")
    dt_obs: float = param(1.0, min=0.05, unit="s", help="Interval between target observations.")
    noise_sigma: float = param(1.0, min=0.0, unit="m", help="Std dev of position noise per axis.")
    turn_rate: float = param(
        0.02, unit="rad/s", help="Turn rate of the 'turning' path (radius speed/turn_rate)."
    )
    evasive_turn_rate: float = param(
        0.12, min=0.0, unit="rad/s", help="Max |turn rate| of an evasive manoeuvre."
    )
    evasive_min_s: float = param(3.0, min=0.1, unit="s", help="Shortest evasive manoeuvre.")
    evasive_max_s: float = param(8.0, min=0.1, unit="s", help="Longest evasive manoeuvre.")
    n_trials: int = param(8, min=1, help="Random paths per kind.")
    n_origins: int = param(6, min=1, help="Prediction instants per path.")
    origin_spacing_s: float = param(10.0, min=0.0, unit="s", help="Time between instants.")
    horizons_s: tuple[float, ...] = param(
        (10.0, 30.0, 60.0), unit="s", help="Look-ahead times scored."
    )
    prediction: PredictionConfig = field(default_factory=PredictionConfig)


def synthetic_path(
    kind: str, t: Array, cfg: PredictionEvalConfig, rng: np.random.Generator
) -> tuple[Array, Array]:
    """True positions at times t (uniform grid) of a path of the given kind.

    The heading is integrated from a piecewise-constant turn rate (cumulative
    sums, no loop over samples); start position and heading are random.
    """
    dt = float(t[1] - t[0])
    if kind == "straight":
        w = np.zeros_like(t)
    elif kind == "turning":
        w = np.full_like(t, cfg.turn_rate * rng.choice([-1.0, 1.0]))
    elif kind == "evasive":
        n_seg = int(np.ceil((t[-1] - t[0]) / cfg.evasive_min_s)) + 1
        lengths = rng.uniform(cfg.evasive_min_s, cfg.evasive_max_s, n_seg)
        rates = rng.uniform(-cfg.evasive_turn_rate, cfg.evasive_turn_rate, n_seg)
        seg = np.searchsorted(np.cumsum(lengths), t - t[0], side="right")
        w = rates[np.minimum(seg, n_seg - 1)]
    else:
        raise ValueError(f"unknown path kind {kind!r}; expected one of {PATH_KINDS}")
    phi = rng.uniform(-np.pi, np.pi) + np.concatenate(([0.0], np.cumsum(w[1:] * dt)))
    x0, y0 = rng.uniform(0.0, 500.0, 2)
    steps = cfg.speed * dt
    x = x0 + np.concatenate(([0.0], np.cumsum(steps * np.cos(phi[1:]))))
    y = y0 + np.concatenate(([0.0], np.cumsum(steps * np.sin(phi[1:]))))
    return x, y


def compare_predictors(
    seed: int = 0, cfg: PredictionEvalConfig | None = None
) -> dict[str, dict[str, dict[float, float]]]:
    """RMSE (m) per path kind, predictor and horizon: result[kind][predictor][horizon]."""
    cfg = cfg or PredictionEvalConfig()
    rng = np.random.default_rng(seed)
    poly = PolynomialPredictor(cfg.prediction)
    cv = ConstantVelocityPredictor(cfg.prediction)
    horizons = np.asarray(cfg.horizons_s, float)
    history = cfg.prediction.history_s
    duration = history + (cfg.n_origins - 1) * cfg.origin_spacing_s + float(horizons.max())
    t = np.arange(0.0, duration + cfg.dt_obs, cfg.dt_obs)
    origins = history + cfg.origin_spacing_s * np.arange(cfg.n_origins)
    out: dict[str, dict[str, dict[float, float]]] = {}
    for kind in PATH_KINDS:
        sq = {name: np.zeros(horizons.size) for name in PREDICTORS}
        count = 0
        for _ in range(cfg.n_trials):
            x, y = synthetic_path(kind, t, cfg, rng)
            xn = x + rng.normal(0.0, cfg.noise_sigma, t.size)
            yn = y + rng.normal(0.0, cfg.noise_sigma, t.size)
            for t0 in origins:
                seen = (t <= t0 + 1e-9) & (t >= t0 - history - 1e-9)
                tq = t0 + horizons
                xt, yt = np.interp(tq, t, x), np.interp(tq, t, y)
                for name, model in (
                    ("polynomial", poly.fit(t[seen], xn[seen], yn[seen])),
                    ("constant_velocity", cv.fit(t[seen], xn[seen], yn[seen])),
                ):
                    px, py = model.predict(tq)
                    sq[name] += (px - xt) ** 2 + (py - yt) ** 2
                count += 1
        out[kind] = {
            name: {
                float(h): float(np.sqrt(e / count)) for h, e in zip(horizons, sq[name], strict=True)
            }
            for name in PREDICTORS
        }
    return out
