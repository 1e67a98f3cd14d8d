"""Kinematics, odometry noise, collisions, batching and determinism."""

import math

import numpy as np
import pytest

from activeslam.errors import ConfigError
from activeslam.sim import THESIS_ACTIONS, BatchSimulator, OdometryConfig, RobotConfig, SimConfig
from activeslam.sim.odometry import (
    compose_increment,
    decompose,
    increment_covariance,
    motion_variances,
    relative_pose,
)
from activeslam.sim.robot import integrate_unicycle
from activeslam.world import World, load_world


def test_unicycle_matches_fine_numerical_integration():
    pose = np.array([[0.3, -0.2, 2.5]])
    for v, w in [(0.1, 0.0), (0.05, 0.3), (0.05, -0.3), (0.0, 1.0), (0.4, 1.7)]:
        exact = integrate_unicycle(pose, np.array([v]), np.array([w]), 0.7)
        p = pose[0].copy()
        n = 20000
        for _ in range(n):
            p = p + (0.7 / n) * np.array([v * math.cos(p[2]), v * math.sin(p[2]), w])
        np.testing.assert_allclose(exact[0, :2], p[:2], atol=1e-5)
        assert math.remainder(exact[0, 2] - p[2], 2 * math.pi) == pytest.approx(0, abs=1e-9)


def test_thesis_actions():
    np.testing.assert_allclose(
        THESIS_ACTIONS.to_velocity([0, 1, 2]), [[0.1, 0], [0.05, 0.3], [0.05, -0.3]]
    )
    np.testing.assert_array_equal(THESIS_ACTIONS.is_turn([0, 1, 2]), [False, True, True])
    with pytest.raises(ValueError, match="actions"):
        THESIS_ACTIONS.to_velocity([3])
    with pytest.raises(ValueError):
        THESIS_ACTIONS.to_velocity([0.5])


