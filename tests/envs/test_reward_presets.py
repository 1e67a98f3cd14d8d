"""Reward presets (issue 20): ``thesis`` is eq 3.6 bit for bit, ``exploration``'s terms
equal an independent computation from the SLAM map and the info's D-opt, names are checked,
and the preset name reaches an evaluation's metrics.json."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from helpers import WALL_POSE, assert_same

from activeslam.envs import ActiveSLAMEnv, ActiveSLAMVectorEnv, EnvConfig
from activeslam.envs.config import make_env_config
from activeslam.envs.reward import (
    REWARD_PRESETS,
    RewardConfig,
    RewardInputs,
    exploration_terms,
)
from activeslam.errors import ConfigError

THESIS_INFO_KEYS = {
    "reward_base", "reward_uncertainty", "d_opt", "coverage", "collided", "pose",
    "pose_estimate", "odometry", "distance", "pose_covariance", "keyframe",
    "loop_closure", "n_nonfinite", "episode_step",
}  # fmt: skip
EXPLORATION_TERMS = ("cells", "uncertainty", "collision", "loop_closure")


def _poses(env) -> np.ndarray:
    """Robot 0 faces the wall (collides within ~30 forward steps), the others at spawn 0."""
    spawn = np.asarray(env.world.spawns[0], dtype=np.float64)
    return np.array([WALL_POSE] + [spawn] * (env.num_envs - 1), dtype=np.float64)


def _actions(n_steps: int, n: int, seed: int = 2) -> np.ndarray:
    """Robot 0 forward only; the others mostly forward with runs of turns."""
    rng = np.random.default_rng(seed)
    a = np.where(rng.random((n_steps, n)) < 0.75, 0, rng.integers(1, 3, (n_steps, n)))
    a[:, 0] = 0
    return a


def _run(env, actions, seed=0):
    """Steps of a NEXT_STEP vector env: (reward, info, valid) per step, after the reset."""
    _, info0 = env.reset(seed=seed, options={"poses": _poses(env)})
    out, done = [], np.zeros(env.num_envs, dtype=bool)
    for a in actions:
        _, r, term, trunc, info = env.step(a)
        out.append((r, info, ~done))
        done = term | trunc
    return info0, out


# ----------------------------------------------------------------------------- thesis
def test_thesis_preset_is_eq_3_6_bit_for_bit():
    """Eq 3.6 recomputed from each step's D-opt and action (same float operations on the
    same (N,) arrays, so equal bit for bit; math.tanh agrees to 1e-15), autoresets and a
    collision included; an explicit ``reward="thesis"`` env is the default env."""
    n, steps = 3, 70
    acts = _actions(steps, n)
    default = ActiveSLAMVectorEnv(n, max_episode_steps=40)
    explicit = ActiveSLAMVectorEnv(n, max_episode_steps=40, reward="thesis")
    assert default.config.reward == explicit.config.reward == RewardConfig(preset="thesis")
    _, run_d = _run(default, acts)
    _, run_e = _run(explicit, acts)
    collisions = resets = 0
    for k, ((r, info, valid), (r_e, info_e, _)) in enumerate(zip(run_d, run_e, strict=True)):
        assert set(k_ for k_ in info if not k_.startswith("_")) == THESIS_INFO_KEYS, k
        assert_same(info, info_e, f"step {k} info")
        assert np.array_equal(r, r_e), k
        d, col, a = info["d_opt"], info["collided"], acts[k]
        expected = np.where(
            col, -100.0, np.where(a != 0, -0.1, 1.0) + np.tanh(0.01 / np.maximum(d, 1e-12))
        )
        assert np.array_equal(r[valid], expected[valid]), k
        assert np.all(r[~valid] == 0.0), k
        assert np.array_equal(info["reward_base"] + info["reward_uncertainty"], r), k
        for i in np.flatnonzero(valid):
            formula = -100.0 if col[i] else (-0.1 if a[i] else 1.0) + math.tanh(0.01 / d[i])
            assert abs(r[i] - formula) <= 1e-15, (k, i)
        collisions += int(np.sum(col & valid))
        resets += int(np.sum(~valid))
    assert collisions >= 1 and resets >= 2


# ------------------------------------------------------------------------ exploration
CUSTOM = {"preset": "exploration", "new_area_scale": 0.5, "d_opt_scale": 2.0,
          "d_opt_floor": 1e-4, "crash_penalty": -2.0, "loop_bonus": 0.25}  # fmt: skip


def _known(env, i: int) -> int:
    """Known (free or occupied) cells of robot i's SLAM map, from its occupancy_map()."""
    return int(np.count_nonzero(env.occupancy_map(i).data != -1))


