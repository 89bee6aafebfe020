"""DDPG options beyond the paper: n-step returns, TD3's corrections, prioritized replay, updates per
transition, and the config checks that refuse combinations that cannot work.

Each option's exact semantics is checked against a hand computation; the defaults are the paper's DDPG,
which ``test_defaults_leave_the_papers_learner_unchanged`` and the existing learner tests pin down.
"""

import dataclasses
import math

import numpy as np
import pytest
import torch
from gymnasium import spaces

from agents.base import LearnerSpec, Transition
from agents.config import ConfigError, load_run_config
from agents.ddpg import Config, build
from agents.ddpg.networks import MLP
from agents.ddpg.nstep import NStepWindows
from agents.ddpg.prioritized import PrioritizedSampler, SumTree
from agents.ddpg.replay import ReplayBuffer
from agents.ddpg.update import DDPGUpdate
from agents.trainer import Runner, Trainer
from tests.agents.test_ddpg_learner import mpe_config

GAMMA = 0.9


def spec(obs: int = 3, act: int = 2, seed: int = 0) -> LearnerSpec:
    return LearnerSpec(
        "ddpg", ("a", "b"), spaces.Box(-5, 5, (obs,)), spaces.Box(0, 1, (act,)), np.random.SeedSequence(seed)
    )


def small(**options) -> Config:
    base = {"hidden_sizes": (8,), "batch_size": 4, "learning_starts": 1, "buffer_size": 64, "exploration": "none"}
    return Config(**{**base, **options})


def transition(rng, agent="a", elapsed=1.0, terminated=False, truncated=False, obs=3, act=2) -> Transition:
    return Transition(
        agent, rng.normal(size=obs).astype(np.float32), rng.random(act).astype(np.float32), float(rng.normal()),
        rng.normal(size=obs).astype(np.float32), elapsed, terminated, truncated,
    )  # fmt: skip


def row(t: Transition) -> tuple:
    return (t.obs, t.action, t.reward, t.next_obs, t.elapsed, t.terminated, t.truncated)


# -- n-step returns --------------------------------------------------------------------------------
def expected_window(ts: list[Transition]) -> tuple:
    """The n-step transition of ``ts`` by hand: rewards discounted by the durations before them."""
    reward, elapsed = 0.0, 0.0
    for t in ts:
        reward += GAMMA**elapsed * t.reward
        elapsed += t.elapsed
    return ts[0].obs, ts[0].action, reward, ts[-1].next_obs, elapsed, ts[-1].terminated, ts[-1].truncated


def assert_rows_equal(got: list[tuple], want: list[tuple]) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g[0], w[0])
        np.testing.assert_array_equal(g[1], w[1])
        assert g[2] == pytest.approx(w[2], rel=1e-12)
        np.testing.assert_array_equal(g[3], w[3])
        assert g[4:] == w[4:]


def test_nstep_sums_semi_markov_rewards_discounted_by_the_durations_before_them():
    rng = np.random.default_rng(0)
    durations = [1.0, 5.0, 1.0, 2.0, 5.0]  # walks (1 step) and kicks (5 steps)
    ts = [transition(rng, elapsed=e) for e in durations]
    emitted = []
    windows = NStepWindows(3, GAMMA, lambda *r: emitted.append(r))
    for t in ts:
        windows.push("a", row(t))
    # complete windows only: [0, 1, 2], [1, 2, 3], [2, 3, 4]; the last two transitions wait for more
    assert_rows_equal(emitted, [expected_window(ts[k : k + 3]) for k in range(3)])
    assert emitted[0][2] == pytest.approx(ts[0].reward + 0.9 * ts[1].reward + 0.9**6 * ts[2].reward)
    assert emitted[0][4] == 7.0 and windows.pending() == 2


