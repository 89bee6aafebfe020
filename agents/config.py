"""Run configs: dataclasses read from YAML (``yaml.safe_load``) and validated strictly.

A run config names the env, the learners and which agents each controls, the training budget, the
evaluation schedule and the checkpoints (``docs/training.md`` lists every key). Validation is strict: an
unknown key, a value of the wrong type or out of its range is a :class:`ConfigError` naming the file and
the dotted key, e.g. ``configs/x.yaml: train.episodes: expected an integer >= 0, got -3``. Each learner's
``config:`` block is validated against that learner type's own ``Config`` dataclass.

YAML anchors and aliases (``config: &grawolf`` ... ``config: *grawolf``) are expanded into independent
copies on load (:func:`unshare`): ``yaml.safe_load`` returns one shared object for every alias, so without
this ``--set learners.attacker.config.beta=0.2`` would change the defender's ``config`` too.

``--set key=value`` overrides (:func:`apply_overrides`) use dotted keys (``train.episodes=100``), parse the
value as YAML (``true``, ``0.5``, ``[1, 2]``), and accept ``*`` for every entry of a mapping
(``learners.*.config.variant=slow``).
"""

from __future__ import annotations

import copy
import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from agents.registry import learner_module


class ConfigError(ValueError):
    """A config that does not validate; the message names the file and the key."""


def param(default: Any = dataclasses.MISSING, *, low: float | None = None, high: float | None = None, **kwargs: Any):
    """A dataclass field with an allowed range ``[low, high]`` (either end optional) checked on load."""
    metadata = {"low": low, "high": high}
    if default is not dataclasses.MISSING and isinstance(default, list | dict):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=metadata, **kwargs)
    return field(default=default, metadata=metadata, **kwargs)


# -- the run config ---------------------------------------------------------------------------------
@dataclass
class EnvConfig:
    """Which env to run: a registered name (``reach_circle``), a PettingZoo registry id, or ``module:callable``."""

    id: str = "reach_circle"
    kwargs: dict[str, Any] = field(default_factory=dict)  # keyword arguments of the env's constructor


@dataclass
class LearnerEntry:
    """One learner and the agents it controls."""

    type: str  # a learner type of agents.registry: random, grawolf, ddpg
    agents: list[str]  # env agents it acts for: one, several (parameter sharing), or a team (joint: true)
    joint: bool = False  # one joint learner deciding for the whole team at once
    joint_observation: Literal["concat", "first"] = "concat"  # team obs: members' obs concatenated, or the first's
    team_reward: Literal["mean", "sum", "first"] = "mean"  # how members' rewards become the team's reward
    frozen: bool = False  # act but never learn (a fixed policy, e.g. a challenger's opponent)
    init: str | None = None  # checkpoint file or run dir to load this learner's state from ("PATH#name": that one)
    config: Any = field(default_factory=dict)  # the learner type's hyperparameters (validated against its Config)


@dataclass
class TrainConfig:
    episodes: int = param(1000, low=0)  # training episodes (trials)
    reward_at: Literal["start", "end"] = "start"  # a step's reward is discounted from the step's start or end
    # auto: a bar on a terminal, lines otherwise; YAML reads a bare off / on as false / true, so those work too.
    progress: bool | Literal["auto", "bar", "lines", "off"] = "auto"
    progress_interval: float = param(10.0, low=0.0)  # seconds between progress lines (not the bar)


@dataclass
class EvalConfig:
    every: int = param(0, low=0)  # evaluate after every this many training episodes; 0: never
    episodes: int = param(100, low=1)  # episodes per evaluation
    seed: int = param(1_000_000, low=0)  # evaluation episode k is reset with seed + k (the same every time)


@dataclass
class CheckpointConfig:
    every: int = param(500, low=0)  # checkpoint after every this many episodes; 0: only at the end
    keep: Literal["last", "all"] = "last"  # keep only the newest checkpoint, or every one
    keep_at: list[int] = field(default_factory=list)  # also write these episodes' checkpoints and never delete them


@dataclass
class RunConfig:
    name: str = "run"  # run name: the default run directory is runs/<name>
    seed: int = param(0, low=0)  # the one run seed; every RNG of the run derives from it
    env: EnvConfig = field(default_factory=EnvConfig)
    learners: dict[str, LearnerEntry] = field(default_factory=dict)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)


# -- loading ----------------------------------------------------------------------------------------
DEFAULT_CONFIG = "grawolf_reach_circle.yaml"


def unshare(data: Any) -> Any:
    """``data`` with every mapping and list rebuilt, so no two places share one object.

    ``yaml.safe_load`` returns the very same dict for an anchor and each of its aliases, and
    ``copy.deepcopy`` keeps such sharing (its memo maps one object to one copy), so both would let a
    change to one learner's ``config`` show up in the other's. Scalars are immutable and kept as they are.
    """
    if isinstance(data, Mapping):
        return {key: unshare(value) for key, value in data.items()}
    if isinstance(data, list):
        return [unshare(value) for value in data]
    if isinstance(data, tuple):
        return tuple(unshare(value) for value in data)
    return data


