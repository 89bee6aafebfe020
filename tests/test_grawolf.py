"""GraWoLF: WoLF's convergence on matching pennies, the winning test, the critic's lazy trace, save/load."""

import numpy as np
import pytest
from gymnasium import spaces

from agents import checkpoint
from agents.base import LearnerSpec, Transition
from agents.config import load_run_config
from agents.grawolf import AVG, COUNT, THETA, Config, GraWoLF, is_winning
from agents.trainer import Trainer


def make(obs_space, n_actions=2, seed=0, agents=("a",), **config) -> GraWoLF:
    spec = LearnerSpec("test", tuple(agents), obs_space, spaces.Discrete(n_actions), np.random.SeedSequence(seed))
    return GraWoLF(spec, Config(**config))


def matching_pennies(variant: str, seed: int, episodes: int) -> np.ndarray:
    """Self-play on matching pennies; the row player's P(heads) every 50 rounds."""
    learner = {
        "type": "grawolf",
        "config": {
            "variant": variant,
            "delta_win": 0.02,
            "delta_lose": 0.08,
            "beta": 0.2,
            "gamma": 0.9,
            "time_unit": "steps",
        },
    }
    data = {
        "seed": seed,
        "env": {"id": "matrix_game", "kwargs": {"game": "matching_pennies"}},
        "learners": {side: {**learner, "agents": [side]} for side in ("row", "column")},
        "train": {"progress": "off"},
    }
    trainer = Trainer(load_run_config(data=data))
    row = trainer.runner.learner("row")
    trajectory = []
    for block in range(episodes // 50):
        trainer.config.train.episodes = 50 * (block + 1)
        trainer.run()
        trajectory.append(row.policy(0)[0])
    return np.array(trajectory)


def test_wolf_converges_to_the_mixed_equilibrium_where_a_fixed_rate_cycles_away():
    wolf = matching_pennies("wolf", seed=0, episodes=6000)
    fast = matching_pennies("fast", seed=0, episodes=6000)
    late = slice(len(wolf) // 2, None)
    # WoLF ends near (0.5, 0.5); the fixed (losing) rate spirals out to the pure strategies.
    assert np.abs(wolf[late] - 0.5).mean() < 0.1
    assert np.abs(fast[late] - 0.5).mean() > 0.4
    assert abs(wolf[-1] - 0.5) < 0.15


def test_winning_test_on_a_hand_computed_case():
    q = np.array([1.0, 0.0])
    # The current policy puts 0.7 on the better action, the average policy 0.5: 0.7 > 0.5, winning.
    assert is_winning(np.array([0.7, 0.3]), np.array([0.5, 0.5]), q)
    assert not is_winning(np.array([0.3, 0.7]), np.array([0.5, 0.5]), q)  # 0.3 < 0.5: losing
    assert not is_winning(np.array([0.5, 0.5]), np.array([0.5, 0.5]), q)  # equal: not winning (strict)
    q3 = np.array([2.0, -1.0, 0.5])
    pi, avg = np.array([0.2, 0.2, 0.6]), np.array([0.3, 0.5, 0.2])  # 0.4 - 0.2 + 0.3 = 0.5 v 0.6 - 0.5 + 0.1 = 0.2
    assert is_winning(pi, avg, q3)


def test_actor_step_is_the_policy_gradient_with_the_advantage():
    learner = make(
        spaces.Discrete(1), n_actions=2, variant="fast", delta_lose=0.5, beta=0.0, gamma=0.9, time_unit="steps"
    )
    learner.table[[0, 1], THETA] = [0.3, -0.2]  # rows of (s=0, a=0) and (s=0, a=1)
    learner.table[[0, 1], 3] = [1.0, -1.0]  # W: Q(0, 0) = 1, Q(0, 1) = -1
    learner.start_episode(["a"])
    action = learner.act("a", 0)
    pi = np.exp([0.3, -0.2]) / np.exp([0.3, -0.2]).sum()
    q = np.array([1.0, -1.0])
    expected = np.array([0.3, -0.2]) + 0.5 * pi * (q - pi @ q)  # gamma^0 at the first decision
    learner.observe(Transition("a", 0, action, 1.0, 0, 1.0, True, False, 0.0))
    assert np.allclose(learner.table[[0, 1], THETA], expected)
    # The average weights: one update each, so the running mean is the new value itself.
    assert np.allclose(learner.table[[0, 1], COUNT], 1.0)
    assert np.allclose(learner.table[[0, 1], AVG], expected)
    assert learner.end_episode()["win_rate_share"] == 0.0  # fast never uses delta_win


def test_lazy_trace_critic_equals_dense_sarsa_lambda():
    """The critic against Sarsa(lambda) with an explicit, dense eligibility trace."""
    n_states, n_actions = 4, 3
    gamma, lam, beta = 0.8, 0.9, 0.3
    learner = make(
        spaces.Discrete(n_states),
        n_actions,
        seed=3,
        gamma=gamma,
        lam=lam,
        beta=beta,
        decision_rule=False,
        time_unit="steps",
        delta_win=0.0,
        delta_lose=0.0,
    )
    rng = np.random.default_rng(7)
    w = np.zeros(n_states * n_actions)
    for _episode in range(3):
        learner.start_episode(["a"])
        e = np.zeros_like(w)
        state = 0
        action = learner.act("a", state)
        previous_elapsed = None
        for step in range(12):
            next_state = int(rng.integers(n_states))
            reward, elapsed = float(rng.normal()), float(rng.choice([1.0, 2.0, 0.5]))
            done = step == 11
            transition = Transition("a", state, action, reward, next_state, elapsed, done, False, float(step))
            learner.observe(transition)
            next_action = None if done else learner.act("a", next_state)
            # The reference: e <- gamma^dt lambda e + phi; w <- w + beta delta e.
            if previous_elapsed is not None:
                e *= gamma**previous_elapsed * lam
            e[state * n_actions + action] += 1.0
            bootstrap = 0.0 if done else w[next_state * n_actions + next_action]
            delta = reward + gamma**elapsed * bootstrap - w[state * n_actions + action]
            w += beta * delta * e
            previous_elapsed = elapsed
            if not done:
                q_now = np.concatenate([learner.q_values(s) for s in range(n_states)])
                assert np.allclose(q_now, w, atol=1e-10)
            state, action = next_state, next_action
        learner.end_episode()
        assert np.allclose(learner.table[:, 3], w, atol=1e-10)  # folded into W at the end


def test_decision_rule_keeps_the_action_and_merges_the_steps():
    learner = make(spaces.Box(-1, 1, (2,)), n_actions=3, tile_widths=[0.8, 0.8], gamma=0.5, time_unit="steps")
    learner.start_episode(["a"])
    obs = np.array([0.1, 0.1], dtype=np.float32)
    action = learner.act("a", obs)
    same = obs + np.float32(1e-4)  # same tiles
    learner.observe(Transition("a", obs, action, 1.0, same, 1.0, False, False, 0.0))
    assert learner.updates == 0  # no new decision, no update
    assert learner.act("a", same) == action
    memory = learner._memory["a"]
    assert memory.pending_reward == 1.0 and memory.pending_elapsed == 1.0
    learner.observe(Transition("a", same, action, 1.0, same, 1.0, False, False, 1.0))
    assert memory.pending_reward == 1.0 + 0.5 * 1.0 and memory.pending_elapsed == 2.0


def test_save_load_round_trip_restores_identical_actions():
    data = {
        "learners": {
            "attacker": {"type": "grawolf", "agents": ["attacker"]},
            "defender": {"type": "grawolf", "agents": ["defender"]},
        },
        "train": {"episodes": 30, "progress": "off"},
    }
    config = load_run_config(data=data)
    trainer = Trainer(config)
    trainer.run()
    learner = trainer.runner.learner("attacker")
    saved = checkpoint.decode_state(checkpoint.encode_state({"s": learner.state_dict()}), "memory")["s"]
    copy = Trainer(load_run_config(data=data)).runner.learner("attacker")
    copy.load_state_dict(saved)
    rng = np.random.default_rng(0)
    observations = rng.uniform(-1, 1, (50, 7)).astype(np.float32)
    observations[:, 0] = np.abs(observations[:, 0])
    learner.start_episode(["attacker"])
    copy.start_episode(["attacker"])
    actions = [learner.act("attacker", o) for o in observations]
    assert actions == [copy.act("attacker", o) for o in observations]
    assert np.array_equal(learner.table, copy.table)
    assert len(set(actions)) > 1


def test_wolf_needs_the_slower_rate_when_winning():
    with pytest.raises(ValueError, match="delta_win"):
        Config(delta_win=5.0, delta_lose=1.0).validate()
    with pytest.raises(TypeError, match="Discrete action"):
        GraWoLF(
            LearnerSpec("x", ("a",), spaces.Discrete(1), spaces.Box(-1, 1, (1,)), np.random.SeedSequence(0)), Config()
        )


@pytest.mark.parametrize("shared", [False, True], ids=["one learner per side", "one learner for both"])
def test_cached_blocks_give_the_same_learning_as_gathering_every_time(monkeypatch, shared):
    """A decision keeps its gathered rows for its update; gathering them again must change nothing."""
    if shared:
        learners = {"both": {"type": "grawolf", "agents": ["attacker", "defender"]}}
    else:
        learners = {side: {"type": "grawolf", "agents": [side]} for side in ("attacker", "defender")}
    data = {"learners": learners, "train": {"episodes": 40, "progress": "off"}}

    def tables(force_gather: bool) -> list[np.ndarray]:
        trainer = Trainer(load_run_config(data=data))
        if force_gather:
            update = GraWoLF._update

            def stale_update(self, agent, memory, decision):
                decision.version = -1  # every decision marked stale: its block and Q(s, a) gathered again
                return update(self, agent, memory, decision)

            monkeypatch.setattr(GraWoLF, "_update", stale_update)
        trainer.run()
        monkeypatch.undo()
        return [c.learner.table.copy() for c in trainer.runner.controllers]

    cached, gathered = tables(False), tables(True)
    for a, b in zip(cached, gathered, strict=True):
        assert np.abs(a).sum() > 0
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_a_learner_saved_mid_episode_continues_as_the_original():
    """The open decision is saved without its gathered rows; the restored learner gathers them again."""
    box = spaces.Box(-1, 1, (2,))
    rng = np.random.default_rng(4)
    observations = rng.uniform(-1, 1, (40, 2)).astype(np.float32)
    rewards = rng.normal(size=40)

    def play(learner, steps):
        for k in steps:
            obs, next_obs = observations[k], observations[k + 1]
            action = learner.act("a", obs)
            learner.observe(Transition("a", obs, action, float(rewards[k]), next_obs, 0.1, False, False, 0.1 * k))

    original = make(box, n_actions=3, seed=5, tile_widths=[0.5, 0.5])
    original.start_episode(["a"])
    play(original, range(15))
    state = checkpoint.decode_state(checkpoint.encode_state({"s": original.state_dict()}), "memory")["s"]
    restored = make(box, n_actions=3, seed=5, tile_widths=[0.5, 0.5])
    restored.load_state_dict(state)
    assert restored._memory["a"].decision is not None  # saved mid-episode: an open decision
    play(original, range(15, 39))
    play(restored, range(15, 39))
    np.testing.assert_allclose(restored.table, original.table, rtol=1e-12, atol=1e-15)
    assert restored.updates == original.updates > 30


def test_a_joint_learner_without_the_decision_rule_acts_as_observe_decided():
    """A joint learner's team observation is a new array at every call: act() must still hand out the
    decision observe() made (and bootstrapped from), not draw a second action."""
    from agents.base import LearnerSpec, Transition
    from agents.grawolf import Config, build

    obs_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    spec = LearnerSpec("team", ("team",), obs_space, spaces.Discrete(6), np.random.SeedSequence(3), ("a", "b"))
    config = Config(decision_rule=False, num_tilings=2, tile_widths=[0.5, 0.5], table_log2=8, time_unit="steps")
    learner = build(spec, config)
    learner.start_episode(["team"])
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, 2).astype(np.float32)
    action = learner.act("team", obs)
    for step in range(200):
        next_obs = rng.uniform(-1, 1, 2).astype(np.float32)
        learner.observe(Transition("team", obs, action, 0.1, next_obs, 1.0, False, False, float(step)))
        planned = learner._memory_of("team").decision.action
        action = learner.act("team", next_obs.copy())  # equal, not the same object
        assert action == planned + learner.action_start, step
        obs = next_obs
