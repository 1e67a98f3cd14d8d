"""A trained actor as a :class:`~activeslam.policy.Policy`: how it picks actions.

Modes (thesis code):

- ``sample``: draw from the categorical of the mean probabilities ``mu`` (training);
- ``greedy``: ``argmax mu`` (evaluation);
- ``override``: greedy, unless ``Sigma[a, a] > tau`` while the lowest-variance action
  has variance ``< tau``: then take that action (the thesis's uncertainty-aware
  override, ``tau`` = :data:`~activeslam.policy.OVERRIDE_THRESHOLD` by default). Its
  fallback is the lowest-variance action; without a covariance it is greedy.

Beyond the thesis, two ways for the variance to shape the action:

- ``thompson``: draw logits z ~ N(m, S) from the propagated Gaussian of the logits
  (before the softmax) and take ``argmax z`` (Thompson sampling, Thompson 1933; Russo et
  al. 2018), one seeded stream per robot (:meth:`ActorPolicy.reset`);
- ``risk-averse``: ``argmax_a mu_a - k sqrt(Sigma[a, a])``, a lower confidence bound on
  each action's probability (``k`` = ``risk``).

Without a covariance (the deterministic actor) both are greedy.

Per-frame signals (:attr:`ActionChoice.signals`): ``variance`` Sigma[a_hat, a_hat] at
``a_hat = argmax mu`` (the thesis's "Variance"; 0 for the deterministic actor),
``trace`` tr Sigma (Bayesian only), ``entropy`` H(mu) = -sum_a mu_a log mu_a (float64,
from the logits in :meth:`ActorPolicy.act`), and
from the logits' Gaussian (Bayesian, :meth:`ActorPolicy.act` only) ``logit_variance``
S[a_hat, a_hat] and ``logit_trace`` tr S; on request (:meth:`ActorPolicy.act` only)
``sigma_hat``, Immerkær's noise sigma of the frame the policy sees
(:func:`~activeslam.agents.noise_estimate.immerkaer_sigma`).

Input noise (``input_noise="immerkaer"``, Bayesian, :meth:`ActorPolicy.act` only): the
first layer receives ``Gaussian(x, var = sigma_hat(x)^2)`` per pixel instead of a
deterministic frame, so the propagated Sigma carries the frame's estimated sensor noise
(the convolution rule's ``conv(v, M^2) + s patchsum(mu^2 + v)`` with v > 0; docs/design.md,
"VDP formulas"). ``mu`` and so the greedy action are unchanged (the VDP means are first order).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import torch

from activeslam.agents.actor import Actor
from activeslam.agents.noise_estimate import immerkaer_sigma
from activeslam.errors import ConfigError
from activeslam.policy import (
    ACTING_MODES,
    OVERRIDE_THRESHOLD,
    SIGMA_MODES,
    ActionChoice,
    PolicyContext,
)
from activeslam.vdp import Gaussian, mean_only

__all__ = [
    "MODES",
    "SIGNALS",
    "DEFAULT_SIGNALS",
    "INPUT_NOISES",
    "ActorPolicy",
    "as_observation_tensor",
]

MODES = ACTING_MODES
"""The ``mode`` values of an :class:`ActorPolicy`."""
DEFAULT_SIGNALS = ("variance", "trace", "entropy", "logit_variance", "logit_trace")
"""The signals an :class:`ActorPolicy` computes unless told otherwise."""
SIGNALS = (*DEFAULT_SIGNALS, "sigma_hat")
"""Every valid signal name."""
INPUT_NOISES = (None, "immerkaer")
"""``input_noise`` options: None (a deterministic input) or each frame's Immerkær sigma."""
THOMPSON_SALT = 0x7A0B
"""Separates a robot's Thompson-sampling stream from its other seeded streams."""
_JITTER = 1e-9


