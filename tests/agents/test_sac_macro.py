"""SAC's macro head (``policy: macro``): the critic's canonical actions, the exact sums over team choices,
one update by hand, acting, exact resume, the free kick end to end, and the refused configs."""

import copy
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from gymnasium import spaces

from agents.base import LearnerSpec, Transition
from agents.config import load_run_config
from agents.sac import Config, build
from agents.trainer import Trainer
from tests.agents.test_sac import assert_state_round_trip

SMALL = {"hidden_sizes": (8,), "batch_size": 16, "learning_starts": 16, "buffer_size": 64, "policy": "macro"}
# The free kick's layout: per agent (walk, kick) selectors in [0, 1], then forward, sideways, turn in [-1, 1].
LOW, HIGH = np.array([0, 0, -1, -1, -1], np.float32), np.ones(5, np.float32)


def team_spec(seed: int = 0) -> LearnerSpec:
    space = spaces.Box(np.tile(LOW, 2), np.tile(HIGH, 2))
    members = ("attacker_0", "attacker_1")
    return LearnerSpec("team", ("team",), spaces.Box(-5, 5, (4,)), space, np.random.SeedSequence(seed), members)


def transitions(count: int, seed: int = 0) -> list[Transition]:
    rng = np.random.default_rng(seed)
    return [
        Transition(
            "team", rng.normal(size=4).astype(np.float32), rng.uniform(np.tile(LOW, 2), 1.0).astype(np.float32),
            float(rng.normal()), rng.normal(size=4).astype(np.float32), float(rng.integers(1, 4)),
            bool(rng.random() < 0.2), False,
        )
        for _ in range(count)
    ]  # fmt: skip


