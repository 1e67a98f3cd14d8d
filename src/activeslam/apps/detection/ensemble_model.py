"""A deep ensemble as an attackable model: the mean of its members' softmax outputs."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from activeslam.agents.actor import Actor
from activeslam.vdp import Gaussian

__all__ = ["EnsembleModel"]


class EnsembleModel(nn.Module):
    """What the attacks need of a model (:mod:`activeslam.robustness.perturbations`):
    ``forward`` gives the mean probabilities p = mean_m p_m (Lakshminarayanan et al.
    2017); the attack loss is the cross-entropy of p, so FGSM and PGD attack the ensemble
    as a whole (white box)."""

    bayesian = False
    kind = "ensemble"

    def __init__(self, actors: list[Actor]):
        super().__init__()
        self.members = nn.ModuleList(actors)
        self.n_actions = actors[0].n_actions

    def forward(self, obs: torch.Tensor) -> Gaussian:
        return Gaussian(torch.stack([m(obs).mean for m in self.members]).mean(0))

    def logits_and_probs(self, obs: torch.Tensor) -> tuple[Gaussian, Gaussian]:
        pred = self(obs)
        return Gaussian(torch.log(pred.mean.clamp_min(1e-8))), pred

    log_probs = staticmethod(Actor.log_probs)
    action_variances = staticmethod(Actor.action_variances)

    def attack_loss(self, pred: Gaussian, actions: torch.Tensor) -> torch.Tensor:
        return F.nll_loss(self.log_probs(pred), actions, reduction="none")
