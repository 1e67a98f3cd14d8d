"""Shared test fixtures: shared data, one torch thread, real depth frames, tiny checkpoints,
the benchmark scripts as modules."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def benchmark_script():
    """``load(name)``: the script ``benchmarks/<name>.py`` as a module (the test skips in an
    installed package, which has no benchmarks/ folder)."""

    def load(name: str):
        path = BENCHMARKS / f"{name}.py"
        if not path.exists():
            pytest.skip("an installed package: no benchmarks/ folder")
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load


@pytest.fixture
def shared_data() -> Path:
    """The team's real test inputs (a data folder beside the checkout); skipped in a user's clone."""
    if not SHARED_DATA.is_dir():
        pytest.skip("the team's test data (shared/data beside the checkout) is absent")
    return SHARED_DATA


@pytest.fixture(autouse=True)
def _one_thread():
    """One torch thread per test: the suite runs on 2 cores, often beside other work."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_tmp(tmp_path_factory):
    """SB3 writes an (empty) log folder per ``learn`` into the system temp dir unless
    ``SB3_LOGDIR`` names one: keep them with pytest's other temporary files."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))
    yield
    mp.undo()


@pytest.fixture(scope="session")
def frames() -> torch.Tensor:
    """(32, 1, 32, 32) depth frames [m] of 4 robots driving 8 steps in circuit2."""
    from activeslam.envs import ActiveSLAMVectorEnv

    env = ActiveSLAMVectorEnv(4, world="circuit2")
    obs, _ = env.reset(seed=0)
    out = [obs]
    for _ in range(7):
        obs, *_ = env.step(np.array([0, 1, 2, 1]))
        out.append(obs)
    env.close()
    return torch.from_numpy(np.concatenate(out))


@pytest.fixture(scope="session")
def tiny_checkpoints(tmp_path_factory) -> dict[str, str]:
    """Checkpoint dirs of a Bayes and a DET agent trained for 64 steps (seconds)."""
    from activeslam.agents import A2CConfig, preset, train

    root = tmp_path_factory.mktemp("tiny_agents")
    threads = torch.get_num_threads()
    out = {}
    for agent in ("bayes", "det"):
        cfg = preset(
            "thesis", agent=agent, steps=64, epoch_steps=16,
            a2c=A2CConfig(n_envs=2, n_steps=8), progress=False, tensorboard=False, threads=1,
        )  # fmt: skip
        train(cfg, root / agent)
        out[agent] = str(root / agent / "checkpoint")
    torch.set_num_threads(threads)
    return out
