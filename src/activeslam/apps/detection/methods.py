"""The uncertainty methods of the detection study, each a :class:`~activeslam.policy.Policy`.

=================  ========  =====================================================
method             networks  signals (per frame)
=================  ========  =====================================================
``bayes-vdp``      Bayes     Sigma[a_hat, a_hat] (thesis), tr Sigma, logit variance
                             S[a_hat, a_hat], tr S (its softmax entropy is ``det-softmax``'s
                             kind of signal, measured there)
``bayes-vdp-sigma`` Bayes    the same, with the input covariance sigma_hat^2 I fed to the
                             first layer (sigma_hat: Immerkaer 1996, from the frame)
``det-softmax``    DET       softmax entropy H(p)
``mc-dropout-10``  DET       MC dropout, T = 10 (Gal & Ghahramani 2016): predictive and
``mc-dropout-30``            expected entropy, mutual information (BALD; Houlsby et al.
                             2011), Var p[a_hat], tr Var p; T = 30
``ensemble``       all DET   a deep ensemble of the DET networks (Lakshminarayanan et al.
                             2017), the same sampling signals
=================  ========  =====================================================

Every method also gets ``sigma_hat`` (Immerkaer's noise estimate of the frame alone), the
non-learned bar, computed on the very frames the method scores.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["METHODS", "Method", "method_policy"]

_VDP = ("variance", "trace", "logit_variance", "logit_trace")
_SAMPLING = ("predictive_entropy", "expected_entropy", "mutual_information", "variance", "trace")


@dataclass(frozen=True)
class Method:
    """A detection method: which networks it stands on, its signals, its adaptive attacks."""

    name: str
    family: str
    """``bayes`` or ``det``: the networks it is built from (and that drive its frames)."""
    signals: tuple[str, ...]
    stealth: tuple[str, ...]
    """The signals the known-detector attack (stealth PGD) pushes down."""
    pooled: bool = False
    """One unit built from all networks of the family (the ensemble)."""


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("bayes-vdp", "bayes", _VDP, ("variance", "logit_variance")),
        Method("bayes-vdp-sigma", "bayes", _VDP, ("variance",)),
        Method("det-softmax", "det", ("entropy",), ("entropy",)),
        Method("mc-dropout-10", "det", _SAMPLING, ("entropy",)),
        Method("mc-dropout-30", "det", _SAMPLING, ("entropy",)),
        Method("ensemble", "det", _SAMPLING, ("entropy",), pooled=True),
    )
}


def method_policy(method: Method, actors: list):
    """The policy of ``method`` on ``actors`` (one network, or the family for an ensemble)."""
    from activeslam.agents import ActorPolicy, EnsemblePolicy, MCDropoutPolicy

    if method.pooled:
        return EnsemblePolicy(actors)
    (actor,) = actors
    if method.name.startswith("mc-dropout-"):
        return MCDropoutPolicy(actor, samples=int(method.name.rsplit("-", 1)[1]))
    noise = "immerkaer" if method.name == "bayes-vdp-sigma" else None
    signals = tuple(s for s in method.signals if s != "sigma_hat")
    return ActorPolicy(actor, signals=signals, input_noise=noise)
