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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from agents.loggers import logger_names
from agents.registry import learner_module

# The validation rules live in agents.schema; learners and callers import them from here too.
from agents.schema import ConfigError, check_params, from_dict, param  # noqa: F401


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
    # This learner's own seed in place of the run seed: its initial weights, exploration and replay draws
    # follow it while the env's episodes still follow the run seed, so a run's starts and its learner's
    # draws can be varied one at a time. None: the run seed.
    seed: int | None = param(None, low=0)
    config: Any = field(default_factory=dict)  # the learner type's hyperparameters (validated against its Config)


@dataclass
class TrainConfig:
    episodes: int = param(1000, low=0)  # training episodes (trials)
    reward_at: Literal["start", "end"] = "start"  # a step's reward is discounted from the step's start or end
    # auto: a bar on a terminal, lines otherwise; YAML reads a bare off / on as false / true, so those work too.
    progress: bool | Literal["auto", "bar", "lines", "off"] = "auto"
    progress_interval: float = param(10.0, low=0.0)  # seconds between progress lines (not the bar)
    # Dashboards that also get every metrics row (agents/loggers.py): tensorboard, wandb. A name, a comma
    # list or a list (checked by agents.loggers.logger_names, whose errors list the choices), loaded as a
    # list. The run directory's CSV / JSONL files are written regardless.
    logger: Any = field(default_factory=list)
    # A start curriculum for training episodes only (agents/curriculum.py): "none" (every episode starts
    # where the env draws it), or a named start draw used for a curriculum_share of the training episodes.
    # It changes the task being trained on; evaluation always uses the env's own starts.
    curriculum: Literal["none", "free_kick_receiver", "free_kick_small_kicker_angle"] = "none"
    curriculum_share: float = param(0.0, low=0.0, high=1.0)  # share of training episodes from the curriculum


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


MAX_CONFIG_VALUES = 1_000_000  # values a config may expand to (YAML aliases multiply them)


def unshare(data: Any, _budget: list[int] | None = None) -> Any:
    """``data`` with every mapping and list rebuilt, so no two places share one object.

    ``yaml.safe_load`` returns the very same dict for an anchor and each of its aliases, and
    ``copy.deepcopy`` keeps such sharing (its memo maps one object to one copy), so both would let a
    change to one learner's ``config`` show up in the other's. Scalars are immutable and kept as they are.
    A ConfigError if the copies would exceed :data:`MAX_CONFIG_VALUES` values: a few lines of nested
    aliases (a "billion laughs") would otherwise expand until memory runs out.
    """
    budget = [MAX_CONFIG_VALUES] if _budget is None else _budget
    budget[0] -= 1
    if budget[0] < 0:
        raise ConfigError(f"the config expands to more than {MAX_CONFIG_VALUES} values (nested YAML aliases?)")
    if isinstance(data, Mapping):
        return {key: unshare(value, budget) for key, value in data.items()}
    if isinstance(data, list):
        return [unshare(value, budget) for value in data]
    if isinstance(data, tuple):
        return tuple(unshare(value, budget) for value in data)
    return data


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping holding one key twice.

    Plain ``safe_load`` keeps the last of two equal keys silently, so a config with ``seed: 1`` and, further
    down, ``seed: 2`` trains seed 2 while its reader sees seed 1. Merge keys (``<<: *base``) still override
    the merged mapping's keys, as YAML means them to.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    if key in seen:
                        raise DuplicateKeyError(key, line, seen[key])
                    seen[key] = line
                except TypeError:  # an unhashable key: the base constructor reports it
                    continue
        return super().construct_mapping(node, deep=deep)


class DuplicateKeyError(yaml.YAMLError):
    """A YAML mapping with one key twice (line numbers 1-based)."""

    def __init__(self, key: Any, line: int, first: int) -> None:
        self.key, self.line, self.first = key, line, first
        where = f"line {line}" + (f" (first on line {first})" if first != line else "")
        super().__init__(f"{where}: duplicate key {key!r}; a mapping takes each key once")


def safe_load_strict(text: str) -> Any:
    """``yaml.safe_load`` that refuses duplicate mapping keys (:class:`DuplicateKeyError`)."""
    return yaml.load(text, Loader=_StrictLoader)  # a SafeLoader subclass: no object tags


