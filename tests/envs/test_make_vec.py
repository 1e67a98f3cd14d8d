"""``gymnasium.make_vec`` builds the native vector env; Gymnasium's vector API contract.

Gymnasium 1.x ships no checker for vector envs (``gymnasium.utils.env_checker`` checks
single envs; ``check_env`` on ``ActiveSLAMEnv`` is in test_envs_api.py), so these tests
check spaces, dtypes and shapes, the declared ``AutoresetMode.NEXT_STEP`` against
Gymnasium's own ``SyncVectorEnv`` running the single env in that mode, and seeding.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from activeslam.envs import ActiveSLAMEnv, ActiveSLAMVectorEnv, EnvConfig

ID = "activeslam:ActiveSLAM-v0"
SHORT = EnvConfig(max_episode_steps=4, spawn="random")


def _actions(n_steps: int, n: int, seed: int = 3) -> np.ndarray:
    """Mostly forward (collisions happen), some turns."""
    rng = np.random.default_rng(seed)
    return np.where(rng.random((n_steps, n)) < 0.7, 0, rng.integers(1, 3, (n_steps, n)))


@pytest.mark.parametrize("mode", [None, "vector_entry_point"])
def test_make_vec_gives_the_native_env(mode):
    """No mode: Gymnasium >= 1.0 picks the spec's vector_entry_point (no warning about
    the autoreset metadata either)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv = gym.make_vec(ID, num_envs=3, vectorization_mode=mode)
    assert type(venv) is ActiveSLAMVectorEnv and venv.num_envs == 3
    assert venv.spec.id == "ActiveSLAM-v0"
    assert venv.spec.kwargs["vectorization_mode"] == "vector_entry_point"
    assert isinstance(venv.metadata["autoreset_mode"], AutoresetMode)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP


def test_make_vec_passes_env_kwargs():
    venv = gym.make_vec(ID, num_envs=2, world="circuit2", obs="lidar", max_episode_steps=7,
                        spawn="random", reward={"eta": 0.02})  # fmt: skip
    cfg = venv.config
    assert (cfg.world, cfg.obs, cfg.spawn) == ("circuit2", "lidar", "random")
    assert cfg.max_episode_steps == 7
    assert cfg.reward.eta == 0.02
    assert venv.spec.kwargs["max_episode_steps"] == 7
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, 360)
    for _ in range(6):
        assert not venv.step(np.ones(2, dtype=np.int64))[3].any()  # turning: no collision
    assert venv.step(np.ones(2, dtype=np.int64))[3].all()  # the 7th step truncates


@pytest.mark.parametrize("obs", ["depth", "dict"])
def test_spaces_shapes_and_dtypes(obs):
    n = 3
    venv = gym.make_vec(ID, num_envs=n, obs=obs, max_episode_steps=5)
    single = ActiveSLAMEnv(obs=obs)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == gym.vector.utils.batch_space(single.observation_space, n)
    assert venv.action_space == gym.spaces.MultiDiscrete([3] * n)
    o, info = venv.reset(seed=0)
    assert venv.observation_space.contains(o)
    for a in _actions(6, n):
        o, r, term, trunc, info = venv.step(a)
        assert venv.observation_space.contains(o)
        assert r.shape == term.shape == trunc.shape == (n,)
        assert r.dtype == np.float64 and term.dtype == trunc.dtype == np.bool_
        for key in ("d_opt", "coverage", "episode_step", "collided"):
            assert info[key].shape == (n,) and info["_" + key].all()
        assert info["pose"].shape == (n, 3) and info["pose_covariance"].shape == (n, 3, 3)


def test_autoreset_matches_gymnasium_next_step_mode():
    """The declared mode, checked against Gymnasium's implementation of it: a
    ``SyncVectorEnv`` of single envs in ``NEXT_STEP`` mode, stepped with the same actions,
    gives the same observations, rewards, terminations and truncations bit for bit."""
    n, steps = 2, 14
    native = gym.make_vec(ID, num_envs=n, config=SHORT)
    sync = SyncVectorEnv([lambda: ActiveSLAMEnv(config=SHORT)] * n,
                         autoreset_mode=AutoresetMode.NEXT_STEP)  # fmt: skip
    a_native, a_sync = native.reset(seed=4), sync.reset(seed=4)
    assert data_equivalence(a_native[0], a_sync[0], exact=True)
    ends = 0
    for k, a in enumerate(_actions(steps, n)):
        a_native, a_sync = native.step(a), sync.step(a)
        for part in range(4):
            assert data_equivalence(a_native[part], a_sync[part], exact=True), (k, part)
        for key in ("d_opt", "episode_step", "collided"):
            assert np.array_equal(a_native[4][key], a_sync[4][key]), (k, key)
        ends += int(np.sum(a_native[2] | a_native[3]))
    assert ends >= 3  # several autoresets exercised


def test_autoreset_step_ignores_the_action_and_starts_an_episode():
    """NEXT_STEP, by hand: the step after an episode end returns the reset observation,
    reward 0, not done and ``episode_step`` 0, whatever the action."""
    venv = gym.make_vec(ID, num_envs=2, max_episode_steps=3)
    venv.reset(seed=0)
    for _ in range(3):
        obs, r, term, trunc, info = venv.step(np.array([0, 1]))
    assert trunc.all() and (info["episode_step"] == 3).all()
    obs, r, term, trunc, info = venv.step(np.array([2, 2]))
    assert (r == 0).all() and not (term | trunc).any()
    assert (info["episode_step"] == 0).all()
    fresh, _ = gym.make_vec(ID, num_envs=2, max_episode_steps=3).reset(seed=0)
    assert np.array_equal(obs, fresh)  # fixed spawn: the same start as a new env's


def test_seeding_reproducible():
    n = 3

    def run(seed):
        venv = gym.make_vec(ID, num_envs=n, config=SHORT)
        out = [venv.reset(seed=seed)[0]]
        out += [venv.step(a)[0] for a in _actions(8, n)]
        return np.stack(out)

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[0], c[0])  # random spawns differ
    assert not np.array_equal(a[0][0], a[0][1])  # sub-envs get seeds s + i
