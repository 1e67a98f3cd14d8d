"""Perturbations of the depth frame the agent sees: noise, blur, FGSM, PGD and variants.

Every perturbation maps a batch of clean frames ``x`` (B, 1, 32, 32) [m] to
``(x', n)`` with ``n = x' - x`` the perturbation *actually added* (what the SNR is
computed from; docs/design.md, "SNR"). Randomness comes from one
``numpy.random.Generator`` per robot, so a robot-epoch's noise depends only on
its own seed (not on which other robots share the batch).

- :class:`GaussianNoise`: ``n ~ N(0, sigma^2)`` per pixel (thesis Gaussian test,
  sigma in metres);
- :class:`FGSM`: thesis eq 4.2, ``x' = x + eps sign(grad_x J(x, a_hat))`` with
  ``a_hat = argmax mu(x)`` the agent's own prediction on the clean frame and
  ``J = actor.attack_loss`` (Bayes: Gaussian NLL of onehot(a_hat) under (mu, Sigma);
  DET: cross-entropy);
- :class:`PGD`: ``steps`` signed-gradient ascent steps of size ``alpha`` on the same
  loss, projected onto the L-inf ball of radius ``eps`` around ``x``, from a random
  start in the ball (Madry et al. 2018);
- :class:`StealthPGD`: PGD aimed at the uncertainty-aware agent: maximise the
  cross-entropy of ``a_hat`` (flip the action) minus ``penalty`` times the excess of
  the log-variance ``log Sigma[a', a']`` of the new predicted action ``a'`` over the
  clean frame's, so the variance warning (:class:`~activeslam.robustness.UncertaintyMonitor`)
  does not fire. On the deterministic agent it is PGD on the cross-entropy. ``signal``
  picks the detector it evades: ``variance`` (default), ``logit_variance`` (S[a', a'] of
  the logits' Gaussian), ``entropy`` (H(mu)) or ``sigma_hat`` (Immerkær's noise estimate
  of x', :func:`~activeslam.agents.noise_estimate.immerkaer_sigma`);
- :class:`SaltPepper`: a fraction ``p`` of the pixels, each set to 0 (pepper) or the
  camera's far clip (salt) with probability 1/2 (impulse noise, Gonzalez & Woods 2018, 5.2);
- :class:`Blur`: Gaussian blur of ``sigma`` pixels (separable, replicate border, radius
  ceil(3 sigma)); deterministic;
- :class:`SmoothPGD`: PGD whose perturbation stays low-pass: each step
  ``delta <- clip_eps(G_s * (delta + alpha sign(g)))`` with G_s the Gaussian blur of
  ``smooth_sigma`` px, so Immerkær's sigma_hat (which annihilates smooth fields) barely
  moves.

Clipping: the thesis code adds the perturbation to the depth frame in metres and
feeds it as is, negative depths included. That is the default here
(``clip_min=None``). ``clip_min=0.0`` clips the perturbed frame at 0 m (a depth
camera cannot report negative depth); ``n`` is then what remains after clipping,
so the SNR stays that of the perturbation actually seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from activeslam.agents.noise_estimate import immerkaer_sigma
from activeslam.errors import ConfigError
from activeslam.sim.depth_camera import DepthCameraConfig

__all__ = [
    "NOISES",
    "DEFAULT_LEVELS",
    "Perturbation",
    "NoPerturbation",
    "GaussianNoise",
    "FGSM",
    "PGD",
    "StealthPGD",
    "STEALTH_SIGNALS",
    "SaltPepper",
    "Blur",
    "SmoothPGD",
    "gaussian_blur",
    "make_perturbation",
]

NOISES = ("none", "gaussian", "fgsm", "pgd", "stealth", "salt_pepper", "blur", "smooth_pgd")
SIGMA_NOISES = ("stealth",)
"""The noises whose attack reads the policy's covariance (a warning signal)."""
STEALTH_SIGNALS = ("variance", "logit_variance", "entropy", "sigma_hat")
"""The detector signals :class:`StealthPGD` can keep at their clean value."""

