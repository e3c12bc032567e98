"""The leader's target prediction measured on the live track, against the truth.

Offline, `agents.hunting.prediction_eval` scores the predictors on synthetic
paths. Here the question is how the leader predicts in a real run: every
`every_s` of simulated time the probe takes the observations the current
leader's hunt planner holds (its own sonar contacts, the shared ones and the
target fixes, as fused in that run), fits each predictor to them exactly as
the leader would (`max_speed` from its hunting config), and notes the
predicted position `h` seconds ahead for each horizon. It also notes the true
target position at each probe. After the run, a prediction made at t for
t + h is compared with the truth at t + h; predictions whose t + h lies after
the end of the run are not scored. The probe only reads the agents (never
changes them), so a probed run gives the same result as an unprobed one.

The probe's output is plain JSON: per predictor and horizon the count and sum
of squared errors (so seeds pool into one RMSE) and the run's own RMSE.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.auv import AuvAgent
from agents.hunting.prediction import (
    AdaptivePredictor,
    ConstantVelocityPredictor,
    PolynomialPredictor,
)

HORIZONS_S = (5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
PROBE_EVERY_S = 5.0
PREDICTORS = ("polynomial", "constant_velocity", "adaptive")


class PredictionProbe:
    """Records the leader's predictions and the truth at every probe tick."""

    def __init__(
        self,
        dt: float,
        every_s: float = PROBE_EVERY_S,
        horizons_s: Sequence[float] = HORIZONS_S,
    ) -> None:
        self.dt = dt
        self.every = max(1, round(every_s / dt))
        self.horizons_s = tuple(float(h) for h in horizons_s)
        self.ahead = tuple(round(h / dt) for h in self.horizons_s)  # in ticks
        self.truth: dict[int, tuple[float, float]] = {}
        # (tick, predictor) -> predicted (x, y) per horizon
        self.predicted: dict[tuple[int, str], list[tuple[float, float]]] = {}
        self.adaptive_chose: dict[str, int] = {"polynomial": 0, "constant_velocity": 0}

    def due(self, tick: int) -> bool:
        return tick % self.every == 0

    def note_truth(self, tick: int, xy: tuple[float, float]) -> None:
        self.truth[tick] = (float(xy[0]), float(xy[1]))

    def note_leader(self, tick: int, now: float, agent: AuvAgent) -> None:
        """Fit every predictor to the leader's observations and note its predictions."""
        ts, xs, ys = agent.hunt.observations
        if ts.size < 2:
            return
        cfg = agent.hunt.config
        max_speed = cfg.target_max_speed or None
        pcfg = cfg.prediction
        at = now + np.array(self.horizons_s)
        adaptive = AdaptivePredictor(pcfg)
        choice = adaptive.choose(ts, xs, ys, max_speed)
        self.adaptive_chose[choice] += 1
        models = {
            "polynomial": PolynomialPredictor(pcfg).fit(ts, xs, ys, max_speed),
            "constant_velocity": ConstantVelocityPredictor(pcfg).fit(ts, xs, ys),
        }
        models["adaptive"] = models[choice]
        for name in PREDICTORS:
            px, py = models[name].predict(at)
            self.predicted[(tick, name)] = list(zip(px.tolist(), py.tolist(), strict=True))

    def summary(self) -> dict[str, Any]:
        """Per predictor and horizon: n, sum of squared errors (m^2), RMSE (m; None if n=0)."""
        n = [0] * len(self.horizons_s)
        sse = {p: [0.0] * len(self.horizons_s) for p in PREDICTORS}
        for (tick, name), preds in self.predicted.items():
            for k, (ahead, (px, py)) in enumerate(zip(self.ahead, preds, strict=True)):
                true = self.truth.get(tick + ahead)
                if true is None:
                    continue
                if name == PREDICTORS[0]:
                    n[k] += 1
                sse[name][k] += (px - true[0]) ** 2 + (py - true[1]) ** 2
        rmse = {
            p: [math.sqrt(s / c) if c else None for s, c in zip(sse[p], n, strict=True)]
            for p in PREDICTORS
        }
        return {
            "every_s": self.every * self.dt,
            "horizons_s": list(self.horizons_s),
            "n": n,
            "sse": sse,
            "rmse": rmse,
            "adaptive_chose": dict(self.adaptive_chose),
        }
