"""DDPG networks: the paper's shapes and output ranges, the action map onto the Box, exploration."""

import numpy as np
import pytest
import torch
from gymnasium import spaces

from agents.ddpg.actions import BoxScaling, Gaussian, MacroEpsilon, make_exploration
from agents.ddpg.networks import MLP, soft_update

FREE_KICK_ACTION = spaces.Box(
    low=np.array([0, 0, -1, -1, -1], dtype=np.float32), high=np.ones(5, dtype=np.float32), dtype=np.float32
)
JOINT_ACTION = spaces.Box(np.tile(FREE_KICK_ACTION.low, 2), np.tile(FREE_KICK_ACTION.high, 2), dtype=np.float32)


@pytest.mark.parametrize(("n_actions", "critic_in"), [(5, 23), (10, 28)])
def test_networks_have_the_papers_shapes_and_output_ranges(n_actions, critic_in):
    rng = np.random.default_rng(0)
    actor = MLP(18, n_actions, (64, 48, 32), "sigmoid", rng)
    critic = MLP(critic_in, 1, (64, 48, 32), "linear", rng)
    assert [tuple(layer.weight.shape) for layer in actor.layers] == [(64, 18), (48, 64), (32, 48), (n_actions, 32)]
    assert [tuple(layer.weight.shape) for layer in critic.layers] == [(64, critic_in), (48, 64), (32, 48), (1, 32)]
    x = torch.from_numpy(rng.normal(0, 50, (256, 18)).astype(np.float32))  # large inputs saturate the logistic
    out = actor(x)
    assert out.shape == (256, n_actions) and out.min() >= 0 and out.max() <= 1
    assert out.min() < 0.01 and out.max() > 0.99
    q = critic(torch.cat([x, out], dim=1))
    assert q.shape == (256, 1) and (q.min() < 0 < q.max())  # linear: unbounded, both signs


def test_initial_weights_follow_the_seed_only():
    a = MLP(18, 5, (64, 48, 32), "sigmoid", np.random.default_rng(7))
    torch.manual_seed(123)  # torch's global RNG must play no part
    b = MLP(18, 5, (64, 48, 32), "sigmoid", np.random.default_rng(7))
    c = MLP(18, 5, (64, 48, 32), "sigmoid", np.random.default_rng(8))
    for pa, pb, pc in zip(a.parameters(), b.parameters(), c.parameters(), strict=True):
        assert torch.equal(pa, pb) and not torch.equal(pa, pc)
    for layer in a.layers:  # PyTorch's nn.Linear distribution: uniform in +-1/sqrt(fan_in)
        bound = 1 / np.sqrt(layer.in_features)
        assert layer.weight.abs().max() <= bound and layer.bias.abs().max() <= bound
        assert layer.weight.abs().max() > 0.9 * bound