@pytest.mark.parametrize("end", ["terminated", "truncated"])
def test_nstep_episode_end_cuts_every_open_window_short(end):
    rng = np.random.default_rng(1)
    ts = [transition(rng, elapsed=e) for e in (1.0, 5.0, 1.0)]
    ts.append(transition(rng, elapsed=2.0, **{end: True}))
    emitted = []
    windows = NStepWindows(3, GAMMA, lambda *r: emitted.append(r))
    for t in ts:
        windows.push("a", row(t))
    # [0, 1, 2] complete, then the end emits [1, 2, 3], [2, 3] and [3], each carrying the end's flag:
    # terminated ones will not bootstrap, truncated ones bootstrap from transition 3's next_obs.
    want = [expected_window(ts[0:3]), expected_window(ts[1:4]), expected_window(ts[2:4]), expected_window(ts[3:4])]
    assert_rows_equal(emitted, want)
    cut = [False, True, True, True]
    assert [r[5] for r in emitted] == (cut if end == "terminated" else [False] * 4)
    assert [r[6] for r in emitted] == (cut if end == "truncated" else [False] * 4)
    assert windows.pending() == 0


def test_nstep_windows_are_per_agent():
    rng = np.random.default_rng(2)
    a = [transition(rng, "a", elapsed=e) for e in (1.0, 2.0, 1.0)]
    b = [transition(rng, "b", elapsed=e) for e in (5.0, 1.0)]
    b[-1] = dataclasses.replace(b[-1], terminated=True)
    emitted = []
    windows = NStepWindows(2, GAMMA, lambda *r: emitted.append(r))
    for t in (a[0], b[0], a[1], b[1], a[2]):  # interleaved as the trainer hands IL transitions over
        windows.push(t.agent, row(t))
    want = [expected_window(a[0:2]), expected_window(b[0:2]), expected_window(b[1:2]), expected_window(a[1:3])]
    assert_rows_equal(emitted, want)
    windows.flush()  # a window cut without an episode end bootstraps from where it stands
    assert_rows_equal(emitted[4:], [expected_window(a[2:3])])


def test_nstep_target_bootstraps_with_gamma_to_the_total_duration():
    """Through the learner and its update: the critic's error on an n-step row is Q(s_0, a_0) - y by hand."""
    learner = build(spec(), small(n_step=3, batch_size=1))
    rng = np.random.default_rng(3)
    ts = [transition(rng, elapsed=e) for e in (1.0, 5.0, 2.0)]
    for t in ts:
        learner.observe(t)
    assert len(learner.buffer) == 1
    window = expected_window(ts)
    r, e = window[2], window[4]
    with torch.no_grad():
        s0 = torch.from_numpy(np.concatenate([ts[0].obs, learner.scaling.to_unit(ts[0].action)]))
        q = float(learner.critic(s0[None]))
        s3 = torch.from_numpy(ts[-1].next_obs)[None]
        q_next = float(learner.target_critic(torch.cat([s3, learner.target_actor(s3)], 1)))
    y = r + GAMMA**e * q_next
    result = learner.update(torch.zeros(1, dtype=torch.int64))
    assert result.critic_loss == pytest.approx((q - y) ** 2, rel=1e-5)


def test_nstep_il_through_the_trainer_builds_one_row_per_transition_per_agent():
    config = load_run_config(data=mpe_config(n_step=3, updates_per_episode=0))
    runner = Runner(config)
    learner = runner.learner("ddpg")
    seen = []
    observe = learner.observe

    def recording(t: Transition):
        # copies: the trainer's observation arrays are only valid until the next env step
        seen.append(dataclasses.replace(t, obs=np.copy(t.obs), next_obs=np.copy(t.next_obs)))
        return observe(t)

    learner.observe = recording
    runner.play(seed=1, learn=True)
    assert len(learner.buffer) == len(seen) == 30  # every transition starts one (possibly cut) window
    want = []
    for agent in ("agent_0", "agent_1", "agent_2"):
        mine = [t for t in seen if t.agent == agent]
        want += [expected_window(mine[k : k + 3]) for k in range(len(mine))]
    rows = learner.buffer.storage[:30].numpy()
    b = learner.buffer
    got = {(tuple(r[b.obs_columns]), round(float(r[b.reward_column]), 4), float(r[b.elapsed_column])) for r in rows}
    assert got == {(tuple(w[0]), round(w[2], 4), w[4]) for w in want}
    assert sorted(rows[:, b.elapsed_column].tolist()) == [1.0] * 3 + [2.0] * 3 + [3.0] * 24  # max_cycles 10


