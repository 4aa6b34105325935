"""Networks by name. Training and the predictor build networks only through `build`.

Every network maps (n, 1, p, p) height patches to n logits and has `features(x)`, the last
convolutional feature map (for Grad-CAM). A new architecture is one REGISTRY entry (and
its name in the config schema's `$defs/model` enum; a test keeps the two equal). The
feature baseline `hog_rf` is not a network: it lives in learn.baseline.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import torch
from torch import nn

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


# name -> builder(pixels): a network for square patches of `pixels`.
REGISTRY: dict[str, Callable[[int], nn.Module]] = {
    "cnn": SmallCNN,
    "microresnet3": partial(_micro, 3, False),
    "microresnet3_se": partial(_micro, 3, True),
    "microresnet7": partial(_micro, 7, False),
    "microresnet7_se": partial(_micro, 7, True),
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
