"""The SAC learner: its log-probability and targets by hand, acting, determinism, exact resume, errors.

The trainer wiring runs on mpe2's continuous ``simple_spread`` with small networks, as the DDPG tests do.
"""

import copy
import math

import numpy as np
import pytest
import torch
from gymnasium import spaces

from agents.base import LearnerSpec, Transition
from agents.config import ConfigError, load_run_config
from agents.sac import Config, SACLearner, build
from agents.trainer import Trainer
from tests.agents.test_ddpg_learner import mpe_config

SMALL = {"hidden_sizes": (8,), "batch_size": 16, "learning_starts": 16, "buffer_size": 64}


def spec(obs: int = 3, act: int = 2, seed: int = 0) -> LearnerSpec:
    low, high = np.array([-2.0] * act, np.float32), np.array([3.0] * act, np.float32)
    return LearnerSpec("sac", ("a",), spaces.Box(-5, 5, (obs,)), spaces.Box(low, high), np.random.SeedSequence(seed))


def transitions(count: int, seed: int = 0, obs: int = 3, act: int = 2) -> list[Transition]:
    rng = np.random.default_rng(seed)
    return [
        Transition(
            "a", rng.normal(size=obs).astype(np.float32), rng.uniform(-2, 3, act).astype(np.float32),
            float(rng.normal()), rng.normal(size=obs).astype(np.float32), float(rng.integers(1, 4)),
            bool(rng.random() < 0.2), False,
        )
        for _ in range(count)
    ]  # fmt: skip


def sac_config(**options) -> dict:
    config = mpe_config(**options)
    config["learners"]["ddpg"]["type"] = "sac"
    learner = config["learners"]["ddpg"]["config"]
    for key in ("exploration",):
        learner.pop(key)
    return config


def test_log_prob_is_the_tanh_squashed_gaussian():
    learner = build(spec(), Config(**SMALL))
    obs = torch.randn((5, 3), generator=torch.Generator().manual_seed(1))
    state = learner.sample_rng.get_state()
    unit, log_prob = learner._sample(learner.actor(obs))
    # The same draw by torch.distributions: Normal(mean, std) pushed through tanh.
    learner.sample_rng.set_state(state)
    out = learner.actor(obs)
    mean, log_std = out[:, :2], out[:, 2:].clamp(-20, 2)
    noise = torch.randn(mean.shape, generator=learner.sample_rng)
    base = torch.distributions.Normal(mean, log_std.exp())
    squashed = torch.distributions.TransformedDistribution(base, [torch.distributions.TanhTransform()])
    u = torch.tanh(mean + log_std.exp() * noise)
    torch.testing.assert_close(unit, (u + 1) / 2)
    torch.testing.assert_close(log_prob, squashed.log_prob(u.clamp(-1 + 1e-6, 1 - 1e-6)).sum(1), rtol=1e-4, atol=1e-3)


def test_one_update_by_hand():
    """The critic target, the three losses and the soft update of one step, recomputed independently."""
    learner = build(spec(), Config(**SMALL, tau=0.5, initial_alpha=0.3))
    for t in transitions(16):
        learner.observe(t)
    indices = torch.arange(16)
    batch = learner.buffer.gather(indices)
    b = learner.buffer
    obs, act, next_obs = batch[:, b.obs_columns], batch[:, b.action_columns], batch[:, b.next_obs_columns]
    reward, elapsed, done = batch[:, b.reward_column], batch[:, b.elapsed_column], batch[:, b.terminated_column]
    critics = [[p.detach().clone() for p in c.parameters()] for c in learner.critics]
    targets = [[p.detach().clone() for p in c.parameters()] for c in learner.target_critics]
    rng_state = learner.sample_rng.get_state()
    # By hand, with copies of the networks and the same random stream.
    actor = copy.deepcopy(learner.actor)
    q1, q2 = (copy.deepcopy(c) for c in learner.critics)
    t1, t2 = (copy.deepcopy(c) for c in learner.target_critics)
    generator = torch.Generator().manual_seed(0)
    generator.set_state(rng_state)

    def sample(o):
        out = actor(o)
        mean, log_std = out[:, :2], out[:, 2:].clamp(-20, 2)
        x = mean + log_std.exp() * torch.randn(mean.shape, generator=generator)
        logp = torch.distributions.Normal(mean, log_std.exp()).log_prob(x).sum(1)
        logp = logp - torch.log(1 - torch.tanh(x) ** 2).sum(1)
        return (torch.tanh(x) + 1) / 2, logp

    alpha = 0.3
    with torch.no_grad():
        a2, logp2 = sample(next_obs)
        qn = torch.minimum(t1(torch.cat([next_obs, a2], 1)), t2(torch.cat([next_obs, a2], 1))).squeeze(1)
        y = reward + 0.9**elapsed * (1 - done) * (qn - alpha * logp2)
        expected_loss = sum(float(((q(torch.cat([obs, act], 1)).squeeze(1) - y) ** 2).mean()) for q in (q1, q2)) / 2
    result = learner._update(batch, None)
    assert result["critic_loss"] == pytest.approx(expected_loss, rel=1e-5)
    # The target critics moved halfway (tau 0.5) toward the critics after their step.
    for target, old_target, critic, old in zip(learner.target_critics, targets, learner.critics, critics, strict=True):
        for p_target, p_old_target, p_critic, p_old in zip(
            target.parameters(), old_target, critic.parameters(), old, strict=True
        ):
            assert not torch.equal(p_critic, p_old)  # the critic stepped
            torch.testing.assert_close(p_target, 0.5 * p_old_target + 0.5 * p_critic)
    # The temperature stepped against the entropy gap: alpha falls while the entropy exceeds its target.
    assert result["entropy"] > learner.target_entropy and learner.alpha < 0.3


