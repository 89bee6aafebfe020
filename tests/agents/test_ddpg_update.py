"""DDPG replay buffer and update: ring buffer, sampling, the semi-Markov target, fused == autograd."""

import numpy as np
import pytest
import torch

from agents.ddpg.networks import MLP
from agents.ddpg.replay import ReplayBuffer
from agents.ddpg.update import DDPGUpdate


def _add(buffer: ReplayBuffer, value: float, terminated: bool = False, truncated: bool = False, elapsed=1.0):
    obs = np.full(buffer.obs_size, value, np.float32)
    action = np.full(buffer.action_size, value / 100, np.float32)
    buffer.add(obs, action, value, obs + 1, elapsed, terminated, truncated)


def test_replay_buffer_stores_every_column():
    buffer = ReplayBuffer(4, obs_size=3, action_size=2)
    buffer.add(np.array([1, 2, 3]), np.array([0.25, 0.5]), -1.5, np.array([4, 5, 6]), 3.0, True, False)
    buffer.add(np.zeros(3), np.zeros(2), 2.0, np.zeros(3), 1.0, False, True)
    row = buffer.storage[0]
    assert row[buffer.obs_columns].tolist() == [1, 2, 3]
    assert row[buffer.action_columns].tolist() == [0.25, 0.5]
    assert row[buffer.next_obs_columns].tolist() == [4, 5, 6]
    assert row[buffer.reward_column] == -1.5 and row[buffer.elapsed_column] == 3.0
    assert row[buffer.terminated_column] == 1.0 and row[buffer.truncated_column] == 0.0
    assert buffer.storage[1, buffer.terminated_column] == 0.0 and buffer.storage[1, buffer.truncated_column] == 1.0
    assert buffer.obs_action_columns == slice(0, 5)  # the critic's input is one column slice


def test_replay_buffer_wraps_around_and_samples_only_written_rows():
    buffer = ReplayBuffer(5, obs_size=2, action_size=1)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="empty"):
        buffer.sample_indices(rng, 3)
    for value in range(3):
        _add(buffer, value)
    assert len(buffer) == 3 and buffer.position == 3
    rows = buffer.gather(buffer.sample_indices(rng, 2000))
    assert set(rows[:, buffer.reward_column].tolist()) == {0.0, 1.0, 2.0}  # never an unwritten (zero) row beyond
    for value in range(3, 8):
        _add(buffer, value)
    assert len(buffer) == 5 and buffer.position == 3
    assert buffer.storage[:, buffer.reward_column].tolist() == [5, 6, 7, 3, 4]  # the oldest were overwritten
    rows = buffer.gather(buffer.sample_indices(rng, 2000))
    assert set(rows[:, buffer.reward_column].tolist()) == {3.0, 4.0, 5.0, 6.0, 7.0}


def test_replay_buffer_state_round_trip_and_bad_state():
    buffer = ReplayBuffer(4, obs_size=2, action_size=1)
    for value in range(6):
        _add(buffer, value)
    state = buffer.state_dict()
    other = ReplayBuffer(4, obs_size=2, action_size=1)
    other.load_state_dict(state)
    assert torch.equal(other.storage, buffer.storage) and (other.size, other.position) == (4, 2)
    with pytest.raises(ValueError, match="expected shape"):
        ReplayBuffer(4, obs_size=3, action_size=1).load_state_dict(state)


def _networks(obs_size: int, action_size: int, seed: int, impl: str, buffer: ReplayBuffer, batch: int, gamma=0.9):
    rng = np.random.default_rng(seed)
    actor = MLP(obs_size, action_size, (16, 12, 8), "sigmoid", rng)
    critic = MLP(obs_size + action_size, 1, (16, 12, 8), "linear", rng)
    target_actor = MLP(obs_size, action_size, (16, 12, 8), "sigmoid", rng)
    target_critic = MLP(obs_size + action_size, 1, (16, 12, 8), "linear", rng)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=1e-3, fused=True)
    critic_opt = torch.optim.Adam(critic.parameters(), lr=1e-3, fused=True)
    update = DDPGUpdate(
        actor, critic, target_actor, target_critic, actor_opt, critic_opt, buffer,
        gamma=gamma, tau=0.01, batch_size=batch, impl=impl,
    )  # fmt: skip
    return update


