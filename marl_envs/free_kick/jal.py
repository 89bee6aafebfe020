"""``FreeKickJAL-v0``: the free kick as one single-agent Gymnasium env over the joint action."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from marl_envs.core import validation
from marl_envs.free_kick.env import FreeKickEnv
from marl_envs.free_kick.roles import ATTACKER_0, ATTACKER_1, ATTACKERS


class FreeKickJALEnv(gymnasium.Env):
    """## Description

    The joint-action learner's view of :class:`~marl_envs.free_kick.env.FreeKickEnv`: one agent
    controls both attackers with a 10-value action and receives the team reward (eq. 16). It wraps
    the same simulation (a ``FreeKickEnv`` built with ``reward_mode="team"``), so everything on that
    page (field, physics, macro actions, defenders, outcomes) holds here.

    ## Action Space

    ``Box(10,)``, float32: attacker_0's five values (walk selector, kick selector, forward, sideways,
    turn) followed by attacker_1's, with the bounds of the ParallelEnv (``[0, 1]`` for the selectors,
    ``[-1, 1]`` for the walk arguments). The half of a busy attacker is ignored.

    ## Observation Space

    ``Box(18,)``, float32: attacker_0's observation of the ParallelEnv (own pose, teammate pose, ball
    position and velocity, defender position, goalkeeper y, five time bits).

    ## Rewards

    The team decides at t = 0 and at every time step after either attacker's macro action ends. Time
    steps in which both attackers are busy (both kicking) are simulated inside one ``step()``, whose
    reward is the discounted sum ``sum_k gamma^k R_{t+k}`` of the team rewards of the steps it
    covered, and ``info["duration"]`` their number. A learner bootstraps with ``gamma ** duration``.

    ## Starting State

    As the ParallelEnv's (``reset(seed=..., options=...)`` is passed through).

    ## Episode End

    As the ParallelEnv's: termination on a goal, a defending robot's touch or the ball leaving the
    half; truncation after ``max_steps`` (20) time steps. ``info["outcome"]`` names the reason.

    ``info`` also holds ``duration``, ``ready`` (which attackers the next action drives),
    ``reward_terms`` (the team terms of each covered step, summed undiscounted), ``time`` and ``step``.

    ## Arguments

    | Argument      | Default | Meaning                                                          |
    |---------------|---------|------------------------------------------------------------------|
    | `gamma`       | 0.9     | discount per time step for the reward of a multi-step ``step()`` |
    | `render_mode` | None    | None, "rgb_array" or "human"                                     |
    | `**kwargs`    |         | any keyword argument of ``free_kick_v0`` except ``reward_mode``   |

    ```python
    import gymnasium, marl_envs
    env = gymnasium.make("marl_envs/FreeKickJAL-v0", gamma=0.9)
    ```

    ## Version History

    * v0: initial release.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": FreeKickEnv.metadata["render_fps"]}

    def __init__(self, gamma: float = 0.9, render_mode: str | None = None, **kwargs: Any) -> None:
        if "reward_mode" in kwargs:
            raise ValueError(
                f"FreeKickJAL-v0 always uses the team reward; got reward_mode={kwargs['reward_mode']!r} "
                "(use free_kick_v0 for individual rewards)"
            )
        self.gamma = validation.check_number("gamma", gamma)
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma!r}")
        self.sim = FreeKickEnv(reward_mode="team", render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        half = self.sim.action_space(ATTACKER_0)
        self.action_space = spaces.Box(
            np.concatenate([half.low, half.low]), np.concatenate([half.high, half.high]), dtype=np.float32
        )
        self.observation_space = self.sim.observation_space(ATTACKER_0)
        self._half_space = half
        self._actions: dict[str, np.ndarray] = {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        observations, infos = self.sim.reset(seed=seed, options=options)
        self._ready = {agent: infos[agent]["ready"] for agent in ATTACKERS}
        info = {"duration": 0, "ready": dict(self._ready), "outcome": None, "time": 0.0, "step": 0}
        return observations[ATTACKER_0], info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self.sim.agents:
            raise ValueError(
                "FreeKickJAL-v0: step() called with no episode running: call reset() first "
                "(before the first episode, or after the last one ended)"
            )
        joint = validation.box_action("joint action", action, self.action_space)
        actions = {ATTACKER_0: joint[:5].astype(np.float32), ATTACKER_1: joint[5:].astype(np.float32)}
        total, discount, duration = 0.0, 1.0, 0
        terms: dict[str, float] = {}
        while True:
            observations, rewards, terminations, truncations, infos = self.sim.step(actions)
            total += discount * rewards[ATTACKER_0]
            discount *= self.gamma
            duration += 1
            info0 = infos[ATTACKER_0]
            for name, value in info0["reward_terms"].items():
                terms[name] = terms.get(name, 0.0) + value
            terminated, truncated = terminations[ATTACKER_0], truncations[ATTACKER_0]
            ready = {agent: infos[agent]["ready"] for agent in ATTACKERS}
            if terminated or truncated or any(ready.values()):
                break
        self._ready = ready
        info = {
            "duration": duration,
            "ready": ready,
            "outcome": info0["outcome"],
            "reward_terms": terms,
            "time": info0["time"],
            "step": info0["step"],
        }
        return observations[ATTACKER_0], float(total), bool(terminated), bool(truncated), info

    def render(self) -> np.ndarray | None:
        return self.sim.render()

    def close(self) -> None:
        self.sim.close()
