"""20 RMSprop steps on 2 toy images must cut the normal error (mean angle, training pixels) at least 2x."""
import numpy as np
import pytest
import torch

from depthfill.model import ModelConfig, build_model
from depthfill.solve import OFFSETS8
from depthfill.train.data import FramePool, collate
from depthfill.train.losses import MultiTaskLoss
from depthfill.train.loop import seed_everything
from depthfill.train.toy import ToyFrames

FACTOR = 2.0


def _mean_angle(pred, target, valid):
    cos = (pred * target).sum(1).clamp(-1, 1)
    return torch.rad2deg(torch.arccos(cos))[valid].mean().item()


@pytest.fixture
def two_threads():
    """torch on 2 threads for the test, and back to what it was after (later fp32 tests round by it)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(previous)


def test_overfit_two_images(two_threads):
    seed_everything(0)
    pool = FramePool([ToyFrames(2, seed=5, height=32, width=48)])
    batch = collate([pool[0], pool[1]])
    model = build_model(ModelConfig(width=8, levels=3)).train()
    opt = torch.optim.RMSprop(model.parameters(), lr=1e-3)
    loss_fn = MultiTaskLoss({"normals": 1.0, "boundaries": 0.1}, offsets=OFFSETS8)
    valid = batch["target_valid"]
    first = None
    for _ in range(20):
        out = model(batch["input"])
        if first is None:
            first = _mean_angle(out["normals"].detach(), batch["normals"], valid)
        loss, _ = loss_fn(out, batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        last = _mean_angle(model(batch["input"])["normals"], batch["normals"], valid)
    assert np.isfinite(last)
    assert last * FACTOR < first, (first, last)