# -- TD3 -------------------------------------------------------------------------------------------
def update_for(buffer: ReplayBuffer, impl: str, batch: int, seed: int = 5, **options) -> DDPGUpdate:
    rng = np.random.default_rng(seed)
    o, a = buffer.obs_size, buffer.action_size
    nets = [MLP(o, a, (16, 8), "sigmoid", rng), MLP(o + a, 1, (16, 8), "linear", rng)]
    nets += [MLP(o, a, (16, 8), "sigmoid", rng), MLP(o + a, 1, (16, 8), "linear", rng)]
    twin = {}
    if options.pop("twin", False):
        critic2, target2 = MLP(o + a, 1, (16, 8), "linear", rng), MLP(o + a, 1, (16, 8), "linear", rng)
        twin = {"critic2": critic2, "target_critic2": target2}
        twin["critic2_optimizer"] = torch.optim.Adam(critic2.parameters(), lr=1e-3, fused=True)
    opts = [torch.optim.Adam(n.parameters(), lr=1e-3, fused=True) for n in nets[:2]]
    return DDPGUpdate(*nets, *opts, buffer, gamma=0.8, tau=0.01, batch_size=batch, impl=impl, **twin, **options)


def filled_buffer(rows: int = 6, obs: int = 2, act: int = 2, seed: int = 4) -> ReplayBuffer:
    buffer = ReplayBuffer(rows + 2, obs_size=obs, action_size=act)
    rng = np.random.default_rng(seed)
    for i in range(rows):
        buffer.add(rng.normal(size=obs), rng.random(act), rng.normal(), rng.normal(size=obs),
                   float(1 + i % 5), i == 2, i == 3)  # fmt: skip
    return buffer


def hand_target(update: DDPGUpdate, buffer: ReplayBuffer, n: int, next_action=None) -> tuple[torch.Tensor, ...]:
    rows = buffer.storage[:n]
    obs_action, next_obs = rows[:, buffer.obs_action_columns], rows[:, buffer.next_obs_columns]
    with torch.no_grad():
        a = update.target_actor(next_obs) if next_action is None else next_action
        q_next = update.target_critic(torch.cat([next_obs, a], 1)).squeeze(1)
        if update.critic2 is not None:
            q_next = torch.minimum(q_next, update.target_critic2(torch.cat([next_obs, a], 1)).squeeze(1))
        live = 1 - rows[:, buffer.terminated_column]
        y = rows[:, buffer.reward_column] + 0.8 ** rows[:, buffer.elapsed_column] * live * q_next
        q1 = update.critic(obs_action).squeeze(1)
        q2 = update.critic2(obs_action).squeeze(1) if update.critic2 is not None else None
    return y, q1, q2


@pytest.mark.parametrize("impl", ["fused", "autograd"])
def test_twin_critics_target_the_smaller_target_critic_and_both_learn_it(impl):
    buffer = filled_buffer()
    update = update_for(buffer, impl, batch=6, twin=True)
    y, q1, q2 = hand_target(update, buffer, 6)
    before2 = [p.clone() for p in update.critic2.parameters()]
    result = update(torch.arange(6))
    expected = (float(((q1 - y) ** 2).mean()) + float(((q2 - y) ** 2).mean())) / 2
    assert result.critic_loss == pytest.approx(expected, rel=1e-5)
    assert all(not torch.equal(a, b) for a, b in zip(before2, update.critic2.parameters(), strict=True))


@pytest.mark.parametrize("impl", ["fused", "autograd"])
def test_target_policy_smoothing_adds_clipped_noise_inside_the_action_bounds(impl):
    buffer = filled_buffer()
    generator = torch.Generator().manual_seed(11)
    update = update_for(buffer, impl, batch=6, target_noise=0.3, target_noise_clip=0.2, noise_generator=generator)
    replay = torch.Generator().manual_seed(11)
    noise = torch.randn((6, 2), generator=replay)
    with torch.no_grad():
        next_action = update.target_actor(buffer.storage[:6, buffer.next_obs_columns])
    smoothed = (next_action + (0.3 * noise).clamp(-0.2, 0.2)).clamp(0.0, 1.0)
    y, q1, _ = hand_target(update, buffer, 6, next_action=smoothed)
    result = update(torch.arange(6))
    assert result.critic_loss == pytest.approx(float(((q1 - y) ** 2).mean()), rel=1e-5)
    # the smoothing itself: within +-clip of the target action and inside [0, 1]
    big = update_for(buffer, impl, batch=6, target_noise=5.0, target_noise_clip=0.2, noise_generator=generator)
    out = big._smooth_(torch.full((6, 2), 0.9))
    assert out.min() >= 0.7 - 1e-6 and out.max() <= 1.0 and (out == 1.0).any() and (out < 0.9).any()


