"""Summary statistics of Monte-Carlo runs: success intervals and spreads.

Success is a proportion from few runs (10 or so), where the normal
approximation is poor near 0 and 1; the Wilson score interval stays inside
[0, 1] and is close to nominal coverage even there. Costs are summarised by
mean, sample standard deviation and the quartiles, since a failed hunt can
make a long tail.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Z95 = 1.959963984540054  # two-sided 95% normal quantile


def p50_p99(xs: Sequence[float]) -> dict[str, float | int | None]:
    """Median and 99th percentile (numpy's linear interpolation), rounded to 3 places, and n."""
    if not len(xs):
        return {"p50": None, "p99": None, "n": 0}
    a = np.asarray(xs, dtype=float)
    return {
        "p50": round(float(np.percentile(a, 50)), 3),
        "p99": round(float(np.percentile(a, 99)), 3),
        "n": int(a.size),
    }


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (0, 1) when n == 0."""
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"expected 0 <= successes <= n, got {successes} of {n}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Spread:
    """Mean, sample std (0 for one value) and quartiles of a sample; NaN when empty."""

    n: int
    mean: float
    std: float
    median: float
    q1: float
    q3: float


def spread(values: Sequence[float]) -> Spread:
    a = np.asarray([v for v in values if v is not None], float)
    if a.size == 0:
        nan = float("nan")
        return Spread(0, nan, nan, nan, nan, nan)
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    std = float(a.std(ddof=1)) if a.size > 1 else 0.0
    return Spread(int(a.size), float(a.mean()), std, float(med), float(q1), float(q3))


@dataclass(frozen=True)
class Rate:
    """k successes of n with the Wilson 95% interval."""

    k: int
    n: int
    lo: float
    hi: float

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else float("nan")


def rate(flags: Sequence[bool]) -> Rate:
    k, n = sum(bool(f) for f in flags), len(flags)
    lo, hi = wilson_interval(k, n)
    return Rate(k, n, lo, hi)