def test_target_uses_gamma_to_the_duration_and_no_bootstrap_on_termination():
    """A hand-computed batch: the critic's loss after zero steps equals mean((Q - y)^2) with y by hand."""
    buffer = ReplayBuffer(8, obs_size=2, action_size=1)
    rewards = [1.0, -2.0, 0.5, 3.0]
    elapsed = [1.0, 3.0, 5.0, 2.0]
    terminated = [False, False, True, False]
    truncated = [False, True, False, False]  # truncation still bootstraps
    rng = np.random.default_rng(4)
    obs = rng.normal(size=(4, 2)).astype(np.float32)
    next_obs = rng.normal(size=(4, 2)).astype(np.float32)
    actions = rng.random((4, 1)).astype(np.float32)
    for i in range(4):
        buffer.add(obs[i], actions[i], rewards[i], next_obs[i], elapsed[i], terminated[i], truncated[i])
    for impl in ("fused", "autograd"):
        update = _networks(2, 1, seed=5, impl=impl, buffer=buffer, batch=4, gamma=0.8)
        with torch.no_grad():
            q_next = update.target_critic(
                torch.cat([torch.from_numpy(next_obs), update.target_actor(torch.from_numpy(next_obs))], 1)
            ).squeeze(1)
            q = update.critic(torch.from_numpy(np.concatenate([obs, actions], 1))).squeeze(1)
        expected_y = [rewards[i] + (0 if terminated[i] else 0.8 ** elapsed[i] * float(q_next[i])) for i in range(4)]
        expected_loss = float(np.mean((q.numpy() - np.array(expected_y)) ** 2))
        result = update(torch.arange(4))
        assert result.critic_loss == pytest.approx(expected_loss, rel=1e-5), impl


def test_fused_update_matches_the_autograd_reference():
    buffer = ReplayBuffer(500, obs_size=6, action_size=3)
    rng = np.random.default_rng(6)
    for _ in range(500):
        buffer.add(
            rng.normal(size=6), rng.random(3), rng.normal(), rng.normal(size=6),
            float(rng.integers(1, 6)), bool(rng.random() < 0.2), bool(rng.random() < 0.1),
        )  # fmt: skip
    fused = _networks(6, 3, seed=7, impl="fused", buffer=buffer, batch=64)
    reference = _networks(6, 3, seed=7, impl="autograd", buffer=buffer, batch=64)
    sample_rng = np.random.default_rng(8)
    for _ in range(20):
        indices = buffer.sample_indices(sample_rng, 64)
        got, want = fused(indices), reference(indices)
        assert got.critic_loss == pytest.approx(want.critic_loss, rel=1e-4, abs=1e-6)
        assert got.actor_q == pytest.approx(want.actor_q, rel=1e-4, abs=1e-6)
    for name in ("actor", "critic", "target_actor", "target_critic"):
        for a, b in zip(getattr(fused, name).parameters(), getattr(reference, name).parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)
    pairs = zip(fused.target_actor.parameters(), fused.actor.parameters(), strict=True)
    assert all(not torch.equal(a, b) for a, b in pairs)  # targets lag behind (tau = 0.01)


def test_update_refuses_a_wrong_batch():
    buffer = ReplayBuffer(10, obs_size=2, action_size=1)
    _add(buffer, 1.0)
    update = _networks(2, 1, seed=0, impl="fused", buffer=buffer, batch=4)
    with pytest.raises(ValueError, match="needs 4 row indices"):
        update(torch.zeros(3, dtype=torch.int64))
    with pytest.raises(ValueError, match="update_impl must be one of"):
        _networks(2, 1, seed=0, impl="jit", buffer=buffer, batch=4)
