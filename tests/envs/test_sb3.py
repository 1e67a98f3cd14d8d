"""``activeslam.envs.sb3.SB3VecEnv``: SB3's same-step autoreset over the native env.

SB3's ``check_env`` takes single ``gym.Env``s only (it runs on ``ActiveSLAMEnv`` in
test_envs_api.py); the adapter is checked here against the native env stepped by hand,
through SB3's ``VecCheckNan``/``VecMonitor`` wrappers, and by training ``A2C``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch  # noqa: E402
from stable_baselines3 import A2C  # noqa: E402
from stable_baselines3.common.vec_env import VecCheckNan, VecEnv, VecMonitor  # noqa: E402

from activeslam.envs import ActiveSLAMVectorEnv, EnvConfig  # noqa: E402
from activeslam.envs.sb3 import SB3VecEnv, make_sb3_vec_env  # noqa: E402

N, MAX_STEPS, STEPS = 3, 6, 16
# robot 0 starts just below circuit2's top wall facing it: terminated on its first step
POSES = np.array([[0.0, 0.45, math.pi / 2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def _config(obs: str) -> EnvConfig:
    return EnvConfig(max_episode_steps=MAX_STEPS, spawn="random", obs=obs)


def _actions(seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.where(rng.random((STEPS, N)) < 0.7, 0, rng.integers(1, 3, (STEPS, N)))


def _row(obs, i):
    return {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else obs[i]


def _native_by_hand(obs_kind: str, actions: np.ndarray):
    """Robot ``i``'s real steps on the NEXT_STEP native env, driven with ``actions[:, i]``
    (the autoreset steps get a dummy action); ``resets[i]`` are its autoreset observations."""
    env = ActiveSLAMVectorEnv(N, config=_config(obs_kind))
    first, _ = env.reset(seed=0, options={"poses": POSES})
    rows = [[] for _ in range(N)]
    resets = [[] for _ in range(N)]
    taken = np.zeros(N, dtype=int)
    pending = np.zeros(N, dtype=bool)  # the native env autoresets these on this step
    while (taken < STEPS).any() or pending.any():
        a = actions[np.minimum(taken, STEPS - 1), np.arange(N)]
        obs, r, term, trunc, info = env.step(np.where(pending, 2, a))
        real = ~pending & (taken < STEPS)
        for i in np.flatnonzero(pending):
            resets[i].append(_row(obs, i))
        for i in np.flatnonzero(real):
            rows[i].append((_row(obs, i), r[i], term[i], trunc[i], info["d_opt"][i]))
        taken += real
        pending = real & (term | trunc)
    return first, rows, resets


def _ends(rows) -> int:
    return sum(bool(t or u) for _, _, t, u, _ in rows)


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


@pytest.mark.parametrize("obs_kind", ["depth", "dict"])
def test_same_step_autoreset_matches_the_native_env(obs_kind):
    """Every SB3 step k of robot i is native real step k: same reward, done and d_opt;
    when done, ``terminal_observation`` is the native final observation and the returned
    one the native autoreset observation; ``TimeLimit.truncated`` = truncated and not
    terminated. So no action is lost and none is applied twice."""
    actions = _actions()
    first, rows, resets = _native_by_hand(obs_kind, actions)
    venv = SB3VecEnv(ActiveSLAMVectorEnv(N, config=_config(obs_kind)))
    venv.seed(0)
    venv.set_options({"poses": POSES})
    obs = venv.reset()
    assert _same(obs, first)
    seen = {"terminated": 0, "truncated": 0}
    for k in range(STEPS):
        obs, rewards, dones, infos = venv.step(actions[k])
        for i in range(N):
            n_obs, n_r, n_term, n_trunc, n_dopt = rows[i][k]
            assert rewards[i] == np.float32(n_r) and dones[i] == (n_term or n_trunc), (k, i)
            assert infos[i]["d_opt"] == n_dopt
            assert infos[i]["TimeLimit.truncated"] == bool(n_trunc and not n_term)
            if dones[i]:
                assert _same(infos[i]["terminal_observation"], n_obs), (k, i)
                assert _same(_row(obs, i), resets[i][_ends(rows[i][: k + 1]) - 1]), (k, i)
                assert venv.reset_infos[i]["episode_step"] == 0
                seen["terminated" if n_term else "truncated"] += 1
            else:
                assert "terminal_observation" not in infos[i]
                assert _same(_row(obs, i), n_obs), (k, i)
    assert seen["terminated"] >= 1 and seen["truncated"] >= 2


def test_vec_env_api():
    venv = make_sb3_vec_env(2, max_episode_steps=3, world="circuit2")
    assert isinstance(venv, VecEnv) and venv.num_envs == 2
    assert venv.observation_space.shape == (1, 32, 32) and venv.action_space.n == 3
    assert venv.get_attr("num_envs") == [2, 2] and venv.env_is_wrapped(object) == [False] * 2
    assert venv.env.config.max_episode_steps == 3
    venv.seed(3)
    a = venv.reset()
    venv.seed(3)
    assert np.array_equal(a, venv.reset())  # seeds are used by the next reset
    venv.set_options([{"poses": POSES[:2]}, {}])
    with pytest.raises(ValueError, match="same options"):
        venv.reset()
    venv.close()


def test_a2c_trains_on_the_adapter():
    """SB3 A2C (MlpPolicy) through VecCheckNan (raises on NaN/inf) and VecMonitor."""
    torch.set_num_threads(1)
    venv = VecMonitor(VecCheckNan(make_sb3_vec_env(4, max_episode_steps=20), raise_exception=True))
    model = A2C("MlpPolicy", venv, n_steps=8, seed=0, device="cpu",
                policy_kwargs={"net_arch": [32]})  # fmt: skip
    model.learn(total_timesteps=320)
    assert model.num_timesteps == 320
    assert len(model.ep_info_buffer) >= 4  # episodes of <= 20 steps finished
    assert all(ep["l"] <= 20 for ep in model.ep_info_buffer)
    actions, _ = model.predict(venv.reset(), deterministic=True)
    assert actions.shape == (4,)


def test_benchmark_peer_has_the_det_networks(benchmark_script):
    """bench_train.py's SB3 A2C: the DET actor's and the critic's layers (same parameter
    shapes), and it trains a couple of updates."""
    from dataclasses import replace

    from activeslam.agents import preset
    from activeslam.agents.actor import Actor
    from activeslam.agents.networks import ThesisCritic

    cfg = preset("thesis", agent="det")
    cfg = replace(cfg, steps=64, epoch_steps=16, threads=1,
                  a2c=replace(cfg.a2c, n_envs=2, n_steps=16))  # fmt: skip
    model = benchmark_script("bench_train").make_sb3_a2c(cfg)
    shapes = sorted(tuple(p.shape) for p in model.policy.parameters())
    ours = [*Actor("det", cfg.network).parameters(), *ThesisCritic().parameters()]
    assert shapes == sorted(tuple(p.shape) for p in ours)
    model.learn(total_timesteps=64)
    assert model.num_timesteps == 64
