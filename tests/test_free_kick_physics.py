"""The free kick's speed paths play the same episodes as the plain physics they stand for.

Two shortcuts keep ``Pitch.simulate`` fast: physics steps in which nothing moves are skipped, and the
solid-body projections run only for the robot pairs, posts and edges that can meet within the step.
A reference pitch without either must give bit-identical episodes. So must pymunk's public API, which
``marl_envs.core.pymunk_fast`` falls back to when pymunk's internals move.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from marl_envs import free_kick_v0
from marl_envs.core import pymunk_fast
from marl_envs.free_kick.physics import Pitch
from marl_envs.free_kick.roles import ATTACKERS, DEFENDER, KEEPER, ROBOTS
from marl_envs.free_kick.scripted import policy

ROOT = Path(__file__).resolve().parents[1]
# The module, not the `env` function that the package exports under the same name.
free_kick_env = importlib.import_module("marl_envs.free_kick.env")


class ReferencePitch(Pitch):
    """The physics without the shortcuts: every physics step runs, every projection is checked."""

    skip_idle_steps = False

    def plan_projections(self, horizon: float) -> None:
        robots = self.robots
        shares = (
            ("attacker_0", "attacker_1", 0.5),
            ("attacker_0", DEFENDER, 1.0),
            ("attacker_1", DEFENDER, 1.0),
            ("attacker_0", KEEPER, 1.0),
            ("attacker_1", KEEPER, 1.0),
            (DEFENDER, KEEPER, 1.0),
        )
        self._pairs = [(robots[a].raw, robots[b].raw, share) for a, b, share in shares]
        self._edges = [robots[name].raw for name in (*ATTACKERS, DEFENDER)]
        field = self.settings.field
        self._posts = [
            (robots[name].raw, px, py)
            for name in (*ATTACKERS, DEFENDER)
            for px, py in (field.left_post, field.right_post)
        ]
        self._projections = True


def play(episodes: int, scripted: bool, **kwargs) -> str:
    """A digest of ``episodes`` episodes: every observation, reward, info and the episode records."""
    env = free_kick_v0.parallel_env(**kwargs)
    digest = hashlib.sha256()
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode)
        rng = np.random.default_rng(episode)
        players = {agent: policy("pass", episode, agent=agent, env=env) for agent in ATTACKERS} if scripted else None
        while env.agents:
            if players is None:
                space = env.action_space(ATTACKERS[0])
                actions = {agent: rng.uniform(space.low, space.high).astype(np.float32) for agent in env.agents}
            else:
                actions = {agent: np.asarray(players[agent](obs[agent]), dtype=np.float32) for agent in env.agents}
            obs, rewards, terminations, truncations, infos = env.step(actions)
            digest.update(repr((sorted((a, o.tobytes()) for a, o in obs.items()), sorted(rewards.items()))).encode())
            digest.update(
                repr((sorted(terminations.items()), sorted(truncations.items()), sorted(infos.items()))).encode()
            )
        record = env.episode_record()
        digest.update(repr((record.states, record.kicks, record.outcome)).encode())
    return digest.hexdigest()


@pytest.mark.parametrize(
    ("scripted", "kwargs"),
    [(False, {}), (False, {"reward_mode": "team", "walk_speed": (0.6, 0.5, 2.0)}), (True, {})],
    ids=["random", "random-fast-walkers", "scripted-pass"],
)
def test_reference_physics_plays_the_same_episodes(monkeypatch, scripted, kwargs):
    fast = play(40, scripted, **kwargs)
    monkeypatch.setattr(free_kick_env, "Pitch", ReferencePitch)
    assert play(40, scripted, **kwargs) == fast


def test_reference_physics_would_see_a_missed_projection(monkeypatch):
    # The comparison above can fail: a pitch that never projects lets robots overlap and plays other episodes.
    class NoProjections(Pitch):
        def plan_projections(self, horizon: float) -> None:
            self._pairs, self._edges, self._posts, self._projections = [], [], [], False

    fast = play(40, False, walk_speed=(0.6, 0.5, 2.0))
    monkeypatch.setattr(free_kick_env, "Pitch", NoProjections)
    assert play(40, False, walk_speed=(0.6, 0.5, 2.0)) != fast


_DIGEST = textwrap.dedent(
    """
    import hashlib, numpy as np
    from marl_envs import free_kick_v0, reach_circle_v0
    from marl_envs.core import pymunk_fast
    from test_env_copies import sampled_actions  # the tests' one random-action helper

    digest = hashlib.sha256()
    for make in (free_kick_v0.parallel_env, reach_circle_v0.parallel_env):
        env = make()
        for episode in range(15):
            obs, _ = env.reset(seed=episode)
            rng = np.random.default_rng(episode)
            while env.agents:
                actions = sampled_actions(env, rng)
                obs, rewards, *_ = env.step(actions)
                step = (sorted((a, o.tobytes()) for a, o in obs.items()), sorted(rewards.items()))
                digest.update(repr(step).encode())
    print(pymunk_fast.is_fast(), digest.hexdigest())
    """
)


def test_pymunk_public_api_fallback_plays_the_same_episodes():
    runs = {}
    for fallback in ("0", "1"):
        env = {
            **os.environ,
            "MARL_ENVS_PYMUNK_FALLBACK": fallback,
            "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")]),
        }
        result = subprocess.run(
            [sys.executable, "-c", _DIGEST], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
        )
        assert result.returncode == 0, result.stderr[-2000:]
        runs[fallback] = result.stdout.split()
    assert runs["0"][0] == str(pymunk_fast.is_fast()) and runs["1"][0] == "False"
    assert runs["0"][1] == runs["1"][1]


def test_robot_names_cover_the_state_layout():
    # The flat State tuple's layout (four poses, then the ball) is what every module slices.
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    assert len(env.state()) == 3 * len(ROBOTS) + 4
