"""Map encoders, registered as ``encoder``: uint8 crops [B, 3, S, S] -> features [B, D].

Each builder takes the crop size and the output width and returns an
``nn.Module``.  Inputs are scaled to [0, 1] inside (optionally ImageNet
normalised for ResNet-18), so observations stay uint8 end to end.
"""
from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from mosab.errors import ConfigError
from mosab.registry import register

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def scale_maps(img: torch.Tensor, dtype: torch.dtype = torch.float32,
               memory_format: torch.memory_format = torch.channels_last) -> torch.Tensor:
    """uint8 crops -> floats in [0, 1] laid out for the convolutions.  The trainer
    does this once per PPO batch: per minibatch and epoch it cost ~1/3 of a small
    encoder's forward pass.  Straight to ``dtype``: bf16 holds 0-255 exactly and
    multiplies in float, so this rounds once, to the bits of float32 scaling then
    casting, at ~half the memory traffic (a float32 copy of a batch is ~300 MB)."""
    return img.contiguous(memory_format=memory_format).to(dtype).mul_(1.0 / 255.0)


class _Scaled(nn.Module):
    """uint8 -> float in [0, 1] (optionally normalised), conv trunk, flatten, linear + ReLU."""

    def __init__(self, trunk: nn.Module, size_px: int, out_dim: int, imagenet_norm: bool = False):
        super().__init__()
        self.trunk = trunk
        trunk.eval()  # the shape probe is one sample: BatchNorm must not train on it
        with torch.no_grad():
            flat = trunk(torch.zeros(1, 3, size_px, size_px)).flatten(1).shape[1]
        trunk.train()
        self.fc = nn.Sequential(nn.Linear(flat, out_dim), nn.ReLU())
        self.imagenet_norm = imagenet_norm
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.out_dim = out_dim

    def forward(self, img: torch.Tensor) -> torch.Tensor:
        x = img  # floats are already scaled (a PPO batch)
        if img.dtype == torch.uint8:
            kind = img.device.type
            # under autocast the first conv would cast float32 to its dtype anyway: the same bits, one copy less
            cast = torch.is_autocast_enabled(kind) and not self.imagenet_norm
            x = scale_maps(img, torch.get_autocast_dtype(kind) if cast else torch.float32)
        if self.imagenet_norm:
            x = (x - self.mean) / self.std
        return self.fc(self.trunk(x).flatten(1))


@register("encoder", "nature_cnn")
def nature_cnn(size_px: int, out_dim: int, **_) -> nn.Module:
    """The paper's fine-map encoder: 3 convs 32/64/64, kernels 8/4/3, strides 4/2/1."""
    if size_px < 36:
        raise ConfigError(f"nature_cnn needs crops >= 36 px, got {size_px} (use encoder small_cnn)")
    trunk = nn.Sequential(nn.Conv2d(3, 32, 8, 4), nn.ReLU(), nn.Conv2d(32, 64, 4, 2), nn.ReLU(),
                          nn.Conv2d(64, 64, 3, 1), nn.ReLU())
    return _Scaled(trunk, size_px, out_dim)


class SpatialSoftmax(nn.Module):
    """Keypoints of a feature map (Levine et al., 2016): per channel, the expected
    (x, y) under a softmax over positions, in [-1, 1] with (0, 0) at the crop
    centre (the robot), plus the channel's peak logit (is anything there?).  The
    position of a thing in the heading-up crop is its bearing, kept exactly rather
    than learned through a flattening linear layer."""

    def __init__(self, channels: int, keypoints: int):
        super().__init__()
        self.proj = nn.Conv2d(channels, keypoints, 1)
        self.out_dim = 3 * keypoints

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        logits = self.proj(x).float()
        b, k, h, w = logits.shape
        flat = logits.flatten(2)
        p = torch.softmax(flat, -1).view(b, k, h, w)
        ys = torch.linspace(-1.0, 1.0, h, device=x.device)
        xs = torch.linspace(-1.0, 1.0, w, device=x.device)
        ex, ey = (p.sum(2) * xs).sum(-1), (p.sum(3) * ys).sum(-1)
        return torch.cat([ex, ey, flat.amax(-1)], -1)