def test_stored_actions_are_canonical():
    """The chosen selector 1, the other 0; the walk keeps its arguments, a kick's sit at the range's middle."""
    learner = build(team_spec(), Config(**SMALL))
    walk_then_kick = np.array([0.7, 0.2, 0.5, -0.4, 1.0, 0.1, 0.6, -1.0, 0.3, 0.9], np.float32)
    tie = np.array([0.5, 0.5, -1.0, 0.0, 1.0, 0.5, 0.5, 0.2, 0.2, 0.2], np.float32)
    for action in (walk_then_kick, tie):
        learner.observe(
            Transition("team", np.zeros(4, np.float32), action, 0.0, np.zeros(4, np.float32), 1.0, False, False)
        )
    stored = learner.buffer.gather(torch.arange(2))[:, learner.buffer.action_columns].numpy()
    # In actor units: the arguments' Box [-1, 1] maps onto [0, 1], so 0.5 is an argument of 0.
    np.testing.assert_allclose(stored[0], [1, 0, 0.75, 0.3, 1.0, 0, 1, 0.5, 0.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(stored[1], [1, 0, 0.0, 0.5, 1.0, 1, 0, 0.6, 0.6, 0.6], atol=1e-6)  # ties walk


def test_team_choices_are_summed_exactly():
    """Four team choices with product probabilities, their canonical actions, the weighted log-density."""
    learner = build(team_spec(), Config(**SMALL))
    head = learner.macro
    assert head.output_size == 2 * 2 + 2 * 2 * 3 and learner.actor.layers[-1].out_features == 16
    out = 0.5 * torch.randn((5, 16), generator=torch.Generator().manual_seed(3))  # tanh far from saturation
    state = learner.sample_rng.get_state()
    terms = head.policy(out, learner.sample_rng)
    learner.sample_rng.set_state(state)
    noise = torch.randn((5, 6), generator=learner.sample_rng)
    mean, log_std = out[:, 4:10], out[:, 10:].clamp(-20, 2)
    x = mean + log_std.exp() * noise
    args = (torch.tanh(x) + 1) / 2
    block_probs = torch.softmax(out[:, :4].reshape(5, 2, 2), dim=2)
    x64 = x.double()  # the reference in float64: log(1 - tanh(x) ** 2) loses digits in float32
    base = torch.distributions.Normal(mean.double(), log_std.double().exp())
    per_arg = (base.log_prob(x64) - torch.log(1 - torch.tanh(x64) ** 2)).float()
    for c, (k0, k1) in enumerate(itertools.product(range(2), repeat=2)):
        torch.testing.assert_close(terms["p"][:, c], block_probs[:, 0, k0] * block_probs[:, 1, k1])
        expected = torch.zeros(5, 10)
        for block, k in enumerate((k0, k1)):
            expected[:, 5 * block + k] = 1.0
            expected[:, 5 * block + 2 : 5 * block + 5] = args[:, 3 * block : 3 * block + 3] if k == 0 else 0.5
        torch.testing.assert_close(terms["actions"][:, c], expected)
    torch.testing.assert_close(terms["p"].sum(1), torch.ones(5))
    walk = block_probs[:, :, 0]  # the walk is the only macro action that reads the arguments
    weighted = (per_arg.reshape(5, 2, 3).sum(2) * walk).sum(1)
    torch.testing.assert_close(terms["continuous_log_prob"], weighted, rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(terms["reading"], walk.sum(1))


def replayed_batch(learner, rows: int) -> tuple[torch.Tensor, tuple[torch.Tensor, ...]]:
    """``rows`` transitions observed and gathered back as one batch, with its columns (obs, action,
    next obs, reward, elapsed, terminated) split out for a by-hand update."""
    for t in transitions(rows):
        learner.observe(t)
    batch = learner.buffer.gather(torch.arange(rows))
    obs, obs_action, next_obs, reward, elapsed, terminated = learner.buffer.columns(batch)
    return batch, (obs, obs_action[:, learner.buffer.obs_size :], next_obs, reward, elapsed, terminated)


def test_one_macro_update_by_hand():
    """The critic target (an exact sum over team choices), both temperature steps and the soft update."""
    learner = build(team_spec(), Config(**SMALL, tau=0.5, initial_alpha=0.3, discrete_target_entropy=0.1))
    batch, (obs, act, next_obs, reward, elapsed, done) = replayed_batch(learner, 16)
    actor = copy.deepcopy(learner.actor)
    q1, q2 = (copy.deepcopy(c) for c in learner.critics)
    t1, t2 = (copy.deepcopy(c) for c in learner.target_critics)
    generator = torch.Generator().manual_seed(0)
    generator.set_state(learner.sample_rng.get_state())
    alpha = 0.3
    with torch.no_grad():
        terms = learner.macro.policy(actor(next_obs), generator)
        value = torch.zeros(16)
        for row, c in itertools.product(range(16), range(4)):  # one row and one team choice at a time
            a = terms["actions"][row, c]
            q = min(float(t(torch.cat([next_obs[row], a])[None])) for t in (t1, t2))
            value[row] += terms["p"][row, c] * (q - alpha * terms["log_p"][row, c])
        value -= alpha * terms["continuous_log_prob"]
        y = reward + 0.9**elapsed * (1 - done) * value
        expected_loss = sum(float(((q(torch.cat([obs, act], 1)).squeeze(1) - y) ** 2).mean()) for q in (q1, q2)) / 2
    old_targets = [[p.detach().clone() for p in c.parameters()] for c in learner.target_critics]
    result = learner._update_macro(batch, None)
    assert result["critic_loss"] == pytest.approx(expected_loss, rel=1e-5)
    for target, old_target, critic in zip(learner.target_critics, old_targets, learner.critics, strict=True):
        for p_target, p_old, p_critic in zip(target.parameters(), old_target, critic.parameters(), strict=True):
            torch.testing.assert_close(p_target, 0.5 * p_old + 0.5 * p_critic)
    # Adam's first step is lr * sign(gradient): the discrete temperature falls while the choice's entropy
    # (near log 2 per block at the start) exceeds its target of 0.1 per block.
    assert result["discrete_entropy"] > 0.2
    assert float(learner.log_alpha_discrete.detach()) == pytest.approx(math.log(0.3) - 1e-3, abs=1e-6)
    stats = learner.end_episode()
    assert {"discrete_entropy", "alpha_discrete", "alpha", "entropy"} <= set(stats)


def test_sampled_target_takes_one_drawn_team_choice_per_row():
    """macro_target: sampled: per row one team choice drawn from pi_d(.|s') by the update's generator,
    its min target Q minus alpha_d log pi_d, and the arguments' exact entropy term."""
    learner = build(team_spec(), Config(**SMALL, initial_alpha=0.3, macro_target="sampled"))
    batch, (obs, act, next_obs, reward, elapsed, done) = replayed_batch(learner, 16)
    actor, critics = copy.deepcopy(learner.actor), [copy.deepcopy(c) for c in learner.critics]
    targets = [copy.deepcopy(c) for c in learner.target_critics]
    generator = torch.Generator().manual_seed(0)
    generator.set_state(learner.sample_rng.get_state())
    with torch.no_grad():
        terms = learner.macro.policy(actor(next_obs), generator)
        drawn = torch.multinomial(terms["p"], 1, generator=generator).squeeze(1)
        value = torch.zeros(16)
        for row in range(16):
            c = int(drawn[row])
            q = min(float(t(torch.cat([next_obs[row], terms["actions"][row, c]])[None])) for t in targets)
            value[row] = q - 0.3 * terms["log_p"][row, c] - 0.3 * terms["continuous_log_prob"][row]
        y = reward + 0.9**elapsed * (1 - done) * value
        expected = sum(float(((q(torch.cat([obs, act], 1)).squeeze(1) - y) ** 2).mean()) for q in critics) / 2
    assert learner._update_macro(batch, None)["critic_loss"] == pytest.approx(expected, rel=1e-5)


def test_sampled_target_is_an_unbiased_sample_of_the_exact_sum():
    """Averaged over many draws, the sampled choice value is the exact sum over the four team choices."""
    exact = build(team_spec(), Config(**SMALL))
    sampled = build(team_spec(), Config(**SMALL, macro_target="sampled"))
    next_obs = torch.randn((3, 4), generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        terms = exact.macro.policy(2.0 * exact.actor(next_obs), exact.sample_rng)  # choices far from uniform
        alpha_d = torch.tensor(0.5)
        want = exact._next_choice_value(next_obs, terms, alpha_d)
        draws = torch.stack([sampled._next_choice_value(next_obs, terms, alpha_d) for _ in range(4000)])
    spread = draws.std(0) / math.sqrt(len(draws))
    assert bool((draws.std(0) > 0).all())  # the draws do differ: it is not the exact sum again
    assert bool(((draws.mean(0) - want).abs() < 5 * spread + 1e-6).all())


def test_acting_takes_the_likeliest_macro_action_or_draws_one():
    learner = build(team_spec(), Config(**SMALL))
    obs = np.array([0.5, -1.0, 2.0, 0.1], np.float32)
    out = learner.actor.act_numpy(obs)
    greedy = learner.act("team", obs, explore=False)
    for block in range(2):
        chosen = int(np.argmax(out[2 * block : 2 * block + 2]))
        np.testing.assert_array_equal(greedy[5 * block : 5 * block + 2], np.eye(2)[chosen])
        np.testing.assert_allclose(
            greedy[5 * block + 2 : 5 * block + 5], np.tanh(out[4 + 3 * block : 7 + 3 * block]), rtol=1e-5
        )
    draws = np.array([learner.act("team", obs) for _ in range(4000)])
    assert np.all(draws >= np.tile(LOW, 2)) and np.all(draws <= 1.0)
    logits = out[:2]
    walk = math.exp(logits[0]) / (math.exp(logits[0]) + math.exp(logits[1]))
    assert draws[:, 0].mean() == pytest.approx(walk, abs=0.03)  # the walk's share of attacker_0's draws


def test_state_round_trip():
    config = Config(**SMALL, n_step=2, prioritized=True)
    assert_state_round_trip(build(team_spec(), config), build(team_spec(), config), transitions(80))


def free_kick_macro(episodes: int, macro_target: str = "exact", **options) -> dict:
    """The committed macro JAL config, shrunk to a few episodes of small networks."""
    config = yaml.safe_load((Path(__file__).resolve().parents[2] / "configs/free_kick/sac_jal_macro.yaml").read_text())
    config["train"]["episodes"] = episodes
    config["eval"] = {"every": 3, "episodes": 2, "seed": 1000000}
    config["checkpoint"] = {"every": 2}
    learner = config["learners"]["team"]["config"]
    learner.update(hidden_sizes=[8], batch_size=8, learning_starts=8, buffer_size=200, priority_beta_updates=10)
    learner["macro_target"] = macro_target
    config.update(options)
    return config


@pytest.mark.parametrize("target", ["exact", "sampled"])
def test_free_kick_jal_same_seed_same_curve_and_exact_resume(tmp_path, target):
    whole = Trainer(load_run_config(data=free_kick_macro(5, target)), tmp_path / "whole", progress=False).run()
    again = Trainer(load_run_config(data=free_kick_macro(5, target)), tmp_path / "again", progress=False).run()
    assert whole.history == again.history
    assert any("team/alpha_discrete" in row for row in whole.history)
    Trainer(load_run_config(data=free_kick_macro(3, target)), tmp_path / "resumed", progress=False).run()
    resumed = Trainer.resume(tmp_path / "resumed", episodes=5, progress=False).run()
    assert resumed.history == whole.history


@pytest.mark.parametrize(
    "options,message",
    [
        ({"discrete_target_entropy": 0.7}, r"discrete_target_entropy \(0.7\) must be below log\(macro_selectors\)"),
        ({"macro_argument_options": [2]}, r"macro_argument_options must list macro action indices in 0..1, got \[2\]"),
        ({"macro_selectors": 6}, r"learner 'team': macro_selectors=6 does not fit per-agent action blocks of 5"),
        ({"policy": "gaussian", "macro_target": "sampled"}, r"macro_target \('sampled'\) applies to policy: macro"),
    ],
)
def test_bad_macro_configs_name_the_key(options, message):
    with pytest.raises(ValueError, match=message):
        build(team_spec(), Config(**{**SMALL, **options}))


@pytest.mark.parametrize(
    ("features_name", "inputs"), [("free_kick_egocentric_teammate", 48), ("free_kick_no_time", 13)]
)
def test_input_features_feed_the_macro_team_and_its_fused_update(features_name, inputs):
    """Input features on the JAL's 18-value view: the networks' inputs, stored as features, updated."""
    from agents.ddpg.features import FEATURES

    space = spaces.Box(np.tile(LOW, 2), np.tile(HIGH, 2))
    spec = LearnerSpec(
        "team", ("team",), spaces.Box(-10, 10, (18,)), space, np.random.SeedSequence(0), ("attacker_0", "attacker_1")
    )
    config = Config(**SMALL, observation_features=features_name, update_impl="fused")
    learner = build(spec, config)
    assert learner.actor.in_size == inputs and learner.critics[0].in_size == inputs + 10
    rng = np.random.default_rng(0)
    observations = rng.uniform(-3, 3, size=(17, 18)).astype(np.float32)
    for obs, next_obs in itertools.pairwise(observations):
        action = rng.uniform(np.tile(LOW, 2), 1.0).astype(np.float32)
        learner.observe(Transition("team", obs, action, 1.0, next_obs, 1.0, False, False))
    stored = learner.buffer.storage.numpy()[:16]
    feature_map = FEATURES[features_name][0]
    np.testing.assert_array_equal(stored[:, learner.buffer.obs_columns], feature_map(observations[:-1]))
    np.testing.assert_array_equal(stored[:, learner.buffer.next_obs_columns], feature_map(observations[1:]))
    before = [p.detach().clone() for p in learner.actor.parameters()]
    learner.end_episode()
    assert any(not torch.equal(b, p) for b, p in zip(before, learner.actor.parameters(), strict=True))
