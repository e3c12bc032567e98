"""The AUV's target track: the closed-form weighted fit against a least-squares solver."""

from __future__ import annotations

import numpy as np
import pytest

from agents.target_track import TargetTrack


def lstsq_fit(samples: list[tuple[float, float, float, float]]) -> tuple[float, ...]:
    """The same weighted fit by `numpy.linalg.lstsq`: (px, py, vx, vy) at the newest time."""
    a = np.asarray(samples)
    t, x, y, w = a.T
    dt = t - t.max()
    sq = np.sqrt(w)
    design = np.stack([sq, dt * sq], axis=1)
    coef = np.linalg.lstsq(design, np.stack([x * sq, y * sq], axis=1), rcond=None)[0]
    (px, py), (vx, vy) = coef
    return px, py, vx, vy


@pytest.mark.parametrize("seed", range(20))
def test_fit_equals_least_squares_on_noisy_mixed_weight_tracks(seed: int) -> None:
    rng = np.random.default_rng(seed)
    track = TargetTrack(window_s=10.0)
    t0 = rng.uniform(0.0, 5000.0)  # far from zero, as late in a long run
    x0, y0 = rng.uniform(-1e4, 1e4, 2)
    vx, vy = rng.uniform(-2.0, 2.0, 2)
    n = int(rng.integers(5, 120))
    times = np.sort(t0 + rng.uniform(0.0, 12.0, n))  # some fall out of the window
    for t in rng.permutation(times):  # out of order, as shared contacts arrive late
        sigma = float(rng.choice([0.5, 3.0]))  # sonar contacts and external fixes
        track.add(float(t), x0 + vx * (t - t0) + rng.normal(0, sigma), y0 + vy * (t - t0), sigma)
    est = track.estimate()
    assert est is not None
    kept = list(track._samples)  # noqa: SLF001 - the window the fit used
    ref = lstsq_fit(kept)
    assert est.t == max(s[0] for s in kept)
    assert (est.x, est.y, est.vx, est.vy) == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_constant_velocity_is_recovered_exactly() -> None:
    track = TargetTrack(window_s=10.0)
    for k in range(10):
        t = 100.0 + 0.5 * k
        track.add(t, 3.0 + 1.5 * t, -2.0 - 0.5 * t, 1.0)
    est = track.estimate()
    assert est is not None
    assert (est.vx, est.vy) == pytest.approx((1.5, -0.5), abs=1e-12)
    assert est.at(110.0) == pytest.approx((3.0 + 1.5 * 110.0, -2.0 - 0.5 * 110.0), abs=1e-9)


def test_too_short_a_span_gives_the_newest_point_without_velocity() -> None:
    track = TargetTrack()
    track.add(5.0, 1.0, 2.0, 1.0)
    track.add(5.4, 9.0, 9.0, 1.0)
    track.add(5.2, 4.0, 4.0, 1.0)
    est = track.estimate()
    assert est is not None and (est.t, est.x, est.y, est.vx, est.vy) == (5.4, 9.0, 9.0, 0.0, 0.0)


def test_speed_is_capped_and_the_estimate_is_cached_until_a_new_sample() -> None:
    track = TargetTrack(window_s=10.0, max_speed=1.0)
    for k in range(6):
        track.add(float(k), 4.0 * k, 0.0, 1.0)
    est = track.estimate()
    assert est is not None and (est.vx, est.vy) == pytest.approx((1.0, 0.0))
    assert track.estimate() is est
    track.add(6.0, 24.0, 0.0, 1.0)
    assert track.estimate() is not est
