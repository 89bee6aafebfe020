"""The actor's gradient through its logistic output: the exact chain rule, or inverting gradients.

With the exact rule an output saturated at 0 or 1 gets a gradient of ``a (1 - a)`` times the critic's, about
nothing: on the free kick the receiver's kick selector sits at ``a < 1e-3`` after a few thousand episodes and
the actor can never make it kick again (docs/results/ddpg_efficient.md). ``actor_gradient: inverting``
(Hausknecht and Stone, 2016) scales the critic's gradient by the room left toward the bound it points to.
"""

import numpy as np
import pytest
import torch

from agents.config import ConfigError, load_run_config
from agents.ddpg import Config, build
from agents.ddpg.networks import MLP
from agents.ddpg.replay import ReplayBuffer
from agents.ddpg.update import DDPGUpdate, inverted_logistic_grad
from tests.test_ddpg_learner import mpe_config
from tests.test_ddpg_options import small, spec, transition, update_for


def test_inverted_gradient_scales_by_the_room_left_toward_the_bound_it_points_to():
    action = torch.tensor([0.001, 0.999, 0.5, 0.001, 0.999])
    grad = torch.tensor([-1.0, -1.0, 2.0, 3.0, 0.5])  # dL/da < 0: the loss asks to raise a
    want = torch.tensor([-0.999, -0.001, 1.0, 0.003, 0.4995])
    torch.testing.assert_close(inverted_logistic_grad(grad.clone(), action), want)
    # the exact rule would give a saturated output almost nothing back
    assert abs(float(-1.0 * 0.001 * 0.999)) < 1e-3


def saturated_update(impl: str, actor_gradient: str) -> DDPGUpdate:
    """A one-output actor saturated at 0 and a fixed critic that prefers larger actions (Q = 5 a)."""
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(16, obs_size=2, action_size=1)
    for _ in range(16):
        buffer.add(rng.normal(size=2), rng.random(1), 0.0, rng.normal(size=2), 1.0, True, False)
    actor, target_actor = MLP(2, 1, (4,), "sigmoid", rng), MLP(2, 1, (4,), "sigmoid", rng)
    critic, target_critic = MLP(3, 1, (4,), "linear", rng), MLP(3, 1, (4,), "linear", rng)
    with torch.no_grad():
        actor.layers[-1].bias.fill_(-12.0)  # sigmoid(-12 + small) < 1e-5
        for layer in critic.layers:
            layer.weight.zero_()
            layer.bias.zero_()
        critic.layers[0].weight[0, 2] = 1.0  # hidden unit 0 = relu(a), Q = 5 * hidden 0
        critic.layers[0].bias[0] = 0.1
        critic.layers[1].weight[0, 0] = 5.0
    # Plain SGD shows the gradient itself (Adam rescales a consistently tiny gradient, which hides it here
    # but not in a real batch, where the saturated states' pushes are outweighed by the others).
    actor_opt = torch.optim.SGD(actor.parameters(), lr=0.5)
    critic_opt = torch.optim.SGD(critic.parameters(), lr=0.0)  # the critic stays as set
    return DDPGUpdate(
        actor, critic, target_actor, target_critic, actor_opt, critic_opt, buffer,
        gamma=0.9, tau=0.01, batch_size=16, impl=impl, actor_gradient=actor_gradient,
    )  # fmt: skip


@pytest.mark.parametrize("impl", ["fused", "autograd"])
def test_a_saturated_output_comes_back_only_with_inverting_gradients(impl):
    obs = torch.from_numpy(np.random.default_rng(1).normal(size=(16, 2)).astype(np.float32))
    outputs = {}
    for actor_gradient in ("logistic", "inverting"):
        update = saturated_update(impl, actor_gradient)
        for _ in range(60):
            update(torch.arange(16))
        with torch.no_grad():
            outputs[actor_gradient] = float(update.actor(obs).mean())
    assert outputs["logistic"] < 1e-3  # stuck: the critic's push never reaches the logits
    assert outputs["inverting"] > 0.5  # back in the interior, toward the critic's preference


def test_fused_matches_autograd_with_inverting_gradients():
    buffer = ReplayBuffer(200, obs_size=5, action_size=3)
    rng = np.random.default_rng(6)
    for _ in range(200):
        buffer.add(rng.normal(size=5), rng.random(3), rng.normal(), rng.normal(size=5),
                   float(rng.integers(1, 6)), bool(rng.random() < 0.2), False)  # fmt: skip
    sides = [update_for(buffer, impl, batch=32, actor_gradient="inverting") for impl in ("fused", "autograd")]
    sample = np.random.default_rng(8)
    for _ in range(10):
        indices = buffer.sample_indices(sample, 32)
        got, want = (side(indices) for side in sides)
        assert got.actor_q == pytest.approx(want.actor_q, rel=1e-4)
    for a, b in zip(sides[0].actor.parameters(), sides[1].actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def test_the_default_is_the_exact_chain_rule_and_the_same_updates():
    assert Config().actor_gradient == "logistic"
    rng = np.random.default_rng(9)
    ts = [transition(rng) for _ in range(20)]
    results = []
    for learner in (build(spec(), small()), build(spec(), small(actor_gradient="logistic"))):
        for t in ts:
            learner.observe(t)
        results.append([learner.end_episode() for _ in range(3)])
    assert results[0] == results[1]
    inverting = build(spec(), small(actor_gradient="inverting"))
    for t in ts:
        inverting.observe(t)
    assert [inverting.end_episode() for _ in range(3)] != results[0]


def test_an_unknown_actor_gradient_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config\.actor_gradient"):
        load_run_config(data=mpe_config(actor_gradient="straight"))
    expected = r"Config: actor_gradient: expected one of \['logistic', 'inverting'\], got 'straight'"
    with pytest.raises(ValueError, match=expected):
        Config(actor_gradient="straight").validate()
