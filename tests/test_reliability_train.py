"""Reliability of training runs and checkpoints: no run is lost, overwritten or
silently corrupted, and every bad input is one clear error.

Each test pins a failure of an earlier version: silent overwrites and resumes, config
values that crashed deep inside torch, meta.json / log files that gave tracebacks, a
full disk, NaN training and tensors that were never verified.
"""

import errno
import hashlib
import json
import math
import re
import shutil
import warnings
from pathlib import Path

import pytest
import torch

from activeslam.agents import A2CConfig, A2CTrainer, load_actor, preset, train
from activeslam.agents import checkpoint as ck
from activeslam.agents.trainer import RunFinishedWarning, TrainingDivergedError
from activeslam.config import update_from_yaml
from activeslam.errors import ActiveSLAMError, CheckpointError, ConfigError, ResultError

MODELS = Path(ck.__file__).resolve().parents[1] / "models"


def _cfg(steps=64, **a2c):
    """2 robots, 8-step rollouts, 16-step epochs: 32 env steps per epoch."""
    return preset(
        "thesis", agent="det", world="circuit", steps=steps, epoch_steps=16, progress=False,
        tensorboard=False, threads=1, a2c=A2CConfig(n_envs=2, n_steps=8, **a2c),
    )  # fmt: skip


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished 64-step run (2 epochs, a checkpoint after each); copy it before use."""
    out = tmp_path_factory.mktemp("reliability") / "run"
    threads = torch.get_num_threads()
    train(_cfg(), out)
    torch.set_num_threads(threads)
    return out


@pytest.fixture
def run(finished, tmp_path) -> Path:
    return Path(shutil.copytree(finished, tmp_path / "run"))


def _snapshot(directory: Path) -> dict[str, str]:
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def _one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert isinstance(exc.value, ActiveSLAMError) and "\n" not in text
    return text


# ------------------------------------------------------- 1. overwrites and resumes
def test_training_into_an_existing_run_is_refused_and_force_starts_anew(run):
    before = _snapshot(run)
    with pytest.raises(ConfigError) as exc:
        train(_cfg(), run)
    text = _one_line(exc)
    assert str(run) in text and "--resume" in text and "--force" in text
    assert _snapshot(run) == before  # nothing was touched
    (run / "log.jsonl").write_text('{"step": 999999, "stale": true}\n')
    metrics = train(_cfg(steps=32), run, force=True)
    assert metrics["steps"] == 32
    rows = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines()]
    assert not any("stale" in r for r in rows) and rows[-1]["step"] == 32
    _, meta = ck.load_checkpoint(run / "checkpoint")
    assert meta["step"] == 32  # the old run's 64-step checkpoint is gone


def test_an_empty_or_lock_only_directory_is_not_a_run(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / ".activeslam.lock").write_text("")
    trainer = A2CTrainer(_cfg(steps=16), tmp_path / "out")  # no error
    assert not trainer.resumed
    with pytest.raises(ConfigError, match="exclude each other"):
        A2CTrainer(_cfg(), tmp_path / "other", resume=True, force=True)


def test_resume_without_a_checkpoint_is_refused(tmp_path):
    with pytest.raises(CheckpointError) as exc:
        train(_cfg(), tmp_path / "new", resume=True)
    text = _one_line(exc)
    assert "nothing to resume" in text and str(tmp_path / "new") in text
    assert not (tmp_path / "new" / "metrics.json").exists()  # no fresh run was started
    stopped = tmp_path / "stopped"  # stopped before its first checkpoint
    stopped.mkdir()
    (stopped / "log.jsonl").write_text('{"step": 16}\n')
    with pytest.raises(CheckpointError, match="--force"):
        train(_cfg(), stopped, resume=True)


def test_resume_of_a_finished_run_changes_nothing(run):
    before = _snapshot(run)
    stored = json.loads((run / "metrics.json").read_text())
    with pytest.warns(RunFinishedWarning, match="already finished") as record:
        metrics = train(_cfg(), run, resume=True)
    assert len(record) == 1 and "\n" not in str(record[0].message)
    assert metrics == stored and math.isfinite(metrics["final_epoch"]["epoch/return_mean"])
    assert _snapshot(run) == before
    with pytest.warns(RunFinishedWarning):  # a smaller budget: finished too, config.yaml kept
        train(_cfg(steps=32), run, resume=True)
    assert _snapshot(run) == before


def test_finished_run_without_metrics_gets_them_back_from_its_logs(run):
    stored = json.loads((run / "metrics.json").read_text())
    (run / "metrics.json").unlink()  # killed after the last checkpoint
    with pytest.warns(RunFinishedWarning, match="missing metrics.json"):
        metrics = train(_cfg(), run, resume=True)
    assert metrics["final_epoch"]["epoch/return_mean"] == stored["final_epoch"]["epoch/return_mean"]
    written = json.loads((run / "metrics.json").read_text())
    assert (
        written["learning_curve"]
        == stored["learning_curve"]
        == json.loads(json.dumps(metrics["learning_curve"]))
    )
    (run / "metrics.json").write_text('{"steps": ')
    with pytest.raises(ResultError) as exc:
        train(_cfg(), run, resume=True)
    assert "metrics.json" in _one_line(exc)


def test_cli_refuses_an_existing_run_in_one_line(run, tmp_path, capsys):
    from activeslam.cli import main

    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(
        "epoch_steps: 16\nprogress: false\ntensorboard: false\nthreads: 1\n"
        "a2c:\n  n_envs: 2\n  n_steps: 8\n"
    )
    base = ["train", "--agent", "det", "--world", "circuit", "--steps", "64", "--seed", "0",
            "--config", str(cfg_file), "--no-progress", "--out"]  # fmt: skip
    capsys.readouterr()
    assert main([*base, str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume" in err[0]
    assert main([*base, str(tmp_path / "nothing"), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nothing to resume" in err[0]


# ------------------------------------------------------------- 2. config validation
@pytest.mark.parametrize(
    ("yaml_text", "field"),
    [
        ("threads: 0", "threads"),
        ("checkpoint_every_epochs: 0", "checkpoint_every_epochs"),
        ("steps: -5", "steps"),
        ("seed: -1", "seed"),
        ("a2c: {actor_lr: -1}", "actor_lr"),
        ("a2c: {actor_lr: .nan}", "actor_lr"),
        ("a2c: {adam_lr: 0}", "adam_lr"),
        ("a2c: {critic_lr: .inf}", "critic_lr"),
        ("a2c: {actor_lr_end: -1}", "actor_lr_end"),
        ("a2c: {gamma: 0}", "gamma"),
        ("a2c: {gamma: 1.5}", "gamma"),
        ("a2c: {n_steps: 0}", "n_steps"),
        ("a2c: {n_envs: 0}", "n_envs"),
        ("a2c: {max_grad_norm: -1}", "max_grad_norm"),
        ("a2c: {entropy_coef: .nan}", "entropy_coef"),
        ("network: {dropout: 1.0}", "dropout"),
        ("network: {prior_var: 0}", "prior_var"),
    ],
)
def test_bad_config_values_name_their_field(tmp_path, yaml_text, field):
    path = tmp_path / "c.yaml"
    path.write_text(yaml_text + "\n")
    with pytest.raises(ConfigError) as exc:
        update_from_yaml(preset("thesis"), path)
    assert field in _one_line(exc)


def test_valid_edge_values_are_accepted():
    A2CConfig(gamma=1.0, actor_lr_end=0.0, max_grad_norm=math.inf, variance_threshold=math.inf)


def test_a_yaml_list_is_not_a_config(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError) as exc:
        update_from_yaml(preset("thesis"), path)
    assert str(path) in _one_line(exc)


@pytest.mark.parametrize(
    "meta_text",
    ["[1, 2]", '"text"', "{", b"\xc1\xff\x00binary"],
    ids=["list", "string", "truncated", "binary"],
)
def test_unreadable_meta_json_is_one_line(run, meta_text):
    meta = run / "checkpoint" / "meta.json"
    meta.write_bytes(meta_text if isinstance(meta_text, bytes) else meta_text.encode())
    for load in (load_actor, lambda d: train(_cfg(steps=96), d.parent, resume=True)):
        with pytest.raises(CheckpointError) as exc:
            load(run / "checkpoint")
        assert "meta.json" in _one_line(exc)


def test_meta_json_without_config_or_counters_is_one_line(run):
    path = run / "checkpoint" / "meta.json"
    meta = json.loads(path.read_text())
    path.write_text(json.dumps({k: v for k, v in meta.items() if k != "config"}))
    with pytest.raises(CheckpointError, match="config") as exc:
        load_actor(run / "checkpoint")
    _one_line(exc)
    with pytest.raises(CheckpointError, match="config"):
        train(_cfg(steps=96), run, resume=True)
    path.write_text(json.dumps({**meta, "step": "many"}))
    with pytest.raises(CheckpointError, match="counters"):
        train(_cfg(steps=96), run, resume=True)


def test_an_exported_policy_is_not_resumable(run, tmp_path):
    ck.export_policy(run / "checkpoint", tmp_path / "exported", {"note": "test"})
    load_actor(tmp_path / "exported")  # loads for evaluation
    (tmp_path / "r").mkdir()
    shutil.copytree(tmp_path / "exported", tmp_path / "r" / "checkpoint")
    with pytest.raises(CheckpointError, match="not a resumable training checkpoint"):
        train(_cfg(steps=96), tmp_path / "r", resume=True)


def test_a_truncated_tensor_file_is_one_line(run):
    model = run / "checkpoint" / "model.safetensors"
    model.write_bytes(model.read_bytes()[:1000])
    with pytest.raises(CheckpointError) as exc:
        load_actor(run / "checkpoint")
    assert "model.safetensors" in _one_line(exc)


def test_a_log_row_cut_short_is_dropped_on_resume(run):
    """A kill (or a full disk) in the middle of a log write leaves half a row."""
    with open(run / "log.jsonl", "a") as fh:
        fh.write('{"step": 70, "train/act')
    with open(run / "epochs.csv", "a") as fh:
        fh.write("80,1")
    metrics = train(_cfg(steps=96), run, resume=True)
    rows = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines()]
    assert metrics["steps"] == 96 and [r["epoch"] for r in rows if "epoch" in r] == [0, 1, 2]
    lines = (run / "log.jsonl").read_text().splitlines()
    (run / "log.jsonl").write_text("\n".join([lines[0], "garbage", *lines[1:]]) + "\n")
    with pytest.raises(CheckpointError, match="line 2"):
        train(_cfg(steps=128), run, resume=True)


# -------------------------------------------------------------------- 3. disk full
def test_disk_full_while_writing_the_tensors_keeps_the_previous_checkpoint(run, monkeypatch):
    before = _snapshot(run / "checkpoint")

    def full(path, data):
        Path(path).write_bytes(data[:100])
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(ck, "_write_bytes", full)
    with pytest.raises(CheckpointError) as exc:
        train(_cfg(steps=96), run, resume=True)
    text = _one_line(exc)
    assert "disk full while writing model.safetensors" in text
    assert "the previous checkpoint is kept" in text
    assert _snapshot(run / "checkpoint") == before  # no temporary left either
    monkeypatch.undo()
    assert train(_cfg(steps=96), run, resume=True)["steps"] == 96  # resumes once space is back


def test_disk_full_while_writing_meta_json_keeps_the_old_tensors_too(run, monkeypatch):
    """The tensor file is renamed into place only after meta.json was written too."""
    before = _snapshot(run / "checkpoint")
    real_fsync, calls = ck.os.fsync, []

    def fsync(fd):
        calls.append(fd)
        if len(calls) == 2:  # the second temporary: meta.json
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_fsync(fd)

    monkeypatch.setattr(ck.os, "fsync", fsync)
    with pytest.raises(CheckpointError, match="disk full while writing meta.json"):
        ck.save_checkpoint(run / "checkpoint", {"actor": {"w": torch.ones(3)}}, {"step": 1})
    monkeypatch.undo()
    assert _snapshot(run / "checkpoint") == before
    load_actor(run / "checkpoint")


def test_disk_full_while_logging_is_one_line(run, monkeypatch):
    from activeslam.agents.logger import RunLogger

    def full(self, step, row, *, epoch_row=False):
        raise OSError(errno.ENOSPC, "No space left on device", str(self.jsonl))

    monkeypatch.setattr(RunLogger, "log", full)
    with pytest.raises(CheckpointError) as exc:
        train(_cfg(steps=96), run, resume=True)
    text = _one_line(exc)
    assert "disk full while writing log.jsonl" in text and "(step 64) is kept" in text


# ----------------------------------------------------------------------- 4. NaN guard
def _poisoned(trainer: A2CTrainer, when: str, tensor, value: float) -> None:
    """Fill ``tensor`` with ``value`` after the first checkpoint (``save``) or the last update."""
    if when == "save":
        real = trainer.save

        def hook(directory):
            out = real(directory)
            with torch.no_grad():
                tensor.fill_(value)
            return out

        trainer.save = hook
    else:
        real_update = trainer._update

        def hook(batch):
            row = real_update(batch)
            if trainer.updates_done == trainer.total_updates:
                with torch.no_grad():
                    tensor.fill_(value)
            return row

        trainer._update = hook


@pytest.mark.parametrize(
    ("part", "when", "value", "expect"),
    [
        ("actor", "save", math.nan, r"step 32 \(after update 2\): actor\.\S+ holds NaN or inf"),
        ("actor", "save", 1e38, r"step 32 \(after update 2\): the actor's output is NaN or inf"),
        ("critic", "save", math.nan, r"step 48 \(update 3\): train/value_loss is nan"),
        ("critic", "last update", math.nan, r"step 96 \(after update 6\): critic\.\S+ holds NaN"),
        ("actor", "last update", 1e38, r"step 96 \(after update 6\): the actor's output is NaN"),
    ],
)
def test_non_finite_training_stops_and_keeps_the_last_good_checkpoint(
    tmp_path, part, when, value, expect
):
    """NaN weights, weights so large that the actor's output overflows, a NaN critic:
    training stops with one line, and the checkpoint on disk is the last finite one."""
    trainer = A2CTrainer(_cfg(steps=96), tmp_path / "r")
    net = trainer.actor if part == "actor" else trainer.critic
    _poisoned(trainer, when, next(net.parameters()), value)
    with pytest.raises(TrainingDivergedError) as exc:
        trainer.train()
    text = _one_line(exc)
    assert re.search(expect, text), text
    step = 64 if when == "last update" else 32
    assert f"the last checkpoint (step {step}) is kept" in text
    parts, meta = ck.load_checkpoint(tmp_path / "r" / "checkpoint")  # finite, loads
    assert meta["step"] == step and not (tmp_path / "r" / "metrics.json").exists()


def test_a_checkpoint_with_non_finite_tensors_is_refused(run):
    parts, meta = ck.load_checkpoint(run / "checkpoint")
    # a float tensor (the key order may put an int64 batch-norm counter first)
    name = next(k for k, v in parts["actor"].items() if v.is_floating_point())
    parts["actor"][name] = torch.full_like(parts["actor"][name], math.nan)
    keep = {k: v for k, v in meta.items() if k not in ("format", "versions", "fingerprints")}
    ck.save_checkpoint(run / "checkpoint", parts, keep)  # as an older trainer did
    with pytest.raises(CheckpointError) as exc:
        load_actor(run / "checkpoint")
    assert "NaN or inf" in _one_line(exc) and f"actor.{name}" in str(exc.value)
    with pytest.raises(CheckpointError, match="NaN or inf"):
        train(_cfg(steps=96), run, resume=True)
    path = run / "checkpoint" / "meta.json"  # an older one, without a hash: the error alone
    path.write_text(json.dumps({k: v for k, v in json.loads(path.read_text()).items()
                                if k != "model_sha256"}))  # fmt: skip
    with warnings.catch_warnings(), pytest.raises(CheckpointError, match="NaN or inf"):
        warnings.simplefilter("error")
        load_actor(run / "checkpoint")


# ------------------------------------------------------------- 5. tensors verified
def test_the_tensor_file_is_verified_by_its_sha256(run):
    meta = json.loads((run / "checkpoint" / "meta.json").read_text())
    model = run / "checkpoint" / "model.safetensors"
    assert meta["model_sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    data = bytearray(model.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 200] = bytes(b ^ 0xFF for b in data[mid : mid + 200])
    model.write_bytes(bytes(data))
    with pytest.raises(CheckpointError) as exc:
        load_actor(run / "checkpoint")
    assert "model.safetensors does not match its SHA-256 in meta.json" in _one_line(exc)
    with pytest.raises(CheckpointError, match="SHA-256"):
        train(_cfg(steps=96), run, resume=True)


def test_an_older_checkpoint_without_a_hash_loads_with_a_warning(run):
    path = run / "checkpoint" / "meta.json"
    meta = json.loads(path.read_text())
    del meta["model_sha256"]
    path.write_text(json.dumps(meta, indent=2))
    model_bytes = (run / "checkpoint" / "model.safetensors").read_bytes()
    with pytest.warns(ck.CheckpointWarning, match="no SHA-256") as record:
        load_actor(run / "checkpoint")
    assert len(record) == 1 and "\n" not in str(record[0].message)
    digest = ck.add_model_hash(run / "checkpoint")
    assert (run / "checkpoint" / "model.safetensors").read_bytes() == model_bytes
    assert json.loads(path.read_text()) == {**meta, "model_sha256": digest}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_actor(run / "checkpoint")


@pytest.mark.parametrize(
    "name",
    ["bayes", "det"] + sorted(str(p.relative_to(MODELS)) for p in MODELS.glob("zoo/*/seed*")),
)
def test_shipped_checkpoints_carry_their_hash(name):
    directory = MODELS / name
    meta = json.loads((directory / "meta.json").read_text())
    digest = hashlib.sha256((directory / "model.safetensors").read_bytes()).hexdigest()
    assert meta.get("model_sha256") == digest
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_actor(directory)
