"""free_kick_v0 dynamics: macro-action timing, the scripted defenders, the five outcomes, the physics,
and the spec's sanity claims about its defaults."""

import math

import numpy as np
import pytest

from marl_envs import free_kick_v0
from marl_envs.free_kick.curriculum import small_kicker_angle_start
from marl_envs.free_kick.scripted import ScriptedAttackers

AGENTS = ("attacker_0", "attacker_1")
KICK = np.array([0.0, 1.0, 0.0, 0.0, 0.0], dtype=np.float32)
NOISELESS = {"kick_speed_noise": 0.0, "kick_angle_noise": 0.0}


def walk(forward=0.0, sideways=0.0, turn=0.0):
    return np.array([1.0, 0.0, forward, sideways, turn], dtype=np.float32)


def stand_all():
    return {a: walk() for a in AGENTS}


def random_actions(env, rng):
    return {a: rng.uniform(env.action_space(a).low, env.action_space(a).high).astype(np.float32) for a in env.agents}


def aim_from_behind(ball, target, gap=0.25):
    """A pose ``gap`` behind ``ball`` on the line to ``target``, facing along it."""
    angle = math.atan2(target[1] - ball[1], target[0] - ball[0])
    return (ball[0] - gap * math.cos(angle), ball[1] - gap * math.sin(angle), angle)


def run_until_done(env, actions_fn, limit=25):
    obs = infos = None
    for _ in range(limit):
        obs, rew, term, trunc, infos = env.step(actions_fn())
        if not env.agents:
            return obs, rew, term, trunc, infos
    raise AssertionError("episode did not end")


# -- macro actions ----------------------------------------------------------------------------------
def test_a_kick_lasts_exactly_five_steps_and_ready_says_so():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0, options={"scenario": {"attacker_0": (0.5, 0.0, 0.0)}})  # far from the ball: a miss
    readiness, durations, names = [], [], []
    for step in range(7):
        action = KICK if step == 0 else walk()
        _, _, _, _, infos = env.step({"attacker_0": action, "attacker_1": walk()})
        readiness.append(infos["attacker_0"]["ready"])
        durations.append(infos["attacker_0"]["duration"])
        names.append(infos["attacker_0"]["macro_action"])
        assert infos["attacker_1"]["ready"] and infos["attacker_1"]["duration"] == 1
    assert readiness == [False, False, False, False, True, True, True]
    assert durations == [1, 2, 3, 4, 5, 1, 1]  # on the ready step: the macro action's length
    assert names == ["kick"] * 5 + ["walk"] * 2


def test_the_larger_selector_wins_and_a_tie_walks():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    _, _, _, _, infos = env.step(
        {
            "attacker_0": np.array([0.5, 0.5, 0, 0, 0], np.float32),
            "attacker_1": np.array([0.2, 0.3, 1, 1, 1], np.float32),
        }
    )
    assert infos["attacker_0"]["macro_action"] == "walk"
    assert infos["attacker_1"]["macro_action"] == "kick"


