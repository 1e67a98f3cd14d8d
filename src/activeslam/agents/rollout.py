"""Rollout storage and n-step returns for A2C.

For robot ``i`` and rollout step ``t`` (0 <= t < T) the return target is

    R_t = r_t + gamma * (1 - terminated_t) * B_t,
    B_t = V(s'_t)   if truncated_t or t = T - 1  (bootstrap from the critic),
    B_t = R_{t+1}   otherwise,

where ``s'_t`` is the observation returned with step ``t`` (the true final
observation when the episode ended: Gymnasium's next-step autoreset). So a time
limit bootstraps and a collision does not (Pardo et al. 2018). Steps where the
vector env performed an autoreset (the action was ignored, reward 0) are masked
out of the losses. Advantages are ``A_t = R_t - V(s_t)`` (thesis eq 3.4 with
n-step targets; Mnih et al. 2016).
"""

from __future__ import annotations

import numpy as np

__all__ = ["RolloutBuffer", "nstep_returns"]


def nstep_returns(
    rewards: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    bootstrap: np.ndarray,
    gamma: float,
) -> np.ndarray:
    """n-step return targets (T, N) from (T, N) rewards and flags.

    Args:
        rewards: r_t.
        terminated: episode ended without bootstrapping (collision).
        truncated: episode ended by a time limit (bootstrap from ``bootstrap``).
        bootstrap: V(s'_t), used where ``truncated`` or at ``t = T - 1``.
        gamma: discount.
    """
    T = rewards.shape[0]
    out = np.zeros_like(rewards, dtype=np.float64)
    nxt = bootstrap[T - 1].astype(np.float64)
    for t in range(T - 1, -1, -1):
        tail = np.where(truncated[t] | (t == T - 1), bootstrap[t], nxt)
        out[t] = rewards[t] + gamma * (1.0 - terminated[t]) * tail
        nxt = out[t]
    return out


class RolloutBuffer:
    """Per-update storage of a (T, N) rollout from N robots."""

    def __init__(self, n_steps: int, n_envs: int):
        self.n_steps, self.n_envs = n_steps, n_envs
        shape = (n_steps, n_envs)
        self.rewards = np.zeros(shape, np.float64)
        self.terminated = np.zeros(shape, bool)
        self.truncated = np.zeros(shape, bool)
        self.valid = np.zeros(shape, bool)
        self.actions = np.zeros(shape, np.int64)
        self.t = 0

    def reset(self) -> None:
        self.t = 0

    def add(self, actions, rewards, terminated, truncated, valid) -> None:
        t = self.t
        self.actions[t] = actions
        self.rewards[t] = rewards
        self.terminated[t] = terminated
        self.truncated[t] = truncated
        self.valid[t] = valid
        self.t += 1

    @property
    def full(self) -> bool:
        return self.t >= self.n_steps

    def returns(self, bootstrap: np.ndarray, gamma: float) -> np.ndarray:
        """n-step targets for the first ``t`` stored steps (see module docstring)."""
        t = self.t
        return nstep_returns(
            self.rewards[:t], self.terminated[:t], self.truncated[:t], bootstrap[:t], gamma
        )
