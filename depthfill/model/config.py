"""What a network is: architecture, inputs, outputs and the size it runs at (a plain, serialisable record)."""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from ..errors import InputError

ARCHS = ("compact", "paper")
INPUTS = ("color", "depth", "both", "color+rawnormals")
#: Output heads and their channel counts.
OUTPUT_CHANNELS = {"normals": 3, "boundaries": 3, "depth": 1, "derivatives": 8}
INPUT_CHANNELS = {"color": 3, "depth": 2, "both": 5, "color+rawnormals": 7}
#: The inputs that include the color image.
COLOR_INPUTS = ("color", "both", "color+rawnormals")


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """A network's definition; stored inside every checkpoint.

    Attributes:
        arch: "compact" (small U-Net for the CPU) or "paper" (VGG-16 SegNet with skips, the original).
        inputs: "color" (RGB in [0, 1] - 0.5, 3 ch), "depth" (metres + valid mask, 2 ch), "both" (5 ch) or
            "color+rawnormals" (color, then the normals of the raw depth and their mask: 7 ch; a variant that
            is not the paper's: it needs the frame's depth and intrinsics at prediction time).
        outputs: heads, a subset of OUTPUT_CHANNELS in any order.
        width: channels of the compact U-Net's first level (doubles per level); ignored by "paper".
        levels: number of 2x down-samplings of the compact U-Net (the input size must divide 2**levels).
        native_width: the network runs on images resized to this width (aspect kept, height rounded to a
            multiple of 2**levels); the Predictor resizes its outputs back.
    """

    arch: str = "compact"
    inputs: str = "color"
    outputs: tuple[str, ...] = ("normals", "boundaries")
    width: int = 16
    levels: int = 4
    native_width: int = 320

    def __post_init__(self) -> None:
        if self.arch not in ARCHS:
            raise InputError(f"model arch must be one of {ARCHS}, got {self.arch!r}")
        if self.inputs not in INPUTS:
            raise InputError(f"model inputs must be one of {INPUTS}, got {self.inputs!r}")
        outputs = tuple(self.outputs)
        bad = [o for o in outputs if o not in OUTPUT_CHANNELS]
        if bad or not outputs or len(set(outputs)) != len(outputs):
            raise InputError(f"model outputs must be distinct names from {tuple(OUTPUT_CHANNELS)}, got {outputs}")
        object.__setattr__(self, "outputs", outputs)
        if self.arch == "paper" and self.levels != 4:
            raise InputError("the paper network has exactly 4 pooling levels")
        if self.width < 1 or self.levels < 1 or self.native_width < 2 ** self.levels:
            raise InputError(f"bad compact sizes: width={self.width}, levels={self.levels}, "
                             f"native_width={self.native_width}")

    @property
    def in_channels(self) -> int:
        return INPUT_CHANNELS[self.inputs]

    @property
    def uses_color(self) -> bool:
        return self.inputs in COLOR_INPUTS

    @property
    def uses_depth(self) -> bool:
        return self.inputs != "color"

    @property
    def uses_raw_normals(self) -> bool:
        """The network reads the raw depth's normals, so prediction needs the frame's intrinsics too."""
        return self.inputs == "color+rawnormals"

    @property
    def multiple(self) -> int:
        """Input height and width must be multiples of this."""
        return 2 ** self.levels

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["outputs"] = list(self.outputs)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "ModelConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        extra = set(d) - known
        if extra:
            raise InputError(f"unknown model config keys: {sorted(extra)}")
        d = dict(d)
        if "outputs" in d:
            d["outputs"] = tuple(d["outputs"])
        return cls(**d)
