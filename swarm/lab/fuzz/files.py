"""A fuzzed scenario as files: `NAME.toml` beside its map `NAME.map.txt`.

`swarm sim DIR/scenarios/NAME.toml` replays one exactly: the file holds every key
that was drawn, the run's seed included, and names its map relative to itself,
so a directory of scenarios can be moved or copied into a repository's test data.
The TOML writer covers what a draw holds (tables, arrays of tables, strings,
booleans, numbers and lists of them); tomllib reads it back to the same values.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from swarm.lab.atomic import atomic_write
from swarm.lab.fuzz.generate import Drawn

SCENARIO_DIR = "scenarios"


def scenario_path(out: Path, name: str) -> Path:
    return out / SCENARIO_DIR / f"{name}.toml"


def write_drawn(out: Path, drawn: Drawn, seed: int) -> Path:
    """Write the scenario and its map under out/scenarios/; the scenario's path.

    The map goes first, so that a scenario file on disk always has its map.
    """
    path = scenario_path(out, drawn.name)
    path.parent.mkdir(parents=True, exist_ok=True)
    map_name = f"{drawn.name}.map.txt"
    comment = (
        f"{drawn.name}: a {drawn.summary['map']} map drawn by "
        f"`swarm fuzz --seed {seed}` (scenario {drawn.index})"
    )
    atomic_write(path.parent / map_name, drawn.chart.to_text(comment))
    keys = dict(drawn.keys)
    keys["world"] = {"map": map_name, **keys["world"]}
    head = (
        f"# {drawn.keys['description']}\n"
        f"# Drawn by `swarm fuzz --seed {seed}` (scenario {drawn.index}); "
        f"replay: swarm sim {path.name}\n"
    )
    atomic_write(path, head + toml_text(keys))
    return path


def toml_text(doc: dict[str, Any]) -> str:
    """`doc` as TOML: scalars first, then sub-tables, then arrays of tables."""
    lines: list[str] = []
    _table(lines, [], doc)
    return "\n".join(lines).lstrip("\n") + "\n"


def _table(lines: list[str], path: list[str], doc: dict[str, Any]) -> None:
    subtables = {k: v for k, v in doc.items() if isinstance(v, dict)}
    arrays = {k: v for k, v in doc.items() if _is_table_array(v)}
    for k, v in doc.items():
        if k not in subtables and k not in arrays:
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in subtables.items():
        sub = [*path, k]
        if any(not isinstance(x, dict) and not _is_table_array(x) for x in v.values()):
            lines += ["", f"[{'.'.join(map(_key, sub))}]"]
        _table(lines, sub, v)
    for k, items in arrays.items():
        sub = [*path, k]
        for item in items:
            lines += ["", f"[[{'.'.join(map(_key, sub))}]]"]
            _table(lines, sub, item)


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _value(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"TOML has no place for {v!r} here")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")