@pytest.mark.parametrize("on_collision", ["terminate", "respawn"])
def test_exploration_terms_equal_an_independent_computation(on_collision):
    """Each term against its definition: new cells = the change of the known-cell count of
    ``env.occupancy_map(i)`` between steps (times the cell area), the D-opt term from the
    info's D-opt values before and after the step, the collision and loop terms from the
    info's flags; 0 where a collision replaces them, and all terms 0 on autoreset steps."""
    n, steps = 3, 90
    env = ActiveSLAMVectorEnv(n, max_episode_steps=45, reward=CUSTOM, on_collision=on_collision)
    cfg = env.config.reward
    acts = _actions(steps, n)
    _, info = env.reset(seed=0, options={"poses": _poses(env)})
    known = [_known(env, i) for i in range(n)]
    d_prev = np.asarray(info["d_opt"]).copy()
    done = np.zeros(n, dtype=bool)
    seen = {"cells": 0, "uncertainty": 0, "collision": 0, "clipped": 0, "negative_unc": 0}
    area = env.config.slam.map_resolution**2
    for k, a in enumerate(acts):
        _, r, term, trunc, info = env.step(a)
        valid = ~done
        for key in ("reward_cells", "reward_collision", "reward_loop_closure"):
            assert info[key].shape == (n,) and info["_" + key].all()
        for i in range(n):
            now = _known(env, i)
            where = f"{on_collision} step {k} robot {i}"
            got = {t: float(info[f"reward_{t}"][i]) for t in EXPLORATION_TERMS}
            if not valid[i]:  # autoreset: reward 0, the reset's info
                assert r[i] == 0.0 and all(v == 0.0 for v in got.values()), where
            else:
                col = bool(info["collided"][i])
                gain = (now - known[i]) * area / cfg.new_area_scale
                drop = (
                    math.log(max(d_prev[i], cfg.d_opt_floor))
                    - math.log(max(float(info["d_opt"][i]), cfg.d_opt_floor))
                ) / cfg.d_opt_scale
                want = {
                    "cells": 0.0 if col else min(1.0, max(-1.0, gain)),
                    "uncertainty": 0.0 if col else min(1.0, max(-1.0, drop)),
                    "collision": cfg.crash_penalty if col else 0.0,
                    "loop_closure": cfg.loop_bonus if info["loop_closure"][i] and not col else 0.0,
                }
                for t in EXPLORATION_TERMS:
                    assert got[t] == pytest.approx(want[t], rel=1e-12, abs=1e-12), (where, t)
                assert r[i] == pytest.approx(sum(want.values()), abs=1e-12), where
                seen["cells"] += want["cells"] > 0
                seen["uncertainty"] += want["uncertainty"] > 0
                seen["negative_unc"] += want["uncertainty"] < 0
                seen["collision"] += col
                seen["clipped"] += abs(gain) > 1 and not col
            known[i] = now
        assert np.array_equal(info["reward_base"] + info["reward_uncertainty"], r), k
        d_prev = np.asarray(info["d_opt"]).copy()
        done = term | trunc
    assert seen["cells"] >= 5 and seen["uncertainty"] >= 5 and seen["negative_unc"] >= 20
    assert seen["collision"] >= 1, seen


def test_exploration_terms_pure_function():
    """Clipping, the D-opt floor, NaN, collision and the loop bonus, on synthetic inputs."""
    cfg = RewardConfig(preset="exploration", crash_penalty=-1.0, loop_bonus=0.5)
    f = cfg.d_opt_floor
    inputs = RewardInputs(
        collided=np.array([False, False, False, True, False, False]),
        turning=np.zeros(6, dtype=bool),
        uncertainty=np.array([1e-3, 1e-3, 5e-5, 1e-3, np.nan, 1e-2]),
        uncertainty_prev=np.array([2e-3, 1e-3, 1e-6, 1e-1, 1e-3, 1e-3]),
        new_area=np.array([0.25, 3.0, 0.0, 5.0, -0.5, 0.0]),
        loop_closure=np.array([True, False, False, True, False, False]),
    )
    t = exploration_terms(inputs, cfg)
    assert set(t) == set(EXPLORATION_TERMS) == set(REWARD_PRESETS["exploration"].terms)
    np.testing.assert_allclose(t["cells"], [0.25, 1.0, 0.0, 0.0, -0.5, 0.0], rtol=0, atol=1e-15)
    assert t["uncertainty"][0] == pytest.approx(math.log(2.0), rel=1e-14)  # halved U
    assert t["uncertainty"][1] == 0.0  # unchanged
    assert t["uncertainty"][2] == 0.0 and 5e-5 < f  # both below the floor
    assert t["uncertainty"][3] == 0.0  # collision replaces it
    assert t["uncertainty"][4] == 0.0  # NaN: unknown
    assert t["uncertainty"][5] == -1.0  # log 10 > 1: clipped
    np.testing.assert_array_equal(t["collision"], [0, 0, 0, -1.0, 0, 0])
    np.testing.assert_array_equal(t["loop_closure"], [0.5, 0, 0, 0, 0, 0])