def _yaml_problem(err: yaml.YAMLError) -> str:
    """One line for a YAML error: what is wrong and where (PyYAML's own text spans several lines)."""
    if isinstance(err, DuplicateKeyError):
        return str(err)
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or getattr(err, "context", None)
    if problem and mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return " ".join(str(err).split())


def read_yaml(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML file (safe_load, aliases expanded into copies), or a ConfigError naming the file.

    A directory, a file that is not UTF-8 text, YAML with a key given twice and YAML that is not a mapping
    are each refused with the file named; a missing file stays a FileNotFoundError.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(
            f"{path}: is a directory; expected a YAML run config file (e.g. configs/reach_circle/grawolf.yaml)"
        )
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise
    except OSError as err:
        raise ConfigError(f"{path}: cannot be read: {err.strerror or err}") from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start}); a run config is a YAML "
            "text file in UTF-8"
        ) from None
    try:
        data = unshare(safe_load_strict(text))
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {_yaml_problem(err)}") from err
    except RecursionError:  # PyYAML composes nested nodes recursively
        raise ConfigError(f"{path}: not a usable YAML config: nested too deeply") from None
    except ConfigError as err:  # unshare's budget: name the file
        raise ConfigError(f"{path}: {err}") from None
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
    path: str | Path | None = None,
    overrides: Sequence[str] = (),
    data: Mapping[str, Any] | None = None,
    *,
    trust_code: bool = True,
) -> RunConfig:
    """A validated :class:`RunConfig` from a YAML file (None: the embedded default) plus ``--set`` overrides.

    ``trust_code``: the caller vouches for this config (a file the user named, a mapping the program
    built), so a ``module:callable`` ``env.id`` in it may run, here and for the rest of the process (see
    :func:`trust_env_id`). With ``trust_code=False`` such an id is refused (:class:`UntrustedConfigError`)
    unless it was vouched for already; read a run directory's config with :func:`load_run_dir_config`.
    """
    if data is not None:
        raw, source = copy.deepcopy(unshare(data)), "<config>"
    elif path is None:
        raw, source = unshare(safe_load_strict(default_config_text())), f"<embedded {DEFAULT_CONFIG}>"
    else:
        raw, source = read_yaml(path), str(path)
    if overrides:
        raw = apply_overrides(raw, overrides)
        source = f"{source} (with --set {' '.join(overrides)})"
    config = run_config_from_dict(raw, source)
    check_env_trust(config.env.id, source, trust_code)
    return config


def load_run_dir_config(run_dir: str | Path, *, trust_config: bool = False) -> RunConfig:
    """The config a run directory records (``RUN_DIR/config.yaml``), for evaluating, resuming or replaying it.

    A run directory may come from someone else (a shared drive, a download), so its config is data, not
    code: a ``module:callable`` ``env.id`` in it is refused with :class:`UntrustedConfigError` unless
    ``trust_config`` (the CLI's ``--trust-config``) or this process already trusts that id (it named a
    config with it). Registered env ids always load. FileNotFoundError if there is no ``config.yaml``.
    """
    run_dir = Path(run_dir)
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} is not a run directory (written by marl train): it has no config.yaml")
    return load_run_config(path, trust_code=trust_config)


# -- env ids: which run code, and who may name them --------------------------------------------------
class UntrustedConfigError(ConfigError):
    """A config from a run directory names code to run (a ``module:callable`` env id) and is not trusted."""


# The ``module:callable`` env ids this process was given in a config it trusts; see :func:`trust_env_id`.
_trusted_env_ids: set[str] = set()


def is_code_env_id(env_id: str) -> bool:
    """Whether ``env_id`` names code to import and call (``module:callable``) rather than a registered env.

    marl_envs names and ids and PettingZoo registry ids (which contain no ``:``) are registered; so are
    the registered envs' own entry points (``marl_envs.reach_circle_v0:parallel_env``): they run nothing a
    user did not install with this package. Every other ``module:callable`` is code.
    """
    if ":" not in env_id:
        return False
    from marl_envs.registration import ENVS

    own = {f"{entry.module}:parallel_env" for entry in ENVS} | {entry.parallel_env for entry in ENVS}
    return env_id not in own