DEFAULT_LEVELS: dict[str, tuple[float, ...]] = {
    "none": (0.0,),
    "gaussian": (1e-4, 1e-3, 0.1, 0.2, 0.3, 0.4, 0.5),  # thesis Table 4.1, sigma [m]
    "fgsm": (1e-4, 1e-3, 0.01, 0.05, 0.1, 0.2),  # thesis Table 4.2, eps [m]
    "pgd": (1e-4, 1e-3, 0.01, 0.05, 0.1, 0.2),  # beyond the thesis, same eps
    "stealth": (1e-4, 1e-3, 0.01, 0.05, 0.1, 0.2),  # beyond the thesis, same eps
    "salt_pepper": (0.01, 0.02, 0.05, 0.1, 0.2),  # fraction of pixels replaced
    "blur": (0.5, 1.0, 1.5, 2.0),  # Gaussian blur sigma [px]
    "smooth_pgd": (1e-4, 1e-3, 0.01, 0.05, 0.1, 0.2),  # eps [m], as pgd
}


def _clip(x_adv: Tensor, clip_min: float | None) -> Tensor:
    return x_adv if clip_min is None else x_adv.clamp_min(clip_min)


@dataclass(frozen=True)
class Perturbation:
    """Base: ``level`` is sigma (Gaussian) or eps (attacks), in metres."""

    level: float = 0.0
    clip_min: float | None = None
    """None: no clipping (thesis code); 0.0: clip perturbed depth at 0 m."""

    name = "none"
    needs_gradient = False

    def __call__(self, actor, x: Tensor, rngs: list[np.random.Generator]) -> tuple[Tensor, Tensor]:
        """(B, 1, H, W) clean frames -> (perturbed frames, perturbation actually added)."""
        raise NotImplementedError


@dataclass(frozen=True)
class NoPerturbation(Perturbation):
    """The clean frame (n = 0)."""

    def __call__(self, actor, x, rngs):
        return x, torch.zeros_like(x)


@dataclass(frozen=True)
class GaussianNoise(Perturbation):
    """Additive N(0, sigma^2) per pixel, sigma = ``level`` [m] (thesis Gaussian test)."""

    name = "gaussian"

    def __call__(self, actor, x, rngs):
        shape = x.shape[1:]
        n = np.stack([r.standard_normal(shape, dtype=np.float32) for r in rngs])
        n = torch.from_numpy(n) * float(self.level)
        x_adv = _clip(x + n, self.clip_min)
        return x_adv, x_adv - x


def _own_action(actor, x: Tensor) -> Tensor:
    with torch.no_grad():
        return actor(x).mean.argmax(-1)


def _grad(x_adv: Tensor, objective) -> Tensor:
    """grad_x of ``objective(x)`` (per-sample losses, summed) at ``x_adv``."""
    x_adv = x_adv.detach().requires_grad_(True)
    loss = objective(x_adv).sum()
    (g,) = torch.autograd.grad(loss, x_adv)
    return g


def gaussian_blur(x: Tensor, sigma: float) -> Tensor:
    """Separable Gaussian blur of (B, C, H, W) ``x`` by ``sigma`` pixels: radius ceil(3 sigma),
    replicate border (``scipy.ndimage.gaussian_filter(mode="nearest", radius=ceil(3 sigma))``);
    ``sigma = 0``: ``x`` itself."""
    if sigma <= 0:
        return x
    r = math.ceil(3.0 * sigma)
    t = torch.arange(-r, r + 1, dtype=torch.float64)
    k = torch.exp(-0.5 * (t / sigma) ** 2)
    k = (k / k.sum()).to(dtype=x.dtype, device=x.device)
    b, c, h, w = x.shape
    y = F.pad(x.reshape(b * c, 1, h, w), (r, r, r, r), mode="replicate")
    y = F.conv2d(F.conv2d(y, k.view(1, 1, 1, -1)), k.view(1, 1, -1, 1))
    return y.reshape(b, c, h, w)


@dataclass(frozen=True)
class FGSM(Perturbation):
    """Thesis eq 4.2: ``x + eps sign(grad_x attack_loss(x, a_hat))``, eps = ``level``."""

    name = "fgsm"
    needs_gradient = True

    def __call__(self, actor, x, rngs):
        # one forward with gradient gives both a_hat (its argmax) and the loss
        x_in = x.detach().requires_grad_(True)
        pred = actor(x_in)
        a_hat = pred.mean.detach().argmax(-1)
        (g,) = torch.autograd.grad(actor.attack_loss(pred, a_hat).sum(), x_in)
        x_adv = _clip(x + float(self.level) * g.sign(), self.clip_min)
        return x_adv.detach(), (x_adv - x).detach()


