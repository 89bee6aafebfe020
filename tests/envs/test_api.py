"""PettingZoo's own API checks, one suite over every registered env.

Each env's own test file checks what is particular to it; what every env owes PettingZoo (the parallel
and AEC APIs, seeding, rendering where it renders) is checked here, so a newly registered env is checked
without anyone writing a test for it. ``VARIANTS`` adds keyword sets whose code paths differ.
"""

from __future__ import annotations

import types

import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test

from marl_envs import ENVS
from marl_envs.registration import load_entry_point

# Keyword sets beyond the defaults that take other code paths, per env name.
VARIANTS = {
    "reach_circle": [{"continuous_actions": True}, {"obs_mode": "global"}],
    "free_kick": [{"reward_mode": "team"}],
}
# max_cycles_test plays random actions and needs its episodes to last max_cycles steps: the free kick's
# random kicks end most of them within a few steps, so it runs with a nearly dead kick and the defender
# out of reach (the limit's semantics do not depend on either).
LONG_EPISODES = {"free_kick": {"kick_speed": 0.01, "defender_distance": 2.0}}
CASES = [(entry, kwargs) for entry in ENVS for kwargs in [{}, *VARIANTS.get(entry.name, [])]]


def _case_id(case: tuple) -> str:
    entry, kwargs = case
    return entry.name + "".join(f"-{key}={value}" for key, value in kwargs.items())


@pytest.fixture(params=CASES, ids=[_case_id(case) for case in CASES])
def case(request):
    return request.param


def test_parallel_api(case):
    entry, kwargs = case
    parallel_api_test(load_entry_point(entry.parallel_env)(**kwargs), num_cycles=300)


def test_aec_api(case):
    entry, kwargs = case
    api_test(load_entry_point(entry.aec_env)(**kwargs), num_cycles=300)


@pytest.mark.parametrize("entry", ENVS, ids=lambda entry: entry.name)
def test_seeding(entry):
    parallel_seed_test(load_entry_point(entry.parallel_env))


@pytest.mark.parametrize("entry", ENVS, ids=lambda entry: entry.name)
def test_max_cycles(entry):
    make = load_entry_point(entry.parallel_env)
    if not _takes(entry, "max_cycles"):
        pytest.skip(f"{entry.name} has no step limit (max_cycles)")
    extra = LONG_EPISODES.get(entry.name, {})
    aec = load_entry_point(entry.aec_env)
    module = types.SimpleNamespace(
        parallel_env=lambda **kwargs: make(**extra, **kwargs), env=lambda **kwargs: aec(**extra, **kwargs)
    )
    max_cycles_test(module)


@pytest.mark.parametrize("entry", ENVS, ids=lambda entry: entry.name)
def test_rendering_headless(entry, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    aec = load_entry_point(entry.aec_env)
    modes = aec().metadata.get("render_modes", [])
    if not modes:
        pytest.skip(f"{entry.name} does not render")
    # The human window plays in real time at render_fps; a high rate keeps the test fast.
    fast = {"render_fps": 250} if _takes(entry, "render_fps") else {}
    render_test(lambda render_mode=None: aec(render_mode=render_mode, **fast))


def _takes(entry, argument: str) -> bool:
    """Whether the env's class takes keyword ``argument``."""
    import inspect

    env = load_entry_point(entry.parallel_env)()
    return argument in inspect.signature(type(env).__init__).parameters