def trust_env_id(env_id: str) -> None:
    """Let ``module:callable`` env id ``env_id`` run in this process, also from run directories.

    Called for every config loaded with ``trust_code=True``: a user who named a config with
    ``mypkg.envs:make_env`` vouched for that callable, so the runs trained from it can be resumed and
    evaluated without ``--trust-config``. The sweep and reproduce workers get the same set
    (:func:`trusted_env_ids`), as they serve the same command.
    """
    if is_code_env_id(env_id):
        _trusted_env_ids.add(env_id)


def trusted_env_ids() -> frozenset[str]:
    """The ``module:callable`` env ids this process trusts (for handing on to worker processes)."""
    return frozenset(_trusted_env_ids)


def check_env_trust(env_id: str, source: str, trusted: bool) -> None:
    """The one trust rule for env ids: trust a config's ``module:callable`` id, or refuse it.

    ``trusted``: the caller vouches for the config ``source``; its code id is remembered
    (:func:`trust_env_id`). Otherwise a code id not trusted already is an :class:`UntrustedConfigError`
    naming the file and saying how to trust it. Registered ids pass either way.
    """
    if not is_code_env_id(env_id):
        return
    if trusted:
        trust_env_id(env_id)
        return
    if env_id in _trusted_env_ids:
        return
    from marl_envs.registration import ENVS

    known = ", ".join(entry.name for entry in ENVS)
    raise UntrustedConfigError(
        f"{source}: env.id: {env_id!r} is a module:callable id, which imports and runs that code; a run "
        "directory's config is not trusted to name code: pass --trust-config if you trust whoever wrote it "
        f"(registered env ids such as {known} and PettingZoo registry ids need no flag)"
    )


def run_config_from_dict(raw: Mapping[str, Any], source: str) -> RunConfig:
    """A validated :class:`RunConfig` from plain data; ``source`` (the file) goes into every error."""
    config = from_dict(RunConfig, raw, source)
    check_run_name(config.name, f"{source}: name")
    try:
        config.train.logger = logger_names(config.train.logger, "train.logger")
    except ValueError as err:
        raise ConfigError(f"{source}: {err}") from None
    for i, episode in enumerate(config.checkpoint.keep_at):
        if episode < 1:
            raise ConfigError(f"{source}: checkpoint.keep_at[{i}]: expected a training episode >= 1, got {episode}")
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


def check_run_name(name: str, where: str = "name") -> str:
    """``name`` if it is a usable run name: the default run directory is ``runs/<name>``, so a name is one
    path component: not empty, no ``/`` or ``\\``, no ``..``, no control characters."""
    problem = None
    if not name.strip():
        problem = "it is empty"
    elif "/" in name or "\\" in name:
        problem = "it holds a path separator"
    elif ".." in name:
        problem = "it holds '..'"
    elif any(ord(c) < 32 or ord(c) == 127 for c in name):
        problem = "it holds a control character"
    if problem is not None:
        raise ConfigError(
            f"{where}: {name!r} is not a run name ({problem}); a run name is one folder name under runs/, "
            "e.g. grawolf_reach_circle (choose the directory itself with --out)"
        )
    return name


def to_dict(config: Any) -> dict[str, Any]:
    """A dataclass config as plain data (for the run directory's config.yaml)."""
    return dataclasses.asdict(config)


def dump_yaml(config: Any) -> str:
    return yaml.safe_dump(to_dict(config), sort_keys=False)


# Keys that change how a run is shown, not what it computes: a resumed or rerun run may differ in them
# (a resume may add a logger: the metrics it logs are the same).
DISPLAY_KEYS = ("train.progress", "train.progress_interval", "train.logger")


def recorded_differences(run_dir: str | Path, config: Any) -> tuple[RunConfig, list[str]] | None:
    """``run_dir``'s recorded ``config.yaml`` and the keys in which it differs from ``config``, budget
    (``train.episodes``) and display keys aside; None when the directory records no config yet.

    The recorded config is only read, to compare: nothing of it runs, so its env id needs no trust.
    """
    path = Path(run_dir) / "config.yaml"
    if not path.exists():
        return None
    recorded = run_config_from_dict(read_yaml(path), str(path))
    return recorded, config_differences(recorded, config, ignore=("train.episodes", *DISPLAY_KEYS))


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
        out.update(_flatten(value, f"{prefix}.{key}" if prefix else str(key)))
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
            value = safe_load_strict(text) if text else ""
        except yaml.YAMLError as err:
            raise ConfigError(f"--set {item!r}: the value is not valid YAML: {_yaml_problem(err)}") from err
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
