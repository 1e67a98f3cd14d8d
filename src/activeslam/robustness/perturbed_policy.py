"""A policy that acts on perturbed frames: the robustness study's view of an agent."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from activeslam.agents import ActorPolicy, as_observation_tensor
from activeslam.envs.wrappers import snr_db
from activeslam.policy import ActionChoice, PolicyContext
from activeslam.robustness.perturbations import Perturbation
from activeslam.seeding import NOISE_SALT

__all__ = ["PerturbedPolicy"]


class PerturbedPolicy:
    """``policy`` sees ``perturbation(x)`` instead of each clean frame ``x``.

    Attacks take their gradient from ``attack_model`` (default: the policy's own actor;
    another agent's actor makes a transfer attack). Robot i's random noise comes from
    ``default_rng([seeds[i], NOISE_SALT])``, so it depends on its own seed only. Each
    choice gains the signal ``snr_db`` (docs/design.md, "SNR"); :attr:`last_frames`
    holds the latest (clean, seen) batch.
    """

    def __init__(self, policy: ActorPolicy, perturbation: Perturbation, attack_model=None):
        self.policy = policy
        self.perturbation = perturbation
        self.attack_model = policy.actor if attack_model is None else attack_model
        self.name = policy.name
        self._rngs: list[np.random.Generator] = []
        self.last_frames: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self, seeds: Sequence[int]) -> None:
        self._rngs = [np.random.default_rng([int(s), NOISE_SALT]) for s in seeds]
        self.policy.reset(seeds)

    def act(self, obs, context: PolicyContext | None = None) -> ActionChoice:
        x = as_observation_tensor(obs)
        x_seen, noise = self.perturbation(self.attack_model, x, self._rngs)
        choice = self.policy.act(x_seen, context)
        self.last_frames = (x.numpy(), x_seen.detach().numpy())
        snr = np.asarray(
            snr_db(x.numpy(), noise.detach().numpy(), axis=(1, 2, 3)), dtype=np.float64
        )
        return replace(choice, signals={**choice.signals, "snr_db": snr})