def test_delayed_actor_and_targets_move_only_every_policy_delay_updates():
    learner = build(spec(), small(policy_delay=3))
    rng = np.random.default_rng(5)
    for _ in range(8):
        learner.observe(transition(rng))
    moved = []
    for _ in range(6):
        actor = [p.clone() for p in learner.actor.parameters()]
        target = [p.clone() for p in learner.target_critic.parameters()]
        critic = [p.clone() for p in learner.critic.parameters()]
        stats = learner.end_episode()  # one update each
        changed = lambda old, net: not all(torch.equal(a, b) for a, b in zip(old, net.parameters(), strict=True))  # noqa: E731
        assert changed(critic, learner.critic)  # the critic steps every time
        moved.append((changed(actor, learner.actor), changed(target, learner.target_critic), "actor_q" in stats))
    assert moved == [(False, False, False)] * 2 + [(True, True, True)] + [(False, False, False)] * 2 + [(True,) * 3]


def test_fused_matches_autograd_with_every_option_on():
    buffer = ReplayBuffer(300, obs_size=5, action_size=3)
    rng = np.random.default_rng(6)
    for _ in range(300):
        buffer.add(rng.normal(size=5), rng.random(3), rng.normal(), rng.normal(size=5),
                   float(rng.integers(1, 6)), bool(rng.random() < 0.2), bool(rng.random() < 0.1))  # fmt: skip
    sides = [
        update_for(
            buffer,
            impl,
            batch=32,
            twin=True,
            target_noise=0.1,
            target_noise_clip=0.25,
            noise_generator=torch.Generator().manual_seed(3),
        )
        for impl in ("fused", "autograd")
    ]
    sample = np.random.default_rng(8)
    for step in range(12):
        indices = buffer.sample_indices(sample, 32)
        weights = torch.from_numpy(sample.random(32).astype(np.float32))
        got, want = (side(indices, weights, actor_step=step % 2 == 1) for side in sides)
        assert got.critic_loss == pytest.approx(want.critic_loss, rel=1e-4, abs=1e-6)
        assert (math.isnan(got.actor_q) and math.isnan(want.actor_q)) or got.actor_q == pytest.approx(want.actor_q)
        torch.testing.assert_close(got.td_error, want.td_error, rtol=1e-4, atol=1e-5)
    for name in ("actor", "critic", "critic2", "target_actor", "target_critic", "target_critic2"):
        for a, b in zip(getattr(sides[0], name).parameters(), getattr(sides[1], name).parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


# -- prioritized replay ------------------------------------------------------------------------------
def test_sum_tree_sums_finds_prefixes_and_updates():
    tree = SumTree(5)  # not a power of two: padded to 8 leaves
    for i, value in enumerate([1.0, 2.0, 3.0, 4.0, 0.5]):
        tree.set(i, value)
    assert tree.total == 10.5 and tree.leaf_count == 8
    targets = np.array([0.0, 0.99, 1.0, 2.99, 3.0, 5.99, 6.0, 9.99, 10.0, 10.49])
    assert tree.find(targets).tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]
    tree.update(np.array([3, 0, 3]), np.array([7.0, 0.25, 7.0]))
    assert tree.total == pytest.approx(12.75) and tree.leaves.tolist() == [0.25, 2.0, 3.0, 7.0, 0.5]
    other = SumTree(5)
    other.rebuild(tree.leaves.copy())
    np.testing.assert_array_equal(other.nodes, tree.nodes)
    one = SumTree(1)
    one.set(0, 2.0)
    assert one.total == 2.0 and one.find(np.array([0.0, 1.9])).tolist() == [0, 0]


