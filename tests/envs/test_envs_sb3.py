"""Stable-Baselines3 trains on the env (smoke test)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest


def test_ppo_smoke():
    sb3 = pytest.importorskip("stable_baselines3")
    import torch

    torch.set_num_threads(1)
    env = gym.make("ActiveSLAM-v0", max_episode_steps=50)
    model = sb3.PPO(
        "MlpPolicy",
        env,
        n_steps=64,
        batch_size=32,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [32]},
    )
    model.learn(total_timesteps=128)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(np.asarray(action)))
