"""Actor objectives of the Bayesian and deterministic A2C (losses to minimise).

With ``mu, Sigma`` the actor's predictive mean and covariance of the action
probabilities, ``a_t`` the taken action, ``A_t`` the advantage (no gradient) and
``KL`` the weight posteriors' KL to the prior (sum over layers):

- ``code`` (thesis public code, default): ``0.5 (NLL(onehot(a); mu, Sigma) + w KL)
  + mean_t(A_t CE(a_t, mu_t))``, ``NLL`` averaged over the batch;
- ``thesis`` (thesis text, eq 3.3): ``-mean_t(A_t log N(onehot(a_t); mu_t, Sigma_t))
  + w KL``: the advantage-weighted likelihood, the KL outside the weighting (a reading:
  eq 3.3 weights the ELBO by the advantage and does not say where the KL goes);
- ``thesis-inside``: eq 3.3 read with the KL inside the weighting,
  ``mean_t(A_t (NLL_t + w KL))``: the whole ELBO weighted by the advantage, so the KL's
  pull follows the sign and size of the mean advantage (with ``normalize_advantages``
  that mean is zero and the KL drops out);
- ``split`` (beyond the thesis): the ``code`` objective with the NLL's gradient kept to
  the weight *variances* (``rho``): the weight means learn from the policy gradient and
  the KL alone, the variances from ``0.5 (NLL + w KL)``. Why: on-policy, with
  ``a ~ mu``, the NLL's gradient through ``mu`` is ``Sigma^-1 (mu - E[onehot(a)]) = 0`` in
  expectation, pure noise of size ``~1/Sigma`` that swamped the policy gradient
  (docs/agents.md). The trainer applies ``variance_loss`` to ``Actor.variance_parameters()``
  only and clips the two parameter groups separately.
- deterministic actor: ``mean_t(A_t CE(a_t, mu_t))``.

The NLL is weighted by ``nll_weight`` (1 in the thesis) in every Bayes objective. All
subtract ``entropy_coef * H(mu)`` (an entropy bonus, beyond the thesis).
Masked (autoreset) steps are excluded from every mean.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch.nn.functional as F
from torch import Tensor

from activeslam.agents.policy import Actor
from activeslam.vdp import Gaussian, gaussian_nll

__all__ = ["ActorLoss", "actor_loss", "value_loss"]


@dataclass
class ActorLoss:
    """The loss and its terms (floats for logging)."""

    loss: Tensor
    policy: float
    nll: float
    kl: float
    entropy: float
    variance_loss: Tensor | None = None
    """``split`` only: the loss whose gradient goes to the weight variances alone."""


def _masked_mean(x: Tensor, mask: Tensor) -> Tensor:
    return (x * mask).sum() / mask.sum().clamp_min(1.0)


def actor_loss(
    actor: Actor,
    pred: Gaussian,
    actions: Tensor,
    advantages: Tensor,
    mask: Tensor,
    *,
    objective: str = "code",
    kl_weight: float = 1e-3,
    entropy_coef: float = 0.0,
    nll_eps: float = 1e-3,
    nll_weight: float = 1.0,
) -> ActorLoss:
    """The actor loss for one batch (see module docstring)."""
    log_p = actor.log_probs(pred)
    ce = F.nll_loss(log_p, actions, reduction="none")
    entropy = -(pred.mean * log_p).sum(-1)
    ent = _masked_mean(entropy, mask)
    adv = advantages.detach()
    policy = _masked_mean(adv * ce, mask)  # the policy gradient term of all but ``thesis``
    loss = policy
    nll_value = kl_value = 0.0
    variance_loss = None
    if actor.bayesian:
        target = F.one_hot(actions, actor.n_actions).to(pred.mean.dtype)
        nll = gaussian_nll(pred, target, eps=nll_eps, reduction="none")
        nll_mean = _masked_mean(nll, mask)
        kl = actor.kl()
        if objective == "code":
            loss = 0.5 * (nll_weight * nll_mean + kl_weight * kl) + policy
        elif objective == "thesis":
            policy = _masked_mean(adv * nll_weight * nll, mask)  # -A log N = A * NLL
            loss = policy + kl_weight * kl
        elif objective == "thesis-inside":
            policy = _masked_mean(adv * (nll_weight * nll + kl_weight * kl), mask)
            loss = policy
        elif objective == "split":
            loss = 0.5 * kl_weight * kl + policy
            variance_loss = 0.5 * nll_weight * nll_mean
        else:
            raise ValueError(f"unknown objective {objective!r}")
        nll_value = float(nll_mean.detach())
        kl_value = float(kl.detach())
    loss = loss - entropy_coef * ent
    return ActorLoss(
        loss, float(policy.detach()), nll_value, kl_value, float(ent.detach()), variance_loss
    )


def value_loss(values: Tensor, returns: Tensor, mask: Tensor) -> Tensor:
    """Mean squared error of the critic on unmasked steps."""
    return _masked_mean((values - returns) ** 2, mask)
