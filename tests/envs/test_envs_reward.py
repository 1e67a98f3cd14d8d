"""Thesis eq 3.6: the pure function and the env on scripted situations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import WALL_POSE, drive_forward_until_done

from activeslam.envs import ActiveSLAMEnv, RewardConfig, reward_terms, thesis_reward
from activeslam.errors import ConfigError

ETA = 0.01


def eq_3_6(collided: bool, turning: bool, d_opt: float) -> float:
    """The thesis formula, written out independently of the package."""
    if collided:
        return -100.0
    return (-0.1 if turning else 1.0) + math.tanh(ETA / d_opt)


def test_thesis_reward_vectorised():
    cfg = RewardConfig()
    collided = np.array([True, False, False, False, False])
    turning = np.array([False, False, True, False, True])
    u = np.array([1e-3, 1e-3, 1e-3, 1e-1, 0.0])
    r = thesis_reward(collided, turning, u, cfg)
    expected = [eq_3_6(c, t, max(d, 1e-12)) for c, t, d in zip(collided, turning, u, strict=True)]
    np.testing.assert_allclose(r, expected, rtol=0, atol=1e-15)
    assert r[4] == pytest.approx(-0.1 + 1.0)  # U = 0: the full bonus
    base, bonus = reward_terms(collided, turning, u, cfg)
    assert np.array_equal(base + bonus, r) and bonus[0] == 0.0
    nan = thesis_reward(np.array([False]), np.array([False]), np.array([np.nan]), cfg)
    assert nan[0] == 1.0  # unknown uncertainty: no bonus


def test_reward_config_is_checked():
    with pytest.raises(ConfigError, match="eta"):
        RewardConfig(eta=-1.0)
    with pytest.raises(ConfigError, match="collision"):
        RewardConfig(collision=float("nan"))
    assert RewardConfig().collision == -100.0 and RewardConfig().eta == 0.01


def test_going_straight_and_turning_in_place():
    env = ActiveSLAMEnv()
    env.reset(seed=0)
    for action, turning in [(0, False)] * 5 + [(1, True)] * 5 + [(2, True)] * 5:
        _, r, term, trunc, info = env.step(action)
        assert not term and not trunc
        assert info["d_opt"] > 0
        assert r == pytest.approx(eq_3_6(False, turning, info["d_opt"]), abs=1e-12)
        assert info["reward_base"] == (-0.1 if turning else 1.0)
        assert info["reward_base"] + info["reward_uncertainty"] == r


def test_drive_into_a_wall():
    env = ActiveSLAMEnv()
    env.reset(seed=0, options={"pose": WALL_POSE})
    steps = drive_forward_until_done(env)
    *before, (_, r, term, trunc, info) = steps
    assert term and not trunc and info["collided"]
    assert r == -100.0 and info["reward_base"] == -100.0 and info["reward_uncertainty"] == 0.0
    assert 15 < len(steps) < 40  # 0.75 m wall - 0.21 m range at 0.02 m per step
    for _, r_b, term_b, _, info_b in before:
        assert not term_b and r_b == pytest.approx(eq_3_6(False, False, info_b["d_opt"]))
    assert info["pose"][1] > 0.4  # it did drive towards the wall


def test_eta_is_a_parameter():
    env = ActiveSLAMEnv(reward={"eta": 1.0, "straight": 2.0})
    env.reset(seed=0)
    _, r, _, _, info = env.step(0)
    assert r == pytest.approx(2.0 + math.tanh(1.0 / info["d_opt"]))


def test_truncated_at_epoch_length():
    env = ActiveSLAMEnv(max_episode_steps=4)
    env.reset(seed=0)
    ends = [env.step(1)[2:4] for _ in range(4)]
    assert ends == [(False, False)] * 3 + [(False, True)]
    assert ActiveSLAMEnv().config.max_episode_steps == 1500


def test_graph_criterion_is_selectable():
    env = ActiveSLAMEnv(slam={"graph_criterion": True})
    pose_env = ActiveSLAMEnv()
    env.reset(seed=0)
    pose_env.reset(seed=0)
    for _ in range(20):  # > one keyframe (0.25 m)
        _, r, _, _, info = env.step(0)
        _, _, _, _, pose_info = pose_env.step(0)
        assert r == pytest.approx(eq_3_6(False, False, info["d_opt"]), abs=1e-12)
    assert env.slam.n_keyframes > 1
    assert info["d_opt"] != pose_info["d_opt"]  # a different criterion feeds the reward