def test_prioritized_draws_in_proportion_to_priority_alpha_and_weights_correct_it():
    sampler = PrioritizedSampler(8, alpha=0.5, beta=0.4, beta_updates=10, eps=0.01)
    for row in range(4):
        sampler.added(row)
    assert sampler.tree.leaves[:4].tolist() == [1.0] * 4  # new rows: the largest priority so far (1)
    errors = torch.tensor([0.99, 3.99, 8.99, 15.99])
    sampler.update(torch.arange(4), errors)
    p = (errors.double().numpy() + 0.01) ** 0.5  # 1, 2, 3, 4
    np.testing.assert_allclose(sampler.tree.leaves[:4], p)
    assert sampler.max_priority == pytest.approx(16.0)
    sampler.added(4)
    assert sampler.tree.leaves[4] == pytest.approx(4.0)  # max_priority ** alpha
    sampler.tree.set(4, 0.0)  # leave rows 0-3 only
    indices, weights = sampler.sample(np.random.default_rng(0), 4, 10_000, updates=5)
    counts = np.bincount(indices.numpy(), minlength=4) / 10_000
    np.testing.assert_allclose(counts, p / p.sum(), atol=2e-4)  # stratified: nearly exact
    beta = 0.4 + 0.6 * 5 / 10
    w = (4 * p / p.sum()) ** -beta
    np.testing.assert_allclose(weights.numpy(), (w / w.max())[indices.numpy()], rtol=1e-6)
    assert [sampler.beta_at(u) for u in (0, 5, 10, 20)] == pytest.approx([0.4, 0.7, 1.0, 1.0])


def test_priority_alpha_zero_is_uniform_with_unit_weights():
    sampler = PrioritizedSampler(4, alpha=0.0, beta=1.0, beta_updates=0, eps=1e-6)
    for row in range(4):
        sampler.added(row)
    sampler.update(torch.arange(4), torch.tensor([0.0, 1.0, 10.0, 100.0]))
    indices, weights = sampler.sample(np.random.default_rng(1), 4, 400, updates=0)
    assert np.bincount(indices.numpy()).tolist() == [100] * 4 and weights.eq(1.0).all()


@pytest.mark.parametrize("impl", ["fused", "autograd"])
def test_importance_weights_scale_the_critic_loss_and_td_errors_come_back(impl):
    buffer = filled_buffer()
    update = update_for(buffer, impl, batch=6)
    y, q1, _ = hand_target(update, buffer, 6)
    weights = torch.tensor([1.0, 0.5, 0.25, 1.0, 0.0, 0.75])
    result = update(torch.arange(6), weights)
    assert result.critic_loss == pytest.approx(float((weights * (q1 - y) ** 2).mean()), rel=1e-5)
    torch.testing.assert_close(result.td_error, (q1 - y).abs())
    assert update(torch.arange(6)).td_error is None  # uniform replay: none computed


def test_prioritized_learner_writes_new_priorities_from_the_td_errors():
    learner = build(spec(), small(prioritized=True, priority_alpha=0.7, priority_eps=0.01, batch_size=16))
    rng = np.random.default_rng(7)
    for _ in range(10):
        learner.observe(transition(rng))
    assert learner.sampler.tree.leaves[:10].tolist() == [1.0] * 10
    sampled = {}
    update = learner.update

    def spy(indices, weights=None, actor_step=True):
        result = update(indices, weights, actor_step)
        sampled.update(zip(indices.tolist(), result.td_error.tolist(), strict=True))  # the last one of a row
        return result

    learner.update = spy
    learner.end_episode()
    leaves = learner.sampler.tree.leaves
    for index, error in sampled.items():
        assert leaves[index] == pytest.approx((error + 0.01) ** 0.7, rel=1e-6)
    assert all(leaves[i] == 1.0 for i in range(10) if i not in sampled)


# -- updates per transition ------------------------------------------------------------------------
def test_updates_per_transition_adds_updates_in_proportion_to_the_data_and_carries_the_fraction():
    learner = build(spec(), small(updates_per_episode=1, updates_per_transition=0.3))
    rng = np.random.default_rng(8)
    counts = []
    for length in (7, 7, 3, 0):
        before = learner.updates
        for _ in range(length):
            learner.observe(transition(rng))
        learner.end_episode()
        counts.append(learner.updates - before)
    # credits 2.1 -> 2 (0.1 left), 2.2 -> 2 (0.2 left), 1.1 -> 1 (0.1 left), 0.1 -> 0
    assert counts == [3, 3, 2, 1]
    waiting = build(spec(), small(updates_per_transition=1.0, learning_starts=10))
    for _ in range(9):
        waiting.observe(transition(rng))
    waiting.end_episode()
    assert waiting.updates == 0 and waiting.update_credit == 0.0  # no backlog while the buffer fills


