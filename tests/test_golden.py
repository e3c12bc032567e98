"""Every paper scenario and a chaos run give exactly the checked-in results (tests/golden.py)."""

from __future__ import annotations

import json

import pytest

from tests.golden import case_names, compute, differences, path_of


@pytest.mark.parametrize("name", case_names())
def test_result_equals_the_golden_file(name: str) -> None:
    expected = json.loads(path_of(name).read_text())
    diff = differences(expected, compute(name))
    assert not diff, (
        f"{name} differs from {path_of(name).name} ({len(diff)} fields): "
        + "; ".join(diff[:8])
        + ". If the change is meant to alter results, say so in the commit and run"
        " `python -m tests.golden`."
    )


def test_differences_name_each_changed_leaf() -> None:
    a = {"x": 1.0, "l": [1, {"y": 2}], "gone": 1}
    b = {"x": 1.0000001, "l": [1, {"y": 3}], "new": 0}
    assert differences(a, b) == [
        "gone: missing",
        "l[1].y: 2 -> 3",
        "new: new field 0",
        "x: 1.0 -> 1.0000001",
    ]
    assert differences(a, a) == []
