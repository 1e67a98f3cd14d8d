"""The shifts of the detection study, in three families, each with its own table.

- ``noise`` (sensor noise): ``gaussian`` (sigma [m]), ``salt_pepper`` (pixel fraction),
  ``blur`` (Gaussian blur sigma [px]);
- ``attack``: ``fgsm`` (thesis eq 4.2), ``pgd`` (Madry et al. 2018), ``smooth_pgd`` (a
  low-pass PGD that keeps sigma_hat low), ``stealth_<signal>`` (stealth PGD that also
  pushes ``<signal>`` down: a known-detector attack), and ``transfer_fgsm`` /
  ``transfer_pgd`` (crafted on the *other* method family's network of the same seed);
- ``novel`` (novel places): frames the same network sees in worlds it never trained on.

Levels are in the perturbation's own unit; a novel place's level is its world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from activeslam.envs.wrappers import snr_db
from activeslam.errors import ConfigError
from activeslam.robustness.perturbations import make_perturbation

__all__ = ["FAMILIES", "Shift", "family_of", "apply_shift"]

FAMILIES = {
    "noise": ("gaussian", "salt_pepper", "blur"),
    "attack": ("fgsm", "pgd", "smooth_pgd", "stealth", "transfer_fgsm", "transfer_pgd"),
    "novel": ("novel",),
}
_BATCH = 200


@dataclass(frozen=True)
class Shift:
    """One (shift, level): ``kind`` is a name of :data:`FAMILIES`; ``signal`` names the
    signal a stealth attack pushes down; ``world`` is a novel place."""

    kind: str
    level: float = 0.0
    signal: str | None = None
    world: str | None = None

    @property
    def name(self) -> str:
        if self.kind == "novel":
            return "novel"
        return f"stealth_{self.signal}" if self.kind == "stealth" else self.kind

    @property
    def key(self) -> str:
        """A file-name-safe id of the shift and its level."""
        if self.kind == "novel":
            return "novel_" + "".join(c if c.isalnum() else "-" for c in str(self.world))
        return f"{self.name}_{self.level:g}"

    @property
    def family(self) -> str:
        return family_of(self.kind)


def family_of(kind: str) -> str:
    for family, kinds in FAMILIES.items():
        if kind in kinds:
            return family
    raise ConfigError(f"unknown shift {kind!r}; valid: {[k for v in FAMILIES.values() for k in v]}")


def _perturbation(shift: Shift):
    base = shift.kind.removeprefix("transfer_")
    if shift.kind == "stealth":
        return make_perturbation("stealth", shift.level, signal=shift.signal)
    return make_perturbation(base, shift.level)


def apply_shift(
    shift: Shift, frames: np.ndarray, model, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """(shifted frames, per-frame SNR [dB]) of ``frames`` under ``shift``; attacks take
    their gradient from ``model``; frame i's noise comes from ``default_rng([seed, i])``."""
    pert = _perturbation(shift)
    out, snr = np.empty_like(frames), np.empty(len(frames))
    for start in range(0, len(frames), _BATCH):
        x = torch.from_numpy(frames[start : start + _BATCH])
        rngs = [np.random.default_rng([seed, start + i]) for i in range(len(x))]
        x_seen, noise = pert(model, x, rngs)
        out[start : start + len(x)] = x_seen.detach().numpy()
        snr[start : start + len(x)] = snr_db(x.numpy(), noise.detach().numpy(), axis=(1, 2, 3))
    return out, snr
