"""Deep ensembles (Lakshminarayanan et al. 2017): independently trained actors as one policy.

:class:`EnsemblePolicy` averages the members' softmax outputs (each member's mean path,
:func:`activeslam.vdp.mean_only`, in evaluation mode: no dropout) and picks actions from
the average; the members' disagreement gives the uncertainty signals
(:func:`~activeslam.agents.sample_signals.sample_signals` with T = members: BALD mutual
information, predictive and expected entropy, variance, trace).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import torch

from activeslam.agents.actor import Actor
from activeslam.agents.policy import as_observation_tensor
from activeslam.agents.sample_signals import SAMPLE_MODES, sample_choice
from activeslam.errors import ConfigError
from activeslam.policy import ActionChoice, PolicyContext
from activeslam.seeding import derive_seed
from activeslam.vdp import mean_only

__all__ = ["ENSEMBLE_SALT", "EnsemblePolicy"]

ENSEMBLE_SALT = 0xE45B
"""Separates ``sample`` mode's action stream from a robot's other seeded streams."""


@contextmanager
def _evaluation_mode(actor: torch.nn.Module) -> Iterator[None]:
    """Inside: ``actor`` in evaluation mode; afterwards every module's mode as before."""
    modes = {m: m.training for m in actor.modules()}
    try:
        actor.eval()
        yield
    finally:
        for m, mode in modes.items():
            m.training = mode


class EnsemblePolicy:
    """The mean of several actors' action probabilities (see module docstring).

    Args:
        actors: the members (>= 2, one action count).
        mode: ``greedy`` (argmax of the mean probabilities) or ``sample`` (a draw from it).
    """

    def __init__(self, actors: Sequence[Actor], mode: str = "greedy"):
        if mode not in SAMPLE_MODES:
            raise ConfigError(f"mode must be one of {list(SAMPLE_MODES)}, got {mode!r}")
        actors = list(actors)
        if len(actors) < 2:
            raise ConfigError(f"an ensemble needs >= 2 members, got {len(actors)}")
        counts = sorted({int(a.n_actions) for a in actors})
        if len(counts) > 1:
            raise ConfigError(f"ensemble members have different action counts {counts}")
        self.actors = actors
        self.mode = mode
        self.name = "ensemble"
        self.reset([0])

    def reset(self, seeds: Sequence[int]) -> None:
        """Seed ``sample`` mode's action stream from the robots' seeds."""
        seed = derive_seed(ENSEMBLE_SALT, *(int(s) for s in seeds))
        self.generator = torch.Generator().manual_seed(seed)

    def member_probs(self, obs) -> torch.Tensor:
        """(members, B, A) softmax outputs, one per member, in float64 from the logits (a
        float32 softmax rounds confident members to p = 1 exactly, and their spread to 0)."""
        x = as_observation_tensor(obs)
        out = []
        with torch.no_grad(), mean_only(True):
            for actor in self.actors:
                with _evaluation_mode(actor):
                    device = next(actor.parameters()).device
                    logits, _ = actor.logits_and_probs(x.to(device))
                    out.append(torch.softmax(logits.mean.detach().cpu().double(), -1))
        return torch.stack(out)

    def act(self, obs, context: PolicyContext | None = None) -> ActionChoice:
        """Actions and signals of :meth:`member_probs` (:func:`sample_choice`)."""
        return sample_choice(self.member_probs(obs), self.mode, self.generator)
