"""FreeKickJAL-v0: the joint-action Gymnasium view over the same free-kick simulation."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import marl_envs  # noqa: F401  (registers the Gymnasium view)
from marl_envs import free_kick_v0
from marl_envs.free_kick.jal import FreeKickJALEnv
from marl_envs.free_kick.scripted import ScriptedAttackers

KICK = [0.0, 1.0, 0.0, 0.0, 0.0]
STAND = [1.0, 0.0, 0.0, 0.0, 0.0]


def joint(a0, a1):
    return np.array([*a0, *a1], dtype=np.float32)


def test_gymnasium_env_checker():
    check_env(FreeKickJALEnv())
    check_env(gymnasium.make("marl_envs/FreeKickJAL-v0").unwrapped)


def test_stable_baselines3_env_checker():
    with pytest.warns(UserWarning, match="symmetric and normalized Box action space"):
        sb3_check_env(FreeKickJALEnv())  # the selectors live in [0, 1], as in the paper's logistic actor


def test_make_passes_keywords_and_the_view_shares_the_simulation():
    env = gymnasium.make("marl_envs/FreeKickJAL-v0", gamma=0.5, kick_angle_noise=0.0)
    inner = env.unwrapped
    assert inner.gamma == 0.5 and inner.sim.kick_angle_noise == 0.0 and inner.sim.reward_mode == "team"
    obs, info = env.reset(seed=3)
    par = free_kick_v0.parallel_env(reward_mode="team", kick_angle_noise=0.0)
    par_obs, _ = par.reset(seed=3)
    np.testing.assert_array_equal(obs, par_obs["attacker_0"])
    assert info["duration"] == 0 and info["ready"] == {"attacker_0": True, "attacker_1": True}


def test_both_kicking_is_one_step_of_five_with_the_discounted_reward():
    gamma = 0.8
    jal = FreeKickJALEnv(gamma=gamma)
    par = free_kick_v0.parallel_env(reward_mode="team")
    scenario = {"scenario": {"attacker_0": (0.5, 0.0, 0.0)}}  # both kicks miss: nothing ends the episode
    jal.reset(seed=1, options=scenario)
    par.reset(seed=1, options=scenario)
    obs, reward, terminated, truncated, info = jal.step(joint(KICK, KICK))
    assert info["duration"] == 5 and info["step"] == 5 and not (terminated or truncated)
    assert info["ready"] == {"attacker_0": True, "attacker_1": True}
    expected = 0.0
    for k in range(5):
        par_obs, rewards, *_ = par.step({"attacker_0": np.float32(KICK), "attacker_1": np.float32(KICK)})
        expected += gamma**k * rewards["attacker_0"]
    assert reward == pytest.approx(expected)
    np.testing.assert_array_equal(obs, par_obs["attacker_0"])


def test_a_walk_beside_a_kick_decides_every_step():
    jal = FreeKickJALEnv()
    jal.reset(seed=0, options={"scenario": {"attacker_0": (0.5, 0.0, 0.0)}})
    _, _, _, _, info = jal.step(joint(KICK, STAND))
    assert info["duration"] == 1 and info["ready"] == {"attacker_0": False, "attacker_1": True}
    for _ in range(4):  # attacker_0's half is ignored while it kicks
        _, _, _, _, info = jal.step(joint([1.0, 0.0, 1.0, 1.0, 1.0], STAND))
        assert info["duration"] == 1
    assert info["ready"]["attacker_0"] and info["step"] == 5


def test_the_scripted_team_scores_through_the_joint_view():
    env = FreeKickJALEnv()
    team = ScriptedAttackers(env)
    obs, info = env.reset(seed=0)
    total_steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(team.joint_action(obs))
        total_steps += info["duration"]
    assert info["outcome"] == "goal" and terminated and reward > 0.0
    assert total_steps == info["step"]


def test_truncation_after_twenty_steps():
    env = FreeKickJALEnv()
    env.reset(seed=0)
    for step in range(1, 21):
        _, _, terminated, truncated, info = env.step(joint(STAND, STAND))
        assert truncated == (step == 20) and not terminated
    assert info["outcome"] == "timeout"


@pytest.mark.parametrize(
    ("action", "error", "match"),
    [
        (np.zeros(5, np.float32), ValueError, "'joint action' has shape"),
        (np.full(10, np.nan, np.float32), ValueError, "finite"),
        (joint([2.0, 0, 0, 0, 0], STAND), ValueError, "outside the action space"),
        ("walk", TypeError, "'joint action' is 'walk'"),
    ],
)
def test_bad_joint_actions(action, error, match):
    env = FreeKickJALEnv()
    env.reset(seed=0)
    with pytest.raises(error, match=match):
        env.step(action)


def test_stepping_without_an_episode_and_bad_keywords():
    env = FreeKickJALEnv(max_steps=1)
    with pytest.raises(ValueError, match="reset"):
        env.step(joint(STAND, STAND))
    env.reset(seed=0)
    env.step(joint(STAND, STAND))
    with pytest.raises(ValueError, match="reset"):
        env.step(joint(STAND, STAND))
    with pytest.raises(ValueError, match="team reward"):
        FreeKickJALEnv(reward_mode="individual")
    with pytest.raises(ValueError, match="gamma must be in"):
        FreeKickJALEnv(gamma=1.5)
    with pytest.raises(ValueError, match="kick_cone"):
        FreeKickJALEnv(kick_cone=-1.0)


def test_render_through_the_view():
    env = FreeKickJALEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.dtype == np.uint8
    env.close()
