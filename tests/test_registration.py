"""marl_envs.registration: every declared entry point resolves and builds, and importing registers them all."""

import importlib
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import pettingzoo
import pytest
from pettingzoo import AECEnv, ParallelEnv

import marl_envs
from marl_envs.registration import ENVS, EnvEntry, GymnasiumView, PlotHook, find_env, load_entry_point, register_all

ROOT = Path(__file__).resolve().parents[1]
VIEWS = [view for entry in ENVS for view in entry.gymnasium_views]


def _ids(entry: EnvEntry) -> str:
    return entry.name


@pytest.mark.parametrize("entry", ENVS, ids=_ids)
def test_the_parallel_entry_point_builds_the_env_and_agrees_with_the_versioned_module(entry):
    make = load_entry_point(entry.parallel_env)
    # Configs build a registered env through entry.module's parallel_env (agents.env_factory): the same one.
    assert make is importlib.import_module(entry.module).parallel_env
    env = make()
    assert isinstance(env, ParallelEnv)
    observations, _ = env.reset(seed=0)
    assert set(observations) == set(env.possible_agents)
    env.step({agent: env.action_space(agent).sample() for agent in env.agents})
    env.close()


@pytest.mark.parametrize("entry", ENVS, ids=_ids)
def test_the_aec_entry_point_builds_the_aec_form(entry):
    env = load_entry_point(entry.aec_env)()
    assert isinstance(env, AECEnv)
    env.reset(seed=0)
    agent = env.agent_selection
    env.step(env.action_space(agent).sample())
    env.close()


@pytest.mark.parametrize("entry", ENVS, ids=_ids)
def test_pettingzoo_makes_every_registered_env_in_both_forms(entry):
    assert pettingzoo.parallel_registry[entry.id].entry_point == entry.parallel_env
    assert pettingzoo.aec_registry[entry.id].entry_point == entry.aec_env
    parallel = pettingzoo.make("parallel", entry.id)
    aec = pettingzoo.make("aec", entry.id)
    assert parallel.possible_agents == aec.possible_agents
    parallel.close()
    aec.close()


@pytest.mark.parametrize("entry", ENVS, ids=_ids)
def test_the_scripted_players_and_the_plot_hook_resolve(entry):
    env = load_entry_point(entry.parallel_env)(**(dict(entry.plot.env_kwargs) if entry.plot else {}))
    observations, _ = env.reset(seed=0)
    if entry.scripted is not None:
        module = importlib.import_module(entry.scripted)
        assert module.POLICIES and callable(module.policy)
    if entry.scripted_team is not None:
        team = load_entry_point(entry.scripted_team)(env)
        agent = env.possible_agents[0]
        assert env.action_space(agent).contains(team.act(observations[agent]))
    if entry.plot is not None:
        assert callable(load_entry_point(entry.plot.entry_point))
    env.close()


@pytest.mark.parametrize("entry", ENVS, ids=_ids)
def test_find_env_takes_the_name_the_id_and_the_module(entry):
    for name in (entry.name, entry.id, entry.module, entry.module.rsplit(".", 1)[-1]):
        assert find_env(name) is entry
    with pytest.raises(ValueError, match="unknown env 'nope'; registered envs: reach_circle"):
        find_env("nope")


@pytest.mark.parametrize("view", VIEWS, ids=lambda view: view.id)
def test_gymnasium_makes_every_declared_view(view):
    assert gymnasium.spec(view.id).entry_point == view.entry_point
    env = gymnasium.make(view.id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()


def test_the_free_kick_declares_its_view_scripted_team_and_plot():
    entry = find_env("free_kick")
    assert entry.gymnasium_ids == ("marl_envs/FreeKickJAL-v0",)
    assert load_entry_point(entry.gymnasium_views[0].entry_point) is marl_envs.free_kick_v0.FreeKickJALEnv
    assert entry.plot.env_kwargs == {"trace_hz": 10}
    with pytest.raises(TypeError):
        entry.plot.env_kwargs["trace_hz"] = 50  # read-only: the entry is shared by every caller


@pytest.mark.parametrize("module", ["reach_circle_v0", "free_kick_v0", "matrix_game_v0"])
def test_the_versioned_modules_only_re_export(module):
    shim = importlib.import_module(f"marl_envs.{module}")
    for name in shim.__all__:
        value = getattr(shim, name)
        where = getattr(value, "__module__", None)
        if where is not None:  # classes and functions say where they are defined: elsewhere
            assert where != shim.__name__, f"{module}.{name} is defined in the shim"


def test_register_all_is_idempotent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Gymnasium warns when an id is registered again
        register_all()
        register_all()


def test_importing_marl_envs_registers_everything_in_a_fresh_process():
    ids = [entry.id for entry in ENVS]
    views = [view.id for view in VIEWS]
    code = (
        "import gymnasium, pettingzoo, marl_envs\n"
        f"assert all(i in pettingzoo.parallel_registry and i in pettingzoo.aec_registry for i in {ids!r})\n"
        f"assert all(v in gymnasium.registry for v in {views!r})\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_entry_points_that_are_not_module_callable_are_refused():
    with pytest.raises(ValueError, match=r"parallel_env: expected 'module:callable'.*got 'nowhere'"):
        EnvEntry("x", "x-v0", "x_v0", "x", parallel_env="nowhere", aec_env="x_v0:env")
    with pytest.raises(ValueError, match="Gymnasium view 'X-v0': expected 'module:callable'"):
        GymnasiumView("X-v0", "x_v0.X")
    with pytest.raises(ValueError, match="plot hook: expected 'module:callable'"):
        PlotHook("x_v0")
    with pytest.raises(ValueError, match=r"module 'marl_envs\.free_kick_v0' has no 'FreeKickJAL'"):
        load_entry_point("marl_envs.free_kick_v0:FreeKickJAL")