def test_a_walk_lasts_one_step_at_the_commanded_body_velocity():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0, options={"scenario": {"attacker_1": (2.0, -1.0, math.pi / 2)}})
    obs, _, _, _, infos = env.step({"attacker_0": walk(), "attacker_1": walk(forward=1.0)})
    assert infos["attacker_1"]["ready"] and infos["attacker_1"]["duration"] == 1
    # Forward at 0.3 m/s for 1 s, facing +y.
    np.testing.assert_allclose(obs["attacker_1"][0:3], [2.0, -0.7, math.pi / 2], atol=1e-5)
    obs, *_ = env.step({"attacker_0": walk(), "attacker_1": walk(sideways=-1.0)})
    np.testing.assert_allclose(obs["attacker_1"][0:2], [2.2, -0.7], atol=1e-5)  # sideways right = +x here
    obs, *_ = env.step({"attacker_0": walk(), "attacker_1": walk(turn=-1.0)})
    np.testing.assert_allclose(obs["attacker_1"][0:3], [2.2, -0.7, math.pi / 2 - 1.0], atol=1e-5)
    # A walk with a turn follows an arc: the exact discrete sum of its 50 physics steps.
    heading = math.pi / 2 - 1.0
    obs, *_ = env.step({"attacker_0": walk(), "attacker_1": walk(forward=1.0, turn=0.5)})
    angles = heading + 0.5 * 0.02 * np.arange(50)
    expected = np.array([2.2, -0.7]) + 0.02 * 0.3 * np.array([np.cos(angles).sum(), np.sin(angles).sum()])
    np.testing.assert_allclose(obs["attacker_1"][0:2], expected, atol=1e-5)
    assert obs["attacker_1"][2] == pytest.approx(heading + 0.5, abs=1e-5)
    # The walk has ended: standing still changes nothing.
    before = obs["attacker_1"][0:3].copy()
    obs, *_ = env.step(stand_all())
    np.testing.assert_array_equal(obs["attacker_1"][0:3], before)


def test_busy_agents_actions_change_nothing():
    runs = []
    for variant in range(3):
        env = free_kick_v0.parallel_env()
        obs, _ = env.reset(seed=4)
        history = []
        for step in range(5):
            # attacker_0 kicks at t = 0; its actions for steps 1-4 differ between runs but are ignored.
            a0 = KICK if step == 0 else [walk(1.0, 1.0, 1.0), walk(-1.0, 0.5, -1.0), KICK][variant]
            obs, rew, _, _, infos = env.step({"attacker_0": a0, "attacker_1": walk(0.5, 0.0, 0.3)})
            history.append((obs["attacker_0"].tolist(), rew, [i["outcome"] for i in infos.values()]))
            if not env.agents:
                break
        runs.append(history)
    assert runs[0] == runs[1] == runs[2]


def test_attacker_0_can_kick_from_where_it_starts():
    # Spec sanity claim 1: the reset puts the ball inside attacker_0's kick zone for every beta.
    env = free_kick_v0.parallel_env()
    for seed in range(30):
        env.reset(seed=seed)
        _, _, _, _, infos = env.step({"attacker_0": KICK, "attacker_1": walk()})
        assert infos["attacker_0"]["kick"] == "hit", seed
    for beta in (0.0, math.pi / 4):  # the two ends of the range
        env = free_kick_v0.parallel_env(kicker_angle_range=(beta, beta))
        env.reset(seed=0)
        assert env.step({"attacker_0": KICK, "attacker_1": walk()})[4]["attacker_0"]["kick"] == "hit"


def test_a_kick_with_the_ball_outside_the_zone_misses():
    env = free_kick_v0.parallel_env()
    obs, _ = env.reset(seed=0)
    # Turn 1 rad away (the cone is 0.6 rad), then kick: the ball stays where it is.
    obs, *_ = env.step({"attacker_0": walk(turn=1.0), "attacker_1": walk()})
    obs, _, _, _, infos = env.step({"attacker_0": KICK, "attacker_1": walk()})
    assert infos["attacker_0"]["kick"] == "miss"
    assert obs["attacker_0"][6:10].tolist() == [1.0, 2.0, 0.0, 0.0]
    # Too far: attacker_1 kicking from its start.
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"attacker_0": walk(), "attacker_1": KICK})
    assert infos["attacker_1"]["kick"] == "miss"
    # Just outside the reach (edge distance 0.2 m): 0.36 m between centres misses, 0.34 m hits.
    for distance, result in ((0.36, "miss"), (0.34, "hit")):
        env.reset(seed=0, options={"scenario": {"attacker_0": (1.0 - distance, 2.0, 0.0)}})
        assert env.step({"attacker_0": KICK, "attacker_1": walk()})[4]["attacker_0"]["kick"] == result


