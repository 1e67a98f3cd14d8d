"""The shipped actors as frozen TorchScript modules (activeslam.vdp.export.freeze)."""

from pathlib import Path

import pytest
import torch

from activeslam.agents.trainer import load_actor
from activeslam.vdp.export import freeze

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
