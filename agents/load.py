"""Load a trained run's policies and play them in a plain PettingZoo loop, without the trainer.

:func:`load` reads a run directory written by ``marl train`` (its ``config.yaml`` and a checkpoint) and
returns :class:`Policies`: one frozen :class:`AgentPolicy` per env agent, each with
``act(observation) -> action``::

    import agents

    policies = agents.load("runs/grawolf_reach_circle")     # the newest checkpoint
    env = policies.make_env()                                 # the run's env, with the run's kwargs
    observations, infos = env.reset(seed=0)
    policies.reset()                                          # at every env.reset()
    while env.agents:
        actions = {agent: policies[agent].act(observations[agent]) for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

The policies are the learners that ``marl evaluate`` plays, built the same way
(:func:`agents.evaluation.policy_config`, then :class:`agents.runner.Runner`), so with the same episode
seeds a plain loop takes exactly the actions ``marl evaluate`` takes, draw for draw, also for stochastic
policies (GraWoLF samples from its Gibbs policy): the learners' random generators are restored from the
checkpoint and continue from there, one episode after another.

Rules that keep a plain loop exact:

* Call :meth:`Policies.reset` at every ``env.reset()`` (a learner starts its episode there, as in the
  trainer). :func:`load` returns the policies already reset for the first episode.
* Envs with multi-step actions (the free kick's macro actions report ``infos[agent]["ready"]``): pass
  the agent's info, ``act(observation, infos[agent])``. A busy agent then repeats its last action (the env
  ignores it) without asking the learner, as the trainer does; without the info every call decides.
* Agents that share one learner draw from one generator: ask them in the order ``env.agents`` lists them.
* A **joint learner** (``joint: true``: one learner deciding for a team) gets a per-agent view: each
  member's ``act`` returns its slice of the team's joint action. The team decides at the first member's
  call of each env step (or, with infos, at the first ready member's), so ask the members in the
  config's order (``env.agents`` order). With infos, a busy member asked before a ready teammate holds
  the previous decision's slice where the trainer would hand it the new one: the env ignores a busy
  agent's action, so the play is the same, only that ignored value differs. A team that observes its
  members' observations concatenated (``joint_observation: concat``) needs every member's observation
  before it decides: its members' ``act`` raises a TypeError; use :meth:`Policies.act` (all agents at
  once) for it. The free kick's joint learner observes its first member only
  (``joint_observation: first``), so both forms work there.

:meth:`Policies.act` (``observations, infos -> actions``, every live agent at once) plays exactly as the
trainer does in every case. The policies never learn: :meth:`~agents.base.Learner.observe` is never
called.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.config import RunConfig
from agents.env_factory import make_env
from agents.evaluation import policy_config
from agents.runner import Runner

__all__ = ["AgentPolicy", "FunctionPolicy", "Policies", "load"]


class AgentPolicy:
    """The frozen policy of one env agent: its learner (or its team's joint learner), acting without
    exploration.

    Attributes:
        agent: the env agent it plays.
        learner_name: the learner of the run that acts for it (the run config's ``learners`` key).
        learner_type: that learner's type (``grawolf``, ``ddpg``, ``random``, ``scripted`` ...).
        joint: whether the learner decides for a team (then :meth:`act` returns this agent's slice).
    """

    def __init__(self, agent: str, slot: Any, team: _TeamView | None = None) -> None:
        self.agent = agent
        self._slot = slot
        self._team = team
        self.learner_name: str = slot.controller.name
        self.learner_type: str = slot.controller.entry.type
        self.joint: bool = bool(slot.joint)

    def act(self, observation: Any, info: Mapping[str, Any] | None = None) -> Any:
        """The action for ``observation`` (this agent's observation from the env).

        ``info`` (optional, ``infos[agent]`` of the same step) lets a busy agent (``info["ready"]`` false)
        repeat its last action without asking the learner, as the trainer does.
        """
        if info is not None and not isinstance(info, Mapping):
            raise TypeError(f"{self.agent}: info must be the agent's infos dict or None, got {type(info).__name__}")
        if self._team is not None:
            return self._team.act(self.agent, observation, info)
        slot = self._slot
        if not slot.open or _ready(info):
            slot.decide(observation, slot.learner.act(slot.id, observation, False))
        return slot.action

    def __call__(self, observation: Any) -> Any:
        """``policy(observation)``: the same as :meth:`act` without an info."""
        return self.act(observation)

    def __repr__(self) -> str:
        joint = ", joint" if self.joint else ""
        return f"AgentPolicy({self.agent!r}, learner {self.learner_name!r} ({self.learner_type}{joint}))"


class _TeamView:
    """One joint learner's team, seen one member at a time (see the module docstring)."""

    def __init__(self, slot: Any) -> None:
        self.slot = slot
        self.asked: set[str] = set()  # members asked since the step began
        self.decided = False  # whether the team decided in this step

    def reset(self) -> None:
        self.asked.clear()
        self.decided = False

    def act(self, member: str, observation: Any, info: Mapping[str, Any] | None) -> Any:
        slot = self.slot
        if not slot.first_obs:
            raise TypeError(
                f"{member} belongs to team {slot.id!r}, whose joint learner observes all its members' observations "
                "concatenated (joint_observation: concat): ask for the team's actions with "
                "Policies.act(observations, infos), which has them all"
            )
        if member in self.asked:  # a member asked twice: a new env step began
            self.asked.clear()
            self.decided = False
        self.asked.add(member)
        if member == slot.members[0]:
            slot.view({member: observation})  # the team decides on this member's observation
        elif slot.members[0] not in slot.last_obs:
            raise ValueError(
                f"team {slot.id!r} decides on {slot.members[0]!r}'s observation: ask {slot.members[0]!r} first "
                "(env.agents order)"
            )
        if not self.decided and (not slot.open or _ready(info)):
            view = slot.view({})  # the first member's latest observation
            slot.decide(view, slot.learner.act(slot.id, view, False))
            self.decided = True
        return slot.env_actions[member]


class FunctionPolicy:
    """A policy from a plain function ``observation -> action`` (a scripted policy, random actions),
    with the same ``act(observation, info=None)`` and ``reset()`` as :class:`AgentPolicy`.

    Args:
        agent: the env agent it plays.
        function: ``observation -> action``.
        label: how it is named in logs and title frames (e.g. ``"scripted block"``).
        reset: called by :meth:`reset` (default: ``function.reset`` where it has one).
    """

    def __init__(
        self, agent: str, function: Callable[[Any], Any], label: str, reset: Callable[[], None] | None = None
    ) -> None:
        if not callable(function):
            raise TypeError(f"{agent}: function must be callable (observation -> action), got {function!r}")
        self.agent = agent
        self.label = label
        self._function = function
        self._reset = reset if reset is not None else getattr(function, "reset", None)
        self._action: Any = None

    def reset(self) -> None:
        """Start an episode: forget the last action and reset the function's own memory."""
        self._action = None
        if self._reset is not None:
            self._reset()

    def act(self, observation: Any, info: Mapping[str, Any] | None = None) -> Any:
        """The function's action; a busy agent (``info["ready"]`` false) repeats its last one."""
        if self._action is None or _ready(info):
            self._action = self._function(observation)
        return self._action

    def __call__(self, observation: Any) -> Any:
        return self.act(observation)

    def __repr__(self) -> str:
        return f"FunctionPolicy({self.agent!r}, {self.label})"


class Policies(Mapping[str, AgentPolicy]):
    """A run's frozen policies: a read-only mapping from env agent to :class:`AgentPolicy`.

    Attributes:
        run_dir: the run directory they come from.
        checkpoint: the checkpoint file they were loaded from.
        episode: the training episode of that checkpoint (None where the file name says none).
        config: the run's config as it was played (every learner frozen, or ``random``).
    """

    def __init__(self, runner: Runner, run_dir: Path, checkpoint: Path) -> None:
        self._runner = runner
        self.run_dir = run_dir
        self.checkpoint = checkpoint
        self.episode = _checkpoint_episode(checkpoint)
        self.config: RunConfig = runner.config
        self._teams = [_TeamView(slot) for slot in runner.slots if slot.joint]
        team_of = {team.slot: team for team in self._teams}
        self._policies: dict[str, AgentPolicy] = {}
        for slot in runner.slots:
            for member in slot.members:
                self._policies[member] = AgentPolicy(member, slot, team_of.get(slot))
        # env.agents order, which is the order the loop asks them in.
        self._policies = {a: self._policies[a] for a in runner.env.possible_agents}
        self.reset()

    def __getitem__(self, agent: str) -> AgentPolicy:
        try:
            return self._policies[agent]
        except KeyError:
            raise KeyError(f"no agent {agent!r}; the run's env has {list(self._policies)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._policies)

    def __len__(self) -> int:
        return len(self._policies)

    @property
    def runner(self) -> Runner:
        """The :class:`~agents.runner.Runner` these policies act through: ``runner.play(seed, learn=False)``
        plays a whole episode with them, as the trainer's evaluations do (``marl rollout`` plays that way)."""
        return self._runner

    @property
    def env_id(self) -> str:
        """The env the run was trained in (``env.id`` of its config)."""
        return self.config.env.id

    def make_env(self, **kwargs: Any) -> Any:
        """A new instance of the run's env with the run's ``env.kwargs``; ``kwargs`` add to them or win
        (e.g. ``render_mode="rgb_array"``)."""
        return make_env(self.config.env.id, {**self.config.env.kwargs, **kwargs})

    def reset(self) -> None:
        """Start an episode: call this at every ``env.reset()`` (each learner starts its episode, as in
        the trainer; a team's view and a busy agent's held action are cleared)."""
        for slot in self._runner.slots:
            slot.reset()
        for team in self._teams:
            team.reset()
        for controller in self._runner.controllers:
            controller.learner.start_episode(controller.ids)

    def act(self, observations: Mapping[str, Any], infos: Mapping[str, Mapping[str, Any]] | None = None) -> dict:
        """Every live agent's action (the agents in ``observations``), as the trainer computes them: a
        learner decides for an agent (or a team) that is ready (``infos[agent]["ready"]``, always without
        ``infos``) and a busy one repeats its last action."""
        if not isinstance(observations, Mapping):
            raise TypeError(f"observations must be a dict agent -> observation, got {type(observations).__name__}")
        unknown = [a for a in observations if a not in self._policies]
        if unknown:
            raise ValueError(f"observations of {unknown}, which are not agents of the run's env {list(self)}")
        actions: dict[str, Any] = {}
        for slot in self._runner.slots:
            live = [m for m in slot.members if m in observations]
            if not live:
                continue
            ready = infos is None or any(_ready(infos.get(m)) for m in live)
            if not slot.open or ready:
                view = slot.view(observations)
                slot.decide(view, slot.learner.act(slot.id, view, False))
            for member in live:
                actions[member] = slot.env_actions[member] if slot.joint else slot.action
        for team in self._teams:  # a later per-agent call starts a fresh step
            team.reset()
        return actions

    def __repr__(self) -> str:
        return f"Policies({str(self.run_dir)!r}, episode {self.episode}, {list(self._policies.values())})"


def load(
    run_dir: str | Path,
    checkpoint: str | int | None = None,
    *,
    random: Sequence[str] = (),
    env: Any = None,
    trust_config: bool = False,
) -> Policies:
    """The frozen policies of a run directory written by ``marl train``, one per env agent.

    Args:
        run_dir: the run directory (its ``config.yaml`` and ``checkpoints/``).
        checkpoint: which checkpoint: None (the newest), a training episode (``3000``), or a checkpoint
            file.
        random: learners or agents of the run to replace by the uniform random policy (as
            ``marl evaluate --random``).
        env: the env the learners are built for (default: a new one from the run's config); only its
            spaces (and, for scripted learners, its geometry) are used, so any instance of the run's env
            will do.
        trust_config: let the run's ``config.yaml`` name code to run (a ``module:callable`` ``env.id``),
            as the CLI's ``--trust-config`` does. A run directory may come from anyone, so without it such
            a run is refused unless this process already trusts that id (it trained the run from a config
            it was given); registered env ids always load.

    Raises:
        FileNotFoundError: ``run_dir`` has no ``config.yaml``, or no such checkpoint.
        ValueError: a name in ``random`` is neither a learner nor an agent of the run.
        agents.config.UntrustedConfigError: the run's config names a ``module:callable`` env and
            ``trust_config`` is false (a ValueError too).
    """
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").is_file():
        raise FileNotFoundError(f"{run_dir} is not a run directory (written by marl train): it has no config.yaml")
    if isinstance(checkpoint, bool) or not (checkpoint is None or isinstance(checkpoint, str | int | Path)):
        raise TypeError(f"checkpoint must be None, an episode number or a file path, got {checkpoint!r}")
    if isinstance(random, str):
        raise TypeError(f"random must be a list of learner or agent names, got the string {random!r}")
    config, path = policy_config(
        run_dir, None if checkpoint is None else str(checkpoint), random=random, trust_config=trust_config
    )
    return Policies(Runner(config, env=env, base_dir=run_dir), run_dir, path)


def _ready(info: Mapping[str, Any] | None) -> bool:
    return True if info is None else bool(info.get("ready", True))


def _checkpoint_episode(path: Path) -> int | None:
    stem = path.stem  # ep_00000060
    return int(stem[3:]) if stem.startswith("ep_") and stem[3:].isdigit() else None
