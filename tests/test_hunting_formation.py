"""Potential points, capacity and the safety conditions of paper 5.2.3."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.hunting.formation import (
    FormationConfigError,
    HuntingConfig,
    capacity,
    potential_points,
    validate_formation,
)


def test_capacity_formula() -> None:
    assert capacity(1.0, 1.0, 2.0, 1.0, 1.0) == math.floor(2 * math.pi * 4 / 4)  # 6
    assert capacity(2.5, 2.5, 5.0, 1.2, 2.0) == 8  # floor(94.25 / 11)
    assert capacity(3.0, 2.0, 4.0, 1.0, 1.0) == math.floor(2 * math.pi * 9 / 10)  # 5


def test_default_config_is_valid_for_five_auvs_and_agrees_with_success_radius() -> None:
    cfg = HuntingConfig()
    assert cfg.r_h == 30.0
    validate_formation(cfg, 5)
    for m in range(1, 6):
        validate_formation(cfg, m)  # failures only make it easier


@pytest.mark.parametrize(
    ("changes", "n", "names"),
    [
        ({"d_s": 2.0}, 5, ("d_s", "r_p")),
        ({"r_d": 6.0, "r_p": 1.0}, 5, ("d_s", "r_d")),
        ({"beta1": 0.9}, 5, ("beta1",)),
        ({"beta2": 0.5}, 5, ("beta2",)),
        ({"r_h": 10.0}, 7, ("l_p", "r_h")),
        ({"r_h": 14.0}, 5, ("r_h", "beta2")),
        ({}, 9, ("capacity",)),
        ({}, 0, ("n_auvs",)),
    ],
)
def test_validation_errors_name_the_parameter(changes: dict, n: int, names: tuple) -> None:
    cfg = dataclasses.replace(HuntingConfig(), **changes)
    with pytest.raises(FormationConfigError) as err:
        validate_formation(cfg, n)
    for name in names:
        assert name in str(err.value)


def test_potential_points_geometry() -> None:
    base, heading, r, m = (100.0, -20.0), 0.7, 30.0, 5
    pts = potential_points(base, heading, r, m)
    assert pts.shape == (m, 2)
    rel = pts - np.array(base)
    np.testing.assert_allclose(np.hypot(rel[:, 0], rel[:, 1]), r)
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    assert ang[0] == pytest.approx(heading)  # T_1 ahead of the target
    steps = np.mod(np.diff(np.concatenate((ang, ang[:1]))), 2 * np.pi)
    np.testing.assert_allclose(steps, 2 * np.pi / m)  # CCW, evenly spaced
    neighbours = np.hypot(*(pts - np.roll(pts, -1, axis=0)).T)
    np.testing.assert_allclose(neighbours, 2 * r * math.sin(math.pi / m))
