"""free_kick_v0 rewards: each pure term on hand-computed positions, and the env's rewards recomputed."""

import math

import numpy as np
import pytest

from marl_envs import free_kick_v0
from marl_envs.free_kick import rewards
from marl_envs.free_kick.scripted import ScriptedAttackers

LEFT, RIGHT = (4.5, 0.75), (4.5, -0.75)


def test_distance_is_euclidean():
    assert rewards.distance((0.0, 0.0), (3.0, 4.0)) == 5.0
    assert rewards.distance((1.0, -2.0), (1.0, -2.0)) == 0.0


def test_goal_distance_in_its_three_regions():
    # Above the left post's line: distance to the left post.
    assert rewards.goal_distance((1.5, 4.75), LEFT, RIGHT) == pytest.approx(5.0)  # (3, 4) away
    assert rewards.goal_distance((4.5, 0.75), LEFT, RIGHT) == 0.0  # on the post, y == y_L counts as above
    # Below the right post's line: distance to the right post.
    assert rewards.goal_distance((0.5, -3.75), LEFT, RIGHT) == pytest.approx(5.0)  # (4, 3) away
    # Between the posts' lines: distance to the goal line.
    assert rewards.goal_distance((1.0, 0.3), LEFT, RIGHT) == pytest.approx(3.5)
    assert rewards.goal_distance((4.7, -0.2), LEFT, RIGHT) == pytest.approx(0.2)  # behind the line too


def test_approach_ball_rewards_getting_closer_to_the_current_ball():
    ball_now = (2.0, 0.0)
    # From 2 m to 1 m away: +1.
    assert rewards.approach_ball(ball_now, (0.0, 0.0), (1.0, 0.0)) == pytest.approx(1.0)
    # Walking away: negative; standing still: 0.
    assert rewards.approach_ball(ball_now, (1.0, 0.0), (0.0, 0.0)) == pytest.approx(-1.0)
    assert rewards.approach_ball(ball_now, (1.0, 1.0), (1.0, 1.0)) == 0.0


def test_ball_to_player_uses_the_players_current_position():
    # The ball moves from (0, 0) to (3, 0); the player is at (3, 4): 5 m -> 4 m.
    assert rewards.ball_to_player((0.0, 0.0), (3.0, 0.0), (3.0, 4.0)) == pytest.approx(1.0)
    assert rewards.ball_to_player((3.0, 0.0), (0.0, 0.0), (3.0, 4.0)) == pytest.approx(-1.0)


def test_ball_to_goal_crosses_regions():
    # From above the left post (3, 4 away: 5 m) to between the posts 1 m before the line.
    assert rewards.ball_to_goal((1.5, 4.75), (3.5, 0.0), LEFT, RIGHT) == pytest.approx(5.0 - 1.0)
    # From between the posts to below the right post (0.6, 0.8 away: 1 m).
    assert rewards.ball_to_goal((3.5, 0.0), (3.9, -1.55), LEFT, RIGHT) == pytest.approx(1.0 - 1.0)


def test_goal_bonus():
    assert rewards.goal_bonus(True) == 20.0
    assert rewards.goal_bonus(False) == 0.0
    assert rewards.goal_bonus(True, reward=5.0) == 5.0


def test_individual_reward_takes_the_max_of_pass_and_shot():
    assert rewards.individual_reward(0.5, 0.2, -0.3, 0.0) == pytest.approx(0.7)
    assert rewards.individual_reward(0.5, -0.2, 0.3, 0.0) == pytest.approx(0.8)
    assert rewards.individual_reward(-0.1, -0.2, -0.3, 20.0) == pytest.approx(19.7)


def test_team_reward_sums_approaches_and_takes_the_max_over_passes_and_shot():
    assert rewards.team_reward([0.1, 0.2], [0.5, -1.0], 0.3, 0.0) == pytest.approx(0.8)
    assert rewards.team_reward([0.1, 0.2], [-0.5, -1.0], 0.3, 20.0) == pytest.approx(20.6)
    assert rewards.team_reward([0.0, 0.0], [-0.5, -0.4], -0.3, 0.0) == pytest.approx(-0.3)


