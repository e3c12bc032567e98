"""TOML tables into the project's frozen config dataclasses, with errors a person can act on.

Every config dataclass declares its fields with `world.params.param`, so this
module can check any table generically: unknown keys, wrong types, values out
of range or not among the choices, and missing required keys all raise
`ConfigError`, whose message names the file, the dotted key and what was
expected. The CLI prints that one line and exits with status 2.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from typing import Any


class ConfigError(Exception):
    """A scenario file is wrong; str() is one line naming file, key and expectation."""

    def __init__(self, file: str, key: str, expected: str) -> None:
        self.file, self.key, self.expected = file, key, expected
        where = f"key '{key}': " if key else ""
        super().__init__(f"{file}: {where}{expected}")

    def __reduce__(self) -> tuple[type[ConfigError], tuple[str, str, str]]:
        # A worker process's error crosses back to the pool by pickle, which would
        # call __init__ with the message alone and break the pool instead.
        return (type(self), (self.file, self.key, self.expected))


def _describe(tp: Any) -> str:
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_describe(args[0]).removeprefix('a ').removeprefix('an ')}s"
        return f"a list of {len(args)} values"
    if origin in (types.UnionType, typing.Union):
        return " or ".join(_describe(a) for a in typing.get_args(tp) if a is not type(None))
    if dataclasses.is_dataclass(tp):
        return "a table"
    return str(tp)


def _fmt(value: Any) -> str:
    return repr(value) if not isinstance(value, str) else f'"{value}"'


def _convert(tp: Any, value: Any, file: str, key: str, meta: dict[str, Any]) -> Any:
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        errors = []
        for a in args:
            try:
                return _convert(a, value, file, key, meta)
            except ConfigError as e:
                errors.append(e)
        raise ConfigError(file, key, f"expected {_describe(tp)}, got {_fmt(value)}")
    if tp is bool:
        if type(value) is not bool:
            raise ConfigError(file, key, f"expected true or false, got {_fmt(value)}")
        return value
    if tp is int:
        if type(value) is not int:
            raise ConfigError(file, key, f"expected an integer, got {_fmt(value)}")
        _check_range(value, file, key, meta)
        return value
    if tp is float:
        if type(value) not in (int, float) or not math.isfinite(value):
            raise ConfigError(file, key, f"expected a number, got {_fmt(value)}")
        _check_range(float(value), file, key, meta)
        return float(value)
    if tp is str:
        if type(value) is not str:
            raise ConfigError(file, key, f"expected a string, got {_fmt(value)}")
        _check_choices(value, file, key, meta)
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if type(value) is not list:
            raise ConfigError(file, key, f"expected {_describe(tp)}, got {_fmt(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(
                _convert(args[0], v, file, f"{key}[{i}]", meta) for i, v in enumerate(value)
            )
        if len(value) != len(args):
            raise ConfigError(file, key, f"expected {_describe(tp)}, got {len(value)} values")
        return tuple(
            _convert(a, v, file, f"{key}[{i}]", meta)
            for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        if type(value) is not dict:
            raise ConfigError(file, key, f"expected a table, got {_fmt(value)}")
        return build(tp, value, file, key)
    raise TypeError(f"config type {tp!r} at {key} is not supported")


def _check_range(value: float, file: str, key: str, meta: dict[str, Any]) -> None:
    lo, hi = meta.get("min"), meta.get("max")
    if lo is not None and value < lo or hi is not None and value > hi:
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        if lo is not None and hi is not None:
            rng = f"between {lo:g} and {hi:g}{unit}"
        elif lo is not None:
            rng = f">= {lo:g}{unit}"
        else:
            rng = f"<= {hi:g}{unit}"
        raise ConfigError(file, key, f"expected a value {rng}, got {value!r}")
    _check_choices(value, file, key, meta)


def _check_choices(value: Any, file: str, key: str, meta: dict[str, Any]) -> None:
    choices = meta.get("choices")
    if choices and value not in choices:
        listed = ", ".join(_fmt(c) for c in choices)
        raise ConfigError(file, key, f"expected one of {listed}, got {_fmt(value)}")


def build(cls: type, table: dict[str, Any], file: str, prefix: str = "") -> Any:
    """Build a `cls` instance from a TOML table, validating every key."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    for name, value in table.items():
        key = f"{prefix}.{name}" if prefix else name
        if name not in fields:
            close = difflib.get_close_matches(name, list(fields), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            valid = ", ".join(sorted(fields))
            raise ConfigError(file, key, f"unknown key{hint}; valid keys here: {valid}")
        f = fields[name]
        kwargs[name] = _convert(hints[name], value, file, key, dict(f.metadata))
    for name, f in fields.items():
        if (
            name not in kwargs
            and f.default is dataclasses.MISSING
            and (f.default_factory is dataclasses.MISSING)
        ):
            key = f"{prefix}.{name}" if prefix else name
            raise ConfigError(file, key, f"missing; expected {_describe(hints[name])}")
    try:
        obj = cls(**kwargs)
    except (ValueError, TypeError) as e:
        raise ConfigError(file, prefix, str(e)) from None
    check = getattr(obj, "validate", None)
    if callable(check):
        try:
            check()
        except ValueError as e:
            raise ConfigError(file, prefix, str(e)) from None
    return obj


def describe_fields(cls: type, prefix: str = "") -> list[tuple[str, str, Any, str]]:
    """(key, type, default, help) rows for documentation and --help texts."""
    rows = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            rows.extend(describe_fields(tp, key))
            continue
        default = f.default if f.default is not dataclasses.MISSING else None
        rows.append((key, _describe(tp), default, f.metadata.get("help", "")))
        args = typing.get_args(tp)
        if typing.get_origin(tp) is tuple and args and dataclasses.is_dataclass(args[0]):
            rows.extend(describe_fields(args[0], f"{key}[]"))  # the keys of each table
    return rows