# -- config checks -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"n_step": 5, "buffer_size": 3, "learning_starts": 1}, r"n_step \(5\) must not exceed buffer_size \(3\)"),
        ({"n_step": 0}, r"config\.n_step: expected a value >= 1"),
        ({"twin_critics": True, "policy_delay": 0}, r"config\.policy_delay: expected a value >= 1"),
        ({"policy_delay": -2}, r"config\.policy_delay: expected a value >= 1"),
        ({"prioritized": True, "priority_alpha": 1.5}, r"config\.priority_alpha: expected a value in \[0.0, 1.0\]"),
        ({"priority_alpha": -0.1}, r"config\.priority_alpha: expected a value in"),
        ({"priority_beta": 1.2}, r"config\.priority_beta: expected a value in"),
        ({"prioritized": True, "priority_eps": 0.0}, r"priority_eps must be positive with prioritized replay"),
        ({"target_noise": -0.1}, r"config\.target_noise: expected a value >= 0"),
        ({"target_noise": 0.2, "target_noise_clip": 0.0}, r"target_noise_clip must be positive"),
        ({"learning_starts": 600}, r"learning_starts \(600\) must not exceed buffer_size \(500\)"),
        ({"updates_per_transition": -1.0}, r"config\.updates_per_transition: expected a value >= 0"),
        ({"twin_critics": "yes"}, r"config\.twin_critics: expected true or false"),
        ({"priority_beta_updates": 1.5}, r"config\.priority_beta_updates: expected an integer"),
    ],
)
def test_bad_option_combinations_are_refused_on_load_naming_the_key(options, message):
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config") as err:
        load_run_config(data=mpe_config(**options))
    assert err.match(message)


def test_direct_construction_is_checked_too():
    with pytest.raises(ValueError, match=r"Config: policy_delay: expected a value >= 1, got 0"):
        Config(policy_delay=0).validate()
    with pytest.raises(ValueError, match=r"Config: priority_alpha: expected a value in \[0.0, 1.0\], got 2.0"):
        Config(priority_alpha=2.0).validate()
    with pytest.raises(ValueError, match=r"learner 'ddpg': n_step \(4\) must not exceed buffer_size \(2\)"):
        build(spec(), small(n_step=4, buffer_size=2))


# -- defaults, state, determinism ----------------------------------------------------------------
def test_defaults_leave_the_papers_learner_unchanged():
    config = Config()
    assert (config.n_step, config.twin_critics, config.target_noise, config.policy_delay) == (1, False, 0.0, 1)
    assert (config.prioritized, config.updates_per_transition) == (False, 0.0)
    learner = build(spec(), small())
    assert learner.nstep is None and learner.sampler is None and learner.critic2 is None and learner.noise_rng is None
    assert set(learner.state_dict()) == {
        "actor", "critic", "target_actor", "target_critic", "actor_optimizer", "critic_optimizer", "buffer",
        "explore_rng", "replay_rng", "updates", "transitions",
    }  # fmt: skip
    # explicit n_step=1 / policy_delay=1 are the default path: the same updates, bit for bit
    rng = np.random.default_rng(9)
    ts = [transition(rng) for _ in range(20)]
    results = []
    for learner in (build(spec(), small()), build(spec(), small(n_step=1, policy_delay=1))):
        for t in ts:
            learner.observe(t)
        results.append([learner.end_episode() for _ in range(3)])
    assert results[0] == results[1]


ALL_ON = {
    "n_step": 3, "twin_critics": True, "target_noise": 0.1, "policy_delay": 2, "prioritized": True,
    "priority_beta_updates": 20, "updates_per_transition": 0.1,
}  # fmt: skip


def test_resume_with_every_option_on_reproduces_training_exactly(tmp_path):
    whole = Trainer(load_run_config(data=mpe_config(episodes=6, **ALL_ON)), tmp_path / "whole", progress=False).run()
    Trainer(load_run_config(data=mpe_config(episodes=3, **ALL_ON)), tmp_path / "resumed", progress=False).run()
    resumed = Trainer.resume(tmp_path / "resumed", episodes=6, progress=False).run()
    assert resumed.history == whole.history
    assert any("ddpg/actor_q" in row for row in whole.history)
    a = Trainer.resume(tmp_path / "whole", progress=False).runner.learner("ddpg").state_dict()
    b = Trainer.resume(tmp_path / "resumed", progress=False).runner.learner("ddpg").state_dict()
    for name in ("actor", "critic", "critic2", "target_critic2"):
        for key in a[name]:
            assert torch.equal(a[name][key], b[name][key])
    np.testing.assert_array_equal(a["priorities"]["leaves"], b["priorities"]["leaves"])
    assert torch.equal(torch.as_tensor(a["noise_rng"]), torch.as_tensor(b["noise_rng"]))


