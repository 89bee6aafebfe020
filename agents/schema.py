"""Strict dataclass validation: the rules every config of this project is checked by.

:func:`from_dict` builds a dataclass from a mapping (a YAML file's contents), checking every key
against the class's type hints and every ``param(low=, high=)`` range; :func:`check_params` checks an
instance built in Python by the same rules. Either raises a :class:`ConfigError` (a ``ValueError``)
naming the source, the dotted key and the value.
"""

from __future__ import annotations

import copy
import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import field
from typing import Any, Literal


class ConfigError(ValueError):
    """A config that does not validate; the message names the file and the key."""


def param(default: Any = dataclasses.MISSING, *, low: float | None = None, high: float | None = None, **kwargs: Any):
    """A dataclass field with an allowed range ``[low, high]`` (either end optional) checked on load."""
    metadata = {"low": low, "high": high}
    if default is not dataclasses.MISSING and isinstance(default, list | dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=metadata, **kwargs)
    return field(default=default, metadata=metadata, **kwargs)


# -- strict dataclass validation --------------------------------------------------------------------
def from_dict(cls: type, data: Any, source: str, where: str = "") -> Any:
    """An instance of dataclass ``cls`` from a mapping, every key and value checked against its type hints."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: {where or 'top level'}: expected a mapping, got {_show(data)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = [k for k in data if k not in fields]
    if unknown:
        key = _join(where, str(unknown[0]))
        raise ConfigError(f"{source}: {key}: unknown key; expected one of {sorted(fields)}")
    kwargs = {}
    for name, spec in fields.items():
        key = _join(where, name)
        if name not in data:
            if spec.default is dataclasses.MISSING and spec.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{source}: {key}: required key is missing")
            continue
        value = _convert(hints[name], data[name], source, key)
        _check_range(spec, value, data[name], source, key)
        kwargs[name] = value
    return cls(**kwargs)


def check_params(config: Any) -> None:
    """Check a config dataclass as strictly as :func:`from_dict` does, however it was built.

    A learner config loaded from YAML is checked key by key on load; one built in Python
    (``ddpg.Config(gamma=2.0)``) or changed afterwards is not. Learners call this when they are built,
    so every field is checked against its type hint and its ``param(low=, high=)`` range in both cases.
    A ConfigError (a ValueError) names the class, the key and the value.
    """
    cls = type(config)
    source = f"{cls.__module__}.{cls.__qualname__}"
    hints = typing.get_type_hints(cls)
    for spec in dataclasses.fields(config):
        value = getattr(config, spec.name)
        _convert(hints[spec.name], value, source, spec.name)
        _check_range(spec, value, value, source, spec.name)


def _check_range(spec: dataclasses.Field, value: Any, given: Any, source: str, key: str) -> None:
    low, high = spec.metadata.get("low"), spec.metadata.get("high")
    if value is None:  # an optional key left unset has no range to be in
        return
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f">= {low}" if high is None else f"<= {high}" if low is None else f"in [{low}, {high}]"
        raise ConfigError(f"{source}: {key}: expected a value {bounds}, got {given!r}")


def _convert(hint: Any, value: Any, source: str, key: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return value
    if dataclasses.is_dataclass(hint):
        return from_dict(hint, value, source, key)
    if origin is Literal:
        if value not in args:
            raise ConfigError(f"{source}: {key}: expected one of {list(args)}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        errors = []
        for option in options:
            try:
                return _convert(option, value, source, key)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(errors[0] if len(errors) == 1 else f"{source}: {key}: {_show(value)} fits none of {hint}")
    if origin is list or origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{source}: {key}: expected a list, got {_show(value)}")
        item_hint = args[0] if args else Any
        items = [_convert(item_hint, v, source, f"{key}[{i}]") for i, v in enumerate(value)]
        return items if origin is list else tuple(items)
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{source}: {key}: expected a mapping, got {_show(value)}")
        value_hint = args[1] if args else Any
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ConfigError(f"{source}: {key}: keys must be strings, got {k!r}")
            out[k] = _convert(value_hint, v, source, f"{key}.{k}")
        return out
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: {key}: expected true or false, got {_show(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{source}: {key}: expected an integer, got {_show(value)}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{source}: {key}: expected a number, got {_show(value)}")
        if value != value or value in (float("inf"), float("-inf")):
            raise ConfigError(f"{source}: {key}: expected a finite number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{source}: {key}: expected a string, got {_show(value)}")
        return value
    raise TypeError(f"config key {key}: unsupported type hint {hint!r}")


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _show(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"
