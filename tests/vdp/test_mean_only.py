"""mean_only(): the predictive mean of a VDP network without its variance, bit for bit."""

import threading

import pytest
import torch

from activeslam.vdp import (
    VDPELU,
    VDPConv2d,
    VDPFlatten,
    VDPLinear,
    VDPSequential,
    VDPSoftmax,
    mean_only,
    mean_only_active,
    thesis_code_actor,
)


@pytest.mark.parametrize("fuse", [True, False])
@pytest.mark.parametrize("train", [False, True])
def test_thesis_actor_mean_is_the_full_forward_mean(fuse, train, gen):
    torch.manual_seed(3)
    net = thesis_code_actor(n_actions=3)
    net.fuse = fuse
    net.train(train)
    x = torch.rand(6, 1, 32, 32, generator=gen) * 5
    with torch.no_grad():
        torch.manual_seed(4)  # same dropout draws
        full = net(x)
        torch.manual_seed(4)
        with mean_only():
            assert mean_only_active()
            m = net(x)
        assert not mean_only_active()
        again = net(x)
    assert torch.equal(m.mean, full.mean)
    assert m.var is None and m.cov is None
    assert again.cov is not None


def test_small_network_with_grad_and_switches(gen):
    net = VDPSequential(
        VDPConv2d(1, 3, 3, padding=1, rho_init=-2.0), VDPELU(), VDPFlatten(),
        VDPLinear(3 * 5 * 5, 4, rho_init=-2.0), VDPSoftmax(),
    )  # fmt: skip
    x = torch.randn(2, 1, 5, 5, generator=gen)
    full = net(x)
    with mean_only():
        m = net(x)
        with mean_only(False):  # nested off
            assert net(x).cov is not None
    torch.testing.assert_close(m.mean, full.mean, rtol=0, atol=0)
    m.mean.sum().backward()  # a mean-only graph trains the weight means
    assert net[0].weight.grad is not None and net[0].rho.grad is None


def test_the_switch_is_per_thread():
    seen = []
    with mean_only():
        t = threading.Thread(target=lambda: seen.append(mean_only_active()))
        t.start()
        t.join()
    assert seen == [False]
