"""Deep ensembles (Lakshminarayanan et al. 2017) as a policy, alone and through a Rollout."""

import copy

import numpy as np
import pytest
import torch

from activeslam.agents import Actor, EnsemblePolicy, MCDropoutPolicy
from activeslam.errors import ConfigError
from activeslam.rollout import FrameLog, Rollout
from activeslam.vdp import mean_only


def _actor(seed: int, kind: str = "det") -> Actor:
    torch.manual_seed(seed)
    return Actor(kind).eval()


@pytest.fixture(scope="module")
def obs():
    return torch.rand(4, 1, 32, 32, generator=torch.Generator().manual_seed(1)) * 4.0


def test_identical_members_are_one_member(obs):
    a = _actor(0)
    choice = EnsemblePolicy([a, copy.deepcopy(a), copy.deepcopy(a)]).act(obs)
    with torch.no_grad(), mean_only(True):
        want = torch.softmax(a.logits_and_probs(obs)[0].mean.double(), -1).numpy()
        float32 = a(obs).mean.double().numpy()
    np.testing.assert_allclose(choice.probs, want, rtol=1e-12)  # float64 from the logits
    np.testing.assert_allclose(choice.probs, float32, rtol=1e-6)  # the network's own softmax
    np.testing.assert_allclose(choice.signals["mutual_information"], 0.0, atol=1e-12)
    np.testing.assert_allclose(choice.signals["trace"], 0.0, atol=1e-15)


def test_greedy_action_is_the_argmax_of_the_averaged_probabilities(obs):
    members = [_actor(1), _actor(2, "bayes")]
    pol = EnsemblePolicy(members)
    probs = pol.member_probs(obs).double().numpy()
    choice = pol.act(obs)
    np.testing.assert_allclose(choice.probs, probs.mean(0), rtol=1e-12)
    assert choice.actions.tolist() == probs.mean(0).argmax(-1).tolist()
    assert np.all(choice.signals["mutual_information"] >= 0) and pol.name == "ensemble"
    members[0].train()
    pol.act(obs)  # each member runs in eval mode (no dropout) and keeps its own mode
    assert members[0].training and not members[1].training
    np.testing.assert_allclose(pol.act(obs).probs, choice.probs, rtol=1e-12)


def test_refusals():
    with pytest.raises(ConfigError, match=">= 2 members"):
        EnsemblePolicy([_actor(0)])
    with pytest.raises(ConfigError, match="action counts"):
        EnsemblePolicy([_actor(0), Actor("det", n_actions=4)])
    with pytest.raises(ConfigError, match="mode"):
        EnsemblePolicy([_actor(0), _actor(1)], mode="thompson")


@pytest.mark.parametrize("kind", ["ensemble", "mc-dropout"])
def test_runs_through_a_rollout(kind):
    from activeslam.envs import ActiveSLAMVectorEnv

    if kind == "ensemble":
        policy = EnsemblePolicy([_actor(0), _actor(1)], mode="sample")
    else:
        policy = MCDropoutPolicy(_actor(0), samples=3)
    env = ActiveSLAMVectorEnv(2, max_episode_steps=20)
    try:
        rollout = Rollout(env, policy)
        rollout.reset([3, 4])
        frames = FrameLog(5, 2)
        for step in rollout.run(5):
            frames.add(step)
            assert step.choice.actions.shape == (2,)
    finally:
        env.close()
    assert {"mutual_information", "variance", "entropy"} <= set(frames.names)
    assert frames.robot("mutual_information", 0).shape == (int(frames.valid[:, 0].sum()),)
