"""SAC's ``update_impl: fused`` (agents.sac.fused): the same networks as the autograd reference after a
run of updates, for each head, critic target and replay; its own exact resume; the refused value."""

import math

import numpy as np
import pytest
import torch
from gymnasium import spaces

from agents.base import LearnerSpec, Transition
from agents.config import load_run_config
from agents.ddpg.networks import MLP
from agents.sac import Config, build
from agents.sac.fused import FusedPasses
from agents.sac.learner import SACLearner
from agents.trainer import Trainer
from tests.agents import test_sac, test_sac_macro
from tests.agents.test_sac import assert_state_round_trip


def shared_spec(seed: int = 0) -> LearnerSpec:
    """Independent learners sharing one macro-head actor-critic: one attacker's action block per row."""
    space = spaces.Box(test_sac_macro.LOW, test_sac_macro.HIGH)
    agents = ("attacker_0", "attacker_1")
    return LearnerSpec("attackers", agents, spaces.Box(-5, 5, (4,)), space, np.random.SeedSequence(seed))


def shared_transitions(count: int, seed: int = 0) -> list[Transition]:
    """The team's transitions cut into one attacker's (its half of every joint action)."""
    return [
        Transition(f"attacker_{k % 2}", t.obs, t.action[:5], t.reward, t.next_obs, t.elapsed, t.terminated, False)
        for k, t in enumerate(test_sac_macro.transitions(count, seed))
    ]


SMALL = {"hidden_sizes": (16, 8), "batch_size": 32, "learning_starts": 32, "buffer_size": 256, "updates_per_episode": 3}
CASES = {
    "gaussian": ({}, test_sac.spec, test_sac.transitions),
    "gaussian, prioritized, 3-step": (
        {"prioritized": True, "n_step": 3},
        test_sac.spec,
        test_sac.transitions,
    ),
    "macro team": ({"policy": "macro"}, test_sac_macro.team_spec, test_sac_macro.transitions),
    "macro, shared by two agents (IL)": ({"policy": "macro"}, shared_spec, shared_transitions),
    "macro team, sampled target, prioritized": (
        {"policy": "macro", "macro_target": "sampled", "prioritized": True},
        test_sac_macro.team_spec,
        test_sac_macro.transitions,
    ),
}


def _train(learner: SACLearner, data: list, episodes: int) -> list[dict]:
    stats = []
    for episode in range(episodes):
        for transition in data[episode * 20 : (episode + 1) * 20]:
            learner.observe(transition)
        stats.append(learner.end_episode())
    return stats


def _parameters(learner: SACLearner) -> list[torch.Tensor]:
    nets = [learner.actor, *learner.critics, *learner.target_critics]
    return [p.detach() for net in nets for p in net.parameters()] + [learner.log_alpha, learner.log_alpha_discrete]


@pytest.mark.parametrize("case", CASES)
def test_fused_learns_the_same_networks_as_autograd(case):
    """Fifteen updates (five episodes of three) from the same seed and data: every weight, target and
    temperature agrees to float rounding, and so do the reported losses (the draws of both come from the
    same generators in the same order)."""
    options, make_spec, make_data = CASES[case]
    data = make_data(200, seed=4)
    impls = ("autograd", "fused")
    learners = {impl: build(make_spec(seed=2), Config(**SMALL, **options, update_impl=impl)) for impl in impls}
    stats = {impl: _train(learner, data, 6) for impl, learner in learners.items()}
    assert learners["fused"].updates == learners["autograd"].updates == 15
    moved = False
    for ref, fused, before in zip(
        _parameters(learners["autograd"]),
        _parameters(learners["fused"]),
        _parameters(build(make_spec(seed=2), Config(**SMALL, **options))),
        strict=True,
    ):
        torch.testing.assert_close(fused, ref, rtol=1e-4, atol=1e-5)
        moved |= not torch.equal(ref, before)
    assert moved  # the comparison is of trained networks, not of two copies of the initial ones
    for ref, fused in zip(stats["autograd"], stats["fused"], strict=True):
        assert ref.keys() == fused.keys()
        for key in ref:
            assert fused[key] == pytest.approx(ref[key], rel=1e-3, abs=1e-5), key


@pytest.mark.parametrize("case", ["gaussian", "macro team"])
def test_fused_resumes_exactly(case):
    options, make_spec, make_data = CASES[case]
    config = {**SMALL, **options, "update_impl": "fused"}
    first, second = build(make_spec(), Config(**config)), build(make_spec(), Config(**config))
    assert_state_round_trip(first, second, make_data(80))