def test_exploration_single_env_equals_vector_sub_env():
    """The shared engine: a single env's exploration rewards are the vector env's, bit for
    bit (its info keeps the eq 3.6 keys; their sum is the reward)."""
    n, steps = 2, 50
    acts = _actions(steps, n, seed=5)
    venv = ActiveSLAMVectorEnv(n, reward="exploration", spawn="random", max_episode_steps=30)
    venv.reset(seed=3)
    vec = [venv.step(a) for a in acts]
    for i in range(n):
        env = ActiveSLAMEnv(reward="exploration", spawn="random", max_episode_steps=30)
        env.reset(seed=3 + i)
        done = False
        for k, a in enumerate(acts[:, i]):
            if done:
                env.reset()
                done = False
                assert vec[k][1][i] == 0.0
                continue
            _, r, term, trunc, info = env.step(int(a))
            assert r == vec[k][1][i], (i, k)
            assert info["reward_base"] + info["reward_uncertainty"] == r
            done = term or trunc


# ------------------------------------------------------------------------- the config
@pytest.mark.parametrize(
    "make",
    [
        lambda: RewardConfig(preset="bogus"),
        lambda: EnvConfig(reward="bogus"),
        lambda: ActiveSLAMEnv(reward="bogus"),
        lambda: ActiveSLAMVectorEnv(1, reward={"preset": "bogus"}),
        lambda: make_env_config(None, {"reward": "Thesis"}),
    ],
)
def test_unknown_preset_is_a_config_error(make):
    with pytest.raises(ConfigError) as err:
        make()
    msg = str(err.value)
    assert "reward.preset" in msg and "'exploration'" in msg and "'thesis'" in msg, msg


def test_reward_accepts_a_preset_name_or_a_mapping():
    assert EnvConfig().reward.preset == "thesis" and EnvConfig().reward == RewardConfig()
    assert EnvConfig(reward="exploration").reward == RewardConfig(preset="exploration")
    cfg = make_env_config(None, {"reward": "exploration"})
    assert cfg.reward == RewardConfig(preset="exploration")
    cfg = make_env_config(None, {"reward": {"preset": "exploration", "loop_bonus": 0.25}})
    assert cfg.reward.preset == "exploration" and cfg.reward.loop_bonus == 0.25
    venv = gym.make_vec("activeslam:ActiveSLAM-v0", num_envs=2, reward="exploration")
    assert venv.config.reward.preset == "exploration"
    _, info = venv.reset(seed=0)
    for t in ("cells", "collision", "loop_closure"):
        assert np.array_equal(info[f"reward_{t}"], np.zeros(2)) and info[f"_reward_{t}"].all()
    with pytest.raises(ConfigError, match="new_area_scale"):
        RewardConfig(preset="exploration", new_area_scale=0.0)
    with pytest.raises(ConfigError, match="d_opt_floor"):
        RewardConfig(d_opt_floor=-1.0)


def test_preset_name_is_in_the_evaluation_metrics(tmp_path):
    """``EvalConfig.env={"reward": "exploration"}`` reaches the env and is stored in
    metrics.json's ``config.env``, from which the env config (and preset) is rebuilt."""
    from activeslam.apps.evaluation import EvalConfig, evaluate

    cfg = EvalConfig(noise="none", epochs=1, epoch_steps=6, robots=1, seed=0,
                     env={"reward": "exploration"})  # fmt: skip
    evaluate("forward", cfg, tmp_path / "ev")
    stored = json.loads((tmp_path / "ev" / "metrics.json").read_text())["config"]["env"]
    assert stored["reward"] == "exploration"
    assert make_env_config(None, stored).reward.preset == "exploration"


def test_exploration_defaults_penalise_crashes_and_pay_no_loop_bonus():
    """The defaults: a crash costs 5 (m^2 of new map), a loop closure pays nothing."""
    inputs = RewardInputs(collided=np.array([True, False]), turning=np.zeros(2, dtype=bool),
                          uncertainty=np.full(2, 1e-3), uncertainty_prev=np.full(2, 1e-3),
                          new_area=np.zeros(2), loop_closure=np.array([False, True]))  # fmt: skip
    t = exploration_terms(inputs, RewardConfig(preset="exploration"))
    np.testing.assert_array_equal(t["collision"], [-5.0, 0.0])
    np.testing.assert_array_equal(t["loop_closure"], [0.0, 0.0])