def test_decompose_compose_round_trip():
    rng = np.random.default_rng(0)
    a = rng.uniform(-2, 2, (50, 3))
    b = a + rng.uniform(-0.3, 0.3, (50, 3))
    r1, t, r2 = decompose(a, b)
    back = compose_increment(a, r1, t, r2)
    np.testing.assert_allclose(back[:, :2], b[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.cos(back[:, 2] - b[:, 2]), 1.0, atol=1e-12)
    # the increment in a's frame equals relative_pose(a, b)
    inc = compose_increment(np.zeros((50, 3)), r1, t, r2)
    rel = relative_pose(a, b)
    np.testing.assert_allclose(inc[:, :2], rel[:, :2], atol=1e-12)


def test_increment_covariance_matches_monte_carlo():
    cfg = OdometryConfig()
    rng = np.random.default_rng(1)
    for rot1, trans, rot2 in [(0.0, 0.02, 0.0), (0.03, 0.0099, 0.03), (0.4, 0.3, -0.2)]:
        r1 = np.full(1, rot1)
        t = np.full(1, trans)
        r2 = np.full(1, rot2)
        v1, vt, v2 = motion_variances(r1, t, r2, cfg)
        n = 200_000
        s1 = rot1 + math.sqrt(v1[0]) * rng.standard_normal(n)
        st = trans + math.sqrt(vt[0]) * rng.standard_normal(n)
        s2 = rot2 + math.sqrt(v2[0]) * rng.standard_normal(n)
        inc = compose_increment(np.zeros((n, 3)), s1, st, s2)
        mc = np.cov(inc.T)
        lin = increment_covariance(r1, t, r2, cfg)[0]
        # first-order propagation: agreement to a few percent of the largest variance
        assert np.abs(mc - lin).max() < 0.05 * np.abs(lin).max()


def test_odometry_drifts_and_true_pose_does_not():
    world = load_world("circuit2")
    sim = BatchSimulator(world, 1, SimConfig(render_depth=False), seed=4)
    for _ in range(200):
        step = sim.step(THESIS_ACTIONS.to_velocity([0]))
    assert step.pose[0, 0] == pytest.approx(200 * 0.02, abs=1e-9)
    err = np.hypot(*(step.odom[0, :2] - step.pose[0, :2]))
    assert 1e-4 < err < 0.5


def test_lidar_collision_rule_fires_before_body_contact():
    world = load_world("circuit2")
    sim = BatchSimulator(world, 1, SimConfig(render_depth=False), seed=0)
    sim.reset(np.array([[0.0, 0.0, math.pi / 2]]))  # facing the wall at y = 0.675
    hits = []
    for _ in range(60):
        step = sim.step(np.array([[0.1, 0.0]]))
        hits.append((step.collision_lidar[0], step.collision_body[0], step.lidar_true[0].min()))
        if step.collided[0]:
            break
    assert step.collided[0] and step.collision_lidar[0] and not step.collision_body[0]
    assert step.lidar_true[0].min() < 0.21
    assert hits[-2][2] >= 0.21


def test_body_collision_blocks_the_move():
    world = load_world("circuit2")
    config = SimConfig(robot=RobotConfig(collision="body"), render_depth=False)
    sim = BatchSimulator(world, 1, config, seed=0)
    sim.reset(np.array([[0.0, 0.0, math.pi / 2]]))
    for _ in range(100):
        step = sim.step(np.array([[0.1, 0.0]]))
        if step.collided[0]:
            break
    assert step.collided[0] and step.collision_body[0]
    # blocked: the body never overlaps the wall and odometry reports no motion
    assert step.clearance[0] >= 0.177 - 1e-9
    np.testing.assert_allclose(step.odom_delta[0], 0.0, atol=1e-12)


def test_batch_equals_one_by_one():
    world = load_world("maze")
    n = 5
    seeds = [10 + i for i in range(n)]
    batch = BatchSimulator(world, n, seed=seeds)
    singles = [BatchSimulator(world, 1, seed=[s]) for s in seeds]
    rng = np.random.default_rng(0)
    for _ in range(30):
        acts = rng.integers(0, 3, n)
        vel = THESIS_ACTIONS.to_velocity(acts)
        b = batch.step(vel)
        for i, single in enumerate(singles):
            s = single.step(vel[i : i + 1])
            for name in ("pose", "odom", "odom_delta", "odom_cov", "lidar", "depth", "collided"):
                np.testing.assert_array_equal(
                    getattr(b, name)[i], getattr(s, name)[0], err_msg=name
                )


def test_same_seed_same_numbers_different_seed_differs():
    world = load_world("circuit")

    def run(seed):
        sim = BatchSimulator(world, 2, seed=seed)
        out = []
        for k in range(20):
            out.append(sim.step(THESIS_ACTIONS.to_velocity([k % 3, 0])).lidar)
        return np.stack(out)

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


def test_bad_configs():
    with pytest.raises(ConfigError, match="body"):
        RobotConfig(body="roomba")
    with pytest.raises(ConfigError, match="collision"):
        RobotConfig(collision="sometimes")
    world = World(np.zeros((10, 10), np.float32), 0.1)
    with pytest.raises(ConfigError, match="seeds"):
        BatchSimulator(world, 2, seed=[1, 2, 3])
    assert RobotConfig(body="burger").body_radius == pytest.approx(0.105)


def test_partial_reset_senses_only_the_reset_robots():
    world = load_world("circuit")
    a = BatchSimulator(world, 3, seed=[1, 2, 3])
    b = BatchSimulator(world, 3, seed=[1, 2, 3])
    vel = THESIS_ACTIONS.to_velocity([0, 1, 2])
    for _ in range(5):
        a.step(vel)
        b.step(vel)
    spawn = np.asarray(world.spawns[0])[None]
    step = a.reset(spawn, np.array([1]))  # only robot 1 restarts in a
    np.testing.assert_array_equal(step.pose[1], spawn[0])
    np.testing.assert_array_equal(step.odom_delta, 0.0)
    for _ in range(5):
        sa, sb = a.step(vel), b.step(vel)
    # robots 0 and 2 drew no noise at robot 1's reset: their numbers are unchanged
    for i in (0, 2):
        np.testing.assert_array_equal(sa.lidar[i], sb.lidar[i])
        np.testing.assert_array_equal(sa.odom[i], sb.odom[i])