def test_numpy_acting_path_matches_torch_and_follows_weight_updates():
    rng = np.random.default_rng(1)
    actor = MLP(18, 10, (64, 48, 32), "sigmoid", rng)
    obs = rng.normal(size=18).astype(np.float32)
    expected = actor(torch.from_numpy(obs)[None])[0].detach().numpy()
    np.testing.assert_allclose(actor.act_numpy(obs), expected, rtol=1e-5, atol=1e-6)
    with torch.no_grad():
        for parameter in actor.parameters():
            parameter.mul_(0.5)  # in place, as optimisers and soft updates write
    expected = actor(torch.from_numpy(obs)[None])[0].detach().numpy()
    np.testing.assert_allclose(actor.act_numpy(obs), expected, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("output", ["sigmoid", "linear"])
def test_hand_written_backward_matches_autograd(output):
    rng = np.random.default_rng(2)
    net = MLP(28, 3, (64, 48, 32), output, rng)
    x = torch.from_numpy(rng.normal(size=(300, 28)).astype(np.float32))
    weights = torch.from_numpy(rng.normal(size=(300, 3)).astype(np.float32))
    # autograd reference: loss = sum(weights * linear_output)
    net.zero_grad()
    linear = net.layers[-1](torch.relu(net.layers[2](torch.relu(net.layers[1](torch.relu(net.layers[0](x)))))))
    (weights * linear).sum().backward()
    expected = [p.grad.clone() for p in net.parameters()]
    net.zero_grads_allocated()
    work = net.workspace(300)
    with torch.no_grad():
        out = net.forward_cached(x, work)
        torch.testing.assert_close(out, net(x))
        first = net.backward(x, work, weights, write_grads=True)
    for got, want in zip((p.grad for p in net.parameters()), expected, strict=True):
        torch.testing.assert_close(got, want, rtol=1e-4, atol=1e-5)
    # the returned gradient w.r.t. the first linear output gives dL/dx through layers[0].weight
    x_grad = x.clone().requires_grad_(True)
    linear = net.layers[-1](torch.relu(net.layers[2](torch.relu(net.layers[1](torch.relu(net.layers[0](x_grad)))))))
    (weights * linear).sum().backward()
    torch.testing.assert_close(first @ net.layers[0].weight, x_grad.grad, rtol=1e-4, atol=1e-5)


def test_soft_update_moves_targets_by_exactly_tau():
    targets = [torch.zeros(3, 2), torch.full((4,), 2.0)]
    sources = [torch.ones(3, 2), torch.full((4,), 4.0)]
    soft_update(targets, sources, 0.25)
    assert torch.equal(targets[0], torch.full((3, 2), 0.25))
    assert torch.equal(targets[1], torch.full((4,), 2.5))
    soft_update(targets, sources, 1.0)
    assert torch.equal(targets[0], sources[0]) and torch.equal(targets[1], sources[1])


# -- the map onto the Box ---------------------------------------------------------------------------
def test_action_mapping_onto_the_box_is_exact():
    scaling = BoxScaling(FREE_KICK_ACTION)
    np.testing.assert_array_equal(scaling.to_env(np.zeros(5)), FREE_KICK_ACTION.low)
    np.testing.assert_array_equal(scaling.to_env(np.ones(5)), FREE_KICK_ACTION.high)
    np.testing.assert_array_equal(scaling.to_env(np.full(5, 0.5)), [0.5, 0.5, 0, 0, 0])
    np.testing.assert_array_equal(scaling.to_env(np.array([0.25, 0.75, 0.25, 0.75, 1.0])), [0.25, 0.75, -0.5, 0.5, 1])
    action = scaling.to_env(np.full(5, 0.3))
    assert action.dtype == np.float32 and FREE_KICK_ACTION.contains(action)
    np.testing.assert_array_equal(scaling.to_unit(np.array([0, 1, -1, 0, 1], np.float32)), [0, 1, 0, 0.5, 1])
    unit = np.random.default_rng(0).random((100, 5))
    for row in unit:
        np.testing.assert_allclose(scaling.to_unit(scaling.to_env(row)), row, atol=1e-7)
    # another Box: read from the space, not hard-coded
    other = BoxScaling(spaces.Box(np.array([-2.0, 10.0]), np.array([2.0, 30.0]), dtype=np.float64))
    np.testing.assert_array_equal(other.to_env(np.array([0.5, 0.25])), [0.0, 15.0])


def test_action_mapping_refuses_unbounded_and_non_box_spaces():
    with pytest.raises(ValueError, match="bounded"):
        BoxScaling(spaces.Box(-np.inf, np.inf, (3,)))
    with pytest.raises(TypeError, match="Box action space"):
        BoxScaling(spaces.Discrete(3))
    with pytest.raises(ValueError, match="has 4 values"):
        BoxScaling(FREE_KICK_ACTION).to_unit(np.zeros(4))


# -- exploration ----------------------------------------------------------------------------------
def _macro(unit: np.ndarray, scaling: BoxScaling, block: int) -> int:
    action = scaling.to_env(unit)
    selectors = action[block * 5 : block * 5 + 2]
    return int(np.argmax(selectors))  # first largest: ties walk, as the env decides


@pytest.mark.parametrize(("space", "blocks"), [(FREE_KICK_ACTION, 1), (JOINT_ACTION, 2)])
def test_macro_epsilon_gives_both_macro_actions_and_noise_within_005(space, blocks):
    scaling = BoxScaling(space)
    explore = MacroEpsilon(scaling, epsilon=0.5, selectors=2, noise=0.05, blocks=blocks)
    rng = np.random.default_rng(3)
    actor_unit = np.tile([0.8, 0.3, 0.5, 0.2, 0.9], blocks)  # the actor walks, with these arguments
    actor_env = scaling.to_env(actor_unit)
    exact = changed_macro = 0
    arg_deltas = []
    n = 4000
    for _ in range(n):
        unit = explore(actor_unit.copy(), rng)
        env_action = scaling.to_env(unit)
        assert space.contains(env_action)
        if np.array_equal(unit, actor_unit):
            exact += 1
            continue
        for block in range(blocks):
            arguments = slice(block * 5 + 2, block * 5 + 5)
            arg_deltas.append(env_action[arguments] - actor_env[arguments])
            changed_macro += _macro(unit, scaling, block) == 1
            # the selector values are the actor's, possibly swapped
            assert sorted(env_action[block * 5 : block * 5 + 2]) == pytest.approx(sorted(actor_env[:2]))
    explored = n - exact
    assert abs(exact / n - 0.5) < 0.03  # half of the decisions follow the actor exactly
    assert abs(changed_macro / (explored * blocks) - 0.5) < 0.04  # the macro is uniform: kick half the time
    deltas = np.concatenate(arg_deltas)
    assert np.abs(deltas).max() <= 0.05 + 1e-6 and np.abs(deltas).max() > 0.045
    assert abs(deltas.mean()) < 0.003  # uniform, centred


def test_macro_epsilon_breaks_selector_ties_toward_the_chosen_macro():
    scaling = BoxScaling(FREE_KICK_ACTION)
    explore = MacroEpsilon(scaling, epsilon=1.0, selectors=2, noise=0.0, blocks=1)
    rng = np.random.default_rng(0)
    for tie in (0.0, 0.5, 1.0):
        kicks = 0
        for _ in range(200):
            unit = explore(np.array([tie, tie, 0.5, 0.5, 0.5]), rng)
            macro = _macro(unit, scaling, 0)
            kicks += macro
            assert unit[macro] > unit[1 - macro]  # strictly: no tie for the env to break
        assert 60 < kicks < 140


def test_macro_epsilon_refuses_blocks_that_do_not_fit():
    with pytest.raises(ValueError, match="equal per-agent blocks"):
        MacroEpsilon(BoxScaling(FREE_KICK_ACTION), 0.5, 2, 0.05, blocks=2)
    with pytest.raises(ValueError, match="macro_selectors=6"):
        MacroEpsilon(BoxScaling(FREE_KICK_ACTION), 0.5, 6, 0.05, blocks=1)


def test_gaussian_and_none_exploration():
    scaling = BoxScaling(spaces.Box(0.0, 1.0, (5,)))
    assert make_exploration("none", scaling, epsilon=0, selectors=2, noise=0, sigma=0, blocks=1) is None
    gauss = make_exploration("gaussian", scaling, epsilon=0, selectors=2, noise=0, sigma=0.1, blocks=1)
    assert isinstance(gauss, Gaussian)
    rng = np.random.default_rng(0)
    samples = np.array([gauss(np.full(5, 0.5), rng) for _ in range(3000)])
    assert abs(samples.std() - 0.1) < 0.01 and abs(samples.mean() - 0.5) < 0.01
    edge = np.array([gauss(np.ones(5), rng) for _ in range(100)])
    assert edge.max() <= 1.0
    with pytest.raises(ValueError, match="exploration must be one of"):
        make_exploration("ou", scaling, epsilon=0, selectors=2, noise=0, sigma=0, blocks=1)


def test_forward_from_the_first_hidden_layer_and_leading_rows_workspaces():
    """forward_cached_from_first_hidden continues forward_cached from a first hidden layer written by the
    caller; a workspace's leading(k) is a view of its first k rows; the misuses are refused."""
    rng = np.random.default_rng(4)
    net = MLP(7, 2, (16, 8), "linear", rng)
    x = torch.from_numpy(rng.normal(size=(30, 7)).astype(np.float32))
    work, other = net.workspace(30), net.workspace(30)
    with torch.no_grad():
        expected = net.forward_cached(x, work).clone()
        torch.addmm(net.layers[0].bias, x, net.layers[0].weight.t(), out=other.hidden[0]).clamp_(min=0.0)
        torch.testing.assert_close(net.forward_cached_from_first_hidden(other), expected)
    leading = work.leading(10)
    assert leading.hidden[0].shape == (10, 16) and leading.hidden[0].data_ptr() == work.hidden[0].data_ptr()
    assert leading.grad_hidden[1].shape == (10, 8) and leading.output.shape == (10, 2)
    with pytest.raises(ValueError, match="at least one hidden layer"):
        MLP(7, 2, (), "linear", rng).forward_cached_from_first_hidden(work)
    net.zero_grads_allocated()
    with pytest.raises(ValueError, match="input x"), torch.no_grad():
        net.backward(None, work, torch.ones(30, 2), write_grads=True)