def test_fused_on_the_free_kick_config_runs_and_repeats():
    """The macro-head JAL config with the fused update trains through the ordinary trainer; the same seed
    gives the same curve."""
    overrides = [
        "train.episodes=40",
        "eval.every=0",
        "train.progress=off",
        "learners.team.config.learning_starts=64",
        "learners.team.config.batch_size=64",
        "learners.team.config.update_impl=fused",
    ]
    curves = []
    for _ in range(2):
        trainer = Trainer(load_run_config("configs/free_kick/sac_jal_macro.yaml", overrides))
        trainer.run()
        episodes = [r for r in trainer.history if r["kind"] == "episode"]
        curves.append([(r["return/attacker_0"], r.get("team/critic_loss")) for r in episodes])
    assert curves[0] == curves[1]
    assert any(loss is not None and np.isfinite(loss) for _, loss in curves[0])


def test_an_unknown_update_impl_is_refused_with_the_key():
    with pytest.raises(ValueError, match="update_impl"):
        load_run_config("configs/free_kick/sac_jal_macro.yaml", ["learners.team.config.update_impl=compiled"])


def _critic_pair(obs_size: int, action_size: int) -> list[MLP]:
    rng = np.random.default_rng(5)
    return [MLP(obs_size + action_size, 1, (16, 12, 8), "linear", rng) for _ in range(2)]