def test_the_kick_meets_the_ball_one_second_in_along_the_heading():
    env = free_kick_v0.parallel_env(**NOISELESS, trace_hz=50)
    env.reset(seed=0, options={"scenario": {"attacker_0": (0.75, 0.0, 0.3), "ball": (1.0, 0.0)}})
    obs, _, _, _, infos = env.step({"attacker_0": KICK, "attacker_1": walk()})
    assert infos["attacker_0"]["kick"] == "hit"
    # Contact at t = 1.0 s exactly, at 3 m/s along the heading (not along the robot-ball line).
    np.testing.assert_allclose(obs["attacker_0"][6:10], [1.0, 0.0, 3 * math.cos(0.3), 3 * math.sin(0.3)], atol=1e-5)
    (kick,) = env.episode_record().kicks
    assert kick.time == pytest.approx(1.0) and kick.hit


def test_a_kicked_ball_rolls_v_squared_over_2a():
    env = free_kick_v0.parallel_env(**NOISELESS, kick_speed=2.0)
    env.reset(seed=0, options={"scenario": {"attacker_0": (0.5, 0.0, 0.0), "ball": (0.75, 0.0), "goalkeeper_y": 0.7}})
    obs = None
    for _ in range(6):
        obs, *_ = env.step({"attacker_0": KICK if obs is None else walk(), "attacker_1": walk()})
    assert obs["attacker_0"][8:10].tolist() == [0.0, 0.0]  # at rest after 2.5 s of rolling
    rolled = obs["attacker_0"][6] - 0.75
    assert rolled == pytest.approx(2.0**2 / (2 * 0.8), abs=0.03)


def test_the_ball_bounces_off_a_robot_with_the_elasticity():
    env = free_kick_v0.parallel_env(ball_friction=0.0)
    env.reset(
        seed=0,
        options={"scenario": {"ball": (1.0, 0.0), "ball_velocity": (1.0, 0.0), "attacker_1": (1.6, 0.0, math.pi)}},
    )
    obs, *_ = env.step(stand_all())
    vx, vy = obs["attacker_0"][8:10]
    assert vx == pytest.approx(-0.3, abs=1e-3) and vy == pytest.approx(0.0, abs=1e-6)


def test_a_walking_robot_pushes_the_ball():
    env = free_kick_v0.parallel_env()
    obs, _ = env.reset(seed=0, options={"scenario": {"attacker_0": (0.78, 2.0, 0.0)}})
    obs, _, _, _, infos = env.step({"attacker_0": walk(forward=1.0), "attacker_1": walk()})
    assert obs["attacker_0"][6] > 1.1  # pushed ahead of the robot, which walked 0.3 m
    assert infos["attacker_0"]["credited"]  # a contact is a touch


# -- scripted defenders -----------------------------------------------------------------------------
def test_defender_does_not_move_and_keeps_its_distance_until_the_first_touch():
    rng = np.random.default_rng(0)
    env = free_kick_v0.parallel_env()
    moved_after_touch = 0
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        start = obs["attacker_0"][10:12].copy()
        touched = False
        while env.agents:
            obs, _, _, _, infos = env.step(random_actions(env, rng))
            touched = touched or any(infos[a]["credited"] for a in AGENTS)
            if not touched:
                np.testing.assert_array_equal(obs["attacker_0"][10:12], start)
                assert math.hypot(*(obs["attacker_0"][6:8] - start)) >= 0.75 - 1e-6
            elif env.agents and not np.array_equal(obs["attacker_0"][10:12], start):
                moved_after_touch += 1
    assert moved_after_touch > 0  # released by the first touch, it chases the ball


def test_an_attacker_cannot_push_the_defender_and_robots_never_overlap():
    env = free_kick_v0.parallel_env(trace_hz=50)
    obs, _ = env.reset(seed=0, options={"scenario": {"attacker_1": (1.65, 1.0, math.pi / 2)}})
    start = obs["attacker_0"][10:12].copy()
    for _ in range(3):  # attacker_1 walks straight into the still defender
        obs, *_ = env.step({"attacker_0": walk(), "attacker_1": walk(forward=1.0)})
    np.testing.assert_array_equal(obs["attacker_0"][10:12], start)
    assert math.hypot(*(obs["attacker_0"][3:5] - start)) == pytest.approx(0.3, abs=1e-6)
    _assert_no_overlaps(env)


