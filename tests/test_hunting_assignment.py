"""Assignment of AUVs to potential points: polar order and bottleneck-optimal."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.hunting.assignment import (
    assign,
    assignment_cost,
    bottleneck_assignment,
    clockwise_angle,
    polar_assignment,
)
from agents.hunting.formation import potential_points
from world.kinematics import VehicleLimits


def _segments_cross(p1, p2, q1, q2) -> bool:
    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    return (orient(p1, p2, q1) * orient(p1, p2, q2) < 0) and (
        orient(q1, q2, p1) * orient(q1, q2, p2) < 0
    )


def test_clockwise_angle_convention() -> None:
    pts = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_allclose(
        clockwise_angle(pts, (0.0, 0.0), 0.0), [0, np.pi / 2, np.pi, 3 * np.pi / 2]
    )


def test_polar_assignment_hand_made_case() -> None:
    """Heading east, points E, N, W, S (T_1..T_4, CCW); AUVs slightly off E, S, W, N."""
    base, heading, m = (0.0, 0.0), 0.0, 4
    auvs = np.array([[100.0, -10.0], [0.0, -100.0], [-100.0, 0.0], [10.0, 100.0]])
    pts = potential_points(base, heading, 30.0, m)
    for best_shift in (False, True):
        cols = polar_assignment(auvs, base, heading, m, best_shift)
        # Each AUV goes to the point on its own side: E->T1, S->T4, W->T3, N->T2.
        assert cols.tolist() == [0, 3, 2, 1]
    # The literal reading (sorted AUVs A_k -> T_k) would send S to N and N to S: crossing.
    literal = [0, 1, 2, 3]
    assert _segments_cross(auvs[1], pts[literal[1]], auvs[3], pts[literal[3]])
    for i, j in itertools.combinations(range(m), 2):
        assert not _segments_cross(auvs[i], pts[cols[i]], auvs[j], pts[cols[j]])


def test_polar_best_shift_rotates_and_fixed_phase_is_paper() -> None:
    """AUVs bunched on the target's left: shift 0 starts at T_1, the best shift rotates."""
    base, heading, m = (0.0, 0.0), 0.0, 3
    ang = np.radians([80.0, 95.0, 110.0])  # CCW angles; clockwise: 280, 265, 250 deg
    auvs = 100.0 * np.column_stack((np.cos(ang), np.sin(ang)))
    fixed = polar_assignment(auvs, base, heading, m, best_shift=False)
    best = polar_assignment(auvs, base, heading, m, best_shift=True)
    # Clockwise: AUV 3 first -> T_1, AUV 2 -> T_3, AUV 1 -> T_2 (points clockwise: T1, T3, T2).
    assert fixed.tolist() == [1, 2, 0]
    assert best.tolist() == [0, 1, 2]  # shift 1: total angular travel 235 deg instead of 295
    pts = potential_points(base, heading, 30.0, m)

    def travel(c: np.ndarray) -> float:
        return float(np.sum(np.hypot(*(auvs - pts[c]).T)))

    assert travel(best) < travel(fixed)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(min_value=1, max_value=5).flatmap(
        lambda m: st.lists(
            st.lists(st.integers(min_value=0, max_value=9), min_size=m, max_size=m),
            min_size=m,
            max_size=m,
        )
    )
)
def test_bottleneck_matches_brute_force(rows: list[list[int]]) -> None:
    cost = np.array(rows, dtype=float)
    m = cost.shape[0]
    cols = bottleneck_assignment(cost)
    assert sorted(cols.tolist()) == list(range(m))
    perms = [np.array(p) for p in itertools.permutations(range(m))]
    best_max = min(assignment_cost(cost, p)[0] for p in perms)
    best_sum = min(
        assignment_cost(cost, p)[1] for p in perms if assignment_cost(cost, p)[0] == best_max
    )
    got_max, got_sum = assignment_cost(cost, cols)
    assert got_max == best_max
    assert got_sum == best_sum


def test_bottleneck_differs_from_min_sum() -> None:
    cost = np.array([[1.0, 2.0], [2.0, 10.0]])  # min-sum picks (0,0),(1,1): max 10
    assert bottleneck_assignment(cost).tolist() == [1, 0]  # max 2


def test_assign_dispatch() -> None:
    lim = VehicleLimits()
    base, heading = (0.0, 0.0), 0.0
    pts = potential_points(base, heading, 30.0, 3)
    states = np.array(
        [
            [200.0, 0.0, np.pi, 0.0, 0.0],
            [-200.0, 10.0, 0.0, 0.0, 0.0],
            [-200.0, -10.0, 0.0, 0.0, 0.0],
        ]
    )
    for method in ("polar", "optimal"):
        cols = assign(method, states, base, heading, pts, lim)
        assert cols[0] == 0  # the AUV ahead takes the point ahead
        assert sorted(cols.tolist()) == [0, 1, 2]
    with pytest.raises(ValueError, match="unknown assignment"):
        assign("greedy", states, base, heading, pts, lim)
