"""The AUV's estimate of the target: a weighted constant-velocity fit over a sliding window.

Measurements come from three places with different quality and latency: the
AUV's own sonar contacts (precise), contacts other AUVs share in their state
messages (precise, but late by the network delay), and the external target
fix (noisy, periodic). A Kalman filter would need them in time order; a
weighted least-squares fit of x(t), y(t) = p + v (t - t_ref) over the last
`window_s` seconds does not, costs microseconds at these rates, and gives a
velocity (hence a heading) that is steady even with metres of fix noise.
Pure Python: the fit runs once per planning cycle of every AUV, on a few
dozen samples, where numpy's per-call overhead is most of the cost.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from operator import itemgetter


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

    @property
    def newest_t(self) -> float | None:
        """When the newest measurement was made (None before the first)."""
        return self._newest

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

    def estimate(self) -> TargetEstimate | None:
        """The fitted position at the newest measurement time, and the velocity.

        The weighted straight-line fit in closed form, about the weighted mean time:
        v = S_tx / S_tt, p = mean(x) - v * mean(dt). Two parameters over a few
        dozen samples: plain sums cost a tenth of a LAPACK call's overhead, and
        centring keeps them as well conditioned as the least-squares solver (the
        spread S_tt / W is at least 1 s^2 whenever a velocity is fitted).
        `tests/test_target_track.py` checks it against `numpy.linalg.lstsq`.
        """
        if not self._dirty:
            return self._cache
        self._dirty = False
        samples = self._samples
        if not samples:
            self._cache = None
            return None
        t_ref = self._newest
        assert t_ref is not None  # set by the first `add`
        sw = swt = swx = swy = 0.0
        for t, x, y, w in samples:
            sw += w
            swt += w * (t - t_ref)
            swx += w * x
            swy += w * y
        mt, mx, my = swt / sw, swx / sw, swy / sw
        stt = stx = sty = 0.0
        for t, x, y, w in samples:
            c = t - t_ref - mt
            wc = w * c
            stt += wc * c
            stx += wc * (x - mx)
            sty += wc * (y - my)
        if len(samples) < 3 or stt / sw < 1.0:  # too little time span to trust a velocity
            newest = max(samples, key=itemgetter(0))
            self._cache = TargetEstimate(t_ref, newest[1], newest[2])
            return self._cache
        vx, vy = stx / stt, sty / stt
        px, py = mx - vx * mt, my - vy * mt
        speed = math.hypot(vx, vy)
        if self.max_speed is not None and speed > self.max_speed > 0:
            vx, vy = vx * self.max_speed / speed, vy * self.max_speed / speed
        self._cache = TargetEstimate(t_ref, px, py, vx, vy)
        return self._cache
