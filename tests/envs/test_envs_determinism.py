"""Same seed, same rollout, bit for bit; the vector env equals N single envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from helpers import WALL_POSE, assert_same

from activeslam.envs import ActiveSLAMEnv, ActiveSLAMVectorEnv

KW = {"spawn": "random", "max_episode_steps": 25, "obs": "dict"}


def _actions(n_steps: int, n: int, seed: int = 7) -> np.ndarray:
    # mostly forward, so that collisions (and autoresets) happen
    rng = np.random.default_rng(seed)
    return np.where(rng.random((n_steps, n)) < 0.7, 0, rng.integers(1, 3, (n_steps, n)))


def _single_rollout(seed: int, actions: np.ndarray, **kw):
    """A single env driven like one sub-env of a NEXT_STEP vector env."""
    env = ActiveSLAMEnv(**kw)
    out = [env.reset(seed=seed)]
    done = False
    for a in actions:
        if done:
            obs, info = env.reset()
            out.append((obs, 0.0, False, False, info))
            done = False
        else:
            out.append(env.step(int(a)))
            done = out[-1][2] or out[-1][3]
    return out


def test_same_seed_same_rollout_single():
    acts = _actions(40, 1)[:, 0]
    a, b = _single_rollout(5, acts, **KW), _single_rollout(5, acts, **KW)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert_same(x, y, f"step {k}")
    c = _single_rollout(6, acts, **KW)
    assert not np.array_equal(a[1][0]["depth"], c[1][0]["depth"])


def test_vector_env_equals_single_envs_bit_for_bit():
    n, steps, seed = 3, 60, 11
    acts = _actions(steps, n)
    venv = ActiveSLAMVectorEnv(n, **KW)
    vec = [venv.reset(seed=seed)]
    for a in acts:
        vec.append(venv.step(a))
    n_resets = sum(int(np.sum(s[2] | s[3])) for s in vec[1:])
    assert n_resets >= 2  # autoreset exercised
    for i in range(n):
        single = _single_rollout(seed + i, acts[:, i], **KW)
        for k, (s, v) in enumerate(zip(single, vec, strict=True)):
            where = f"robot {i} step {k}"
            assert_same(s[0], {key: val[i] for key, val in v[0].items()}, where + " obs")
            info_v = v[-1]
            for key, val in s[-1].items():
                assert_same(val, info_v[key][i], f"{where} info {key}")
            if k:
                assert_same(s[1], v[1][i], where + " reward")
                assert (s[2], s[3]) == (v[2][i], v[3][i]), where


def test_vector_same_seed_twice():
    acts = _actions(20, 2)
    runs = []
    for _ in range(2):
        venv = ActiveSLAMVectorEnv(2, **KW)
        out = [venv.reset(seed=3)]
        out += [venv.step(a) for a in acts]
        runs.append(out)
    for k, (x, y) in enumerate(zip(*runs, strict=True)):
        assert_same(x, y, f"step {k}")


def test_next_step_autoreset():
    venv = ActiveSLAMVectorEnv(2)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    poses = np.array([WALL_POSE, (0.0, 0.0, 0.0)])
    first, _ = venv.reset(seed=0, options={"poses": poses})
    for _ in range(60):
        obs, r, term, trunc, info = venv.step(np.array([0, 1]))
        if term[0]:
            break
    assert term[0] and r[0] == -100.0 and not term[1]
    final_obs = obs[0].copy()
    # the next step ignores robot 0's action, resets it to the spawn, reward 0
    obs, r, term, trunc, info = venv.step(np.array([2, 1]))
    assert r[0] == 0.0 and not term[0] and not trunc[0]
    assert info["episode_step"][0] == 0 and info["episode_step"][1] > 1
    assert np.array_equal(info["pose"][0], venv.world.spawns[0])
    assert not np.array_equal(obs[0], final_obs)
    spawn_obs, _ = ActiveSLAMEnv().reset(seed=0)
    assert np.array_equal(obs[0], spawn_obs)  # the spawn view (noise-free camera)
    obs, r, term, trunc, info = venv.step(np.array([0, 1]))
    assert info["episode_step"][0] == 1 and r[0] > 0


def test_partial_reset_mask():
    venv = ActiveSLAMVectorEnv(2)
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.array([0, 0]))
    _, info = venv.reset(options={"reset_mask": np.array([True, False])})
    assert info["episode_step"][0] == 0
    _, _, _, _, info = venv.step(np.array([0, 0]))
    assert info["episode_step"][0] == 1 and info["episode_step"][1] == 4