def _entropy(probs: torch.Tensor, logits: Gaussian | None) -> np.ndarray:
    """H(mu) in float64. From the logits when given (mu = softmax(m), the VDP softmax's
    mean): a float32 softmax rounds a confident frame to mu_a = 1 exactly (27 % of clean
    circuit2 frames of the zoo's DET seed 0), where every such frame's entropy ties."""
    if logits is not None:
        logp = torch.log_softmax(logits.mean.detach().double(), -1)
        return (-(logp.exp() * logp).sum(-1)).numpy()
    mu = probs.double().clamp_min(1e-12)
    return (-(mu * mu.log()).sum(-1)).numpy()


def as_observation_tensor(obs) -> torch.Tensor:
    """A (B, 1, H, W) float32 tensor of depth frames (a dict observation's ``depth``)."""
    if isinstance(obs, torch.Tensor):
        return obs
    if isinstance(obs, dict):
        obs = obs["depth"]
    return torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))


class ActorPolicy:
    """The policy of an :class:`Actor` (see module docstring).

    Args:
        actor: the network.
        mode: one of :data:`MODES`.
        threshold: the override threshold tau.
        risk: ``risk-averse`` mode's k (standard deviations below the mean).
        generator: torch generator of ``sample`` mode's draws.
        variance: compute Sigma (False: the mean path only, same ``mu``).
        signals: which of :data:`SIGNALS` to compute per frame.
        input_noise: one of :data:`INPUT_NOISES` (see module docstring).
    """

    def __init__(
        self,
        actor: Actor,
        mode: str = "greedy",
        *,
        threshold: float = OVERRIDE_THRESHOLD,
        risk: float = 1.0,
        generator: torch.Generator | None = None,
        variance: bool = True,
        signals: Sequence[str] = DEFAULT_SIGNALS,
        input_noise: str | None = None,
    ):
        if mode not in MODES:
            raise ConfigError(f"mode must be one of {list(MODES)}, got {mode!r}")
        if mode in SIGMA_MODES and not variance and actor.bayesian:
            raise ConfigError(f"mode {mode!r} reads the covariance: it needs variance=True")
        if input_noise not in INPUT_NOISES:
            raise ConfigError(
                f"input_noise must be one of {list(INPUT_NOISES)}, got {input_noise!r}"
            )
        unknown = set(signals) - set(SIGNALS)
        if unknown:
            raise ConfigError(f"unknown signal(s) {sorted(unknown)}; valid: {list(SIGNALS)}")
        self.actor = actor
        self.mode = mode
        self.threshold = float(threshold)
        self.risk = float(risk)
        self.generator = generator
        self._rngs: list[np.random.Generator] = []
        self.variance = variance
        self.signals = tuple(signals)
        self.input_noise = input_noise
        self.name = actor.kind

    def reset(self, seeds: Sequence[int]) -> None:
        """One Thompson-sampling stream per robot, seeded by its reset seed."""
        self._rngs = [np.random.default_rng([int(s), THOMPSON_SALT]) for s in seeds]

    def act(self, obs, context: PolicyContext | None = None) -> ActionChoice:
        """Forward pass without gradients (split at the softmax), then :meth:`choose`."""
        x = as_observation_tensor(obs)
        sigma = None
        if "sigma_hat" in self.signals or self.input_noise is not None:
            with torch.no_grad():
                sigma = immerkaer_sigma(x)
        with torch.no_grad(), mean_only(not self.variance):
            logits, pred = self.actor.logits_and_probs(self._network_input(x, sigma))
        choice = self.choose(pred, logits)
        if "sigma_hat" not in self.signals:
            return choice
        return replace(choice, signals={**choice.signals, "sigma_hat": sigma.double().numpy()})

    def _network_input(self, x: torch.Tensor, sigma: torch.Tensor | None):
        """The frame, or with ``input_noise`` (Bayesian) Gaussian(x, sigma_hat^2 per pixel)."""
        if self.input_noise is None or not self.actor.bayesian or not self.variance:
            return x
        var = (sigma * sigma).view(-1, *([1] * (x.dim() - 1))).expand_as(x)
        return Gaussian(x, var=var.contiguous())

    def choose(self, pred: Gaussian, logits: Gaussian | None = None) -> ActionChoice:
        """Pick actions from a forward pass ``pred`` (and its ``logits``, which the
        ``thompson`` mode and the logit signals need)."""
        probs = pred.mean.detach()
        var_all = Actor.action_variances(pred)
        var_all = None if var_all is None else var_all.detach()
        actions, overridden = self._actions(probs, var_all, logits)
        return ActionChoice(
            actions=actions.numpy(),
            probs=probs.numpy(),
            variances=None if var_all is None else var_all.numpy(),
            overridden=overridden,
            signals={**self._signals(probs, var_all, logits), **self._logit_signals(probs, logits)},
        )

    def _actions(self, probs, var_all, logits) -> tuple[torch.Tensor, np.ndarray | None]:
        greedy = probs.argmax(-1)
        if self.mode == "sample":
            p = probs.clamp_min(0.0)
            draw = torch.multinomial(p / p.sum(-1, keepdim=True), 1, generator=self.generator)
            return draw.squeeze(-1), None
        if var_all is None:
            return greedy, None
        if self.mode == "override":
            chosen_var = var_all.gather(-1, greedy[:, None]).squeeze(-1)
            low_var, low_idx = var_all.min(-1)
            over = (chosen_var > self.threshold) & (low_var < self.threshold)
            return torch.where(over, low_idx, greedy), over.numpy()
        if self.mode == "risk-averse":
            return (probs - self.risk * var_all.clamp_min(0.0).sqrt()).argmax(-1), None
        if self.mode == "thompson" and logits is not None and logits.cov is not None:
            return self._thompson(logits), None
        return greedy, None

    def _thompson(self, logits: Gaussian) -> torch.Tensor:
        """argmax of z = m + L eps, L L^T = S (+ jitter), eps from each robot's stream."""
        m, cov = logits.mean.double(), logits.cov.double()
        eye = torch.eye(m.shape[-1], dtype=m.dtype)
        chol, info = torch.linalg.cholesky_ex(cov + _JITTER * eye)
        diag = torch.diag_embed(cov.diagonal(dim1=-2, dim2=-1).clamp_min(0.0).sqrt())
        chol = torch.where((info == 0)[:, None, None], chol, diag)  # not PD: independent draws
        if len(self._rngs) != m.shape[0]:
            raise ConfigError("thompson mode: call reset(seeds) with one seed per robot first")
        eps = torch.from_numpy(np.stack([g.standard_normal(m.shape[-1]) for g in self._rngs]))
        return (m + (chol @ eps[..., None]).squeeze(-1)).argmax(-1)

    def _logit_signals(self, probs, logits: Gaussian | None) -> dict[str, np.ndarray]:
        if logits is None or not self.actor.bayesian:
            return {}
        var = Actor.action_variances(logits)
        if var is None:
            return {}
        var = var.detach().double()
        out = {}
        if "logit_variance" in self.signals:
            out["logit_variance"] = (
                var.gather(-1, probs.argmax(-1, keepdim=True)).squeeze(-1).numpy()
            )
        if "logit_trace" in self.signals:
            out["logit_trace"] = var.sum(-1).numpy()
        return out

    def _signals(self, probs: torch.Tensor, var_all: torch.Tensor | None,
                 logits: Gaussian | None = None) -> dict[str, np.ndarray]:  # fmt: skip
        out = {}
        if "variance" in self.signals and (var_all is not None or not self.actor.bayesian):
            if var_all is None:
                out["variance"] = np.zeros(probs.shape[0])
            else:
                a_hat = probs.argmax(-1, keepdim=True)
                out["variance"] = var_all.gather(-1, a_hat).squeeze(-1).double().numpy()
        if "entropy" in self.signals:
            out["entropy"] = _entropy(probs, logits)
        if "trace" in self.signals and var_all is not None:
            out["trace"] = var_all.double().sum(-1).numpy()
        return out
