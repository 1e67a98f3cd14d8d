"""MC dropout (Gal & Ghahramani 2016): an actor's dropout kept on at test time as a policy.

:class:`MCDropoutPolicy` runs the actor T times with only its dropout layers
(:class:`~activeslam.vdp.VDPDropout`) in training mode, batch norm and the rest in
evaluation mode, on the batch repeated T times in one forward pass of the *mean* path
(:func:`activeslam.vdp.mean_only`): for the deterministic actor that is its network, for
a Bayesian one MC dropout of its mean network. The T softmax outputs are T samples of the
predictive distribution; their mean gives the action, their spread the uncertainty
signals (:func:`~activeslam.agents.sample_signals.sample_signals`: BALD mutual
information, predictive and expected entropy, variance, trace).

The masks come from a torch generator seeded in :meth:`MCDropoutPolicy.reset` by the
robots' seeds, so a round of robot-epochs is reproducible.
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
from activeslam.vdp import VDPDropout, mean_only

__all__ = ["MC_DROPOUT_SALT", "MCDropoutPolicy", "dropout_sampling"]

MC_DROPOUT_SALT = 0x3CD0
"""Separates the dropout-mask stream of MC dropout from a robot's other seeded streams."""


def _dropouts(actor: torch.nn.Module) -> list[VDPDropout]:
    return [m for m in actor.modules() if isinstance(m, VDPDropout) and m.p > 0.0]


@contextmanager
def dropout_sampling(actor: torch.nn.Module, generator: torch.Generator) -> Iterator[None]:
    """Inside: ``actor`` in evaluation mode but its dropout layers in training mode, drawing
    their masks from ``generator``; afterwards every module's mode and generator as before."""
    modes = {m: m.training for m in actor.modules()}
    layers = _dropouts(actor)
    generators = [m.generator for m in layers]
    try:
        actor.eval()
        for m in layers:
            m.train()
            m.generator = generator
        yield
    finally:
        for m, g in zip(layers, generators, strict=True):
            m.generator = g
        for m, mode in modes.items():
            m.training = mode


class MCDropoutPolicy:
    """MC dropout over ``samples`` masks (see module docstring).

    Args:
        actor: the network (with dropout, p > 0).
        samples: T, the masks per frame (>= 2).
        mode: ``greedy`` (argmax of the mean probabilities) or ``sample`` (a draw from it).
    """

    def __init__(self, actor: Actor, samples: int = 10, mode: str = "greedy"):
        if mode not in SAMPLE_MODES:
            raise ConfigError(f"mode must be one of {list(SAMPLE_MODES)}, got {mode!r}")
        if int(samples) < 2:
            raise ConfigError(f"MC dropout needs samples >= 2, got {samples}")
        if not _dropouts(actor):
            raise ConfigError("MC dropout needs an actor with dropout layers of p > 0")
        self.actor = actor
        # the first top-level dropout: the layers before it run once per frame
        self._first_dropout = next(
            (i for i, m in enumerate(actor.net) if isinstance(m, VDPDropout) and m.p > 0.0), 0
        )
        self.samples = int(samples)
        self.mode = mode
        self.name = "mc-dropout"
        self.reset([0])

    def reset(self, seeds: Sequence[int]) -> None:
        """Seed the mask (and ``sample`` mode's action) streams from the robots' seeds."""
        device = next(self.actor.parameters()).device
        seed = derive_seed(MC_DROPOUT_SALT, *(int(s) for s in seeds))
        self.generator = torch.Generator(device=device).manual_seed(seed)
        self.action_generator = torch.Generator().manual_seed(seed)

    def sample_probs(self, obs) -> torch.Tensor:
        """(T, B, A) softmax outputs (float64) of T dropout masks, in one pass over the T x B batch.

        The layers before the first dropout see the same input under every mask: they run
        once, and their output is repeated T times (the same masks and outputs as running
        the repeated batch through the whole network, at less cost)."""
        x = as_observation_tensor(obs).to(next(self.actor.parameters()).device)
        batch = x.shape[0]
        net, first = self.actor.net, self._first_dropout
        with torch.no_grad(), mean_only(True), dropout_sampling(self.actor, self.generator):
            h = net[:first](x).mean if first else x
            h = h.repeat(self.samples, *([1] * (h.dim() - 1)))
            logits = net[first:-1](h).mean  # the last layer is the softmax
        probs = torch.softmax(logits.double(), -1)  # float64: see EnsemblePolicy.member_probs
        return probs.reshape(self.samples, batch, -1)

    def act(self, obs, context: PolicyContext | None = None) -> ActionChoice:
        """Actions and signals of :meth:`sample_probs` (:func:`sample_choice`)."""
        return sample_choice(self.sample_probs(obs), self.mode, self.action_generator)
