"""The networks: ``paper`` (the original VGG-16 SegNet with skips) and ``compact`` (a small U-Net for the CPU).

Both take (B, C_in, H, W) float32 inputs (see depthfill.model.encoding) and return a dict of head outputs:

- ``normals``: (B, 3, H, W) unit vectors in the OpenCV camera frame (x right, y down, z forward).
- ``boundaries``: (B, 3, H, W) logits for (none, occlusion, crease); softmax them for probabilities.
- ``depth``: (B, 1, H, W) metres.
- ``derivatives``: (B, 8, H, W) D(p) - D(p + o_k) in metres for the 8 offsets of depthfill.solve.OFFSETS8.

H and W must be multiples of 16 (2**levels for the compact net).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import OUTPUT_CHANNELS, ModelConfig


def _conv_bn_relu(cin: int, cout: int) -> list[nn.Module]:
    return [nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]


def _block(cin: int, cout: int, n: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(n):
        layers += _conv_bn_relu(cin if i == 0 else cout, cout)
    return nn.Sequential(*layers)


def _head(name: str, cin: int, mid: int, *, paper: bool) -> nn.Sequential:
    """conv cin->mid, (BN for boundaries), ReLU, conv mid->k; the paper's boundary head ends with a BN too."""
    k = OUTPUT_CHANNELS[name]
    if name == "boundaries":
        layers = [nn.Conv2d(cin, mid, 3, padding=1, bias=False), nn.BatchNorm2d(mid), nn.ReLU(inplace=True),
                  nn.Conv2d(mid, k, 3 if paper else 1, padding=1 if paper else 0)]
        if paper:
            layers.append(nn.BatchNorm2d(k))
        return nn.Sequential(*layers)
    return nn.Sequential(nn.Conv2d(cin, mid, 3, padding=1), nn.ReLU(inplace=True),
                         nn.Conv2d(mid, k, 3 if paper else 1, padding=1 if paper else 0))


def _finish(heads: nn.ModuleDict, x: torch.Tensor) -> dict[str, torch.Tensor]:
    out = {}
    for name, head in heads.items():
        y = head(x).float()  # heads may run under bf16 autocast; outputs are always float32
        if name == "normals":
            y = F.normalize(y, dim=1, eps=1e-6)
        out[name] = y
    return out


def _check_input(x: torch.Tensor, cin: int, multiple: int) -> None:
    if x.ndim != 4 or x.shape[1] != cin:
        raise ValueError(f"network input must be (B, {cin}, H, W), got {tuple(x.shape)}")
    if x.shape[2] % multiple or x.shape[3] % multiple:
        raise ValueError(f"network input H and W must be multiples of {multiple}, got {tuple(x.shape[2:])}")


class PaperNet(nn.Module):
    """The original network (torch/model_deep*.lua of the release).

    VGG-16 convolution blocks 2-2-3-3-3 (64/128/256/512/512), 3x3 conv + BN + ReLU, four 2x2 max-pools whose
    indices drive max-unpooling in the mirrored decoder (a 3-conv 512 block at 1/16 first, as the release's
    deconv5); after each unpool the same-scale encoder features are concatenated (512+512->256, 256+256->128,
    128+128->64, 64+64->heads). Normal head: conv 128->64, ReLU, conv 64->3, L2 normalisation. Boundary head:
    conv 128->64, BN, ReLU, conv 64->3, BN.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        cin = config.in_channels
        self.enc1 = _block(cin, 64, 2)
        self.enc2 = _block(64, 128, 2)
        self.enc3 = _block(128, 256, 3)
        self.enc4 = _block(256, 512, 3)
        self.enc5 = _block(512, 512, 3)
        self.pool = nn.MaxPool2d(2, 2, return_indices=True)
        self.unpool = nn.MaxUnpool2d(2, 2)
        self.dec5 = _block(512, 512, 3)
        self.dec4 = _block(512 + 512, 256, 3)
        self.dec3 = _block(256 + 256, 128, 3)
        self.dec2 = _block(128 + 128, 64, 2)
        self.heads = nn.ModuleDict({name: _head(name, 64 + 64, 64, paper=True) for name in config.outputs})

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        _check_input(x, self.config.in_channels, 16)
        e1 = self.enc1(x)
        p, i1 = self.pool(e1)
        e2 = self.enc2(p)
        p, i2 = self.pool(e2)
        e3 = self.enc3(p)
        p, i3 = self.pool(e3)
        e4 = self.enc4(p)
        p, i4 = self.pool(e4)
        d = self.dec5(self.enc5(p))
        # max_unpool has no bf16 CPU kernel: unpool in float32.
        d = self.dec4(torch.cat([self.unpool(d.float(), i4, output_size=e4.shape[2:]), e4.float()], 1))
        d = self.dec3(torch.cat([self.unpool(d.float(), i3, output_size=e3.shape[2:]), e3.float()], 1))
        d = self.dec2(torch.cat([self.unpool(d.float(), i2, output_size=e2.shape[2:]), e2.float()], 1))
        d = torch.cat([self.unpool(d.float(), i1, output_size=e1.shape[2:]), e1.float()], 1)
        return _finish(self.heads, d)


class CompactNet(nn.Module):
    """A small U-Net for the CPU: ``levels`` 2x max-pool down-samplings, two 3x3 conv + BN + ReLU per level,
    channels width * 2**level (capped at 16 * width); bilinear 2x up-sampling, concatenation with the
    same-scale encoder features, two conv + BN + ReLU; both heads read the full-resolution decoder features.

    width 16, levels 4: 1.97M parameters; width 12 (the bundled compact.pt): 1.11M; width 8 (the fast one): 0.49M.
    """

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        w, L = config.width, config.levels
        ch = [min(w * 2 ** i, 16 * w) for i in range(L + 1)]
        self.enc = nn.ModuleList([_block(config.in_channels, ch[0], 2)] +
                                 [_block(ch[i - 1], ch[i], 2) for i in range(1, L + 1)])
        self.dec = nn.ModuleList([_block(ch[i + 1] + ch[i], ch[i], 2) for i in range(L)])
        self.heads = nn.ModuleDict({name: _head(name, ch[0], ch[0], paper=False) for name in config.outputs})

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.decode(self.encode(x))

    def encode(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The encoder's features at every level, full resolution first (what :meth:`decode` reads)."""
        _check_input(x, self.config.in_channels, self.config.multiple)
        skips = []
        for i, block in enumerate(self.enc):
            x = block(x if i == 0 else F.max_pool2d(x, 2))
            skips.append(x)
        return skips

    def decode(self, skips: list[torch.Tensor]) -> dict[str, torch.Tensor]:
        """The outputs from :meth:`encode`'s features (scene adaptation of the decoder alone reuses them)."""
        x = skips[-1]
        for i in reversed(range(len(self.dec))):
            # bilinear up-sampling in float32 (measured: the same outputs as in bf16 on a 320x256 forward), which is
            # twice as fast as torch's bf16 kernel on the CPU: ~1 ms of a 320x256 forward
            x = F.interpolate(x.float(), size=skips[i].shape[2:], mode="bilinear", align_corners=False).to(x.dtype)
            x = self.dec[i](torch.cat([x, skips[i].to(x.dtype)], 1))
        return _finish(self.heads, x)


def build_model(config: ModelConfig | dict) -> nn.Module:
    """The network named by ``config`` (a ModelConfig or its dict), freshly initialised."""
    if not isinstance(config, ModelConfig):
        config = ModelConfig.from_dict(config)
    return {"paper": PaperNet, "compact": CompactNet}[config.arch](config)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
