"""Training across a world suite (``worlds``): epoch worlds, determinism, resume, defaults."""

import json
from pathlib import Path

import numpy as np
import pytest

import activeslam
from activeslam.agents import preset, train
from activeslam.agents.config import A2CConfig, training_config
from activeslam.agents.trainer import A2CTrainer, same_run
from activeslam.agents.world_schedule import WorldSchedule, check_heldout, suite_env
from activeslam.cli import main
from activeslam.config import replace_from_dict
from activeslam.envs import ActiveSLAMVectorEnv
from activeslam.errors import ConfigError
from activeslam.world import load_world

SUITE = "procedural:0-3,maze"
MODELS = Path(activeslam.__file__).parent / "models"


def _cfg(steps=96, **kw):
    """A tiny DET run: 2 robots, 8-step epochs (16 steps each), 6 epochs."""
    base = dict(agent="det", steps=steps, epoch_steps=8, progress=False, tensorboard=False,
                threads=1, worlds=SUITE, a2c=A2CConfig(n_envs=2, n_steps=8))  # fmt: skip
    return preset("thesis", **{**base, **kw})


def _rows(path):
    rows = [json.loads(x) for x in (path / "log.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in rows]


def _epoch_worlds(path):
    return [(r["epoch"], r["world"]) for r in _rows(path) if "epoch" in r]


class _Recording(ActiveSLAMVectorEnv):
    """The vector env, recording the world of each reset."""

    def __init__(self, n, **kw):
        super().__init__(n, **kw)
        self.reset_worlds = []

    def reset(self, **kw):
        out = super().reset(**kw)
        self.reset_worlds.append(self.world.name)
        return out


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """One uninterrupted run across SUITE, and the env it trained in."""
    out = tmp_path_factory.mktemp("worlds") / "full"
    envs = []

    def factory(n, **kw):
        envs.append(_Recording(n, **kw))
        return envs[-1]

    metrics = train(_cfg(), out, env_factory=factory)
    return out, metrics, envs[0]


def test_worlds_switch_at_epoch_boundaries(full_run):
    out, metrics, env = full_run
    schedule = WorldSchedule(SUITE, 0)
    expected = [(e, schedule.spec(e)) for e in range(6)]
    assert _epoch_worlds(out) == expected
    assert len({w for _, w in expected}) > 1  # the draws do switch worlds
    assert env.reset_worlds == [load_world(w).name for _, w in expected]  # one reset per epoch
    assert env.config.spawn == "random" and env.config.sim.robot.actuation_noise == 0.05
    header = (out / "epochs.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["step", "epoch", "world"]
    assert metrics["worlds"] == SUITE and metrics["final_epoch"]["world"] == expected[-1][1]
    meta = json.loads((out / "checkpoint" / "meta.json").read_text())
    assert meta["config"]["worlds"] == SUITE
    assert "worlds: procedural:0-3,maze" in (out / "config.yaml").read_text()


def test_worlds_run_is_deterministic(full_run, tmp_path):
    out, _, _ = full_run
    train(_cfg(), tmp_path / "again")
    assert _rows(tmp_path / "again") == _rows(out)
    for name in ("model.safetensors", "meta.json"):
        assert (tmp_path / "again" / "checkpoint" / name).read_bytes() == (
            out / "checkpoint" / name
        ).read_bytes()


def test_worlds_run_resumes_exactly(full_run, tmp_path, dying_env):
    out, _, _ = full_run
    killing = dying_env(3 * 8 + 5)  # in the fourth epoch, after its checkpoint

    with pytest.raises(dying_env.Killed):
        train(_cfg(), tmp_path / "killed", env_factory=killing)
    assert len(_epoch_worlds(tmp_path / "killed")) == 3
    train(_cfg(), tmp_path / "killed", resume=True)
    assert _rows(tmp_path / "killed") == _rows(out)
    for name in ("model.safetensors", "meta.json"):
        assert (tmp_path / "killed" / "checkpoint" / name).read_bytes() == (
            out / "checkpoint" / name
        ).read_bytes()
    with pytest.raises(ConfigError, match="differs"):  # worlds is part of the run
        train(_cfg(steps=128, worlds="procedural:0-3"), tmp_path / "killed", resume=True)


def test_cli_worlds_with_the_exploration_reward(tmp_path):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text(
        "epoch_steps: 8\nprogress: false\ntensorboard: false\nthreads: 1\n"
        "env:\n  reward: exploration\na2c:\n  n_envs: 2\n  n_steps: 8\n"
    )
    out = tmp_path / "run"
    argv = ["train", "--agent", "det", "--worlds", SUITE, "--steps", "32", "--out", str(out),
            "--config", str(cfg_file)]  # fmt: skip
    assert main(argv) == 0
    assert [w for _, w in _epoch_worlds(out)] == [WorldSchedule(SUITE, 0).spec(e) for e in (0, 1)]
    config = (out / "config.yaml").read_text()
    assert "worlds: procedural:0-3,maze" in config and "reward: exploration" in config
    rows = _rows(out)
    assert any("rollout/reward_mean" in r for r in rows)
    trainer = A2CTrainer(_cfg(env={"reward": "exploration"}), tmp_path / "t")
    env = trainer.env.unwrapped
    assert env.config.reward.preset == "exploration" and env.config.spawn == "random"
    assert "reward_cells" in env.reset(seed=0)[1]


def test_default_run_writes_no_new_keys(tmp_path):
    cfg = _cfg(steps=16, worlds=None, world="circuit")
    metrics = train(cfg, tmp_path / "d")
    assert "worlds" not in (tmp_path / "d" / "config.yaml").read_text()
    meta = json.loads((tmp_path / "d" / "checkpoint" / "meta.json").read_text())
    assert "worlds" not in meta["config"] and "worlds" not in metrics
    assert "world" not in (tmp_path / "d" / "epochs.csv").read_text().splitlines()[0].split(",")
    assert all("world" not in r for r in _rows(tmp_path / "d"))
    assert A2CTrainer(cfg, tmp_path / "d", resume=True).finished  # an old meta resumes


def test_same_run_still_matches_the_zoo():
    """As ``apps.sweep.plan`` asks: the shipped config at 300k steps, one thread."""
    cfg = training_config("thesis", MODELS / "train_config.yaml", agent="det",
                          world="circuit2", steps=300_000, seed=0)  # fmt: skip
    cfg = replace_from_dict(cfg, {"progress": False, "tensorboard": False, "threads": 1})
    meta = json.loads((MODELS / "zoo" / "det" / "seed0" / "meta.json").read_text())
    assert "worlds" not in meta["config"] and meta["step"] == 300_000
    assert same_run(meta["config"], cfg)
    assert not same_run(meta["config"], replace_from_dict(cfg, {"worlds": "train"}))


def test_schedule_draws_and_cache():
    a, b = WorldSchedule("train", 0), WorldSchedule("train", 0)
    draws = [a.spec(e) for e in range(20)]
    assert draws == [b.spec(e) for e in range(20)] and len(set(draws)) > 10
    assert draws != [WorldSchedule("train", 1).spec(e) for e in range(20)]
    s = WorldSchedule(SUITE, 0, cache_size=2)
    first = s.load("maze")
    assert s.load("maze") is first
    s.load("procedural:0")
    s.load("procedural:1")
    assert list(s._cache) == ["procedural:0", "procedural:1"]


def test_suite_env_defaults_and_explicit_values():
    assert suite_env({}) == {"spawn": "random", "sim": {"robot": {"actuation_noise": 0.05}}}
    mine = {"spawn": "cycle", "sim": {"robot": {"actuation_noise": 0.0}, "render_depth": True}}
    assert suite_env(mine) == mine
    kept = suite_env({"sim": {"robot": {"radius": 0.2}}})
    assert kept["sim"]["robot"] == {"actuation_noise": 0.05, "radius": 0.2}


def test_heldout_overlap_and_config_errors(tmp_path):
    with pytest.warns(UserWarning, match="worlds 'procedural:100005,maze' overlaps the heldout"):
        check_heldout("procedural:100005,maze")
    check_heldout(SUITE, strict=True)  # disjoint: nothing
    with pytest.raises(ConfigError, match="^worlds .*overlaps the heldout suite in house$"):
        check_heldout("maze,house", strict=True)
    argv = ["train", "--agent", "det", "--worlds", "train,house", "--holdout-check",
            "--out", str(tmp_path / "h")]  # fmt: skip
    assert main(argv) == 2 and not (tmp_path / "h" / "config.yaml").exists()
    with pytest.raises(ConfigError, match="^worlds: .*procedural:x"):
        A2CTrainer(_cfg(worlds="procedural:x"), tmp_path / "x")
    with pytest.raises(ConfigError, match="^worlds: excludes env.world"):
        _cfg(env={"world": "maze"})
    with pytest.raises(ConfigError, match="^worlds: an empty suite"):
        _cfg(worlds=" ")


def test_set_world_needs_a_full_reset():
    env = ActiveSLAMVectorEnv(2, world="circuit")
    env.reset(seed=0)
    env.set_world(load_world("maze"))
    with pytest.raises(ValueError, match="every robot"):
        env.reset(options={"reset_mask": np.array([True, False])})
    obs, _ = env.reset(seed=0)
    assert env.world.name == load_world("maze").name and obs.shape == (2, 1, 32, 32)
    with pytest.raises(ConfigError, match="World"):
        env.set_world("maze")