@dataclass(frozen=True)
class PGD(Perturbation):
    """Projected gradient ascent on ``attack_loss(x', a_hat)`` in the L-inf ball of radius eps."""

    steps: int = 10
    """Signed-gradient steps."""
    step_size: float | None = None
    """alpha [m]; None: 2.5 eps / steps (Madry et al. 2018)."""
    random_start: bool = True
    """Start from a uniform point of the ball (from the robots' generators)."""

    name = "pgd"
    needs_gradient = True

    def __post_init__(self) -> None:
        if self.steps < 1:
            raise ConfigError(f"pgd steps must be >= 1, got {self.steps}")

    def _loss(self, actor, a_hat: Tensor, x: Tensor):
        return lambda pred: actor.attack_loss(pred, a_hat)

    def _objective(self, actor, a_hat: Tensor, x: Tensor):
        """The per-sample loss as a function of the perturbed frame."""
        loss_fn = self._loss(actor, a_hat, x)
        return lambda x_in: loss_fn(actor(x_in))

    def _step(self, x: Tensor, x_adv: Tensor, g: Tensor, alpha: float, eps: float) -> Tensor:
        """One signed-gradient step, projected onto the L-inf ball around ``x``."""
        x_adv = x_adv.detach() + alpha * g.sign()
        return _clip(torch.max(torch.min(x_adv, x + eps), x - eps), self.clip_min)

    def __call__(self, actor, x, rngs):
        eps = float(self.level)
        alpha = self.step_size if self.step_size is not None else 2.5 * eps / self.steps
        a_hat = _own_action(actor, x)
        objective = self._objective(actor, a_hat, x)
        if self.random_start:
            u = np.stack([r.uniform(-1.0, 1.0, x.shape[1:]).astype(np.float32) for r in rngs])
            x_adv = _clip(x + eps * torch.from_numpy(u), self.clip_min)
        else:
            x_adv = x.clone()
        for _ in range(self.steps):
            x_adv = self._step(x, x_adv, _grad(x_adv, objective), alpha, eps)
        return x_adv.detach(), (x_adv - x).detach()


@dataclass(frozen=True)
class StealthPGD(PGD):
    """PGD that flips the action while keeping the predicted action variance at its clean value.

    Objective (maximised): ``CE(mu(x'), a_hat) - penalty * relu(log v(x') - log v(x))``
    with ``v = Sigma[a', a']`` of the currently predicted action ``a' = argmax mu(x')``;
    ``signal`` (one of :data:`STEALTH_SIGNALS`) replaces v by another detector's signal
    (a known-detector adaptive attack, Carlini & Wagner 2017, "Adversarial examples are not
    easily detected").
    """

    penalty: float = 10.0
    """Weight of the log-variance excess (scale-free: variances differ by orders of magnitude)."""
    signal: str = "variance"
    """The signal kept at its clean value: variance, logit_variance, entropy, sigma_hat."""

    name = "stealth"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.signal not in STEALTH_SIGNALS:
            raise ConfigError(f"stealth signal {self.signal!r}: expected one of {STEALTH_SIGNALS}")

    def _objective(self, actor, a_hat: Tensor, x: Tensor):
        if self.signal == "variance":
            return super()._objective(actor, a_hat, x)
        signal = _SIGNAL_OF[self.signal]
        with torch.no_grad():
            _, s0 = signal(actor, x)
        log_s0 = None if s0 is None else torch.log(s0.clamp_min(1e-12))

        def objective(x_in):
            pred, s = signal(actor, x_in)
            ce = torch.nn.functional.nll_loss(actor.log_probs(pred), a_hat, reduction="none")
            if s is None or log_s0 is None:
                return ce
            return ce - self.penalty * torch.relu(torch.log(s.clamp_min(1e-12)) - log_s0)

        return objective

    def _loss(self, actor, a_hat: Tensor, x: Tensor):
        with torch.no_grad():
            clean = actor(x)
        v_clean = actor.action_variances(clean)
        log_v0 = None if v_clean is None else torch.log(v_clean.gather(-1, a_hat[:, None]) + 1e-12)

        def loss(pred):
            ce = torch.nn.functional.nll_loss(actor.log_probs(pred), a_hat, reduction="none")
            v_all = actor.action_variances(pred)
            if v_all is None or log_v0 is None:
                return ce
            a_cur = pred.mean.detach().argmax(-1)
            log_v = torch.log(v_all.gather(-1, a_cur[:, None]).clamp_min(1e-12))
            return ce - self.penalty * torch.relu(log_v - log_v0).squeeze(-1)

        return loss


def _logit_variance(actor, x_in: Tensor):
    """(prediction, S[a', a'] of the logits' Gaussian at a' = argmax mu, or None)."""
    logits, pred = actor.logits_and_probs(x_in)
    v = actor.action_variances(logits)
    if v is None:
        return pred, None
    return pred, v.gather(-1, pred.mean.detach().argmax(-1, keepdim=True)).squeeze(-1)


