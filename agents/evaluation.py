"""Evaluations: fixed policies over N episodes, and challengers (a policy's worst case).

- :func:`evaluate`: every learner frozen (loaded from a checkpoint, or ``random``), ``episodes``
  episodes with exploration off, episode ``k`` reset with ``seed + k``; the mean and standard deviation
  of each agent's discounted and undiscounted return, the mean length, and the outcome counts where the
  env reports ``infos[agent]["outcome"]``.
- :func:`challenge`: freeze some learners at a checkpoint, train fresh copies of the others (same type
  and hyperparameters, a new seed) against them for ``episodes`` episodes through the ordinary
  :class:`~agents.trainer.Trainer`, then :func:`evaluate` the pair: the frozen side's worst case
  (Littman's challengers, as the GraWoLF paper uses them).
- ``validate`` (the free-kick's periodic greedy evaluation with its success criterion) belongs to the
  DDPG issue; it is :func:`agents.trainer.evaluate_runner` on the training runner every ``eval.every``
  episodes plus the success rule, and goes in this module next to these two.

Policies come from a run directory (its ``config.yaml`` and a checkpoint) through :func:`policy_config`,
which rewrites the run's config: each learner is frozen at the checkpoint, replaced by ``random``, or left
fresh to be trained (a challenger).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.checkpoint import RunLock
from agents.config import LearnerEntry, RunConfig, load_run_dir_config, recorded_differences
from agents.random_learner import Config as RandomConfig
from agents.run_dir import checkpoint_at, latest_checkpoint
from agents.runner import Runner, evaluate_runner
from agents.trainer import Trainer


def resolve_checkpoint(run_dir: str | Path, checkpoint: str | int | None = None) -> Path:
    """A checkpoint of a run: None (the newest), an episode number, or a file path."""
    run_dir = Path(run_dir)
    if checkpoint is None:
        newest = latest_checkpoint(run_dir)
        if newest is None:
            raise FileNotFoundError(f"run directory {run_dir} has no checkpoints")
        return newest
    if isinstance(checkpoint, int) or str(checkpoint).isdigit():
        return checkpoint_at(run_dir, int(checkpoint))
    path = Path(checkpoint)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    return path


def learner_names(config: RunConfig, names: Sequence[str]) -> list[str]:
    """Learner names for ``names`` given as learner names or as agent names (e.g. ``attacker``)."""
    out = []
    for name in names:
        if name in config.learners:
            out.append(name)
            continue
        owners = [learner for learner, entry in config.learners.items() if name in entry.agents]
        if not owners:
            raise ValueError(
                f"{name!r} is neither a learner ({sorted(config.learners)}) nor an agent of one "
                f"({sorted(a for e in config.learners.values() for a in e.agents)})"
            )
        out.append(owners[0])
    return out


def policy_config(
    run_dir: str | Path,
    checkpoint: str | int | None = None,
    random: Sequence[str] = (),
    fresh: Sequence[str] = (),
    scripted: Mapping[str, str] | None = None,
    *,
    trust_config: bool = False,
) -> tuple[RunConfig, Path]:
    """The run's config with every learner frozen at ``checkpoint``, except ``random``, ``fresh`` and
    ``scripted`` ones (``{learner or agent: scripted policy name}``, played by the env's scripted policy).

    The run's ``config.yaml`` is read with :func:`agents.config.load_run_dir_config`: a
    ``module:callable`` env id in it is refused unless ``trust_config`` (``--trust-config``) or this
    process trusts that id. Returns the config and the checkpoint file used.
    """
    run_dir = Path(run_dir)
    config = load_run_dir_config(run_dir, trust_config=trust_config)
    path = resolve_checkpoint(run_dir, checkpoint).resolve()
    random_names = set(learner_names(config, random))
    fresh_names = set(learner_names(config, fresh))
    scripted_policy = {}
    for who, policy in (scripted or {}).items():
        for name in learner_names(config, [who]):
            scripted_policy[name] = policy
    for kind, names in (("random", random_names), ("challengers", fresh_names)):
        both = names & set(scripted_policy)
        if both:
            raise ValueError(f"learners {sorted(both)} cannot be both scripted and {kind}")
    both = random_names & fresh_names
    if both:
        raise ValueError(f"learners {sorted(both)} cannot be both random and challengers")
    for name, entry in config.learners.items():
        if name in scripted_policy:
            config.learners[name] = scripted_like(entry, scripted_policy[name])
        elif name in random_names:
            config.learners[name] = _played_by(entry, "random", random_like(entry.config))
        elif name in fresh_names:
            # A fresh copy draws from the challenge's seed, not from a seed of the run it copies.
            entry.frozen, entry.init, entry.seed = False, None, None
        else:
            entry.frozen, entry.init = True, f"{path}#{name}"
    return config, path


def scripted_like(entry: LearnerEntry, policy: str) -> LearnerEntry:
    """``entry``'s agents played by the env's scripted ``policy`` (frozen), their returns discounted as
    ``entry``'s were."""
    from agents.scripted_learner import Config as ScriptedConfig

    config = ScriptedConfig(
        policy=policy,
        gamma=float(getattr(entry.config, "gamma", 1.0)),
        time_unit=getattr(entry.config, "time_unit", "auto"),
    )
    return _played_by(entry, "scripted", config)


def _played_by(entry: LearnerEntry, kind: str, config: Any) -> LearnerEntry:
    """A frozen learner of type ``kind`` for ``entry``'s agents, mapped to them as ``entry`` was."""
    return LearnerEntry(
        type=kind,
        agents=list(entry.agents),
        joint=entry.joint,
        joint_observation=entry.joint_observation,
        team_reward=entry.team_reward,
        frozen=True,
        config=config,
    )


def random_like(learner_config: Any) -> RandomConfig:
    """A random learner's config that discounts returns like ``learner_config`` (its gamma and time unit)."""
    return RandomConfig(
        gamma=float(getattr(learner_config, "gamma", 1.0)), time_unit=getattr(learner_config, "time_unit", "auto")
    )


def evaluate(config: RunConfig, episodes: int, seed: int, explore: bool = False) -> dict[str, Any]:
    """``episodes`` episodes of the config's (frozen) policies, episode k reset with ``seed + k``."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    config = copy.deepcopy(config)
    for entry in config.learners.values():
        entry.frozen = True
    return evaluate_runner(Runner(config), episodes, seed, explore=explore)


def challenge(
    config: RunConfig,
    episodes: int,
    eval_episodes: int,
    eval_seed: int,
    run_dir: str | Path | None = None,
    progress: bool | None = False,
    lock: RunLock | None = None,
) -> dict[str, Any]:
    """Train the config's non-frozen learners (the challengers) for ``episodes``, then evaluate the pair.

    ``run_dir`` (optional) keeps the challenger's training run (metrics, checkpoints, resumable) and
    gets the evaluation as ``challenge.json`` from the caller; ``lock``, a held :class:`RunLock` of it,
    lets the caller keep the directory locked until that file is written too. An existing ``run_dir``
    is resumed only if it holds this very challenge (up to ``episodes``); another config is refused with
    the keys that differ, never evaluated as if it were this one.
    """
    challengers = [name for name, entry in config.learners.items() if not entry.frozen]
    if not challengers:
        raise ValueError("a challenge needs at least one learner that is not frozen (the challenger)")
    if not any(entry.frozen for entry in config.learners.values()):
        raise ValueError("a challenge needs at least one frozen learner (the policy being challenged)")
    config = copy.deepcopy(config)
    config.train.episodes = episodes
    config.eval.every = 0
    recorded = None if run_dir is None else recorded_differences(run_dir, config)
    if recorded is not None:
        changed = recorded[1]
        if changed:
            raise ValueError(
                f"{run_dir} holds another challenge (its config differs in {', '.join(changed)}); choose another "
                "--out, or remove that directory"
            )
        # It is the caller's config (env id included), which the caller trusts.
        trainer = Trainer.resume(run_dir, episodes=episodes, progress=progress, lock=lock, trust_config=True)
    else:
        trainer = Trainer(config, run_dir, progress=progress, lock=lock)
    result = trainer.run()
    if result.interrupted:
        raise KeyboardInterrupt
    summary = evaluate_runner(trainer.runner, eval_episodes, eval_seed)
    summary["challengers"] = challengers
    summary["challenger_episodes"] = episodes
    return summary
