"""``activeslam export`` and ``activeslam.runtime`` (docs/deploy.md): the shipped actors
as ONNX files, their metadata, onnxruntime against PyTorch on real frames, the runtime
without torch, and the one-line errors."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("onnxscript")
onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

import activeslam  # noqa: E402
from activeslam.agents import ActorPolicy, load_actor  # noqa: E402
from activeslam.agents.checkpoint import read_meta  # noqa: E402
from activeslam.agents.onnx_export import ActorOutputs, relative_cov_error  # noqa: E402
from activeslam.apps.export import run_export  # noqa: E402
from activeslam.cli import main  # noqa: E402
from activeslam.envs import ActiveSLAMVectorEnv  # noqa: E402
from activeslam.runtime import KEYS, FrameError, ModelError, OnnxActor  # noqa: E402
from activeslam.vdp.export import _inference_copy  # noqa: E402

MODELS = Path(activeslam.__file__).parent / "models"
MU_ATOL, SIGMA_RTOL = 1e-5, 1e-4


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The shipped Bayes and DET actors, exported once (DET by the CLI): {kind: path}."""
    out = tmp_path_factory.mktemp("export")
    assert (
        main(["export", str(MODELS / "det"), "--format", "onnx", "--out", str(out / "det.onnx")])
        == 0
    )
    return {"bayes": run_export(MODELS / "bayes", out / "bayes.onnx").path, "det": out / "det.onnx"}


@pytest.fixture(scope="module")
def real_frames():
    """100 depth frames of circuit2: 4 robots from seeded resets, 25 greedy steps each."""
    actor = load_actor(MODELS / "bayes")
    env = ActiveSLAMVectorEnv(4, world="circuit2")
    obs, _ = env.reset(seed=[11, 12, 13, 14])
    frames = [obs]
    for _ in range(24):
        with torch.no_grad():
            obs, *_ = env.step(actor(torch.as_tensor(obs)).mean.argmax(-1).numpy())
        frames.append(obs)
    env.close()
    return np.concatenate(frames)


def _eager(kind: str, x: np.ndarray) -> list[np.ndarray]:
    module = ActorOutputs(_inference_copy(load_actor(MODELS / kind).net))
    with torch.no_grad():
        return [t.numpy() for t in module(torch.as_tensor(x))]


def test_bayes_export_matches_pytorch_on_real_frames(exported, real_frames):
    """Acceptance (issue 21): mu within 1e-5 absolute and Sigma within 1e-4 of the frame's
    max |Sigma| (floor 1e-30), onnxruntime against PyTorch float32; the logits too."""
    assert real_frames.shape == (100, 1, 32, 32) and (real_frames == 0).any()
    got = list(OnnxActor(exported["bayes"], threads=1).run(real_frames).values())
    want = _eager("bayes", real_frames)
    assert np.abs(got[0] - want[0]).max() <= MU_ATOL
    assert relative_cov_error(got[1], want[1]) <= SIGMA_RTOL
    assert np.abs(got[2] - want[2]).max() <= 1e-3 * max(1.0, np.abs(want[2]).max())
    assert relative_cov_error(got[3], want[3]) <= SIGMA_RTOL


def test_det_export_matches_pytorch_on_real_frames(exported, real_frames):
    actor = OnnxActor(exported["det"], threads=1)
    got, want = list(actor.run(real_frames).values()), _eager("det", real_frames)
    assert actor.kind == "det" and len(got) == 2
    assert np.abs(got[0] - want[0]).max() <= MU_ATOL


def test_act_is_actor_policy_greedy(exported, real_frames):
    """Actions argmax mu and the variance Sigma[a_hat, a_hat], as ActorPolicy's greedy
    mode and its variance signal (0 for DET); one frame (1, 32, 32) is a batch of one."""
    for kind in ("bayes", "det"):
        decision = OnnxActor(exported[kind]).act(real_frames[:16])
        choice = ActorPolicy(load_actor(MODELS / kind), mode="greedy").act(real_frames[:16])
        assert np.array_equal(decision.actions, choice.actions)
        np.testing.assert_allclose(decision.variance, choice.signals["variance"], rtol=1e-4)
        assert (decision.covariance is None) == (kind == "det")
        single = OnnxActor(exported[kind]).act(real_frames[0])
        assert single.probs.shape == (1, 3)


