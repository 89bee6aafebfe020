"""The shape every reproduction shares: a YAML config in a strict dataclass, ``--set`` and flag aliases.

A reproduction (``marl reproduce NAME``) is described by one dataclass whose fields are the keys of its
YAML file (``configs/reach_circle/reproduce_grawolf.yaml``, ``configs/free_kick/reproduce_ddpg.yaml``).
:func:`load_experiment_config` builds it, in this order, each step overriding the one before:

1. the YAML file, or the dataclass's defaults (updated by the experiment's ``defaults``) when there is
   none: a reproduction runs from any directory, and its built-in defaults are the paper's;
2. ``--set KEY=VALUE`` items: a key of the dataclass sets that key (YAML values, dotted keys as in run
   configs); a key of the *run* config (``learners.*.config.beta=0.2``, ``train.progress=off``) is
   appended to the experiment's list of run-config overrides, so that ``--set`` means what it means for
   ``marl train``; any other key is a ValueError naming it and the keys of both;
3. the experiment's named flags (``--episodes 60`` for ``--set episodes=60``), which stay as the short
   spelling of the keys they set.

Then the strict checks: an unknown key is a :class:`~agents.config.ConfigError` (a ValueError) naming it
and the known ones, a value of the wrong type or out of range one naming the key and the value, and the
experiment's own checks (its dataclass's ``validated(source)``) likewise.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, TypeVar

from agents.config import ConfigError, RunConfig, apply_overrides, from_dict, read_yaml

# The top-level keys of a run config: a --set item that starts with one of them overrides the run config.
RUN_CONFIG_KEYS = tuple(f.name for f in dataclasses.fields(RunConfig))


class ExperimentConfig(Protocol):
    """What :func:`load_experiment_config` needs of an experiment's dataclass."""

    def validated(self, source: str = ...) -> ExperimentConfig:
        """The config checked (a ConfigError naming key and value otherwise), with defaults resolved."""
        ...


C = TypeVar("C", bound=ExperimentConfig)


def field_names(cls: type) -> list[str]:
    """The keys of an experiment's dataclass, in their order."""
    return [f.name for f in dataclasses.fields(cls)]


def split_overrides(items: Sequence[str], cls: type, run_key: str) -> tuple[list[str], list[str]]:
    """``--set`` items split into the experiment's own (a key of ``cls``) and the run config's.

    ``run_key`` is the experiment's field that holds the run-config overrides; it is named in the error
    for a key that belongs to neither.
    """
    keys = field_names(cls)
    own, run = [], []
    for item in items:
        if not isinstance(item, str):
            raise TypeError(f"--set {item!r}: expected a 'key=value' string")
        key, sep, _ = item.partition("=")
        head = key.split(".", 1)[0]
        if not sep or not head:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. episodes=100")
        if head in keys:
            own.append(item)
        elif head in RUN_CONFIG_KEYS:
            run.append(item)
        else:
            raise ConfigError(
                f"--set {item!r}: unknown key {head!r}; expected a key of the reproduce config {keys} or of the "
                f"run config {list(RUN_CONFIG_KEYS)} (a run-config key is added to {run_key})"
            )
    return own, run


def load_experiment_config(
    cls: type[C],
    path: str | Path | None,
    overrides: Sequence[str] = (),
    values: Mapping[str, Any] | None = None,
    *,
    run_key: str,
    defaults: Mapping[str, Any] | None = None,
) -> C:
    """The experiment's config: YAML (or defaults), ``--set`` items, then flag ``values``; validated.

    Args:
        cls: the experiment's dataclass (with a ``validated(source)`` method).
        path: its YAML file; None for the dataclass's defaults updated by ``defaults``.
        overrides: ``--set`` items, split by :func:`split_overrides`.
        values: the named flags' values by key; a None value is a flag that was not given.
        run_key: the field holding the run-config overrides (``overrides``, ``run_overrides``).
        defaults: keys that differ from the dataclass's defaults when there is no file (an experiment's
            alternative built-in config).
    """
    known = field_names(cls)
    if run_key not in known:
        raise ValueError(f"run_key {run_key!r}: expected one of the fields of {cls.__name__}, {known}")
    raw: dict[str, Any] = dict(defaults or {}) if path is None else read_yaml(path)
    source = "<defaults>" if path is None else str(path)
    own, run = split_overrides(overrides, cls, run_key)
    if own:
        raw = apply_overrides(raw, own)
    if run:
        listed = raw.get(run_key, [])
        if not isinstance(listed, list | tuple):
            raise ConfigError(f"{source}: {run_key}: expected a list of key=value items, got {listed!r}")
        raw[run_key] = [*listed, *run]
    if overrides:
        source += f" (with --set {' '.join(overrides)})"
    given = {key: value for key, value in (values or {}).items() if value is not None}
    for key in given:
        if key not in known:
            raise ValueError(f"flag value for {key!r}: not a key of {cls.__name__}; expected one of {known}")
    if given:
        raw.update(given)
        source += " (with " + ", ".join(f"{key}={value!r}" for key, value in given.items()) + " from flags)"
    return from_dict(cls, raw, source).validated(source)


def check_ranges(config: Any, source: str) -> None:
    """Every field declared with :func:`agents.config.param` bounds, checked (for configs built in Python,
    which :func:`~agents.config.from_dict` never saw)."""
    for spec in dataclasses.fields(config):
        value = getattr(config, spec.name)
        low, high = spec.metadata.get("low"), spec.metadata.get("high")
        if value is None or (low is None and high is None):
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{source}: {spec.name}: expected a number, got {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            bounds = f">= {low}" if high is None else f"<= {high}" if low is None else f"in [{low}, {high}]"
            raise ConfigError(f"{source}: {spec.name}: expected a value {bounds}, got {value!r}")


def default_config_path(path: str | Path) -> Path | None:
    """``path`` (relative to the working directory) when that file exists, else None: the built-in
    defaults are then the config, so that a reproduction also runs outside a clone."""
    path = Path(path)
    return path if path.is_file() else None


def add_common_arguments(
    parser: argparse.ArgumentParser,
    out: str | None,
    config_help: str,
    config_aliases: Sequence[str] = (),
    out_help: str | None = None,
) -> None:
    """The arguments every reproduction takes: its config file, ``--set``, ``--out`` and the backend.

    ``out``: the default output directory (None: the experiment resolves it, and says how in ``out_help``).
    """
    from agents.sweep import BACKENDS

    parser.add_argument(
        "--reproduce-config", *config_aliases, dest="reproduce_config", default=None, metavar="FILE", help=config_help
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a key of the reproduce config (e.g. episodes=100, seeds=...), or override a key of every run's "
        "config (e.g. learners.*.config.beta=0.2: added to the config's list of run overrides); repeatable; "
        "the named flags below win over it",
    )
    parser.add_argument("--out", default=out, help=out_help or f"output directory (default {out})")
    parser.add_argument(
        "--backend", choices=BACKENDS, default="local", help="local process pool, or one Ray task per run"
    )
    parser.add_argument("--address", help="Ray cluster for --backend ray (default: $RAY_ADDRESS, else a local Ray)")


__all__ = [
    "RUN_CONFIG_KEYS",
    "add_common_arguments",
    "check_ranges",
    "default_config_path",
    "field_names",
    "load_experiment_config",
    "split_overrides",
]
