"""Traversability maps: the one-pass network, its exactness against cutting and
classifying patches one by one, the patch path, unknown pixels and bad input."""

from __future__ import annotations

import pytest
import torch

from krocktrav.learn import models


def _with_statistics(net: torch.nn.Module, pixels: int, seed: int = 0) -> torch.nn.Module:
    """A network with non-trivial BatchNorm statistics and weights, in eval mode."""
    g = torch.Generator().manual_seed(seed)
    net.train()
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=g))
        for _ in range(3):
            net(0.1 * torch.randn(32, 1, pixels, pixels, generator=g))
    return net.eval()


@pytest.mark.parametrize("pixels", [63, 65])  # both stem kernels (7 and 9 px)
def test_onepass_dense_logits_equal_patch_logits(pixels):
    """Over a non-square canvas, logit (i, j) of the dense pass is the logit of the patch
    whose top-left pixel is (4 i, 4 j), with the pose height subtracted as the cutter does."""
    net = _with_statistics(models.build("onepass", pixels), pixels)
    s = net.stride
    g = torch.Generator().manual_seed(1)
    canvas = 5.0 + 0.1 * torch.randn(1, 1, pixels + s * 6, pixels + s * 9, generator=g)
    with torch.no_grad():
        dense = net.dense_logits(canvas)
        assert dense.shape == (7, 10)
        patches = torch.stack(
            [
                canvas[0, :, s * i : s * i + pixels, s * j : s * j + pixels]
                - canvas[0, 0, s * i + pixels // 2, s * j + 20]
                for i in range(7)
                for j in range(10)
            ]
        )
        one_by_one = net(patches).reshape(7, 10)
    assert torch.allclose(dense, one_by_one, atol=1e-5), float((dense - one_by_one).abs().max())


def test_onepass_first_layer_ignores_height_offset_after_training():
    """The zero-sum kernels are a parametrisation: they stay zero-sum through optimiser
    steps, so a constant added to a patch never changes its logit."""
    pixels = 63
    net = models.build("onepass", pixels)
    opt = torch.optim.Adam(net.parameters(), lr=0.05)
    g = torch.Generator().manual_seed(2)
    x = torch.randn(16, 1, pixels, pixels, generator=g)
    for _ in range(3):
        loss = net(x).square().mean() + net(x + 3.0).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    w = net.body[0].weight
    assert torch.allclose(w.sum(dim=(1, 2, 3)), torch.zeros(w.shape[0]), atol=1e-6)
    assert w.abs().sum() > 0
    net.eval()
    with torch.no_grad():
        offsets = torch.linspace(-50, 50, 16)[:, None, None, None]
        assert torch.allclose(net(x), net(x + offsets), atol=1e-4)
    # The weights round-trip through a state dict (what a model file holds).
    again = models.build("onepass", pixels)
    again.load_state_dict(net.state_dict())
    with torch.no_grad():
        assert torch.equal(again.eval()(x), net(x))


def test_onepass_refuses_patches_too_small():
    with pytest.raises(ValueError, match="onepass"):
        models.build("onepass", 31)
