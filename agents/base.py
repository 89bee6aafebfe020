"""The learner protocol: what every learner gives the :class:`~agents.trainer.Trainer`, and what it gets back.

The trainer owns the env loop; a learner owns its maths. The two meet in five calls, in this order for
each episode (one learner may act for several agents, so every per-agent call names the agent)::

    learner.start_episode(agents)                  # the ids it will act for in this episode
    loop over env steps:
        action = learner.act(agent, obs, explore)  # only for its agents that decide now ("ready")
        ... env.step ...
        learner.observe(transition)                # each transition that closed on this step
        stats = learner.end_step()                 # once per env step (per-step updates)
    stats = learner.end_episode()                  # once per episode (per-episode updates)

**Semi-Markov transitions.** A :class:`Transition` runs from one decision of an agent to its next one
(``infos[agent]["ready"]`` where the env has it, every step otherwise), or to the end of the episode. The
trainer discounts inside it with the learner's own :attr:`Learner.gamma`: the reward of the ``j``-th step
it covers is weighted by ``gamma ** tau_j``, ``tau_j`` the time from the decision to that step's start (or
to its end, where the run's config says ``reward_at: end``; see ``docs/training.md``), so a learner
bootstraps with ``reward + gamma ** elapsed * V(next_obs)``. Time is counted in the learner's
:attr:`Learner.time_unit`: ``"seconds"`` (``infos[agent]["dt"]``, e.g. 0.8 per second on the circle
task), ``"steps"`` (one per env step), or ``"auto"`` (seconds where the env reports ``dt``, steps
otherwise).

**Acting without learning.** ``act(..., explore=False)`` asks for the learned policy without any
training-time exploration noise; a stochastic policy (GraWoLF's Gibbs policy) still samples from itself.
Evaluations and frozen opponents call ``act`` (with ``explore=False``, also inside a training
episode) and never ``observe``, so ``act`` must not rely on ``observe`` having been called, and the
update hooks are not called for a frozen learner.

**Joint learners.** A learner mapped to a team (``joint: true`` in the config) acts for the team id
alone: ``act(team, joint_obs, explore)`` returns the joint action (for ``Box`` members their actions
concatenated, in the order the config lists the members), and it receives one transition per team
decision, the team deciding whenever any member is ready. ``LearnerSpec`` gives it the joint spaces.

**State.** :meth:`Learner.state_dict` returns the learner's *full* state, RNG included (numpy
``Generator.bit_generator.state``, ``torch.Generator.get_state()``), as a tree of ``dict`` (str or int
keys), ``list``, ``tuple``, ``str``, ``int``, ``float``, ``bool``, ``None``, numpy arrays and torch
tensors. :mod:`agents.checkpoint` stores such trees without pickle, so loading a checkpoint into a fresh
learner built from the same config and calling the same methods gives bit-identical results: resume is
exact. Anything else in the tree (a custom object) is an error at save time.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from gymnasium import spaces

TimeUnit = Literal["seconds", "steps", "auto"]
TIME_UNITS: tuple[str, ...] = ("seconds", "steps", "auto")

# What the update hooks return: named scalars the trainer logs (prefixed with the learner's name).
Stats = dict[str, float]


@dataclass(slots=True)
class Transition:
    """One semi-Markov step of one agent (or team): from a decision to the next decision or the end.

    Treat it as read-only (it is not frozen only because frozen dataclasses are five times slower to
    build, and the trainer builds one per agent per step). ``obs`` and ``next_obs`` are the env's own
    objects, valid until the next env step: a learner that keeps them (a replay buffer) copies them.

    ``reward`` is already discounted inside the transition (see the module docstring) and ``elapsed`` is
    its duration in the learner's time unit, so the one-step target is
    ``reward + gamma ** elapsed * V(next_obs)`` when not ``terminated``. ``truncated`` (time limit, or the
    agent left the env without terminating) means: bootstrap, but the episode goes no further.
    """

    agent: str  # the env agent id, or the team id for a joint learner
    obs: Any  # observation at the decision (np.ndarray for Box spaces, int for Discrete)
    action: Any  # the action taken at the decision (int, or np.ndarray for Box)
    reward: float  # discounted sum of the rewards of the steps the transition covered
    next_obs: Any  # observation at the next decision, or the last one of the episode
    elapsed: float  # duration, in the learner's time unit (> 0)
    terminated: bool  # the episode ended in a terminal state: no bootstrap
    truncated: bool  # the episode was cut off: bootstrap from next_obs
    time: float = 0.0  # time from the episode's start to the decision, same unit
    info: Mapping[str, Any] = field(default_factory=dict)  # infos[agent] of the step that closed it

    @property
    def done(self) -> bool:
        """True when the episode ended with this transition (either way)."""
        return self.terminated or self.truncated


@dataclass(frozen=True)
class LearnerSpec:
    """What a learner is built for: its agents, their spaces, and its own seed.

    Every learner module registered in :mod:`agents.registry` exposes ``Config`` (a dataclass of its
    hyperparameters, validated by :mod:`agents.config`) and ``build(spec, config) -> Learner``.
    """

    name: str  # the learner's name in the run config (prefix of its logged stats)
    agents: tuple[str, ...]  # the ids act() is called with: env agents, or (team id,) for a joint learner
    observation_space: spaces.Space  # the space of every obs act() receives (all agents share it)
    action_space: spaces.Space  # the space of the actions act() returns
    seed: np.random.SeedSequence  # the learner's own seed; derive every RNG from it
    joint_members: tuple[str, ...] = ()  # for a joint learner: the env agents of its team, in order
    env: Any = None  # the env it plays in, for learners that act by the env's own rules (``scripted``)


class Learner(abc.ABC):
    """Base class of every learner; subclasses implement the four abstract methods.

    Attributes the trainer reads:
        gamma: discount factor per unit of :attr:`time_unit` (a float in [0, 1]).
        time_unit: ``"seconds"``, ``"steps"`` or ``"auto"`` (seconds where the env reports ``dt``).
    """

    gamma: float = 1.0
    time_unit: TimeUnit = "auto"

    @abc.abstractmethod
    def act(self, agent: str, obs: Any, explore: bool = True) -> Any:
        """The action for ``agent`` (one of its ``LearnerSpec.agents``) at observation ``obs``.

        Called only when the agent decides. ``explore=False``: no training-time exploration noise.
        """

    @abc.abstractmethod
    def observe(self, transition: Transition) -> Stats:
        """Receive one closed transition of one of this learner's agents; on-line learners update here."""

    def start_episode(self, agents: Sequence[str]) -> None:  # noqa: B027 (optional hook, no-op by default)
        """A new episode begins for these of the learner's agents (reset traces, per-episode memory)."""

    def end_step(self) -> Stats:
        """Called once after every env step of a training episode, after that step's ``observe`` calls."""
        return {}

    def end_episode(self) -> Stats:
        """Called once at the end of every training episode, after its last ``observe`` calls."""
        return {}

    @abc.abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """The learner's full state (weights, optimiser, buffers, counters, RNG state) as a plain tree."""

    @abc.abstractmethod
    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a state returned by :meth:`state_dict` of a learner built from the same config."""


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """A numpy Generator's state as a plain dict (for :meth:`Learner.state_dict`)."""
    return dict(rng.bit_generator.state)


def restore_generator(rng: np.random.Generator, state: Mapping[str, Any]) -> None:
    """Put ``rng`` back into a state from :func:`generator_state` (same bit generator type)."""
    expected = rng.bit_generator.state["bit_generator"]
    if state.get("bit_generator") != expected:
        raise ValueError(f"RNG state is for bit generator {state.get('bit_generator')!r}, expected {expected!r}")
    rng.bit_generator.state = dict(state)