def read_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML file (safe_load, aliases expanded into copies), or a ConfigError naming the file."""
    path = Path(path)
    try:
        data = unshare(yaml.safe_load(path.read_text()))
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from err
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of config keys at the top, got {type(data).__name__}")
    return data


def default_config_text(name: str = DEFAULT_CONFIG) -> str:
    """The text of an embedded default config (package data under agents/default_configs)."""
    # Next to this module rather than importlib.resources: an editable install may map `agents` as a
    # namespace package, for which resources.files() fails.
    return (Path(__file__).parent / "default_configs" / name).read_text()


def load_run_config(
    path: str | Path | None = None, overrides: Sequence[str] = (), data: Mapping[str, Any] | None = None
) -> RunConfig:
    """A validated :class:`RunConfig` from a YAML file (None: the embedded default) plus ``--set`` overrides."""
    if data is not None:
        raw, source = copy.deepcopy(unshare(data)), "<config>"
    elif path is None:
        raw, source = unshare(yaml.safe_load(default_config_text())), f"<embedded {DEFAULT_CONFIG}>"
    else:
        raw, source = read_yaml(path), str(path)
    if overrides:
        raw = apply_overrides(raw, overrides)
        source = f"{source} (with --set {' '.join(overrides)})"
    return run_config_from_dict(raw, source)


def run_config_from_dict(raw: Mapping[str, Any], source: str) -> RunConfig:
    config = from_dict(RunConfig, raw, source)
    if not config.learners:
        raise ConfigError(f"{source}: learners: expected at least one learner")
    for name, entry in config.learners.items():
        where = f"learners.{name}"
        if not entry.agents:
            raise ConfigError(f"{source}: {where}.agents: expected at least one agent")
        if len(set(entry.agents)) != len(entry.agents):
            raise ConfigError(f"{source}: {where}.agents: an agent is listed twice in {entry.agents}")
        try:
            module = learner_module(entry.type)
        except (ValueError, TypeError, ImportError) as err:
            raise ConfigError(f"{source}: {where}.type: {err}") from err
        if not isinstance(entry.config, Mapping):
            raise ConfigError(f"{source}: {where}.config: expected a mapping, got {type(entry.config).__name__}")
        entry.config = from_dict(module.Config, entry.config, source, f"{where}.config")
        check = getattr(entry.config, "validate", None)
        if check is not None:
            try:
                check()
            except (ValueError, TypeError) as err:
                raise ConfigError(f"{source}: {where}.config: {err}") from err
    owners: dict[str, str] = {}
    for name, entry in config.learners.items():
        for agent in entry.agents:
            if agent in owners:
                raise ConfigError(
                    f"{source}: learners.{name}.agents: agent {agent!r} is already controlled by "
                    f"learners.{owners[agent]}"
                )
            owners[agent] = name
    return config


def to_dict(config: Any) -> dict[str, Any]:
    """A dataclass config as plain data (for the run directory's config.yaml)."""
    return dataclasses.asdict(config)


def dump_yaml(config: Any) -> str:
    return yaml.safe_dump(to_dict(config), sort_keys=False)


# Keys that change how a run is shown, not what it computes: a resumed or rerun run may differ in them.
DISPLAY_KEYS = ("train.progress", "train.progress_interval")


def config_differences(a: Any, b: Any, ignore: Sequence[str] = ()) -> list[str]:
    """The dotted keys whose values differ between two configs (dataclasses or plain mappings), sorted.

    A key present in one and missing in the other differs; ``ignore`` lists keys (and whole subtrees)
    left out of the comparison.
    """
    flat_a = _flatten(to_dict(a) if dataclasses.is_dataclass(a) else a)
    flat_b = _flatten(to_dict(b) if dataclasses.is_dataclass(b) else b)
    missing = object()

    def ignored(key: str) -> bool:
        return any(key == skip or key.startswith(f"{skip}.") for skip in ignore)

    keys = sorted(k for k in set(flat_a) | set(flat_b) if not ignored(k))
    return [k for k in keys if flat_a.get(k, missing) != flat_b.get(k, missing)]


def _flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(node, Mapping) or not node:
        return {prefix: node}
    out: dict[str, Any] = {}
    for key, value in node.items():
        out.update(_flatten(value, _join(prefix, str(key))))
    return out


# -- overrides --------------------------------------------------------------------------------------
def apply_overrides(raw: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """``raw`` with every ``key=value`` of ``overrides`` set (dotted keys, YAML values, ``*`` wildcards)."""
    # unshare first: deepcopy alone keeps two aliases one object, and a --set would change both.
    result = copy.deepcopy(unshare(raw))
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. train.episodes=100")
        try:
            value = yaml.safe_load(text) if text else ""
        except yaml.YAMLError as err:
            raise ConfigError(f"--set {item!r}: the value is not valid YAML: {err}") from err
        _set_path(result, key.split("."), value, item)
    return result


def _set_path(node: dict[str, Any], parts: list[str], value: Any, item: str) -> None:
    head, rest = parts[0], parts[1:]
    keys = list(node) if head == "*" else [head]
    if head == "*" and not keys:
        raise ConfigError(f"--set {item!r}: '*' matched nothing")
    for key in keys:
        if not rest:
            node[key] = copy.deepcopy(value)
            continue
        child = node.setdefault(key, {})
        if child is None:
            child = node[key] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"--set {item!r}: {key} holds {child!r}, not a mapping")
        _set_path(child, rest, value, item)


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
        low, high = spec.metadata.get("low"), spec.metadata.get("high")
        if (low is not None and value < low) or (high is not None and value > high):
            bounds = f">= {low}" if high is None else f"<= {high}" if low is None else f"in [{low}, {high}]"
            raise ConfigError(f"{source}: {key}: expected a value {bounds}, got {data[name]!r}")
        kwargs[name] = value
    return cls(**kwargs)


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