def _assert_no_overlaps(env):
    for _, s in env.trace:
        centres = [(s[0], s[1]), (s[3], s[4]), (s[6], s[7]), (s[9], s[10])]
        for i in range(4):
            for j in range(i + 1, 4):
                gap = math.dist(centres[i], centres[j])
                assert gap >= 2 * env.robot_radius - 1e-9, (i, j, gap)
            x, y = centres[i]
            assert 0.15 - 1e-9 <= x <= 4.35 + 1e-9 and -2.85 - 1e-9 <= y <= 2.85 + 1e-9


def test_random_play_keeps_robots_apart_inside_the_field_and_the_keeper_on_its_line():
    rng = np.random.default_rng(5)
    env = free_kick_v0.parallel_env(trace_hz=50)
    for seed in range(25):
        env.reset(seed=seed)
        while env.agents:
            env.step(random_actions(env, rng))
        _assert_no_overlaps(env)
        for _, s in env.trace:
            assert s[9] == pytest.approx(4.35, abs=1e-9) and abs(s[10]) <= 0.75 + 1e-9


def test_the_goalkeeper_follows_the_ball_ray_on_its_line_and_stops_at_the_post():
    env = free_kick_v0.parallel_env(trace_hz=50, ball_friction=0.0)
    # A ball rolling toward (4.35, 0.5) at 0.5 m/s, far from everything: the keeper side-steps there.
    env.reset(seed=0, options={"scenario": {"ball": (2.35, -0.5), "ball_velocity": (0.4, 0.2)}})
    obs, *_ = env.step(stand_all())
    assert obs["attacker_0"][12] == pytest.approx(0.2, abs=1e-6)  # 0.2 m/s for 1 s
    obs, *_ = env.step(stand_all())
    obs, *_ = env.step(stand_all())
    assert obs["attacker_0"][12] == pytest.approx(0.5, abs=1e-9)  # arrived, and holds there
    # A ray that crosses the line far outside the posts: it stops on the post's y and never passes it.
    env.reset(seed=0, options={"scenario": {"ball": (1.0, -2.0), "ball_velocity": (0.3, 1.0)}})
    for _ in range(6):
        obs, *_ = env.step(stand_all())
        if not env.agents:
            break
    ys = [s[10] for _, s in env.trace]
    assert max(ys) == pytest.approx(0.75, abs=1e-9) and all(abs(y) <= 0.75 + 1e-12 for y in ys)
    assert all(s[9] == pytest.approx(4.35, abs=1e-12) for _, s in env.trace)


def test_the_goalkeeper_holds_while_the_ball_is_still_or_moves_away():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0, options={"scenario": {"ball": (3.0, 0.0), "ball_velocity": (-0.5, 0.5), "goalkeeper_y": -0.3}})
    for _ in range(3):
        obs, *_ = env.step(stand_all())
        assert obs["attacker_0"][12] == pytest.approx(-0.3)


def test_after_the_first_touch_the_defender_walks_straight_at_the_ball():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0, options={"scenario": {"attacker_0": (0.78, 2.0, 0.0)}})
    obs, *_ = env.step({"attacker_0": walk(forward=0.2), "attacker_1": walk()})  # a nudge: the first touch
    before = obs["attacker_0"][10:12].copy()
    ball = obs["attacker_0"][6:8].copy()
    obs, *_ = env.step(stand_all())
    moved = obs["attacker_0"][10:12] - before
    to_ball = ball - before
    cosine = moved @ to_ball / (np.linalg.norm(moved) * np.linalg.norm(to_ball))
    assert cosine > 0.999 and np.linalg.norm(moved) == pytest.approx(0.3, abs=1e-3)  # facing it: full speed
    *_, infos = env.step(stand_all())
    assert infos["attacker_0"]["outcome"] == "defender_touch"