def _entropy(actor, x_in: Tensor):
    """(prediction, H(mu) = -sum_a mu_a log mu_a)."""
    pred = actor(x_in)
    mu = pred.mean.clamp_min(1e-12)
    return pred, -(mu * mu.log()).sum(-1)


def _sigma_hat(actor, x_in: Tensor):
    """(prediction, Immerkær's noise sigma of the frame itself)."""
    return actor(x_in), immerkaer_sigma(x_in)


_SIGNAL_OF = {"logit_variance": _logit_variance, "entropy": _entropy, "sigma_hat": _sigma_hat}

_FAR = DepthCameraConfig().far
"""The depth camera's far clip [m]: the value of a salt pixel."""


@dataclass(frozen=True)
class SaltPepper(Perturbation):
    """Impulse noise: each pixel, with probability p = ``level``, becomes 0 (pepper) or
    ``high`` (salt), 1/2 each (Gonzalez & Woods, Digital Image Processing, 5.2)."""

    high: float = _FAR
    """Salt value [m]; default the depth camera's far clip."""

    name = "salt_pepper"

    def __post_init__(self) -> None:
        if not 0.0 <= self.level <= 1.0:
            raise ConfigError(f"salt_pepper level is a fraction in [0, 1], got {self.level}")

    def __call__(self, actor, x, rngs):
        u = np.stack([r.random((2, *x.shape[1:]), dtype=np.float32) for r in rngs])
        hit = torch.from_numpy(u[:, 0] < self.level)
        salt = torch.from_numpy(u[:, 1] < 0.5).to(x.dtype) * float(self.high)
        x_adv = _clip(torch.where(hit, salt, x), self.clip_min)
        return x_adv, x_adv - x


@dataclass(frozen=True)
class Blur(Perturbation):
    """Gaussian blur (defocus) of sigma = ``level`` pixels (:func:`gaussian_blur`)."""

    name = "blur"

    def __call__(self, actor, x, rngs):
        x_adv = _clip(gaussian_blur(x, float(self.level)), self.clip_min)
        return x_adv, x_adv - x


@dataclass(frozen=True)
class SmoothPGD(PGD):
    """PGD with a low-pass perturbation: ``delta <- clip_eps(G_s * (delta + alpha sign(g)))``.

    G_s is :func:`gaussian_blur` by ``smooth_sigma`` px, so delta is smooth (up to the
    L-inf clip) and Immerkær's sigma_hat, whose mask annihilates planes, barely moves.
    """

    smooth_sigma: float = 2.0
    """Low-pass sigma [px] applied to the perturbation after every step."""

    name = "smooth_pgd"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.smooth_sigma > 0:
            raise ConfigError(f"smooth_pgd smooth_sigma must be > 0, got {self.smooth_sigma}")

    def _step(self, x, x_adv, g, alpha, eps):
        delta = gaussian_blur(x_adv.detach() - x + alpha * g.sign(), self.smooth_sigma)
        return _clip(x + delta.clamp(-eps, eps), self.clip_min)


_KINDS = {
    "none": NoPerturbation,
    "gaussian": GaussianNoise,
    "fgsm": FGSM,
    "pgd": PGD,
    "stealth": StealthPGD,
    "salt_pepper": SaltPepper,
    "blur": Blur,
    "smooth_pgd": SmoothPGD,
}


def make_perturbation(
    noise: str, level: float, *, clip_min: float | None = None, **options
) -> Perturbation:
    """The perturbation ``noise`` (one of :data:`NOISES`) at ``level`` [m] (salt_pepper: a
    fraction of pixels; blur: sigma [px]).

    ``options``: ``steps``, ``step_size``, ``random_start`` (pgd, stealth, smooth_pgd),
    ``penalty`` and ``signal`` (stealth), ``smooth_sigma`` (smooth_pgd), ``high``
    (salt_pepper).
    """
    if noise not in _KINDS:
        raise ConfigError(f"--noise {noise!r}: expected one of {list(NOISES)}")
    if not np.isfinite(level) or level < 0:
        raise ConfigError(f"noise level must be finite and >= 0, got {level}")
    cls = _KINDS[noise]
    allowed = set(cls.__dataclass_fields__) - {"level", "clip_min"}
    options = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ConfigError(f"options {unknown} do not apply to {noise}; valid: {sorted(allowed)}")
    return cls(level=float(0.0 if noise == "none" else level), clip_min=clip_min, **options)