def test_the_passes_give_autograds_values_and_action_gradient_of_the_minimum():
    """FusedPasses.values (the observation part of the first layer once per row) gives each critic's values
    on ``[s_i, a_ic]``, and action_grad (each critic backward on its own minimum rows only) gives the
    autograd gradient of ``sum(g * min(Q_1, Q_2))`` with respect to every action, on a batch where each
    critic is the minimum on some rows."""
    rows, choices, obs_size, action_size = 40, 4, 6, 5
    critics = _critic_pair(obs_size, action_size)
    generator = torch.Generator().manual_seed(3)
    obs = torch.randn(rows, obs_size, generator=generator)
    actions = torch.randn(rows, choices, action_size, generator=generator)
    weights = torch.randn(rows * choices, generator=generator)
    passes = FusedPasses(obs_size, action_size, critics)
    with torch.no_grad():  # shift the second critic so that each is the smaller on about half the rows
        flat = torch.cat([obs[:, None, :].expand(-1, choices, -1), actions], dim=2).reshape(rows * choices, -1)
        critics[1].layers[-1].bias += (critics[0](flat) - critics[1](flat)).mean()  # (a median would tie a row)

    leaf = actions.clone().requires_grad_(True)
    inputs = torch.cat([obs[:, None, :].expand(-1, choices, -1), leaf], dim=2).reshape(rows * choices, -1)
    reference = [critic(inputs).squeeze(1) for critic in critics]
    (weights * torch.minimum(*reference)).sum().backward(retain_graph=True)

    q1, q2 = passes.values(critics, obs, actions)
    torch.testing.assert_close(q1, reference[0].detach(), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(q2, reference[1].detach(), rtol=1e-5, atol=1e-6)
    first = q1 <= q2
    assert 0 < int(first.sum()) < rows * choices  # both critics have rows of their own
    grad = passes.action_grad(critics, weights, first)
    torch.testing.assert_close(grad.view(rows, choices, action_size), leaf.grad, rtol=1e-5, atol=1e-6)

    # All rows on one critic: the other's backward is skipped, and nothing of an earlier call is left over.
    everything = torch.ones(rows * choices, dtype=torch.bool)
    leaf.grad = None
    (weights * reference[0]).sum().backward(inputs=[leaf])
    grad = passes.action_grad(critics, weights, everything)
    torch.testing.assert_close(grad.view(rows, choices, action_size), leaf.grad, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("impl", ["autograd", "fused"])
@pytest.mark.parametrize("case", ["gaussian", "macro team"])
def test_min_alpha_floors_the_continuous_temperature_only(case, impl):
    """Fifteen updates with the entropy above its target push alpha down from 0.05: without a floor it
    falls below 0.045, with ``min_alpha: 0.045`` it stops at the floor exactly, and the updates before
    alpha reaches the floor are the free run's (the floor only clamps what a temperature step left).
    The macro head's discrete temperature has no floor: it falls below 0.045."""
    options, make_spec, make_data = CASES[case]
    data = make_data(200, seed=4)
    config = {**SMALL, **options, "update_impl": impl, "initial_alpha": 0.05, "alpha_lr": 0.01}
    free, floored = (build(make_spec(seed=2), Config(**config, min_alpha=m)) for m in (0.0, 0.045))
    free_stats, floored_stats = _train(free, data, 6), _train(floored, data, 6)
    assert free.alpha < 0.045
    assert floored.alpha == pytest.approx(0.045, rel=1e-6)
    assert [s["alpha"] >= 0.045 * (1 - 1e-6) for s in floored_stats[1:]] == [True] * 5
    assert floored_stats[1]["critic_loss"] == pytest.approx(free_stats[1]["critic_loss"], rel=1e-6)
    if case == "macro team":
        assert floored.log_alpha_discrete.item() < math.log(0.045)


def test_min_alpha_above_initial_alpha_is_refused_with_the_key():
    with pytest.raises(ValueError, match=r"min_alpha \(0.5\) must not exceed initial_alpha \(0.2\)"):
        build(test_sac.spec(), Config(**SMALL, initial_alpha=0.2, min_alpha=0.5))
    with pytest.raises(ValueError, match="min_alpha"):
        load_run_config("configs/free_kick/sac_jal_macro.yaml", ["learners.team.config.min_alpha=-0.1"])


@pytest.mark.parametrize("impl", ["autograd", "fused"])
def test_lr_schedule_falls_linearly_then_holds(impl):
    """With ``lr_decay_updates: 8`` and ``lr_final_fraction: 0.25`` update k (counted from 0) runs at
    ``lr * (1 - 0.75 * min(k / 8, 1))`` for the actor and the critics alike, the temperature's step size
    stays put, and the smaller steps change what is learned."""
    options, make_spec, make_data = CASES["macro team"]
    data = make_data(200, seed=4)
    config = {**SMALL, **options, "update_impl": impl, "actor_lr": 0.004, "critic_lr": 0.002}
    constant = build(make_spec(seed=2), Config(**config))
    decayed = build(make_spec(seed=2), Config(**config, lr_decay_updates=8, lr_final_fraction=0.25))
    steps = []
    original = decayed._update_step

    def recording(batch, weights):
        steps.append((decayed.actor_optimizer.param_groups[0]["lr"], decayed.critic_optimizer.param_groups[0]["lr"]))
        return original(batch, weights)

    decayed._update_step = recording
    constant_stats, decayed_stats = _train(constant, data, 6), _train(decayed, data, 6)
    factors = [1.0 - 0.75 * min(k / 8, 1.0) for k in range(len(steps))]
    assert len(steps) == decayed.updates == 15
    expected = [lr for f in factors for lr in (0.004 * f, 0.002 * f)]
    assert [lr for step in steps for lr in step] == pytest.approx(expected)
    assert decayed.alpha_optimizer.param_groups[0]["lr"] == constant.alpha_optimizer.param_groups[0]["lr"]
    assert decayed_stats[-1] != constant_stats[-1]


def test_lr_schedule_resumes_where_the_checkpoint_left_it():
    """A learner loaded mid-schedule continues it: its next updates match the uninterrupted run's."""
    options, make_spec, make_data = CASES["macro team"]
    config = Config(**SMALL, **options, update_impl="fused", lr_decay_updates=5, lr_final_fraction=0.5)
    first, second = (build(make_spec(seed=2), config) for _ in range(2))
    assert_state_round_trip(first, second, make_data(80, seed=4))
    assert second.actor_optimizer.param_groups[0]["lr"] == pytest.approx(0.0005)


def test_lr_schedule_needs_both_keys():
    with pytest.raises(ValueError, match=r"learner 'sac': lr_final_fraction \(0.5\) and lr_decay_updates \(0\)"):
        build(test_sac.spec(), Config(**SMALL, lr_final_fraction=0.5))
    with pytest.raises(ValueError, match=r"lr_final_fraction \(1.0\) and lr_decay_updates \(100\)"):
        build(test_sac.spec(), Config(**SMALL, lr_decay_updates=100))
    with pytest.raises(ValueError, match="lr_final_fraction"):
        load_run_config("configs/free_kick/sac_jal_macro.yaml", ["learners.team.config.lr_final_fraction=-0.5"])