def test_jal_with_every_option_on_is_deterministic():
    def curve() -> list:
        result = Trainer(load_run_config(data=mpe_config(joint=True, **ALL_ON)), progress=False).run()
        return [(row["kind"], row.get("ddpg/critic_loss"), row.get("return/agent_0/mean")) for row in result.history]

    first = curve()
    assert any(loss is not None for _, loss, _ in first) and curve() == first


# -- observation scaling ---------------------------------------------------------------------------
@pytest.mark.parametrize("n_step", [1, 3])
def test_box_observation_scaling_maps_the_box_onto_minus_one_one(n_step):
    # A Box(-5, 5) dimension and a Box(0, 10) one map onto [-1, 1]; an unbounded one passes unchanged.
    space = spaces.Box(np.array([-5.0, 0.0, -np.inf], np.float32), np.array([5.0, 10.0, np.inf], np.float32))
    learner_spec = LearnerSpec("ddpg", ("a",), space, spaces.Box(0, 1, (2,)), np.random.SeedSequence(0))
    scaled = build(learner_spec, small(observation_scaling="box", n_step=n_step))
    plain = build(learner_spec, small(n_step=n_step))
    obs = np.array([2.5, 10.0, 7.0], np.float32)
    np.testing.assert_allclose(scaled._input(obs), [0.5, 1.0, 7.0])
    # The actor sees the scaled observation: the same networks, fed the scaled values by hand, agree.
    np.testing.assert_array_equal(scaled.policy_unit(obs), plain.policy_unit(np.array([0.5, 1.0, 7.0], np.float32)))
    # And so does the replay buffer, both halves of the transition.
    t = Transition(
        "a", obs, np.array([0.2, 0.8], np.float32), 1.0, np.array([-5.0, 0.0, 1.0], np.float32), 1.0, True, False
    )
    scaled.observe(t)
    scaled.end_episode()
    stored = scaled.buffer.storage.numpy()[0]
    np.testing.assert_allclose(stored[scaled.buffer.obs_columns], [0.5, 1.0, 7.0])
    np.testing.assert_allclose(stored[scaled.buffer.next_obs_columns], [-1.0, -1.0, 1.0])


def test_observation_scaling_none_is_the_paper_path():
    with pytest.raises(ValueError, match=r"observation_scaling: expected one of \['none', 'box'\]"):
        build(spec(), small(observation_scaling="unit"))
    assert build(spec(), small()).obs_centre is None


# -- input features ------------------------------------------------------------------------------
def free_kick_observation() -> np.ndarray:
    obs = np.zeros(18, np.float32)
    obs[0:3] = [1.0, 1.0, math.pi / 2]  # own pose: facing +y
    obs[3:6] = [2.0, -2.5, 0.0]  # teammate: facing +x
    obs[6:8], obs[8:10], obs[10:12] = [1.0, 2.0], [0.0, 1.0], [1.5, 1.5]  # ball, its velocity, defender
    return obs


def test_free_kick_egocentric_features_by_hand():
    from agents.ddpg.features import free_kick_egocentric

    obs = free_kick_observation()
    features = free_kick_egocentric(obs)
    assert features.shape == (44,) and features.dtype == np.float32
    np.testing.assert_array_equal(features[:18], obs)
    # Own frame (heading +y): forward is +y, left is -x. Ball 1 m ahead, rolling away at 1 m/s.
    own = [0, 1, 1, 0, 1, 0, 1, -0.25, -3.5, -1.75, -3.5, 0.5, -0.5]
    # Teammate's frame (heading +x): the world's axes. Left post (4.5, 0.75) is (2.5, 3.25) away.
    mate = [1, 0, -1, 4.5, 0, 1, math.hypot(1, 4.5), 2.5, 3.25, 2.5, 1.75, -0.5, 4.0]
    np.testing.assert_allclose(features[18:31], own, atol=1e-6)
    np.testing.assert_allclose(features[31:], mate, atol=1e-6)
    # A batch gives each row's features.
    batch = np.stack([obs, np.roll(obs, 1)])
    np.testing.assert_array_equal(free_kick_egocentric(batch)[1], free_kick_egocentric(batch[1]))


