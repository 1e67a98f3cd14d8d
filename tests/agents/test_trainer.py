"""Training runs: smoke, determinism, kill-and-resume, CLI."""

import json
import math
from dataclasses import replace

import pytest
import torch

from activeslam.agents import TrainConfig, load_actor, preset, train
from activeslam.agents.config import A2CConfig
from activeslam.cli import main
from activeslam.errors import CheckpointError


def _cfg(agent="bayes", steps=96, a2c=None, **kw):
    """A tiny run; ``a2c``: A2CConfig fields over the 2-robot, 8-step base."""
    return preset(
        "thesis",
        agent=agent,
        world="circuit",
        steps=steps,
        epoch_steps=24,
        progress=False,
        tensorboard=False,
        threads=1,
        a2c=A2CConfig(n_envs=2, n_steps=8, **(a2c or {})),
        **kw,
    )


def _rows(path):
    rows = [json.loads(x) for x in (path / "log.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in rows]


@pytest.mark.parametrize("agent", ["bayes", "det"])
def test_same_seed_same_logs(tmp_path, agent):
    a = train(_cfg(agent, steps=48), tmp_path / "a")
    train(_cfg(agent, steps=48), tmp_path / "b")
    assert a["steps"] == 48 and a["epochs"] == 1
    assert _rows(tmp_path / "a") == _rows(tmp_path / "b")
    c = train(_cfg(agent, steps=48, seed=1), tmp_path / "c")
    assert _rows(tmp_path / "c") != _rows(tmp_path / "a")
    assert c["final_epoch"]["epoch/action_variance"] >= 0


def test_split_objective_trains_and_keeps_variances_finite(tmp_path):
    from activeslam.agents.trainer import A2CTrainer

    cfg = preset(
        "thesis", agent="bayes", world="circuit", steps=48, epoch_steps=24, progress=False,
        tensorboard=False, threads=1,
        a2c=A2CConfig(n_envs=2, n_steps=8, objective="split", optimizer="adam"),
    )  # fmt: skip
    trainer = A2CTrainer(cfg, tmp_path / "s")
    before = {n: p.detach().clone() for n, p in trainer.actor.named_parameters()}
    out = trainer.train()
    after = dict(load_actor(tmp_path / "s" / "checkpoint").named_parameters())
    changed = {n for n in before if not torch.equal(before[n], after[n])}
    assert any(n.endswith("rho") for n in changed) and any(n.endswith("weight") for n in changed)
    assert all(torch.isfinite(p).all() for p in after.values())
    assert math.isfinite(out["final_epoch"]["epoch/action_variance"])
    assert out["final_epoch"]["epoch/action_variance"] >= 0


@pytest.mark.parametrize("channels_last", [False, True])
def test_kill_and_resume_matches_uninterrupted(tmp_path, channels_last, dying_env):
    def _cfg_cl():
        return _cfg(a2c={"channels_last": channels_last})

    full = train(_cfg_cl(), tmp_path / "full")
    killing = dying_env(24 + 10)  # in the second epoch, after the first checkpoint

    with pytest.raises(dying_env.Killed):
        train(_cfg_cl(), tmp_path / "killed", env_factory=killing)
    resumed = train(_cfg_cl(), tmp_path / "killed", resume=True)
    assert resumed["steps"] == full["steps"]
    assert _rows(tmp_path / "killed") == _rows(tmp_path / "full")  # no lost or duplicated rows
    a = load_actor(tmp_path / "full" / "checkpoint")
    b = load_actor(tmp_path / "killed" / "checkpoint")
    for k, v in a.state_dict().items():
        assert torch.equal(v, b.state_dict()[k]), k


def test_resume_with_another_config_is_refused(tmp_path):
    train(_cfg(steps=48), tmp_path / "r")
    from activeslam.errors import ConfigError

    with pytest.raises(ConfigError, match="differs"):
        train(_cfg(steps=48, seed=3), tmp_path / "r", resume=True)


def test_resume_may_change_the_memory_layout(tmp_path):
    """a2c.channels_last changes rounding only, like threads: a run saved in one layout
    resumes in the other, its optimiser state laid out like the parameters."""
    from activeslam.agents.trainer import A2CTrainer

    def cfg(steps, cl):  # Adam: optimiser state for actor and critic
        return _cfg("det", steps=steps, a2c={"channels_last": cl, "optimizer": "adam"})

    train(cfg(48, False), tmp_path / "r")
    trainer = A2CTrainer(cfg(96, True), tmp_path / "r", resume=True)
    assert trainer.resumed and trainer.steps_done == 48
    layouts = [
        (p.stride(), v.stride())
        for opt in (trainer.actor_opt, trainer.critic_opt)
        for p, state in opt.state.items()
        for v in state.values()
        if torch.is_tensor(v) and v.shape == p.shape
    ]
    assert layouts and all(a == b for a, b in layouts)
    for opt in (trainer.actor_opt, trainer.critic_opt):
        assert any(not p.is_contiguous() for p in opt.state)  # saved NCHW, now NHWC
    assert trainer.train()["steps"] == 96


def test_train_cli_and_loading_into_the_other_architecture(tmp_path):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(
        "epoch_steps: 16\nprogress: false\ntensorboard: false\nthreads: 1\n"
        "a2c:\n  n_envs: 2\n  n_steps: 8\n"
    )
    out = tmp_path / "run"
    code = main(
        [
            "train",
            "--agent",
            "det",
            "--world",
            "circuit",
            "--steps",
            "32",
            "--seed",
            "0",
            "--out",
            str(out),
            "--config",
            str(cfg_file),
        ]
    )
    assert code == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["agent"] == "det" and metrics["steps"] == 32
    assert (out / "config.yaml").exists() and (out / "epochs.csv").exists()
    actor = load_actor(out / "checkpoint")
    assert actor.kind == "det"
    from activeslam.agents import Actor
    from activeslam.agents.checkpoint import load_checkpoint, load_state_checked

    parts, _ = load_checkpoint(out / "checkpoint")
    with pytest.raises(CheckpointError, match="does not match"):
        load_state_checked(Actor("bayes"), parts["actor"], "x")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a2c:\n  n_stepz: 3\n")
    assert (
        main(["train", "--agent", "det", "--out", str(tmp_path / "x"), "--config", str(bad)]) == 2
    )


def test_config_errors():
    with pytest.raises(Exception, match="agent"):
        TrainConfig(agent="bayesian")


def test_resume_with_a_larger_budget_extends_the_run(tmp_path):
    train(_cfg(steps=48), tmp_path / "x")
    more = train(_cfg(steps=96), tmp_path / "x", resume=True)
    assert more["steps"] == 96 and more["epochs"] == 2
    train(_cfg(steps=96), tmp_path / "y")
    keys = [(r["step"], "epoch" in r) for r in _rows(tmp_path / "x")]
    assert keys == [
        (r["step"], "epoch" in r) for r in _rows(tmp_path / "y")
    ]  # no lost/duplicated rows


def test_a_budget_that_ended_mid_epoch_extends_to_the_new_budget(tmp_path):
    """64 steps end epoch 1 after 16 of its 48 steps; extended to 160, the run trains
    the 96 steps left in full epochs (the search's rungs of 25k steps end mid-epoch)."""
    train(_cfg(steps=64), tmp_path / "x")
    more = train(_cfg(steps=160), tmp_path / "x", resume=True)
    assert more["steps"] == 160 and more["epochs"] == 4
    epochs = [r["step"] for r in _rows(tmp_path / "x") if "epoch" in r]
    assert epochs == [48, 64, 112, 160]


@pytest.mark.parametrize("agent", ["bayes", "det"])
def test_rollout_graph_trains_with_running_batch_norm(tmp_path, agent):
    """The running statistics change between the rollout's kept forward passes."""
    from activeslam.agents.config import NetworkConfig

    a2c = A2CConfig(n_envs=2, n_steps=8, rollout_graph=True, objective="split")
    cfg = _cfg(agent, steps=48, network=NetworkConfig(batch_norm="running"))
    cfg = replace(cfg, a2c=a2c)
    out = train(cfg, tmp_path / "r")
    actor = load_actor(tmp_path / "r" / "checkpoint")
    assert all(torch.isfinite(p).all() for p in actor.state_dict().values())
    bn = [m for m in actor.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    # 48 env-steps of 2 robots in 8-step rollouts: 3 rollouts x 8 acting passes
    assert int(bn[0].num_batches_tracked) == 24
    assert math.isfinite(out["final_epoch"]["epoch/return_mean"])


@pytest.mark.parametrize("agent", ["bayes", "det"])
def test_rollout_graph_gives_the_recomputed_update(tmp_path, agent):
    """Without dropout and with frozen batch norm the acting and training forward passes
    are one function, so backpropagating through the rollout's own passes must give the
    update of recomputing them (up to float rounding of the batch size)."""
    from activeslam.agents.config import NetworkConfig

    net = NetworkConfig(batch_norm="frozen", dropout=0.0)
    rows, weights = {}, {}
    for graph in (False, True):
        cfg = _cfg(agent, steps=48, network=net)
        a2c = A2CConfig(n_envs=2, n_steps=8, rollout_graph=graph, objective="split")
        cfg = replace(cfg, a2c=a2c)
        train(cfg, tmp_path / str(graph))
        rows[graph] = [r for r in _rows(tmp_path / str(graph)) if "train/actor_loss" in r]
        weights[graph] = load_actor(tmp_path / str(graph) / "checkpoint").state_dict()
    for name, w in weights[False].items():  # the updated weights themselves
        torch.testing.assert_close(weights[True][name], w, rtol=1e-4, atol=1e-6, msg=name)
    assert len(rows[True]) == len(rows[False]) == 3
    for a, b in zip(rows[True], rows[False], strict=True):
        for key in ("train/actor_loss", "train/value_loss", "train/grad_norm_actor"):
            assert a[key] == pytest.approx(b[key], rel=1e-4, abs=1e-6), key


@pytest.mark.parametrize("agent", ["bayes", "det"])
def test_channels_last_trains_the_same_function(tmp_path, agent):
    """NHWC changes only the float rounding: without dropout (whose mask would be drawn in
    another memory order) the updates match NCHW's; the checkpoint loads into a standard
    (NCHW) actor."""
    from activeslam.agents.config import NetworkConfig
    from activeslam.agents.trainer import A2CTrainer

    weights = {}
    for cl in (False, True):
        net = NetworkConfig(batch_norm="running", dropout=0.0)
        cfg = _cfg(agent, 48, {"objective": "split", "channels_last": cl}, network=net)
        trainer = A2CTrainer(cfg, tmp_path / str(cl))
        convs = [p for p in trainer.actor.parameters() if p.dim() == 4 and p.shape[1] > 1]
        convs += [p for p in trainer.critic.parameters() if p.dim() == 4 and p.shape[1] > 1]
        fmt = torch.channels_last if cl else torch.contiguous_format
        assert convs and all(p.is_contiguous(memory_format=fmt) for p in convs)
        assert cl == any(not p.is_contiguous() for p in convs)  # the layout really differs
        trainer.train()
        weights[cl] = load_actor(tmp_path / str(cl) / "checkpoint").state_dict()
    for name, w in weights[False].items():
        torch.testing.assert_close(weights[True][name], w, rtol=1e-4, atol=1e-6, msg=name)


def test_variance_every_changes_only_the_logged_variance(tmp_path):
    """Acting on a mean-only forward between the logged steps gives the same actions and
    weights; only epoch/action_variance (a subsample mean) and timing differ."""
    rows, weights = {}, {}
    for every in (1, 4):
        cfg = _cfg("bayes", steps=48)
        cfg = replace(cfg, a2c=replace(cfg.a2c, variance_every=every))
        train(cfg, tmp_path / str(every))
        rows[every] = _rows(tmp_path / str(every))
        weights[every] = load_actor(tmp_path / str(every) / "checkpoint").state_dict()
    for k in weights[1]:
        assert torch.equal(weights[1][k], weights[4][k]), k
    drop = {"epoch/action_variance"}
    assert [{k: v for k, v in r.items() if k not in drop} for r in rows[1]] == [
        {k: v for k, v in r.items() if k not in drop} for r in rows[4]
    ]
    sub = [r["epoch/action_variance"] for r in rows[4] if "epoch/action_variance" in r]
    full = [r["epoch/action_variance"] for r in rows[1] if "epoch/action_variance" in r]
    assert sub and all(v > 0 and math.isfinite(v) for v in sub) and sub != full
    with pytest.raises(Exception, match="variance_every"):
        A2CConfig(variance_every=0)
