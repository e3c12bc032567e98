"""The AUV's estimate of the target: a weighted constant-velocity fit over a sliding window.

Measurements come from three places with different quality and latency: the
AUV's own sonar contacts (precise), contacts other AUVs share in their state
messages (precise, but late by the network delay), and the external target
fix (noisy, periodic). A Kalman filter would need them in time order; a
weighted least-squares fit of x(t), y(t) = p + v (t - t_ref) over the last
`window_s` seconds does not, costs microseconds at these rates, and gives a
velocity (hence a heading) that is steady even with metres of fix noise.
"""

from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TargetEstimate:
    t: float  # time of the newest measurement used
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0

    def at(self, now: float) -> tuple[float, float]:
        """Position extrapolated to `now` at constant velocity."""
        dt = max(0.0, now - self.t)
        return self.x + self.vx * dt, self.y + self.vy * dt

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        return (self.t, self.x, self.y, self.vx, self.vy)


class TargetTrack:
    """Sliding-window weighted CV fit of the target's track."""

    def __init__(self, window_s: float = 10.0, max_speed: float | None = None) -> None:
        self.window_s = window_s
        self.max_speed = max_speed
        self._samples: deque[tuple[float, float, float, float]] = deque()  # t, x, y, weight
        self._seen: set[tuple[float, float, float]] = set()
        self._cache: TargetEstimate | None = None
        self._dirty = False
        # Newest sample time: a running max equals the max over the window, since the
        # newest sample is never the one dropped for being older than newest - window.
        self._newest: float | None = None

    def add(self, t: float, x: float, y: float, sigma: float) -> None:
        """Add one position measurement with standard deviation `sigma` (m)."""
        key = (t, x, y)
        if key in self._seen:
            return
        self._seen.add(key)
        self._samples.append((t, x, y, 1.0 / max(sigma, 0.05) ** 2))
        self._dirty = True
        if self._newest is None or t > self._newest:
            self._newest = t
        newest = self._newest
        while self._samples and self._samples[0][0] < newest - self.window_s:
            old = self._samples.popleft()
            self._seen.discard(old[:3])

    @property
    def newest_t(self) -> float | None:
        return max((s[0] for s in self._samples), default=None)

    def estimate(self) -> TargetEstimate | None:
        """The fitted position at the newest measurement time, and the velocity."""
        if not self._dirty:
            return self._cache
        self._dirty = False
        if not self._samples:
            self._cache = None
            return None
        n = len(self._samples)
        a = np.fromiter(itertools.chain.from_iterable(self._samples), float, 4 * n).reshape(n, 4)
        t, x, y, w = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
        t_ref = float(t.max())
        dt = t - t_ref
        sw = w.sum()
        # ndarray.sum is np.sum's reduction without its dispatch (the same bits).
        spread = float((w * (dt - (w * dt).sum() / sw) ** 2).sum() / sw)
        if len(a) < 3 or spread < 1.0:  # too little time span to trust a velocity
            i = int(np.argmax(t))
            self._cache = TargetEstimate(t_ref, float(x[i]), float(y[i]))
            return self._cache
        # Weighted rows [1, dt] and [x, y] times sqrt(w), filled column by column (the same
        # products as stacking and scaling, with one sqrt and no temporaries).
        sq = np.sqrt(w)
        design = np.empty((n, 2))
        design[:, 0] = sq
        np.multiply(dt, sq, out=design[:, 1])
        rhs = np.empty((n, 2))
        np.multiply(x, sq, out=rhs[:, 0])
        np.multiply(y, sq, out=rhs[:, 1])
        coef = np.linalg.lstsq(design, rhs, rcond=None)[0]
        (px, py), (vx, vy) = coef
        speed = float(np.hypot(vx, vy))
        if self.max_speed is not None and speed > self.max_speed > 0:
            vx, vy = vx * self.max_speed / speed, vy * self.max_speed / speed
        self._cache = TargetEstimate(t_ref, float(px), float(py), float(vx), float(vy))
        return self._cache