def test_metadata_names_checkpoint_actions_and_observation(exported):
    for kind, path in exported.items():
        props = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
        meta = read_meta(MODELS / kind)
        source = json.loads(props[KEYS["checkpoint"]])
        assert props[KEYS["agent"]] == kind
        assert source["model_sha256"] == meta["model_sha256"]
        assert source["fingerprints"] == meta["fingerprints"]
        assert [a["name"] for a in json.loads(props[KEYS["actions"]])] == [
            "forward", "left", "right"
        ]  # fmt: skip
        spec = json.loads(props[KEYS["input"]])
        assert spec["name"] == "depth" and spec["shape"] == ["batch", 1, 32, 32]
        assert (spec["dtype"], spec["unit"], spec["invalid"]) == ("float32", "m", 0.0)


def test_dynamic_batch(exported):
    actor = OnnxActor(exported["bayes"])
    for b in (1, 7):
        d = actor.act(np.full((b, 1, 32, 32), 2.0, np.float32))
        assert d.probs.shape == (b, 3) and d.covariance.shape == (b, 3, 3)


def test_runtime_imports_no_torch(exported):
    code = (
        "import sys, numpy as np\n"
        "from activeslam.runtime import OnnxActor\n"
        f"a = OnnxActor({str(exported['bayes'])!r})\n"
        "d = a.act(np.ones((2, 1, 32, 32), np.float32))\n"
        "assert d.covariance.shape == (2, 3, 3), d\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'torch')\n"
        "assert not bad, bad[:5]\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]


def test_runtime_imports_only_errors_numpy_and_onnxruntime():
    """The import rule of activeslam.runtime (no torch, no stage of the pipeline)."""
    import ast

    allowed = {"numpy", "onnxruntime", "activeslam.errors"}
    bad = []
    for path in (Path(activeslam.__file__).parent / "runtime").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")]
            for name in names:
                ok = name in allowed or name.startswith("activeslam.runtime")
                if not ok and (name.split(".")[0] not in sys.stdlib_module_names):
                    bad.append(f"{path.name}: {name}")
    assert not bad, bad


def test_runtime_errors_are_one_line(exported, tmp_path):
    with pytest.raises(ModelError, match="no such model file"):
        OnnxActor(tmp_path / "missing.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"not onnx")
    with pytest.raises(ModelError, match="not a loadable ONNX model"):
        OnnxActor(tmp_path / "junk.onnx")
    bare = onnx.load(str(exported["det"]))
    del bare.metadata_props[:]
    onnx.save(bare, str(tmp_path / "bare.onnx"))
    with pytest.raises(ModelError, match="not an activeslam actor export"):
        OnnxActor(tmp_path / "bare.onnx")
    actor = OnnxActor(exported["det"])
    for frame in (np.zeros((2, 32, 32)), np.zeros((1, 1, 16, 32)), np.zeros((0, 1, 32, 32))):
        with pytest.raises(FrameError, match="expected \\(B, 1, 32, 32\\)"):
            actor.act(frame)
    with pytest.raises(FrameError, match="non-finite"):
        actor.act(np.full((1, 1, 32, 32), np.nan))
    with pytest.raises(FrameError, match="dtype"):
        actor.act(np.full((1, 1, 32, 32), "a"))
    for exc in (ModelError, FrameError):
        assert issubclass(exc, activeslam.ActiveSLAMError)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["no/such/dir", "--out", "a.onnx"], "not a checkpoint"),
        ([str(MODELS / "det"), "--format", "tflite", "--out", "a.onnx"], "unknown export format"),
        ([str(MODELS / "det"), "--out", "a.pt"], "needs the suffix .onnx"),
        ([str(MODELS / "det"), "--out", "."], "needs the suffix .onnx"),
    ],
)
def test_cli_errors_exit_2_with_one_line(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["export", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not list(tmp_path.iterdir())
