"""macro_epsilon's linear schedule: epsilon falls from ``epsilon`` to ``epsilon_final`` over
``epsilon_decay_transitions`` observed transitions, then stays; 0 (the default) keeps the paper's constant."""

import numpy as np
import pytest

from agents.config import ConfigError, load_run_config
from agents.ddpg import Config, build
from tests.test_ddpg_learner import mpe_config
from tests.test_ddpg_options import small, spec, transition


def learner(**options):
    return build(spec(act=5), small(exploration="macro_epsilon", epsilon=0.5, **options))


def test_epsilon_falls_linearly_with_the_transitions_observed_then_stays():
    ddpg = learner(epsilon_decay_transitions=10, epsilon_final=0.1)
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(21):
        seen.append(ddpg.epsilon_now())
        ddpg.act("a", rng.normal(size=3).astype(np.float32))
        assert ddpg.exploration.epsilon == pytest.approx(seen[-1])  # act uses the scheduled value
        ddpg.observe(transition(rng, act=5))
    assert seen[0] == 0.5 and seen[5] == pytest.approx(0.3) and seen[10] == pytest.approx(0.1)
    assert seen[20] == pytest.approx(0.1)


def test_without_a_schedule_epsilon_is_constant_and_acting_draws_as_before():
    rng = np.random.default_rng(1)
    ts = [transition(rng, act=5) for _ in range(8)]
    obs = [rng.normal(size=3).astype(np.float32) for _ in range(8)]
    actions = []
    for ddpg in (learner(), learner(epsilon_final=0.1)):  # no decay: epsilon_final is unused
        out = []
        for o, t in zip(obs, ts, strict=True):
            out.append(ddpg.act("a", o))
            ddpg.observe(t)
        assert ddpg.exploration.epsilon == 0.5 and ddpg.epsilon_now() == 0.5
        actions.append(np.array(out))
    np.testing.assert_array_equal(actions[0], actions[1])


def test_the_schedule_keys_are_checked():
    with pytest.raises(ConfigError, match=r"learners\.ddpg\.config\.epsilon_final"):
        load_run_config(data=mpe_config(epsilon_final=1.5))
    with pytest.raises(ValueError, match=r"Config: epsilon_decay_transitions: expected a value >= 0, got -1"):
        Config(epsilon_decay_transitions=-1).validate()
