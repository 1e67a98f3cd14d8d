"""Observation perturbations: exact bookkeeping of n, SNR, seeding, vector form."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from activeslam.envs import (
    ActiveSLAMEnv,
    ActiveSLAMVectorEnv,
    Blur,
    GaussianNoise,
    PerturbObservation,
    PixelDropout,
    SaltAndPepper,
    VectorPerturbObservation,
    apply_blur,
    apply_dropout,
    apply_gaussian,
    apply_salt_and_pepper,
    snr_db,
)
from activeslam.errors import ConfigError

FRAME = np.random.default_rng(0).uniform(0.5, 4.0, (1, 32, 32)).astype(np.float32)


def test_gaussian_noise_statistics_and_snr():
    y, n = apply_gaussian(FRAME, 0.3, np.random.default_rng(1))
    assert y.dtype == n.dtype == np.float32
    assert np.array_equal(y, FRAME + n)
    assert abs(n.std() - 0.3) < 0.02 and abs(n.mean()) < 0.03
    expected = 10 * math.log10(
        float(np.sum(FRAME.astype(float) ** 2) / np.sum(n.astype(float) ** 2))
    )
    assert snr_db(FRAME, n) == pytest.approx(expected)
    assert snr_db(FRAME, np.zeros_like(FRAME)) == np.inf


def test_dropout_salt_pepper_blur():
    rng = np.random.default_rng(2)
    y, n = apply_dropout(FRAME, 0.2, rng)
    dropped = y == 0
    assert 0.1 < dropped.mean() < 0.3 and np.array_equal(n[dropped], -FRAME[dropped])
    assert np.all(n[~dropped] == 0)
    y, n = apply_salt_and_pepper(FRAME, 0.2, rng, low=0.0, high=4.0)
    changed = n != 0
    assert 0.1 < changed.mean() < 0.3 and set(np.unique(y[changed])) <= {0.0, 4.0}
    flat = np.full((2, 1, 8, 8), 2.0, np.float32)
    y, n = apply_blur(flat, 1.0)
    np.testing.assert_allclose(y, flat, atol=1e-6)  # blur keeps a constant image
    y, n = apply_blur(FRAME, 1.0)
    assert np.allclose(y, FRAME + n) and y.std() < FRAME.std()
    assert y.sum() == pytest.approx(FRAME.sum(), rel=0.02)


def test_single_wrapper_records_what_it_added():
    env = PerturbObservation(ActiveSLAMEnv(), GaussianNoise(0.1), seed=0)
    assert env.observation_space.shape == (1, 32, 32) and np.isinf(env.observation_space.high).all()
    obs, info = env.reset(seed=1)
    clean, _ = ActiveSLAMEnv().reset(seed=1)  # dynamics untouched
    assert np.array_equal(obs, clean + info["perturbation"])
    assert np.array_equal(env.last_clean, clean)
    obs, _, _, _, info = env.step(0)
    assert np.array_equal(obs, env.last_clean + info["perturbation"])
    assert info["perturbation"] is env.last_perturbation
    assert np.isfinite(snr_db(env.last_clean, env.last_perturbation))


def test_single_wrapper_is_seeded():
    def run(seed):
        env = PerturbObservation(ActiveSLAMEnv(), PixelDropout(0.1))
        obs = [env.reset(seed=seed)[0]]
        obs += [env.step(0)[0] for _ in range(3)]
        return np.stack(obs)

    assert np.array_equal(run(4), run(4)) and not np.array_equal(run(4), run(5))


def test_clip_and_dict_key():
    env = PerturbObservation(
        ActiveSLAMEnv(obs="dict"), SaltAndPepper(0.5, high=9.0), seed=0, clip=True
    )
    obs, info = env.reset(seed=0)
    assert obs["depth"].max() <= 4.0 and env.observation_space.contains(obs)
    assert np.array_equal(obs["depth"], env.last_clean + info["perturbation"])
    with pytest.raises(ConfigError, match="key"):
        PerturbObservation(ActiveSLAMEnv(obs="dict"), Blur(1.0), key="rgb")
    with pytest.raises(ConfigError, match="sigma"):
        PerturbObservation(ActiveSLAMEnv(), GaussianNoise(-1.0))


def test_vector_wrapper():
    venv = VectorPerturbObservation(ActiveSLAMVectorEnv(3), GaussianNoise(0.2), seed=0)
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, 1, 32, 32) and info["perturbation"].shape == (3, 1, 32, 32)
    obs, _, _, _, info = venv.step(np.array([0, 1, 2]))
    assert np.array_equal(obs, venv.last_clean + info["perturbation"])
    snr = snr_db(venv.last_clean, venv.last_perturbation, axis=(1, 2, 3))
    assert snr.shape == (3,) and np.all(np.isfinite(snr))
    assert isinstance(venv.single_observation_space, gym.spaces.Box)
