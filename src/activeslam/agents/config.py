"""Typed configuration of the agents and their trainer.

The default preset is ``thesis``: the thesis's *public code* choices (docs/design.md,
"Thesis text versus code"), which produced its published numbers. ``thesis-text``
switches to the choices written in the thesis text where they differ (actor layout, objective).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from activeslam.errors import ConfigError
from activeslam.policy.base import OVERRIDE_THRESHOLD

__all__ = ["NetworkConfig", "A2CConfig", "TrainConfig", "preset", "training_config"]

AGENTS = ("bayes", "det")
OBJECTIVES = ("code", "thesis", "thesis-inside", "split")
"""Bayes actor objectives (:mod:`activeslam.agents.objectives`)."""


def _at_least(section: str, obj, names: tuple[str, ...], low: int) -> None:
    """ConfigError naming the first of the integer fields ``names`` below ``low``."""
    for name in names:
        value = getattr(obj, name)
        if value < low:
            raise ConfigError(f"{section}{name} must be >= {low}, got {value}")


def _check_range(section: str, obj, names: tuple[str, ...], low: float, high: float = math.inf,
                 *, open_low: bool = False, open_high: bool = False) -> None:  # fmt: skip
    """ConfigError naming the first float field of ``names`` outside the range (or NaN)."""
    for name in names:
        value = getattr(obj, name)
        above = value > low if open_low else value >= low
        below = value < high if open_high else value <= high
        if not (above and below):  # NaN fails both
            lo, hi = "(" if open_low else "[", ")" if open_high else "]"
            raise ConfigError(f"{section}{name} must lie in {lo}{low:g}, {high:g}{hi}, got {value}")


@dataclass(frozen=True)
class NetworkConfig:
    """Actor and critic networks."""

    actor: str = "thesis-code"
    """Actor layout: ``thesis-code`` (10 VDP convs, the public code) or ``thesis-text``."""
    critic: str = "det"
    """Critic: ``det`` (the public code's deterministic CNN) or ``vdp`` (Bayesian, its mean is V)."""
    dropout: float = 0.2
    """Dropout rate in actor and critic (thesis code)."""
    batch_norm: str = "running"
    """Actor batch norm: ``running`` (default: training folds each batch's statistics into
    the running ones but always normalises with the running ones, so training and
    evaluation compute the same function), ``batch`` (thesis code: batch statistics while
    training, running statistics in evaluation; measured: the two modes' greedy actions
    agreed on 44-75% of frames and the greedy DET policy stayed below forward-only) or ``frozen`` (always the fixed running statistics: a
    learned affine map). Measured: with ``frozen`` the DET policy's softmax saturated to
    "always forward" within 30k steps (entropy 0, no gradient); see docs/agents.md."""
    rho_init: float = -6.9
    """Initial rho of the weight posteriors, sigma^2 = softplus(rho) (thesis code)."""
    prior_var: float = 1.0
    """Variance of the N(0, prior_var I) weight prior for the KL term."""

    def __post_init__(self) -> None:
        if self.actor not in ("thesis-code", "thesis-text"):
            raise ConfigError(f"network.actor: {self.actor!r} is not thesis-code or thesis-text")
        if self.batch_norm not in ("frozen", "batch", "running"):
            raise ConfigError(
                f"network.batch_norm: {self.batch_norm!r} is not batch, running or frozen"
            )
        if self.critic not in ("det", "vdp"):
            raise ConfigError(f"network.critic: {self.critic!r} is not det or vdp")
        _check_range("network.", self, ("dropout",), 0.0, 1.0, open_high=True)
        _check_range("network.", self, ("rho_init",), -math.inf, math.inf, open_low=True,
                     open_high=True)  # fmt: skip
        _check_range("network.", self, ("prior_var",), 0.0, math.inf, open_low=True,
                     open_high=True)  # fmt: skip


@dataclass(frozen=True)
class A2CConfig:
    """Advantage actor-critic hyperparameters (thesis public code unless said)."""

    n_envs: int = 16
    """Robots stepped in parallel (the thesis had one; batching raises throughput: one
    actor forward serves all robots). Each update sees ``n_envs * n_steps`` samples."""
    n_steps: int = 16
    """Rollout length per robot: the thesis's batch of 16, n-step returns."""
    gamma: float = 0.99
    """Discount factor."""
    objective: str = "code"
    """Bayes actor objective: ``code`` (0.5 (NLL + kl_weight KL) + mean(A CE)),
    ``thesis`` (eq 3.3: -mean(A log N(onehot(a); mu, Sigma)) + kl_weight KL),
    ``thesis-inside`` (eq 3.3 with the KL inside the advantage weighting) or ``split``
    (``code`` with the NLL training the weight variances only; see agents/objectives.py)."""
    kl_weight: float = 1e-3
    """Weight of the KL term (thesis code)."""
    nll_weight: float = 1.0
    """Weight of the Gaussian NLL term in every Bayes objective (thesis: 1)."""
    nll_eps: float = 1e-3
    """Jitter eps I added to Sigma in the Gaussian NLL."""
    entropy_coef: float = 0.01
    """Entropy bonus on the action probabilities (beyond the thesis)."""
    value_coef: float = 0.5
    """Critic loss weight: value_coef * MSE (thesis: 0.5 MSE)."""
    max_grad_norm: float = 0.5
    """Gradient clipping of actor and critic (L2 norm)."""
    normalize_advantages: bool = False
    """Standardise advantages per update (beyond the thesis)."""
    optimizer: str = "thesis"
    """``thesis``: actor SGD with polynomial decay ``actor_lr -> actor_lr_end``, critic Adam
    ``critic_lr``; ``adam``: Adam for both (``adam_lr`` actor, ``critic_lr`` critic)."""
    actor_lr: float = 2e-4
    """Initial actor learning rate (thesis SGD)."""
    actor_lr_end: float = 1e-4
    """Final actor learning rate of the polynomial (linear) decay."""
    adam_lr: float = 3e-4
    """Actor learning rate with ``optimizer: adam``."""
    critic_lr: float = 1e-3
    """Critic Adam learning rate (thesis code)."""
    rollout_graph: bool = False
    """Act with the training-mode network and backpropagate through the rollout's own
    forward passes (one forward per sample less). Off by default: with batch norm the
    rollout batch is the N robots at one instant, whose statistics differ from the
    running ones, so the acting policy differs from the evaluated one (greedy actions
    of the two agreed on 44% of frames on a 100k-step DET checkpoint). With ``running``
    batch norm every acting pass folds its N robots into the running statistics (N_steps
    updates per rollout instead of one) and dropout acts on the rollout's actions too.
    Off: act in eval mode, recompute the batch in train mode at the update."""
    variance_every: int = 1
    """Bayes: compute the acting Sigma (for the logged action variance) on every k-th step
    of a rollout only (its first, k + 1-th, ...); the other steps act on a mean-only
    forward (``activeslam.vdp.mean_only``): the same mu bit for bit, so the same actions
    and the same training, for about the cost of the DET actor. ``epoch/action_variance``
    is then the mean over those steps' frames. 1: every step (exact log)."""
    variance_threshold: float = OVERRIDE_THRESHOLD
    """tau of the uncertainty-aware override (thesis code); training samples its actions,
    so only an ``override``-mode :class:`ActorPolicy` made from this config reads it."""
    channels_last: bool = True
    """Train the actor and critic in PyTorch's channels-last memory format (NHWC): the same
    functions, 1.3-1.5x the training steps/s on CPU (faster max-pool and batch norm), but
    other float rounding in the convolutions and dropout masks drawn in another memory
    order, so not the same run bit for bit as ``false`` (the shipped agents were trained
    with ``false``). Checkpoints are stored in the usual layout and load either way
    (docs/agents.md, "Training speed")."""

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ConfigError(f"a2c.objective: {self.objective!r} is not one of {list(OBJECTIVES)}")
        if self.optimizer not in ("thesis", "adam"):
            raise ConfigError(f"a2c.optimizer: {self.optimizer!r} is not thesis or adam")
        _at_least("a2c.", self, ("n_envs", "n_steps", "variance_every"), 1)
        _check_range("a2c.", self, ("gamma",), 0.0, 1.0, open_low=True)
        rates = ("actor_lr", "adam_lr", "critic_lr")  # finite and > 0; the decay may end at 0
        _check_range("a2c.", self, rates, 0.0, math.inf, open_low=True, open_high=True)
        weights = ("actor_lr_end", "kl_weight", "nll_eps", "entropy_coef", "value_coef")
        _check_range("a2c.", self, weights, 0.0, math.inf, open_high=True)
        _check_range("a2c.", self, ("max_grad_norm",), 0.0, open_low=True)  # inf: no clipping
        _check_range("a2c.", self, ("variance_threshold",), 0.0)


@dataclass(frozen=True)
class TrainConfig:
    """A whole training run: agent, world, budget, networks, algorithm, logging."""

    agent: str = "bayes"
    """``bayes`` (VDP actor) or ``det`` (deterministic twin)."""
    world: str = "circuit2"
    """WORLD (built-in name, map file or procedural:SEED); unused when ``worlds`` is set."""
    worlds: str | None = None
    """SUITE to train across (``activeslam.world.suite``): each epoch draws one world of
    it for all robots (:mod:`activeslam.agents.world_schedule`); the env then defaults to
    ``spawn: random`` and ``sim.robot.actuation_noise: 0.05``. None: ``world`` only."""
    steps: int = 300_000
    """Total env steps over all robots (thesis: 200 epochs x 1500 steps = 300k)."""
    seed: int = 0
    """Seed of everything (envs, weights, action sampling)."""
    epoch_steps: int = 1500
    """Steps per robot in a thesis epoch; every epoch starts with a reset of all robots."""
    checkpoint_every_epochs: int = 1
    """Write a checkpoint every this many epochs (and at the end)."""
    threads: int = 2
    """torch CPU threads."""
    tensorboard: bool = True
    """Also log to TensorBoard when the ``tensorboard`` package is installed."""
    progress: bool = True
    """Show a progress bar."""
    env: dict = field(default_factory=dict)
    """Keyword arguments for the environment (see ``activeslam.envs.EnvConfig``)."""
    network: NetworkConfig = field(default_factory=NetworkConfig)
    """Networks."""
    a2c: A2CConfig = field(default_factory=A2CConfig)
    """Algorithm."""

    def __post_init__(self) -> None:
        if self.agent not in AGENTS:
            raise ConfigError(f"agent: {self.agent!r} is not one of {list(AGENTS)}")
        _at_least("", self, ("steps", "epoch_steps", "checkpoint_every_epochs", "threads"), 1)
        _at_least("", self, ("seed",), 0)
        if self.worlds is not None:
            if not self.worlds.strip():
                raise ConfigError("worlds: an empty suite (null trains on `world` alone)")
            if "world" in self.env:
                raise ConfigError("worlds: excludes env.world (the suite picks each epoch's world)")

    @property
    def steps_per_epoch(self) -> int:
        """Env steps of one epoch over all robots."""
        return self.epoch_steps * self.a2c.n_envs


def preset(name: str, **overrides) -> TrainConfig:
    """A named preset: ``thesis`` (public code, the default) or ``thesis-text``."""
    base = TrainConfig()
    if name == "thesis":
        cfg = base
    elif name == "thesis-text":
        cfg = replace(
            base,
            network=replace(base.network, actor="thesis-text", critic="vdp"),
            a2c=replace(base.a2c, objective="thesis"),
        )
    else:
        raise ConfigError(f"unknown preset {name!r}; valid: thesis, thesis-text")
    return replace(cfg, **overrides)


def training_config(preset_name: str = "thesis", config_file: str | Path | None = None,
                    **overrides) -> TrainConfig:  # fmt: skip
    """The config of a training run: a preset, then the keys ``config_file`` states, then
    ``overrides`` (those given as None are ignored), as ``activeslam train`` builds it."""
    from activeslam.config import update_from_yaml

    cfg = preset(preset_name)
    if config_file is not None:  # the file's keys override the preset; unstated keys keep it
        cfg = update_from_yaml(cfg, config_file)
    return replace(cfg, **{k: v for k, v in overrides.items() if v is not None})
