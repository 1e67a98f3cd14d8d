"""The actor network: a Gaussian over the action probabilities (Bayesian) or a point (DET).

The Bayesian actor's forward pass returns the mean ``mu`` (B, A) of the action
probabilities and their covariance ``Sigma`` (B, A, A) (variational density
propagation, docs/design.md "VDP formulas"); the deterministic twin returns ``mu``
alone. Choosing actions from a prediction is :class:`~activeslam.agents.ActorPolicy`'s job.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from activeslam.agents.config import NetworkConfig
from activeslam.agents.networks import build_actor
from activeslam.vdp import Gaussian, VariationalLayer, gaussian_nll, kl_divergence

__all__ = ["Actor"]

_PROB_FLOOR = 1e-8


class Actor(nn.Module):
    """Bayesian (VDP) or deterministic actor over the thesis's actions.

    Args:
        kind: ``bayes`` or ``det``.
        network: network configuration.
        n_actions: number of discrete actions (3 in the thesis).
    """

    def __init__(self, kind: str, network: NetworkConfig | None = None, n_actions: int = 3):
        super().__init__()
        if kind not in ("bayes", "det"):
            raise ValueError(f"kind must be bayes or det, got {kind!r}")
        self.kind = kind
        self.network_config = network or NetworkConfig()
        self.n_actions = n_actions
        self.net = build_actor(self.network_config, kind == "bayes", n_actions)
        self._bn = [m for m in self.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
        if self.network_config.batch_norm == "running":
            for m in self._bn:
                m.register_forward_pre_hook(self._update_running_stats)

    def _update_running_stats(self, module: nn.Module, inputs) -> None:
        """``batch_norm: running``: in training, fold the batch's statistics into the running
        ones (no gradient), then normalise with the running ones, as in evaluation.

        The new statistics are new tensors, not in-place updates: a graph that is kept
        across several forward passes (``a2c.rollout_graph``) saved the earlier ones."""
        if not self.training:
            return
        x = inputs[0]
        mean = x.mean if isinstance(x, Gaussian) else x
        with torch.no_grad():
            # two passes (mean, then squared deviations): the unbiased variance of
            # Tensor.var, whose Welford kernel is 2-5x slower here (docs/agents.md); one
            # value per channel (n = 1) gives 0, not NaN
            batch_mean = mean.mean(dim=(0, 2, 3))
            n = mean.numel() // mean.shape[1]
            dev = mean - batch_mean.view(1, -1, 1, 1)
            batch_var = dev.square_().sum(dim=(0, 2, 3)) / max(n - 1, 1)
            mom = module.momentum if module.momentum is not None else 0.1
            module.running_mean = module.running_mean * (1 - mom) + mom * batch_mean
            module.running_var = module.running_var * (1 - mom) + mom * batch_var
            module.num_batches_tracked += 1

    def train(self, mode: bool = True) -> Actor:
        """Train/eval mode; with ``batch_norm`` ``frozen`` or ``running``, batch norm always
        normalises with its running statistics (the same function in training and evaluation)."""
        super().train(mode)
        if self.network_config.batch_norm in ("frozen", "running"):
            for m in self._bn:
                m.eval()
        return self

    @property
    def bayesian(self) -> bool:
        return self.kind == "bayes"

    def forward(self, obs: Tensor) -> Gaussian:
        """(B, 1, 32, 32) depth in metres -> Gaussian(mean (B, A), cov (B, A, A) or None)."""
        return self.net(obs)

    def logits_and_probs(self, obs: Tensor) -> tuple[Gaussian, Gaussian]:
        """(the Gaussian of the logits before the softmax, :meth:`forward`'s prediction):
        one pass, split before the last layer (the VDP softmax)."""
        logits = self.net[:-1](obs)
        return logits, self.net[-1](logits)

    def variance_parameters(self) -> list[nn.Parameter]:
        """The weight posteriors' ``rho`` (and ``bias_rho``): the parameters that shape
        Sigma only (the mean path never reads them); empty for the deterministic actor."""
        layers = (m for m in self.modules() if isinstance(m, VariationalLayer))
        return [p for m in layers for p in (m.rho, m.bias_rho) if p is not None]

    def mean_parameters(self) -> list[nn.Parameter]:
        """Every other parameter (weight and bias means, batch-norm affine)."""
        ids = {id(p) for p in self.variance_parameters()}
        return [p for p in self.parameters() if id(p) not in ids]

    def kl(self) -> Tensor:
        """KL of the weight posteriors to the prior (sum; 0 for the deterministic actor)."""
        return kl_divergence(self.net)

    @staticmethod
    def log_probs(pred: Gaussian) -> Tensor:
        """log mu, floored so a probability of 0 stays finite."""
        return torch.log(pred.mean.clamp_min(_PROB_FLOOR))

    @staticmethod
    def action_variances(pred: Gaussian) -> Tensor | None:
        """(B, A) diagonal of Sigma, or None for a deterministic prediction."""
        if pred.cov is not None:
            return pred.cov.diagonal(dim1=-2, dim2=-1)
        if pred.var is not None:
            return pred.var
        return None

    def attack_loss(self, pred: Gaussian, actions: Tensor, eps: float = 1e-3) -> Tensor:
        """Per-sample loss of the actor's own predicted ``actions`` (for FGSM/PGD).

        Bayes: the Gaussian NLL of onehot(a) under (mu, Sigma); det: cross-entropy.
        """
        if self.bayesian and pred.cov is not None:
            target = F.one_hot(actions, self.n_actions).to(pred.mean.dtype)
            return gaussian_nll(pred, target, eps=eps, reduction="none")
        return F.nll_loss(self.log_probs(pred), actions, reduction="none")
