"""freeze(): the traced, frozen inference module equals the eager network."""

import subprocess
import sys

import pytest
import torch
from torch import nn

from activeslam.vdp import Gaussian, VDPConv2d, VDPSequential, thesis_code_actor
from activeslam.vdp.export import freeze

# TorchScript is deprecated in the installed PyTorch, which says so on every trace, freeze
# and save; these tests exercise the TorchScript export on purpose (the ONNX export,
# docs/deploy.md, is the supported way out of Python).
pytestmark = pytest.mark.filterwarnings(
    r"ignore:`torch\.jit\.\w+` is deprecated:DeprecationWarning"
)


def _trained_looking(net: nn.Module, gen: torch.Generator) -> nn.Module:
    """Non-default batch-norm statistics and weight variances, as after training."""
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=gen))
        net.train()
        net(torch.rand(8, 1, 32, 32, generator=gen) * 5)
    return net


@pytest.mark.parametrize("deterministic", [False, True])
def test_frozen_thesis_actor_equals_eager_at_other_batch_sizes(deterministic, gen):
    torch.manual_seed(0)
    net = _trained_looking(thesis_code_actor(deterministic=deterministic), gen)
    net.train()
    frozen = freeze(net, torch.rand(1, 1, 32, 32, generator=gen) * 5)
    assert net.training, "freeze must not change the caller's network"
    net.eval()
    for batch in (1, 5, 16):
        x = torch.rand(batch, 1, 32, 32, generator=gen) * 5
        with torch.no_grad():
            ref = net(x)
            mean, second = frozen(x)
        torch.testing.assert_close(mean, ref.mean, rtol=1e-5, atol=1e-7)
        if deterministic:
            assert torch.equal(second, torch.zeros_like(mean))
        else:
            assert second.shape == (batch, 3, 3)
            torch.testing.assert_close(second, ref.cov, rtol=1e-5, atol=1e-9)


def test_diagonal_output_gives_variances(gen):
    net = VDPSequential(VDPConv2d(1, 4, 3, padding=1))
    x = torch.rand(2, 1, 8, 8, generator=gen)
    mean, var = freeze(net, x)(x)
    with torch.no_grad():
        ref = net(x)
    torch.testing.assert_close(mean, ref.mean)
    torch.testing.assert_close(var, ref.var)


def test_saved_module_runs_without_activeslam(tmp_path, gen):
    torch.manual_seed(1)
    net = _trained_looking(thesis_code_actor(), gen).eval()
    x = torch.rand(2, 1, 32, 32, generator=gen) * 5
    path = tmp_path / "actor.pt"
    torch.jit.save(freeze(net, x), str(path))
    torch.save(x, tmp_path / "x.pt")
    code = (
        "import sys; sys.modules['activeslam'] = None\n"  # importing activeslam now fails
        "import torch\n"
        f"m = torch.jit.load({str(path)!r}); x = torch.load({str(tmp_path / 'x.pt')!r})\n"
        f"mean, cov = m(x); torch.save((mean, cov), {str(tmp_path / 'out.pt')!r})\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
    mean, cov = torch.load(tmp_path / "out.pt")
    with torch.no_grad():
        ref = net(x)
    torch.testing.assert_close(mean, ref.mean)
    torch.testing.assert_close(cov, ref.cov)


class _BatchBranch(nn.Module):
    def forward(self, x):
        return Gaussian(x * 2 if x.shape[0] == 1 else -x)  # tracing records one branch


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")  # the branch is the point
def test_a_branch_the_trace_cannot_record_is_refused():
    x = torch.ones(1, 3)
    with pytest.raises(RuntimeError, match="tracing cannot record"):
        freeze(_BatchBranch(), x)
    # a network that does not return a Gaussian gets a clear error
    with pytest.raises(TypeError, match="not Gaussian"):
        freeze(nn.Identity(), x)


def test_export_carries_the_variance_inside_mean_only(gen):
    net = thesis_code_actor().eval()
    x = torch.rand(2, 1, 32, 32, generator=gen) * 5
    from activeslam.vdp import mean_only

    with mean_only():
        frozen = freeze(net, x)
    mean, cov = frozen(x)
    assert cov.shape == (2, 3, 3) and cov.abs().sum() > 0


def test_check_batch_must_differ_from_the_example(gen):
    x = torch.rand(3, 1, 8, 8, generator=gen)
    net = VDPSequential(VDPConv2d(1, 2, 3, padding=1))
    with pytest.raises(ValueError, match="check_batch"):
        freeze(net, x)  # default check_batch 3 = the example's batch
    with pytest.raises(ValueError, match="check_batch"):
        freeze(net, x[:1], check_batch=0)
    with pytest.raises(TypeError, match="batched"):
        freeze(net, torch.rand(8))
    freeze(net, x, check_batch=2)


class _SignBranch(nn.Module):
    def forward(self, x):
        return Gaussian(x * 2 if bool(x.sum() > 0) else -x)


def test_tracer_warnings_of_other_code_are_passed_on():
    with pytest.warns(torch.jit.TracerWarning):
        freeze(_SignBranch(), torch.ones(1, 3))
