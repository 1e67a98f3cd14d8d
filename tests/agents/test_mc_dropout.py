"""MC dropout (Gal & Ghahramani 2016) as a policy: seeded masks, modes restored, refusals."""

import numpy as np
import pytest
import torch

from activeslam.agents import Actor, MCDropoutPolicy, NetworkConfig
from activeslam.agents.mc_dropout import dropout_sampling
from activeslam.agents.sample_signals import SAMPLE_SIGNALS
from activeslam.errors import ConfigError
from activeslam.vdp import VDPDropout


@pytest.fixture(scope="module")
def det():
    torch.manual_seed(0)
    return Actor("det").eval()


@pytest.fixture(scope="module")
def obs():
    return torch.rand(3, 1, 32, 32, generator=torch.Generator().manual_seed(1)) * 4.0


def test_choice_is_the_mean_of_seeded_dropout_samples(det, obs):
    pol = MCDropoutPolicy(det, samples=6)
    pol.reset([7, 8, 9])
    first = pol.act(obs)
    again = pol.act(obs)
    pol.reset([7, 8, 9])
    replay = pol.act(obs)
    np.testing.assert_array_equal(first.probs, replay.probs)  # reproducible masks
    assert not np.array_equal(first.probs, again.probs)  # a new draw per call
    pol.reset([1, 2, 3])
    assert not np.array_equal(pol.act(obs).probs, first.probs)
    assert first.probs.shape == (3, 3) and first.variances.shape == (3, 3)
    np.testing.assert_allclose(first.probs.sum(-1), 1.0, rtol=1e-6)
    assert first.actions.tolist() == first.probs.argmax(-1).tolist()
    assert set(first.signals) == set(SAMPLE_SIGNALS)
    assert np.all(first.signals["trace"] > 0) and np.all(first.signals["mutual_information"] >= 0)
    np.testing.assert_allclose(first.variances.sum(-1), first.signals["trace"], rtol=1e-12)
    assert pol.name == "mc-dropout"


def test_modes_and_generators_are_restored(det, obs):
    layers = [m for m in det.modules() if isinstance(m, VDPDropout)]
    assert layers and not det.training
    MCDropoutPolicy(det, samples=2).act(obs)
    assert not any(m.training for m in det.modules())
    assert all(m.generator is None for m in layers)
    det.train()
    try:
        before = [m.training for m in det.modules()]
        with dropout_sampling(det, torch.Generator()):
            assert all(m.training == isinstance(m, VDPDropout) for m in det.modules())
        assert [m.training for m in det.modules()] == before
    finally:
        det.eval()


def test_only_dropout_is_random_batch_norm_stays_in_eval(obs):
    torch.manual_seed(2)
    actor = Actor("det").eval()
    with torch.no_grad():
        actor.train()  # move the running statistics off their initial values
        for _ in range(3):
            actor(obs * 2.0)
        actor.eval()
        want = actor(obs).mean.double().numpy()
    for m in actor.modules():
        if isinstance(m, VDPDropout):
            m.p = 1e-12  # every element kept: each sample is the eval-mode network
    choice = MCDropoutPolicy(actor, samples=3).act(obs)
    np.testing.assert_allclose(choice.probs, want, rtol=1e-5, atol=1e-7)
    assert np.all(choice.signals["trace"] < 1e-10)


def test_bayes_actor_gives_mc_dropout_of_its_mean_network(obs):
    torch.manual_seed(3)
    choice = MCDropoutPolicy(Actor("bayes").eval(), samples=4, mode="sample").act(obs)
    assert choice.actions.shape == (3,) and choice.variances.shape == (3, 3)


def test_refusals(det):
    with pytest.raises(ConfigError, match="samples >= 2"):
        MCDropoutPolicy(det, samples=1)
    with pytest.raises(ConfigError, match="mode"):
        MCDropoutPolicy(det, mode="override")
    with pytest.raises(ConfigError, match="dropout"):
        MCDropoutPolicy(Actor("det", NetworkConfig(dropout=0.0)))


def test_shared_prefix_gives_the_masks_and_outputs_of_the_full_repeated_pass(det, obs):
    """The layers before the first dropout run once; the result equals running the
    T-times repeated batch through the whole network with the same generator (softmax of
    the logits in float64)."""
    from activeslam.vdp import mean_only

    pol = MCDropoutPolicy(det, samples=5)
    pol.reset([4, 5, 6])
    fast = pol.sample_probs(obs)
    pol.reset([4, 5, 6])
    with torch.no_grad(), mean_only(True), dropout_sampling(det, pol.generator):
        logits = det.logits_and_probs(obs.repeat(5, 1, 1, 1))[0].mean
    full = torch.softmax(logits.double(), -1).reshape(5, 3, -1)
    torch.testing.assert_close(fast, full, rtol=0, atol=0)
