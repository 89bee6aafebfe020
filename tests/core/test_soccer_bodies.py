"""The core pieces the free kick added: soccer half-field, rolling ball, walking robots, pymunk_fast."""

import itertools
import math

import pymunk
import pytest

from marl_envs.core import pymunk_fast
from marl_envs.core.ball import RollingBall
from marl_envs.core.geometry import Field
from marl_envs.core.soccer_field import HalfField
from marl_envs.core.walker import WalkingRobot, clamp_position, push_apart, push_out_of_disc, walk_velocity_toward
from marl_envs.core.world import make_space


def test_half_field_geometry_and_exits():
    f = HalfField()
    assert f.left_post == (4.5, 0.75) and f.right_post == (4.5, -0.75) and f.goal_centre == (4.5, 0.0)
    assert f.area == Field(0.0, 4.5, -3.0, 3.0)
    assert f.ball_exit(4.4, 0.0, 4.52, 0.1) == "goal"
    assert f.ball_exit(4.4, 0.6, 4.6, 0.8) == "goal"  # ends beside the post, but crossed the line at y = 0.7
    assert f.ball_exit(4.4, 0.74, 4.6, 0.94) == "out"  # crossed at y = 0.84, outside the post
    assert f.ball_exit(4.4, 2.0, 4.6, 2.0) == "out"
    assert f.ball_exit(0.1, 0.0, -0.01, 0.0) == "out"
    assert f.ball_exit(1.0, 2.9, 1.0, 3.01) == "out"
    assert f.ball_exit(1.0, 0.0, 1.1, 0.0) is None
    with pytest.raises(ValueError, match="must fit inside"):
        HalfField(width=1.0)
    with pytest.raises(ValueError, match="length must be a positive"):
        HalfField(length=-1.0)


def _ball(friction=0.8, damping=0.0, dt=0.02):
    space = make_space()
    return space, RollingBall(space, 0.0, 0.0, 0.05, 0.045, friction, damping, 0.3, dt)


def test_rolling_ball_decelerates_uniformly_and_stops():
    space, ball = _ball()
    ball.set_velocity(2.0, 0.0)
    speeds = []
    while ball.moving:
        space.step(0.02)
        ball.after_step()
        speeds.append(ball.velocity[0])
    assert speeds[0] == pytest.approx(2.0 - 0.016)
    assert speeds[-1] == 0.0 and len(speeds) == math.floor(2.0 / 0.016)
    assert all(b < a for a, b in itertools.pairwise(speeds))
    assert ball.position[0] == pytest.approx(2.0**2 / (2 * 0.8), abs=0.02)
    assert space.gravity == (0.0, 0.0)


def test_rolling_ball_with_damping_stops_sooner():
    space, ball = _ball(damping=0.5)
    ball.set_velocity(0.0, 2.0)
    for _ in range(2000):
        space.step(0.02)
        ball.after_step()
        if not ball.moving:
            break
    assert not ball.moving and ball.velocity == (0.0, 0.0)
    assert 0.5 < ball.position[1] < 2.0**2 / (2 * 0.8)


def test_walking_robot_plans_the_heading_arc():
    space = make_space()
    robot = WalkingRobot(space, 0.0, 0.0, 0.0, 0.15, (0.3, 0.2, 1.0))
    plan = robot.walk(0.3, 0.0, 0.5, 50, 0.02)
    assert len(plan) == 50 and plan[0] == pytest.approx((0.3, 0.0))
    assert plan[-1] == pytest.approx((0.3 * math.cos(0.49), 0.3 * math.sin(0.49)))
    for k in range(50):
        robot.body.velocity = plan[k]
        space.step(0.02)
    assert robot.heading == pytest.approx(0.5)
    assert robot.clip_command(1.0, -1.0, 5.0) == (0.3, -0.2, 1.0)
    robot.stand()
    assert robot.standing and robot.body.velocity == (0.0, 0.0)


def test_walk_velocity_toward_respects_both_axis_limits():
    vx, vy, f, s = walk_velocity_toward(0.0, 1.0, 0.0, (0.3, 0.2))
    assert (vx, vy, f, s) == pytest.approx((0.3, 0.0, 0.3, 0.0))
    vx, vy, f, s = walk_velocity_toward(0.0, 0.0, 1.0, (0.3, 0.2))
    assert (vx, vy) == pytest.approx((0.0, 0.2))
    vx, vy, f, s = walk_velocity_toward(0.0, 1.0, 1.0, (0.3, 0.2))  # diagonal: the sideways limit binds
    assert abs(f) <= 0.3 + 1e-12 and abs(s) == pytest.approx(0.2) and vx == pytest.approx(vy)
    assert walk_velocity_toward(1.0, 0.0, 0.0, (0.3, 0.2)) == (0.0, 0.0, 0.0, 0.0)


def test_projections_move_only_positions():
    space = make_space()
    a = WalkingRobot(space, 0.0, 0.0, 0.0, 0.15, (0.3, 0.2, 1.0))
    b = WalkingRobot(space, 0.2, 0.0, 0.0, 0.15, (0.3, 0.2, 1.0))
    a.body.velocity = (0.3, 0.0)
    assert push_apart(a.raw, b.raw, 0.3, 1.0)  # b is immovable: a takes the whole overlap
    assert a.position[0] == pytest.approx(-0.1) and b.position == (0.2, 0.0)
    assert a.body.velocity == (0.3, 0.0)  # the command is kept: the robot slides, not stops
    assert not push_apart(a.raw, b.raw, 0.3, 0.5)
    assert push_out_of_disc(b.raw, 0.3, 0.0, 0.2)
    assert math.dist(b.position, (0.3, 0.0)) == pytest.approx(0.2)
    b.body.position = (5.0, -4.0)
    assert clamp_position(b.raw, Field(0.0, 4.5, -3.0, 3.0)) and b.position == (4.5, -3.0)


def test_pymunk_fast_matches_the_public_api():
    assert pymunk_fast.is_fast()
    space = pymunk.Space()
    body = pymunk.Body(1.0, math.inf)
    space.add(body, pymunk.Circle(body, 0.1))
    raw = pymunk_fast.raw_body(body)
    pymunk_fast.set_position(raw, (1.0, 2.0))
    pymunk_fast.set_velocity(raw, (0.5, -0.5))
    pymunk_fast.set_angular_velocity(raw, 0.25)
    assert body.position == (1.0, 2.0) and body.velocity == (0.5, -0.5) and body.angular_velocity == 0.25
    pymunk_fast.step(pymunk_fast.raw_space(space), 0.1)
    assert pymunk_fast.get_position(raw).x == body.position.x == pytest.approx(1.05)
    assert pymunk_fast.get_velocity(raw).y == body.velocity.y and pymunk_fast.get_angle(raw) == body.angle
