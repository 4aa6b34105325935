"""Networks by name. Training and the predictor build networks only through `build`.

Every network maps (n, 1, p, p) height patches to n logits and has `features(x)`, the last
convolutional feature map (for Grad-CAM). A new architecture is one REGISTRY entry (and
its name in the config schema's `$defs/model` enum; a test keeps the two equal). The
feature baseline `hog_rf` is not a network: it lives in learn.baseline.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
import torch
from torch import nn
from torch.nn.utils import parametrize
from torch.nn.utils.fusion import fuse_conv_bn_weights

from krocktrav.errors import KrockError


class SqueezeExcite(nn.Module):
    def __init__(self, ch: int, reduction: int = 4):
        super().__init__()
        self.fc = nn.Sequential(
            nn.Linear(ch, ch // reduction),
            nn.ReLU(inplace=True),
            nn.Linear(ch // reduction, ch),
            nn.Sigmoid(),
        )

    def forward(self, x):
        return x * self.fc(x.mean((2, 3)))[:, :, None, None]


class PreActBlock(nn.Module):
    """Pre-activation residual block (stride 2), optionally with squeeze-and-excitation."""

    def __init__(self, cin: int, cout: int, se: bool, stride: int = 2):
        super().__init__()
        self.bn1, self.bn2 = nn.BatchNorm2d(cin), nn.BatchNorm2d(cout)
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.act = nn.LeakyReLU(0.1, inplace=True)
        self.short = nn.Conv2d(cin, cout, 1, stride, bias=False)
        self.se = SqueezeExcite(cout) if se else nn.Identity()

    def forward(self, x):
        a = self.act(self.bn1(x))
        y = self.conv2(self.act(self.bn2(self.conv1(a))))
        return self.se(y) + self.short(a)


class MicroResNet(nn.Module):
    """The reference thesis's MicroResNet: a 3x3 or 7x7 stem (stride 2, max-pool), three
    pre-activation residual blocks (32, 64, 128 channels), each with or without SE."""

    def __init__(self, stem_kernel: int, se: bool, channels=(32, 64, 128), stem: int = 16):
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(1, stem, stem_kernel, 2, stem_kernel // 2, bias=False), nn.MaxPool2d(2)
        )
        blocks, cin = [], stem
        for c in channels:
            blocks.append(PreActBlock(cin, c, se))
            cin = c
        self.blocks = nn.Sequential(*blocks)
        self.head = nn.Sequential(nn.BatchNorm2d(cin), nn.LeakyReLU(0.1, inplace=True))
        self.fc = nn.Linear(cin, 1)

    def features(self, x):
        return self.head(self.blocks(self.stem(x)))

    def forward(self, x):
        return self.fc(self.features(x).mean((2, 3)))[:, 0]


class SmallCNN(nn.Module):
    """The wheeled-robot paper's network: three 3x3 conv layers of 5 filters, dense 128."""

    def __init__(self, pixels: int):
        super().__init__()
        self.conv = nn.Sequential(
            nn.Conv2d(1, 5, 3),
            nn.ReLU(),
            nn.Conv2d(5, 5, 3),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Conv2d(5, 5, 3),
            nn.ReLU(),
        )
        side = ((pixels - 4) // 2) - 2
        self.fc = nn.Sequential(
            nn.Flatten(), nn.Linear(5 * side * side, 128), nn.ReLU(), nn.Linear(128, 1)
        )

    def features(self, x):
        return self.conv(x)

    def forward(self, x):
        return self.fc(self.conv(x))[:, 0]


def _micro(stem_kernel: int, se: bool, pixels: int) -> nn.Module:
    return MicroResNet(stem_kernel, se)


class ZeroSum(nn.Module):
    """Weight parametrisation: every kernel minus its own mean, so each sums to zero and a
    constant added to the input (the per-patch height offset) changes nothing."""

    def forward(self, w):
        return w - w.mean(dim=(1, 2, 3), keepdim=True)


class OnePassCNN(nn.Module):
    """A CNN that maps a whole terrain in one pass (docs/travmap.md).

    Valid (unpadded) convolutions only, and first-layer kernels that sum to zero (ZeroSum),
    so the logit of a patch equals `dense_logits` of a bigger canvas at that patch's place,
    to float rounding, without subtracting the pose height. The stem has stride 4 (the
    total stride); its 7 or 9 px kernel makes the patch's every pixel count. Without
    padding nothing tells a convolution where it is in the patch, so the head is linear
    over the mean features of a `regions` x `regions` grid of the patch (behind / ahead,
    left / right) instead of one global average.
    """

    stride = 4

    def __init__(self, pixels: int, width: int = 32, regions: int = 4):
        super().__init__()
        k1 = 7 if pixels % 4 == 3 else 9  # (pixels - k1) divisible by the stride

        def block(cin, cout, k, stride=1):
            return [nn.Conv2d(cin, cout, k, stride), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]

        self.body = nn.Sequential(
            *block(1, width // 2, k1, self.stride),
            *block(width // 2, width, 3),
            *block(width, width, 3),
            *block(width, width, 3),
        )
        parametrize.register_parametrization(self.body[0], "weight", ZeroSum())
        self.side = (pixels - k1) // self.stride + 1 - 6  # the body's output side per patch
        if self.side < regions:
            raise KrockError(
                f"model 'onepass' needs patches of at least {k1 + 36} px, got {pixels}"
            )
        self.regions = regions
        self.fc = nn.Linear(width * regions * regions, 1)

    def features(self, x):
        return self.body(x)

    def forward(self, x):
        pooled = nn.functional.adaptive_avg_pool2d(self.features(x), self.regions)
        return self.fc(pooled.flatten(1))[:, 0]

    def dense_logits(self, canvas: torch.Tensor) -> torch.Tensor:
        """(1, 1, H, W) heights (eval mode) -> (h, w) logits: (i, j) is the patch whose
        top-left pixel is (stride * i, stride * j), h = (H - pixels) // stride + 1.

        BatchNorm is folded into the convolutions; the head's region means become box
        filters (cv2.boxFilter, the fastest here) of a 1x1 convolution, read at each
        region's offset."""
        import cv2

        F = nn.functional
        y = canvas
        layers = list(self.body)
        for conv, bn in zip(layers[0::3], layers[1::3], strict=True):
            w, b = fuse_conv_bn_weights(
                conv.weight, conv.bias, bn.running_mean, bn.running_var, bn.eps, bn.weight, bn.bias
            )
            y = F.relu(F.conv2d(y, w, b, conv.stride), inplace=True)
        g, f = self.regions, self.side
        w = self.fc.weight[0].reshape(-1, g, g)  # (C, g, g): flatten order of forward
        planes = F.conv2d(y, w.permute(1, 2, 0).reshape(g * g, -1, 1, 1))[0]
        planes = planes.contiguous().numpy()  # (g * g, H, W): one plane per region
        h, wd = y.shape[-2] - f + 1, y.shape[-1] - f + 1
        out = np.full((h, wd), float(self.fc.bias[0]), np.float64)
        # adaptive_avg_pool2d's regions: [floor(i f / g), ceil((i + 1) f / g)).
        edges = [(i * f // g, -(-(i + 1) * f // g)) for i in range(g)]
        for a, (r0, r1) in enumerate(edges):
            for b, (c0, c1) in enumerate(edges):
                # Anchor (0, 0): box[i, j] is the mean of plane[i : i + kh, j : j + kw].
                box = cv2.boxFilter(
                    planes[a * g + b],
                    -1,
                    (c1 - c0, r1 - r0),
                    anchor=(0, 0),
                    borderType=cv2.BORDER_CONSTANT,
                )
                out += box[r0 : r0 + h, c0 : c0 + wd]
        return torch.from_numpy(out.astype(np.float32))


# name -> builder(pixels): a network for square patches of `pixels`.
REGISTRY: dict[str, Callable[[int], nn.Module]] = {
    "cnn": SmallCNN,
    "microresnet3": partial(_micro, 3, False),
    "microresnet3_se": partial(_micro, 3, True),
    "microresnet7": partial(_micro, 7, False),
    "microresnet7_se": partial(_micro, 7, True),
    "onepass": OnePassCNN,
}


def build(name: str, pixels: int) -> nn.Module:
    """A network for square patches of `pixels`; it returns one logit per patch."""
    if name not in REGISTRY:
        raise KrockError(f"model '{name}' is not a network, expected one of {sorted(REGISTRY)}")
    return REGISTRY[name](pixels)


def parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def device(choice: str = "auto") -> torch.device:
    """`auto`: the GPU when one is present, else the CPU."""
    if choice == "auto":
        choice = "cuda" if torch.cuda.is_available() else "cpu"
    if choice == "cuda" and not torch.cuda.is_available():
        raise KrockError("train.device is 'cuda' but no CUDA device is available")
    return torch.device(choice)


def to_input(patches, dev: torch.device | None = None) -> torch.Tensor:
    """(n, p, p) float32 patches -> (n, 1, p, p) channels_last (fastest on CPU) on `dev`."""
    x = torch.as_tensor(patches).unsqueeze(1)
    if dev is not None:
        x = x.to(dev, non_blocking=True)
    return x.contiguous(memory_format=torch.channels_last)