def test_acting_is_inside_the_box_and_explore_false_is_the_mean():
    learner = build(spec(act=3), Config(**SMALL))
    obs = np.array([0.5, -1.0, 2.0], np.float32)
    greedy = learner.act("a", obs, explore=False)
    out = learner.actor.act_numpy(obs)
    np.testing.assert_allclose(greedy, -2.0 + 5.0 * (np.tanh(out[:3]) + 1) / 2, rtol=1e-6)
    samples = np.array([learner.act("a", obs) for _ in range(200)])
    assert samples.min() >= -2.0 and samples.max() <= 3.0 and samples.std(0).min() > 0.01


def test_same_seed_same_curve_and_exact_resume(tmp_path):
    config = sac_config(episodes=6)
    whole = Trainer(load_run_config(data=config), tmp_path / "whole", progress=False).run()
    again = Trainer(load_run_config(data=config), tmp_path / "again", progress=False).run()
    assert whole.history == again.history
    assert any("ddpg/alpha" in row for row in whole.history)
    Trainer(load_run_config(data=sac_config(episodes=3)), tmp_path / "resumed", progress=False).run()
    resumed = Trainer.resume(tmp_path / "resumed", episodes=6, progress=False).run()
    assert resumed.history == whole.history
    other = Trainer(load_run_config(data=sac_config(episodes=6, seed=1)), tmp_path / "other", progress=False).run()
    assert other.history != whole.history


@pytest.mark.parametrize("n_step,prioritized", [(3, False), (1, True), (3, True)])
def test_state_round_trip_with_the_options(n_step, prioritized):
    config = Config(**SMALL, n_step=n_step, prioritized=prioritized)
    assert_state_round_trip(build(spec(), config), build(spec(), config), transitions(80))


def assert_state_round_trip(first: SACLearner, second: SACLearner, data: list[Transition]) -> None:
    """``second`` loaded with ``first``'s state after half of ``data`` learns and acts exactly as ``first``."""
    for t in data[:40]:
        first.observe(t)
    first.end_episode()
    second.load_state_dict(first.state_dict())
    results = []
    for learner in (first, second):
        for t in data[40:]:
            learner.observe(t)
        results.append((learner.end_episode(), learner.act(data[0].agent, data[0].obs)))
    assert results[0][0] == results[1][0]
    np.testing.assert_array_equal(results[0][1], results[1][1])


def test_bad_configs_name_the_key():
    with pytest.raises(ValueError, match=r"learner 'sac': n_step \(9\) must not exceed buffer_size \(8\)"):
        build(spec(), Config(hidden_sizes=(8,), batch_size=4, learning_starts=4, buffer_size=8, n_step=9))
    with pytest.raises(ValueError, match="initial_alpha must be positive"):
        build(spec(), Config(**SMALL, initial_alpha=0.0))
    with pytest.raises(ValueError, match="priority_alpha"):
        build(spec(), Config(**SMALL, prioritized=True, priority_alpha=1.5))
    with pytest.raises(TypeError, match=r"learner 'sac'.*Box observation space"):
        build(
            LearnerSpec("sac", ("a",), spaces.Discrete(3), spaces.Box(0, 1, (2,)), np.random.SeedSequence(0)),
            Config(**SMALL),
        )
    bad = sac_config()
    bad["learners"]["ddpg"]["config"]["exploration"] = "gaussian"
    with pytest.raises(ConfigError, match="exploration"):
        load_run_config(data=bad)


def test_target_entropy_is_per_action_dimension():
    assert build(spec(act=2), Config(**SMALL)).target_entropy == -2.0
    assert build(spec(act=10), Config(**SMALL, target_entropy_per_dim=-0.5)).target_entropy == -5.0
    assert isinstance(build(spec(), Config(**SMALL)), SACLearner)
    assert math.isclose(build(spec(), Config(**SMALL, initial_alpha=0.2)).alpha, 0.2, rel_tol=1e-6)
