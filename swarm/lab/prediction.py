"""The prediction RMSE table of the hunting issue: polynomial vs constant velocity.

Thin runtime wrapper over `agents.hunting.prediction_eval.compare_predictors`
(pure, seeded), shaped for the closing note and the CLI.
"""

from __future__ import annotations

from agents.hunting.prediction_eval import (
    PATH_KINDS,
    PREDICTORS,
    PredictionEvalConfig,
    compare_predictors,
)

_LABELS = {
    "polynomial": "polynomial (held-out degree, guarded)",
    "constant_velocity": "constant velocity",
}


def prediction_rmse_table(seed: int = 0, config: PredictionEvalConfig | None = None) -> dict:
    """{'seed', 'horizons_s', 'rmse': {path: {predictor: {horizon_s: rmse_m}}}, 'config'}."""
    cfg = config or PredictionEvalConfig()
    return {
        "seed": seed,
        "horizons_s": [float(h) for h in cfg.horizons_s],
        "rmse": compare_predictors(seed, cfg),
        "config": {
            "speed_m_s": cfg.speed,
            "noise_sigma_m": cfg.noise_sigma,
            "dt_obs_s": cfg.dt_obs,
            "turn_rate_rad_s": cfg.turn_rate,
            "evasive_turn_rate_rad_s": cfg.evasive_turn_rate,
            "trials_per_path": cfg.n_trials,
            "instants_per_trial": cfg.n_origins,
        },
    }


def format_prediction_table(table: dict) -> str:
    """Markdown table: one row per path kind and predictor, one RMSE column per horizon."""
    horizons = table["horizons_s"]
    head = "| path | predictor | " + " | ".join(f"RMSE {h:g} s (m)" for h in horizons) + " |"
    rule = "|---|---|" + "---:|" * len(horizons)
    rows = [head, rule]
    for kind in PATH_KINDS:
        for name in PREDICTORS:
            cells = " | ".join(f"{table['rmse'][kind][name][h]:.2f}" for h in horizons)
            rows.append(f"| {kind} | {_LABELS[name]} | {cells} |")
    return "\n".join(rows)