class _Keypointed(nn.Module):
    """A NatureCNN whose first conv also feeds :class:`SpatialSoftmax` keypoints;
    features = [linear + ReLU of the flattened trunk, keypoints]."""

    def __init__(self, size_px: int, out_dim: int, keypoints: int):
        super().__init__()
        self.conv1 = nn.Sequential(nn.Conv2d(3, 32, 8, 4), nn.ReLU())
        self.rest = nn.Sequential(nn.Conv2d(32, 64, 4, 2), nn.ReLU(), nn.Conv2d(64, 64, 3, 1), nn.ReLU())
        self.keypoints = SpatialSoftmax(32, keypoints)
        with torch.no_grad():
            flat = self.rest(self.conv1(torch.zeros(1, 3, size_px, size_px))).flatten(1).shape[1]
        self.fc = nn.Sequential(nn.Linear(flat, out_dim - self.keypoints.out_dim), nn.ReLU())
        self.out_dim = out_dim

    def forward(self, img: torch.Tensor) -> torch.Tensor:
        x = scale_maps(img) if img.dtype == torch.uint8 else img
        h = self.conv1(x)
        return torch.cat([self.fc(self.rest(h).flatten(1)).float(), self.keypoints(h)], -1)


@register("encoder", "nature_keypoints")
def nature_keypoints(size_px: int, out_dim: int, keypoints: int = 8, **_) -> nn.Module:
    """NatureCNN plus spatial-softmax keypoints of its first conv (an encoder that keeps
    the spatial layout): 3 x ``keypoints`` of the ``out_dim`` features are positions."""
    if size_px < 36:
        raise ConfigError(f"nature_keypoints needs crops >= 36 px, got {size_px} (use encoder small_cnn)")
    if not (1 <= keypoints and 3 * keypoints < out_dim):
        raise ConfigError(f"nature_keypoints: 3 x keypoints must be below out_dim={out_dim}, got {keypoints}")
    return _Keypointed(size_px, out_dim, keypoints)


@register("encoder", "small_cnn")
def small_cnn(size_px: int, out_dim: int, channels: int = 32, **_) -> nn.Module:
    """A fast CNN for 2 CPU cores: a 4x4 stride-4 patch conv, then a 3x3 stride-2 conv."""
    c = channels
    trunk = nn.Sequential(nn.Conv2d(3, c // 2, 4, 4), nn.ReLU(), nn.Conv2d(c // 2, c, 3, 2, 1), nn.ReLU())
    return _Scaled(trunk, size_px, out_dim)


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample = (nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))
                           if stride != 1 or cin != cout else None)

    def forward(self, x):
        out = torch.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return torch.relu(out + (x if self.downsample is None else self.downsample(x)))


class ResNet18Trunk(nn.Module):
    """ResNet-18 up to the global average pool, with torchvision's parameter names so
    a torchvision ``resnet18`` state dict loads as is."""

    def __init__(self):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        widths, cin = (64, 128, 256, 512), 64
        for i, cout in enumerate(widths, start=1):
            stride = 1 if i == 1 else 2
            setattr(self, f"layer{i}", nn.Sequential(BasicBlock(cin, cout, stride), BasicBlock(cout, cout, 1)))
            cin = cout
        self.avgpool = nn.AdaptiveAvgPool2d(1)

    def forward(self, x):
        x = self.maxpool(torch.relu(self.bn1(self.conv1(x))))
        for i in range(1, 5):
            x = getattr(self, f"layer{i}")(x)
        return self.avgpool(x)


@register("encoder", "resnet18")
def resnet18(size_px: int, out_dim: int, weights: str | None = None, imagenet_norm: bool = True, **_) -> nn.Module:
    """ResNet-18 (the paper's coarse-map encoder); ``weights``: a local torchvision state dict."""
    trunk = ResNet18Trunk()
    enc = _Scaled(trunk, size_px, out_dim, imagenet_norm)
    if weights:
        path = Path(weights).expanduser()
        if not path.is_file():
            raise ConfigError(f"resnet18 weights {str(path)!r} not found (a torchvision resnet18 state dict)")
        state = torch.load(path, map_location="cpu", weights_only=True)
        state = {k: v for k, v in state.items() if not k.startswith("fc.")}
        missing, unexpected = trunk.load_state_dict(state, strict=False)
        if missing or unexpected:
            raise ConfigError(f"resnet18 weights {str(path)!r}: missing {missing[:5]}, unexpected {unexpected[:5]}")
        enc.pretrained = True  # orthogonal init must leave these weights alone
    return enc


class MapEncoder(nn.Module):
    """Coarse (-> 256) and fine (-> 128) encoders; either may be dropped (not both: mosab/guard.py)."""

    def __init__(self, coarse: nn.Module | None, fine: nn.Module | None):
        super().__init__()
        self.coarse, self.fine = coarse, fine
        self.out_dim = (coarse.out_dim if coarse else 0) + (fine.out_dim if fine else 0)

    def forward(self, coarse_map: torch.Tensor, fine_map: torch.Tensor) -> torch.Tensor:
        parts = []
        if self.coarse is not None:
            parts.append(self.coarse(coarse_map))
        if self.fine is not None:
            parts.append(self.fine(fine_map))
        return torch.cat(parts, -1).float()