# -- the five outcomes -------------------------------------------------------------------------------
def _check_end(env, term, trunc, infos, outcome, truncated=False):
    assert env.agents == []
    for agent in AGENTS:
        assert infos[agent]["outcome"] == outcome
        assert term[agent] is (not truncated) and trunc[agent] is truncated
    with pytest.raises(ValueError, match="reset"):
        env.step(stand_all())


def test_outcome_goal_by_the_scripted_pass_and_shot():
    env = free_kick_v0.parallel_env()
    team = ScriptedAttackers(env)
    obs, infos = env.reset(seed=0)
    box = {}

    def act():
        return team(box.get("obs", obs), box.get("infos", infos))

    for _ in range(25):
        box["obs"], _, term, trunc, box["infos"] = env.step(act())
        if not env.agents:
            break
    _check_end(env, term, trunc, box["infos"], "goal")
    assert box["infos"]["attacker_0"]["reward_terms"]["goal"] == 20.0
    assert box["obs"]["attacker_0"][6] > 4.5 and abs(box["obs"]["attacker_0"][7]) < 0.75


def test_outcome_defender_touch_by_a_direct_shot():
    env = free_kick_v0.parallel_env()
    team = ScriptedAttackers(env, tactic="direct")
    obs, infos = env.reset(seed=0)
    while env.agents:
        obs, _, term, trunc, infos = env.step(team(obs, infos))
    _check_end(env, term, trunc, infos, "defender_touch")


def test_outcome_keeper_touch_by_a_shot_at_the_keeper():
    env = free_kick_v0.parallel_env(**NOISELESS)
    env.reset(seed=0, options={"scenario": {"ball": (3.5, 0.0), "attacker_0": (3.25, 0.0, 0.0)}})
    first = iter([{"attacker_0": KICK, "attacker_1": walk()}])
    _, _, term, trunc, infos = run_until_done(env, lambda: next(first, stand_all()))
    _check_end(env, term, trunc, infos, "keeper_touch")
    assert infos["attacker_0"]["time"] < 2.0


@pytest.mark.parametrize(
    ("ball", "heading", "where"),
    [
        ((1.0, 2.0), 0.0, "over the goal line outside the posts"),
        ((1.0, 2.0), math.pi, "behind the halfway line"),
        ((1.0, 2.0), math.pi / 2, "over the touchline"),
    ],
)
def test_outcome_out(ball, heading, where):
    env = free_kick_v0.parallel_env(**NOISELESS)
    kicker = (ball[0] - 0.25 * math.cos(heading), ball[1] - 0.25 * math.sin(heading), heading)
    env.reset(seed=0, options={"scenario": {"ball": ball, "attacker_0": kicker}})
    first = iter([{"attacker_0": KICK, "attacker_1": walk()}])
    _, rew, term, trunc, infos = run_until_done(env, lambda: next(first, stand_all()))
    _check_end(env, term, trunc, infos, "out")
    assert rew["attacker_0"] < 20.0


def test_outcome_timeout_truncates_after_the_twentieth_step():
    env = free_kick_v0.parallel_env()
    env.reset(seed=0)
    for step in range(1, 21):
        _, _, term, trunc, infos = env.step(stand_all())
        assert infos["attacker_0"]["step"] == step
        if step < 20:
            assert env.agents and not any(trunc.values()) and infos["attacker_0"]["outcome"] is None
    _check_end(env, term, trunc, infos, "timeout", truncated=True)
    assert infos["attacker_0"]["time"] == pytest.approx(20.0)
    short = free_kick_v0.parallel_env(max_steps=3)
    short.reset(seed=0)
    for _ in range(3):
        *_, trunc, infos = short.step(stand_all())
    assert trunc["attacker_0"] and infos["attacker_0"]["outcome"] == "timeout"


