"""Action selection, objectives, checkpoints."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from activeslam.agents import Actor, ActorPolicy
from activeslam.agents.checkpoint import load_checkpoint, load_state_checked, save_checkpoint
from activeslam.agents.objectives import actor_loss
from activeslam.errors import CheckpointError, ConfigError
from activeslam.policy import SIGMA_MODES
from activeslam.vdp import Gaussian


def _pred(mu, var):
    mu = torch.tensor(mu)
    cov = torch.diag_embed(torch.tensor(var))
    return Gaussian(mu, cov=cov)


def test_uncertainty_override():
    actor = Actor("bayes")
    pred = _pred(
        [[0.7, 0.2, 0.1], [0.7, 0.2, 0.1], [0.6, 0.3, 0.1]],
        [[0.5, 0.1, 0.4], [0.2, 0.1, 0.4], [0.5, 0.4, 0.35]],
    )
    greedy = ActorPolicy(actor, "greedy").choose(pred)
    assert greedy.actions.tolist() == [0, 0, 0]
    assert greedy.overridden is None
    over = ActorPolicy(actor, "override", threshold=0.3).choose(pred)
    # row 0: Sigma[0,0] = 0.5 > 0.3 and the lowest variance (0.1, action 1) < 0.3 -> action 1
    # row 1: 0.2 <= 0.3 -> keep; row 2: no action below 0.3 -> keep
    assert over.actions.tolist() == [1, 0, 0]
    assert over.overridden.tolist() == [True, False, False]
    assert over.variance.tolist() == pytest.approx([0.1, 0.2, 0.5])
    # the thesis's signal is Sigma at argmax mu, whatever the override chose
    assert over.signals["variance"].tolist() == pytest.approx([0.5, 0.2, 0.5])


def test_signals_match_their_closed_forms():
    actor = Actor("bayes")
    mu = [[0.7, 0.2, 0.1], [1 / 3, 1 / 3, 1 / 3]]
    var = [[0.5, 0.1, 0.4], [0.2, 0.3, 0.1]]
    choice = ActorPolicy(actor).choose(_pred(mu, var))
    entropy = [-sum(p * math.log(p) for p in row) for row in mu]
    assert choice.signals["entropy"].tolist() == pytest.approx(entropy)
    assert choice.signals["trace"].tolist() == pytest.approx([1.0, 0.6])
    assert choice.signals["variance"].tolist() == pytest.approx([0.5, 0.2])
    assert np.allclose(choice.probs, mu)


def test_deterministic_actor_has_zero_variance_and_no_trace():
    actor = Actor("det")
    choice = ActorPolicy(actor).choose(Gaussian(torch.tensor([[0.1, 0.6, 0.3]])))
    assert choice.actions.tolist() == [1]
    assert choice.variances is None and choice.variance.tolist() == [0.0]
    assert choice.signals["variance"].tolist() == [0.0]
    assert "trace" not in choice.signals


def test_sampling_follows_probabilities():
    actor = Actor("bayes")
    pred = _pred([[0.2, 0.5, 0.3]] * 20000, [[0.01] * 3] * 20000)
    g = torch.Generator().manual_seed(0)
    acts = ActorPolicy(actor, "sample", generator=g).choose(pred).actions
    freq = np.bincount(acts, minlength=3) / len(acts)
    assert freq == pytest.approx([0.2, 0.5, 0.3], abs=0.015)


def test_actor_policy_refuses_unknown_modes_and_signals():
    with pytest.raises(ConfigError, match="mode"):
        ActorPolicy(Actor("det"), "boltzmann")
    with pytest.raises(ConfigError, match="signal"):
        ActorPolicy(Actor("det"), signals=("bald",))


@pytest.mark.parametrize("mode", SIGMA_MODES)
def test_a_mode_that_reads_sigma_refuses_the_mean_path_of_a_bayes_actor(mode):
    """Without Sigma these modes would act greedy without a word; a DET actor has no Sigma
    either way, so it may."""
    with pytest.raises(ConfigError, match=f"mode '{mode}' reads the covariance"):
        ActorPolicy(Actor("bayes"), mode, variance=False)
    assert ActorPolicy(Actor("det"), mode, variance=False).mode == mode


def test_code_objective_matches_formula():
    torch.manual_seed(0)
    actor = Actor("bayes")
    obs = torch.rand(6, 1, 32, 32) * 3
    actor.train()
    pred = actor(obs)
    a = torch.tensor([0, 1, 2, 0, 1, 2])
    adv = torch.tensor([1.0, -2.0, 0.5, 3.0, 0.0, -1.0])
    mask = torch.tensor([1.0, 1, 1, 1, 0, 1])
    out = actor_loss(actor, pred, a, adv, mask, objective="code", kl_weight=1e-3, entropy_coef=0.0)
    # independent computation
    y = F.one_hot(a, 3).float()
    cov = pred.cov + 1e-3 * torch.eye(3)
    d = (y - pred.mean).unsqueeze(-1)
    nll = 0.5 * (d.transpose(1, 2) @ torch.linalg.inv(cov) @ d).squeeze() + 0.5 * torch.logdet(cov)
    ce = -torch.log(pred.mean.gather(1, a[:, None]).squeeze(1))
    m = mask.bool()
    expect = 0.5 * (nll[m].mean() + 1e-3 * actor.kl()) + (adv * ce)[m].mean()
    assert float(out.loss.detach()) == pytest.approx(float(expect.detach()), rel=1e-5)
    thesis = actor_loss(actor, pred, a, adv, mask, objective="thesis", kl_weight=1e-3)
    expect_t = (adv * nll)[m].mean() + 1e-3 * actor.kl()
    assert float(thesis.loss.detach()) == pytest.approx(float(expect_t.detach()), rel=1e-5)
    # the KL inside the advantage weighting, and an NLL weight of 0.3
    inside = actor_loss(actor, pred, a, adv, mask, objective="thesis-inside", kl_weight=1e-3,
                        nll_weight=0.3)  # fmt: skip
    expect_i = (adv * (0.3 * nll + 1e-3 * actor.kl()))[m].mean()
    assert float(inside.loss.detach()) == pytest.approx(float(expect_i.detach()), rel=1e-5)
    code3 = actor_loss(actor, pred, a, adv, mask, objective="code", kl_weight=1e-3, nll_weight=0.3)
    expect_c3 = 0.5 * (0.3 * nll[m].mean() + 1e-3 * actor.kl()) + (adv * ce)[m].mean()
    assert float(code3.loss.detach()) == pytest.approx(float(expect_c3.detach()), rel=1e-5)


def test_thesis_inside_loses_its_kl_under_normalised_advantages():
    """mean_t(A_t (NLL_t + w KL)) = mean_t(A_t NLL_t) + w KL mean_t(A_t): with advantages
    normalised to zero mean over the valid steps (``normalize_advantages``) the KL's weight
    is zero, so ``thesis-inside`` then trains with no prior at all; ``thesis`` keeps it."""
    torch.manual_seed(1)
    actor = Actor("bayes")
    actor.train()
    pred = actor(torch.rand(6, 1, 32, 32) * 3)
    a = torch.tensor([0, 1, 2, 0, 1, 2])
    mask = torch.tensor([1.0, 1, 1, 1, 0, 1])
    adv = torch.tensor([1.0, -2.0, 0.5, 3.0, 7.0, -1.0])
    m = mask.bool()
    adv = (adv - adv[m].mean()) / adv[m].std()  # the trainer's normalisation
    kl = actor.kl()
    for objective, kl_coefficient in (("thesis-inside", 0.0), ("thesis", 1e-3)):
        loss = actor_loss(actor, pred, a, adv, mask, objective=objective, kl_weight=1e-3).loss
        g_loss, g_kl = _grads(loss, [actor.net[0].rho]) + _grads(kl, [actor.net[0].rho])
        # rho's gradient = the NLL's part (the same for both) + coefficient * dKL/drho
        no_kl = actor_loss(actor, pred, a, adv, mask, objective="thesis", kl_weight=0.0).loss
        (g_nll,) = _grads(no_kl, [actor.net[0].rho])
        torch.testing.assert_close(g_loss, g_nll + kl_coefficient * g_kl, atol=1e-6, rtol=1e-4)


def _grads(loss, params):
    return torch.autograd.grad(loss, params, retain_graph=True, allow_unused=True)


def test_mean_path_never_reads_the_weight_variances():
    torch.manual_seed(3)
    actor = Actor("bayes")
    actor.train()
    pred = actor(torch.rand(4, 1, 32, 32) * 3)
    rho = actor.variance_parameters()
    assert rho and all(p.shape[0] > 0 for p in rho)
    assert len(rho) + len(actor.mean_parameters()) == len(list(actor.parameters()))
    for g in _grads(pred.mean.sum(), rho):
        assert g is None or torch.count_nonzero(g) == 0


def test_split_objective_keeps_the_nll_gradient_on_the_variances():
    torch.manual_seed(2)
    actor = Actor("bayes").double()  # float64: the reference subtracts large terms
    actor.train()
    pred = actor(torch.rand(6, 1, 32, 32, dtype=torch.float64) * 3)
    a = torch.tensor([0, 1, 2, 0, 1, 2])
    adv = torch.tensor([1.0, -2.0, 0.5, 3.0, 0.0, -1.0], dtype=torch.float64)
    mask = torch.tensor([1.0, 1, 1, 1, 0, 1], dtype=torch.float64)
    kw = dict(kl_weight=1e-3, entropy_coef=0.01)
    code = actor_loss(actor, pred, a, adv, mask, objective="code", **kw)
    split = actor_loss(actor, pred, a, adv, mask, objective="split", **kw)
    # the two losses add up to the code objective
    total = split.loss + split.variance_loss
    assert float(total.detach()) == pytest.approx(float(code.loss.detach()), rel=1e-6)
    rho, means = actor.variance_parameters(), actor.mean_parameters()
    # variances: split's variance_loss + its KL part == the code objective's gradient
    for g_code, g_var, g_kl in zip(
        _grads(code.loss, rho),
        _grads(split.variance_loss, rho),
        _grads(split.loss, rho),
        strict=True,
    ):
        assert torch.allclose(g_code, g_var + g_kl, rtol=1e-8, atol=1e-12)
    # means: split's main loss is the code objective without its NLL term
    ref = _grads(code.loss - 0.5 * _nll_term(pred, a, mask), means)
    for g_split, g_ref in zip(_grads(split.loss, means), ref, strict=True):
        if g_ref is None:
            assert g_split is None or torch.count_nonzero(g_split) == 0
        else:
            assert torch.allclose(g_split, g_ref, rtol=1e-6, atol=1e-10)


def _nll_term(pred, a, mask):
    """Masked mean Gaussian NLL, computed here independently of activeslam.vdp."""
    y = F.one_hot(a, 3).to(pred.mean.dtype)
    cov = pred.cov + 1e-3 * torch.eye(3, dtype=pred.mean.dtype)
    d = (y - pred.mean).unsqueeze(-1)
    nll = 0.5 * (d.transpose(1, 2) @ torch.linalg.inv(cov) @ d).squeeze() + 0.5 * torch.logdet(cov)
    m = mask.bool()
    return nll[m].mean()


def test_attack_loss_is_nll_for_bayes_and_ce_for_det():
    torch.manual_seed(1)
    obs = torch.rand(4, 1, 32, 32)
    for kind in ("bayes", "det"):
        actor = Actor(kind).eval()
        pred = actor(obs)
        a = pred.mean.argmax(-1)
        loss = actor.attack_loss(pred, a)
        assert loss.shape == (4,) and torch.isfinite(loss).all()
        if kind == "det":
            assert torch.allclose(loss, -torch.log(pred.mean.gather(1, a[:, None]).squeeze(1)))


def test_checkpoint_round_trip_and_architecture_mismatch(tmp_path):
    torch.manual_seed(0)
    bayes, det = Actor("bayes"), Actor("det")
    save_checkpoint(tmp_path / "ck", {"actor": bayes.state_dict()}, {"step": 5})
    parts, meta = load_checkpoint(tmp_path / "ck")
    assert meta["step"] == 5 and "torch" in meta["versions"]
    fresh = Actor("bayes")
    load_state_checked(fresh, parts["actor"], "ck")
    for k, v in bayes.state_dict().items():
        assert torch.equal(v, fresh.state_dict()[k])
    with pytest.raises(CheckpointError, match="architecture"):
        load_state_checked(det, parts["actor"], "ck")
    (tmp_path / "ck" / "model.safetensors").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(tmp_path / "ck")
    with pytest.raises(CheckpointError, match="not a checkpoint"):
        load_checkpoint(tmp_path / "nothing")


def test_frozen_batch_norm_makes_train_and_eval_modes_agree_without_dropout():
    from activeslam.agents.config import NetworkConfig

    torch.manual_seed(0)
    obs = torch.rand(8, 1, 32, 32) * 3
    actor = Actor("det", NetworkConfig(batch_norm="frozen", dropout=0.0))
    actor.train()
    train_mode = actor(obs).mean
    actor.eval()
    assert torch.allclose(train_mode, actor(obs).mean)
    batch = Actor("det", NetworkConfig(batch_norm="batch", dropout=0.0)).train()
    assert not torch.allclose(batch(obs).mean, batch.eval()(obs).mean)


def test_running_batch_norm_is_the_same_function_in_train_and_eval():
    from activeslam.agents.config import NetworkConfig

    torch.manual_seed(0)
    obs = torch.rand(8, 1, 32, 32) * 3
    actor = Actor("bayes", NetworkConfig(batch_norm="running", dropout=0.0))
    bn = actor._bn[0]
    before = bn.running_mean.clone()
    actor.train()
    out_train = actor(obs)
    assert not torch.equal(bn.running_mean, before)  # statistics were folded in
    actor.eval()
    after = bn.running_mean.clone()
    out_eval = actor(obs)  # eval normalises with the statistics the train pass folded in
    assert torch.equal(bn.running_mean, after)  # and does not update them
    assert torch.allclose(out_train.mean, out_eval.mean, atol=1e-6)
    assert torch.allclose(out_train.cov, out_eval.cov, rtol=1e-5, atol=1e-9)


def test_running_batch_norm_folds_the_statistics_nn_batchnorm_would():
    """The hook's update equals nn.BatchNorm2d's own training-mode update of its running
    statistics (momentum 0.1, unbiased batch variance)."""
    from activeslam.agents.config import NetworkConfig

    torch.manual_seed(0)
    actor = Actor("det", NetworkConfig(batch_norm="running")).train()
    seen: dict[int, list] = {i: [] for i in range(len(actor._bn))}
    refs = []
    for i, bn in enumerate(actor._bn):
        bn.register_forward_pre_hook(lambda m, inputs, i=i: seen[i].append(inputs[0].mean))
        ref = torch.nn.BatchNorm2d(bn.num_features)
        ref.load_state_dict(bn.state_dict())
        refs.append(ref.train())
    for _ in range(3):
        actor(torch.rand(4, 1, 32, 32) * 3 + 0.5)  # n = 4 pixels per channel at conv 10
        for i, (bn, ref) in enumerate(zip(actor._bn, refs, strict=True)):
            ref(seen[i][-1].detach())
            # float32 rounding only; n vs n - 1 would differ by >= 1/64 at the deep layers
            torch.testing.assert_close(bn.running_mean, ref.running_mean, rtol=1e-6, atol=1e-7)
            torch.testing.assert_close(bn.running_var, ref.running_var, rtol=1e-6, atol=1e-7)
    assert all(int(bn.num_batches_tracked) == 3 for bn in actor._bn)


def test_export_policy_keeps_the_actor_only(tmp_path):
    from activeslam.agents import TrainConfig, load_actor
    from activeslam.agents.checkpoint import export_policy
    from activeslam.config import to_dict

    torch.manual_seed(0)
    actor = Actor("det")
    meta = {"kind": "activeslam-a2c", "agent": "det", "step": 3,
            "config": to_dict(TrainConfig(agent="det"))}  # fmt: skip
    parts = {"actor": actor.state_dict(), "actor_opt": {"0.x": torch.ones(3)}}
    save_checkpoint(tmp_path / "ck", parts, meta)
    export_policy(tmp_path / "ck", tmp_path / "slim", {"command": "activeslam train ..."})
    parts, slim = load_checkpoint(tmp_path / "slim")
    assert set(parts) == {"actor"} and slim["provenance"]["command"].startswith("activeslam")
    loaded = load_actor(tmp_path / "slim")
    for k, v in actor.state_dict().items():
        assert torch.equal(v, loaded.state_dict()[k])
