"""Declaring config parameters once: default, range and help in one place.

Every tunable constant of the project lives in a frozen dataclass whose
fields are declared with `param(...)`. The scenario loader (swarm.mission.config)
reads the metadata to validate TOML values (type, range, choices) and to
report errors that name the key and what was expected; `swarm sim --help`
and the README list them from the same source.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any


def param(
    default: Any,
    *,
    min: float | None = None,  # noqa: A002 - reads well at call sites
    max: float | None = None,  # noqa: A002
    choices: Sequence[Any] | None = None,
    help: str = "",  # noqa: A002
    unit: str = "",
) -> Any:
    """A dataclass field with a default and validation metadata."""
    meta = {
        "min": min,
        "max": max,
        "choices": tuple(choices) if choices else None,
        "help": help,
        "unit": unit,
    }
    if isinstance(default, (list, dict, set)):
        raise TypeError("use tuples for sequence defaults so configs stay frozen")
    return dataclasses.field(default=default, metadata=meta)