def test_a_goal_ends_inside_the_step_where_the_ball_crosses():
    env = free_kick_v0.parallel_env(**NOISELESS, ball_friction=0.0)
    env.reset(seed=0, options={"scenario": {"ball": (4.0, 0.4), "ball_velocity": (1.0, 0.0), "goalkeeper_y": -0.5}})
    _, rew, term, trunc, infos = env.step(stand_all())
    _check_end(env, term, trunc, infos, "goal")
    assert infos["attacker_0"]["dt"] == pytest.approx(0.52)  # 0.5 m at 1 m/s, judged per 20-ms physics step
    assert rew["attacker_0"] == pytest.approx(20.0)  # nobody touched it: no shot credit, only G


def test_time_bits_encode_the_step():
    env = free_kick_v0.parallel_env()
    obs, _ = env.reset(seed=0)
    assert obs["attacker_0"][13:].tolist() == [0, 0, 0, 0, 0]
    for step in range(1, 21):
        obs, _, _, _, infos = env.step(stand_all())
        bits = obs["attacker_0"][13:].astype(int).tolist()
        assert int("".join(map(str, bits)), 2) == step == infos["attacker_0"]["step"]
        assert obs["attacker_1"][13:].tolist() == obs["attacker_0"][13:].tolist()


# -- the spec's sanity claims ------------------------------------------------------------------------
def test_the_defender_covers_the_whole_goal_mouth_as_seen_from_the_ball():
    env = free_kick_v0.parallel_env(**NOISELESS)
    for target_y in np.linspace(-0.75, 0.75, 13):
        env.reset(seed=0, options={"scenario": {"attacker_0": aim_from_behind((1.0, 2.0), (4.5, target_y))}})
        first = iter([{"attacker_0": KICK, "attacker_1": walk()}])
        *_, infos = run_until_done(env, lambda first=first: next(first, stand_all()))
        assert infos["attacker_0"]["outcome"] == "defender_touch", target_y


def test_the_defender_needs_over_ten_seconds_to_reach_the_second_attackers_area():
    for x in (1.0, 1.5, 2.0):
        env = free_kick_v0.parallel_env()
        # The ball just in front of attacker_1's start; a nudge is the first touch that releases the defender.
        env.reset(seed=0, options={"scenario": {"ball": (x, -2.29), "attacker_1": (x, -2.5, math.pi / 2)}})
        first = iter([{"attacker_0": walk(), "attacker_1": walk(forward=0.1)}])
        *_, infos = run_until_done(env, lambda first=first: next(first, stand_all()))
        assert infos["attacker_0"]["outcome"] == "defender_touch"
        assert infos["attacker_0"]["time"] - 1.0 > 10.0, (x, infos["attacker_0"]["time"])


def test_the_scripted_pass_scores_and_the_direct_shot_never_does():
    results = {}
    for tactic in ("pass", "direct"):
        env = free_kick_v0.parallel_env()
        team = ScriptedAttackers(env, tactic=tactic)
        goals = 0
        for seed in range(40):
            obs, infos = env.reset(seed=seed)
            while env.agents:
                obs, _, _, _, infos = env.step(team(obs, infos))
            goals += infos["attacker_0"]["outcome"] == "goal"
        results[tactic] = goals / 40
    assert results["pass"] >= 0.8
    assert results["direct"] == 0.0


def test_the_scripted_pass_scores_from_the_small_kicker_angle_starts_too():
    # The learners' goal rates flatten below 0.8 because they fail from the starts with the kicker
    # angle below 12 degrees; the scripted team (three walks around the ball, then the pass) scores
    # from those as often as from the rest, so the ceiling is the learners', not the task's.
    env = free_kick_v0.parallel_env()
    team = ScriptedAttackers(env)
    goals = 0
    for seed in range(30):
        start = small_kicker_angle_start(np.random.default_rng(seed), env)
        obs, infos = env.reset(seed=seed, options={"scenario": start})
        while env.agents:
            obs, _, _, _, infos = env.step(team(obs, infos))
        goals += infos["attacker_0"]["outcome"] == "goal"
    assert goals >= 24, goals