def test_free_kick_egocentric_teammate_features_by_hand():
    from agents.ddpg.features import free_kick_egocentric, free_kick_egocentric_teammate

    obs = free_kick_observation()
    features, plain = free_kick_egocentric_teammate(obs), free_kick_egocentric(obs)
    assert features.shape == (48,) and features.dtype == np.float32
    # Each attacker's 13 values as free_kick_egocentric has them, then the other attacker in its frame.
    np.testing.assert_array_equal(features[:31], plain[:31])
    np.testing.assert_array_equal(features[33:46], plain[31:])
    # Own frame (heading +y from (1, 1)): the teammate at (2, -2.5) is 3.5 m behind and 1 m to the right.
    np.testing.assert_allclose(features[31:33], [-3.5, -1.0], atol=1e-6)
    # Teammate's frame (heading +x from (2, -2.5)): the observer is 1 m behind and 3.5 m to the left.
    np.testing.assert_allclose(features[46:48], [-1.0, 3.5], atol=1e-6)
    batch = np.stack([obs, np.roll(obs, 1)])
    np.testing.assert_array_equal(free_kick_egocentric_teammate(batch)[1], free_kick_egocentric_teammate(batch[1]))


def test_free_kick_no_time_drops_exactly_the_time_bits():
    from agents.ddpg.features import free_kick_no_time

    obs = free_kick_observation()
    obs[13:] = [0, 1, 0, 1, 1]  # 11 s
    features = free_kick_no_time(obs)
    assert features.shape == (13,) and features.dtype == np.float32
    np.testing.assert_array_equal(features, obs[:13])
    # Two states that differ only in their clock read the same.
    later = obs.copy()
    later[13:] = [1, 0, 1, 0, 0]
    np.testing.assert_array_equal(free_kick_no_time(later), features)
    np.testing.assert_array_equal(free_kick_no_time(np.stack([obs, later])), np.stack([features, features]))
    with pytest.raises(ValueError, match=r"'free_kick_no_time' needs the free kick's 18-value observation.*\(13,\)"):
        free_kick_no_time(features)


def test_observation_features_feed_the_networks_and_the_buffer():
    from agents.ddpg.features import free_kick_egocentric

    space = spaces.Box(-10, 10, (18,))
    learner_spec = LearnerSpec("team", ("a",), space, spaces.Box(0, 1, (2,)), np.random.SeedSequence(0))
    learner = build(learner_spec, small(observation_features="free_kick_egocentric"))
    assert learner.actor.in_size == 44 and learner.critic.in_size == 46
    obs = free_kick_observation()
    np.testing.assert_array_equal(learner._input(obs), free_kick_egocentric(obs))
    learner.observe(Transition("a", obs, np.array([0.2, 0.8], np.float32), 1.0, obs[::-1].copy(), 1.0, True, False))
    learner.end_episode()
    stored = learner.buffer.storage.numpy()[0]
    np.testing.assert_array_equal(stored[learner.buffer.obs_columns], free_kick_egocentric(obs))
    np.testing.assert_array_equal(stored[learner.buffer.next_obs_columns], free_kick_egocentric(obs[::-1].copy()))


def test_observation_features_refuse_what_they_cannot_read():
    with pytest.raises(ValueError, match=r"learner 'ddpg'.*'free_kick_egocentric' needs 18-value observations, got 3"):
        build(spec(), small(observation_features="free_kick_egocentric"))
    with pytest.raises(ValueError, match=r"observation_features='free_kick_egocentric'.*observation_scaling: none"):
        small(observation_features="free_kick_egocentric", observation_scaling="box").validate()
    expected = (
        r"observation_features: expected one of "
        r"\['none', 'free_kick_egocentric', 'free_kick_egocentric_teammate', 'free_kick_no_time'\]"
    )
    with pytest.raises(ValueError, match=expected):
        build(spec(), small(observation_features="egocentric"))