def _team_reward_from(before: np.ndarray, after: np.ndarray, goal: bool) -> float:
    """Eq. 16 recomputed from two consecutive attacker_0 observations."""
    own0, own1 = before[0:2], after[0:2]
    mate0, mate1 = before[3:5], after[3:5]
    ball0, ball1 = before[6:8], after[6:8]

    def d(p, q):
        return math.hypot(float(p[0] - q[0]), float(p[1] - q[1]))

    def d_goal(p):
        if p[1] >= 0.75:
            return d(p, LEFT)
        if p[1] <= -0.75:
            return d(p, RIGHT)
        return abs(float(p[0]) - 4.5)

    approach = (d(ball1, own0) - d(ball1, own1)) + (d(ball1, mate0) - d(ball1, mate1))
    passes = [d(ball0, own1) - d(ball1, own1), d(ball0, mate1) - d(ball1, mate1)]
    shot = d_goal(ball0) - d_goal(ball1)
    return approach + max(*passes, shot) + (20.0 if goal else 0.0)


@pytest.mark.parametrize("policy", ["scripted", "random"])
def test_team_reward_recomputed_from_consecutive_observations(policy):
    env = free_kick_v0.parallel_env(reward_mode="team")
    team = ScriptedAttackers(env)
    rng = np.random.default_rng(1)
    checked = 0
    for seed in range(6):
        obs, infos = env.reset(seed=seed)
        while env.agents:
            if policy == "scripted":
                actions = team(obs, infos)
            else:
                actions = {
                    a: rng.uniform(env.action_space(a).low, env.action_space(a).high).astype(np.float32)
                    for a in env.agents
                }
            before = obs["attacker_0"]
            obs, rew, _, _, infos = env.step(actions)
            goal = infos["attacker_0"]["outcome"] == "goal"
            expected = _team_reward_from(before, obs["attacker_0"], goal)
            # Observations are float32: the recomputation is exact to float32 rounding of positions.
            assert rew["attacker_0"] == pytest.approx(expected, abs=2e-5)
            assert rew["attacker_1"] == rew["attacker_0"]  # every agent receives the team reward
            checked += 1
    assert checked > 30


def test_individual_reward_terms_add_up_and_follow_the_credit():
    env = free_kick_v0.parallel_env()
    team = ScriptedAttackers(env)
    obs, infos = env.reset(seed=0)
    credited_steps = {"attacker_0": 0, "attacker_1": 0}
    while env.agents:
        obs, rew, _, _, infos = env.step(team(obs, infos))
        for agent in ("attacker_0", "attacker_1"):
            terms = infos[agent]["reward_terms"]
            assert rew[agent] == pytest.approx(
                terms["approach_ball"] + max(terms["pass"], terms["shoot"]) + terms["goal"]
            )
            if not infos[agent]["credited"]:
                assert terms["pass"] == 0.0 and terms["shoot"] == 0.0
            else:
                credited_steps[agent] += 1
    assert infos["attacker_0"]["outcome"] == "goal"
    assert rew["attacker_0"] > 20.0 - 1.0 and infos["attacker_1"]["reward_terms"]["goal"] == 20.0
    # attacker_0 passed (credited while its pass rolled), attacker_1 shot (credited from its touch on).
    assert credited_steps["attacker_0"] >= 2 and credited_steps["attacker_1"] >= 2


def test_credit_contact_counts_only_steps_with_a_touch():
    counts = {}
    for credit in ("last_touch", "contact"):
        env = free_kick_v0.parallel_env(credit=credit)
        team = ScriptedAttackers(env)
        obs, infos = env.reset(seed=0)
        credited = []
        while env.agents:
            obs, _, _, _, infos = env.step(team(obs, infos))
            credited.append(infos["attacker_0"]["credited"])
        counts[credit] = sum(credited)
    # The pass is one kick (one contact step) but rolls over several steps credited to its kicker.
    assert counts["contact"] == 1
    assert counts["last_touch"] > counts["contact"]
