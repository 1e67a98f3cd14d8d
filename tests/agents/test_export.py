"""The shipped actors as frozen TorchScript modules (activeslam.vdp.export.freeze)."""

from pathlib import Path

import pytest
import torch

from activeslam.agents.trainer import load_actor
from activeslam.vdp.export import freeze

# TorchScript is deprecated in the installed PyTorch, which says so on every trace, freeze
# and save; these tests exercise the TorchScript export on purpose (the ONNX export,
# docs/deploy.md, is the supported way out of Python).
pytestmark = pytest.mark.filterwarnings(
    r"ignore:`torch\.jit\.\w+` is deprecated:DeprecationWarning"
)

MODELS = Path(__file__).parents[2] / "src/activeslam/models"


@pytest.mark.parametrize("kind", ["bayes", "det"])
def test_frozen_shipped_actor_equals_eager(kind):
    actor = load_actor(MODELS / kind)
    gen = torch.Generator().manual_seed(0)
    frozen = freeze(actor, torch.rand(1, 1, 32, 32, generator=gen) * 5)
    x = torch.rand(16, 1, 32, 32, generator=gen) * 5
    with torch.no_grad():
        ref = actor(x)
        mean, second = frozen(x)
    torch.testing.assert_close(mean, ref.mean, rtol=1e-5, atol=1e-7)
    if kind == "bayes":
        torch.testing.assert_close(second, ref.cov, rtol=1e-5, atol=1e-9)
        assert torch.equal(mean.argmax(1), ref.mean.argmax(1))
    else:
        assert torch.equal(second, torch.zeros_like(mean))


def test_freezing_the_inner_net_of_a_training_actor():
    """actor.net carries the Actor's running-statistics hook: the copy's owner is in eval
    mode too, so tracing does not update statistics (and the check passes)."""
    from activeslam.agents.config import NetworkConfig
    from activeslam.agents.policy import Actor

    actor = Actor("bayes", NetworkConfig(batch_norm="running")).train()
    before = {k: v.clone() for k, v in actor.state_dict().items()}
    gen = torch.Generator().manual_seed(0)
    frozen = freeze(actor.net, torch.rand(2, 1, 32, 32, generator=gen) * 5)
    assert actor.training
    for k, v in actor.state_dict().items():
        assert torch.equal(v, before[k]), k
    x = torch.rand(4, 1, 32, 32, generator=gen) * 5
    actor.eval()
    with torch.no_grad():
        torch.testing.assert_close(frozen(x)[1], actor(x).cov, rtol=1e-5, atol=1e-9)
