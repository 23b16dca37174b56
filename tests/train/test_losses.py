"""Losses on tiny inputs with hand-derived answers."""
import math

import pytest
import torch
import torch.nn.functional as F

from depthfill.solve import OFFSETS8
from depthfill.train.losses import (MultiTaskLoss, angular_normal_loss, boundary_loss, cosine_normal_loss,
                                    depth_derivatives, pixel_set_mask, smooth_l1_loss)


def _normals(vec, h=2, w=3):
    v = torch.tensor(vec, dtype=torch.float32)
    return (v / v.norm())[None, :, None, None].expand(1, 3, h, w).clone()


def test_cosine_loss_values():
    m = torch.ones(1, 2, 3, dtype=torch.bool)
    z = _normals([0, 0, -1])
    assert cosine_normal_loss(z, z, m).item() == pytest.approx(0.0, abs=1e-6)
    assert cosine_normal_loss(_normals([1, 0, 0]), z, m).item() == pytest.approx(1.0, abs=1e-6)
    assert cosine_normal_loss(-z, z, m).item() == pytest.approx(2.0, abs=1e-6)
    # scale-invariant in the prediction; only masked pixels count
    half = m.clone()
    half[0, :, 1:] = False
    pred = z.clone() * 3
    pred[0, :, :, 1:] = _normals([1, 0, 0])[0, :, :, 1:]
    assert cosine_normal_loss(pred, z, half).item() == pytest.approx(0.0, abs=1e-6)
    empty = torch.zeros_like(m)
    assert cosine_normal_loss(pred, z, empty).item() == 0.0


def test_boundary_loss_matches_weighted_cross_entropy():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 3, 4, 5, generator=g)
    labels = torch.randint(0, 3, (2, 4, 5), generator=g)
    w = (1.0, 100.0, 100.0)
    ref = F.cross_entropy(logits, labels, weight=torch.tensor(w))
    got = boundary_loss(logits, labels, torch.ones(2, 4, 5, dtype=torch.bool), w)
    assert got.item() == pytest.approx(ref.item(), rel=1e-5)
    mask = torch.zeros(2, 4, 5, dtype=torch.bool)
    mask[0, 0, 0] = True  # a single counted pixel: its plain cross-entropy, whatever its weight
    one = F.cross_entropy(logits[:1, :, :1, :1], labels[:1, :1, :1]).item()
    assert boundary_loss(logits, labels, mask, w).item() == pytest.approx(one, rel=1e-5)


def test_pixel_sets():
    valid = torch.tensor([[[True, True, False, True]]])
    raw = torch.tensor([[[1.0, 0.0, 0.0, 2.0]]])
    assert pixel_set_mask(valid, raw, "both").tolist() == [[[True, True, False, True]]]
    assert pixel_set_mask(valid, raw, "observed").tolist() == [[[True, False, False, True]]]
    assert pixel_set_mask(valid, raw, "unobserved").tolist() == [[[False, True, False, False]]]
    with pytest.raises(ValueError):
        pixel_set_mask(valid, raw, "some")


def test_depth_derivatives_of_a_ramp():
    u = torch.arange(5, dtype=torch.float32)
    d = (1.0 + 0.1 * u)[None, None, None, :].expand(1, 1, 4, 5).clone()
    dd = depth_derivatives(d, OFFSETS8)
    assert dd.shape == (1, 8, 4, 5)
    for k, (_dv, du) in enumerate(OFFSETS8):
        inner = dd[0, k, 1:-1, 1:-1]
        torch.testing.assert_close(inner, torch.full_like(inner, -0.1 * du), atol=1e-6, rtol=0)
    assert torch.isnan(dd[0, 0, 0, 0])  # up-left of the corner is outside
    d[0, 0, 2, 2] = 0
    assert torch.isnan(depth_derivatives(d, OFFSETS8)[0, 4, 2, 1])  # right neighbour missing


def test_smooth_l1_ignores_nonfinite_targets():
    pred = torch.zeros(1, 2, 1, 2)
    target = torch.tensor([[[[0.5, float("nan")]], [[2.0, 0.0]]]])
    m = torch.ones(1, 1, 2, dtype=torch.bool)
    # elements: 0.5 -> 0.125, 2.0 -> 1.5, 0.0 -> 0; NaN excluded
    assert smooth_l1_loss(pred, target, m).item() == pytest.approx((0.125 + 1.5 + 0.0) / 3)


def test_multitask_loss_combines_heads():
    g = torch.Generator().manual_seed(0)
    B, H, W = 1, 4, 4
    n = F.normalize(torch.randn(B, 3, H, W, generator=g), dim=1)
    batch = {"normals": n, "target_valid": torch.ones(B, H, W, dtype=torch.bool), "raw_depth": torch.ones(B, H, W),
             "boundaries": torch.zeros(B, H, W, dtype=torch.long), "depth": torch.full((B, H, W), 2.0)}
    outputs = {"normals": n, "boundaries": torch.randn(B, 3, H, W, generator=g), "depth": torch.full((B, 1, H, W), 2.0),
               "derivatives": torch.zeros(B, 8, H, W)}
    loss = MultiTaskLoss({"normals": 1.0, "boundaries": 0.5}, offsets=OFFSETS8)
    total, parts = loss(outputs, batch)
    assert set(parts) == {"normals", "boundaries", "depth", "derivatives"}
    assert parts["normals"].item() == pytest.approx(0, abs=1e-6)
    assert parts["depth"].item() == 0 and parts["derivatives"].item() == 0
    assert total.item() == pytest.approx(0.5 * parts["boundaries"].item(), rel=1e-6)
    assert math.isfinite(total.item())


def test_unobserved_weight_emphasises_holes():
    B, H, W = 1, 1, 2
    target = _normals([0, 0, -1], H, W)
    pred = target.clone()
    pred[0, :, 0, 1] = torch.tensor([1.0, 0, 0])  # wrong (loss 1) at the hole pixel only
    batch = {"normals": target, "target_valid": torch.ones(B, H, W, dtype=torch.bool),
             "raw_depth": torch.tensor([[[1.0, 0.0]]])}
    plain = MultiTaskLoss({"normals": 1.0})({"normals": pred}, batch)[0].item()
    heavy = MultiTaskLoss({"normals": 1.0}, unobserved_weight=3.0)({"normals": pred}, batch)[0].item()
    assert plain == pytest.approx(0.5) and heavy == pytest.approx(0.75)


def test_angular_loss_values():
    m = torch.ones(1, 2, 3, dtype=torch.bool)
    z = _normals([0, 0, -1])
    assert angular_normal_loss(z, z, m).item() == pytest.approx(0.0, abs=2e-3)   # clamped at 1 - 1e-6
    assert angular_normal_loss(_normals([1, 0, 0]) * 5, z, m).item() == pytest.approx(math.pi / 2, abs=1e-5)
    assert angular_normal_loss(_normals([1, 0, -1]), z, m).item() == pytest.approx(math.pi / 4, abs=1e-5)
    w = torch.ones(1, 2, 3)
    w[0, 0] = 3.0   # first row weighted x3: right there, wrong (pi/2) on the second row
    pred = z.clone()
    pred[0, :, 1] = _normals([0, 1, 0])[0, :, 0]
    assert angular_normal_loss(pred, z, m, w).item() == pytest.approx(math.pi / 2 * 1 / 4, abs=2e-3)
    assert angular_normal_loss(pred, z, torch.zeros_like(m)).item() == 0.0


@pytest.mark.parametrize("name, angle_to_likelier", [("cosine", math.degrees(math.atan2(0.3, 0.7))),
                                                      ("angular", 0.0)])
def test_two_sided_target_blend_or_commit(name, angle_to_likelier):
    """A pixel whose target is A (70%) or B (30%, 90 degrees away): 1 - cos is minimised by the blend
    (atan(0.3 / 0.7) = 23.2 degrees from A), the angle by A itself."""
    torch.manual_seed(0)
    a, b = _normals([0, 0, -1], 1, 1), _normals([1, 0, 0], 1, 1)
    fn = {"cosine": cosine_normal_loss, "angular": angular_normal_loss}[name]
    m = torch.ones(1, 1, 1, dtype=torch.bool)
    p = torch.nn.Parameter(_normals([0.3, 0.2, -1], 1, 1))
    opt = torch.optim.Adam([p], lr=0.01)
    for _ in range(1500):
        opt.zero_grad()
        loss = 0.7 * fn(p, a, m) + 0.3 * fn(p, b, m)
        loss.backward()
        opt.step()
    cos = F.cosine_similarity(p.detach(), a, dim=1).clamp(-1, 1).item()
    assert math.degrees(math.acos(cos)) == pytest.approx(angle_to_likelier, abs=1.0)


def test_normal_loss_choice():
    batch = {"normals": _normals([0, 0, -1], 1, 2), "target_valid": torch.ones(1, 1, 2, dtype=torch.bool),
             "raw_depth": torch.ones(1, 1, 2)}
    pred = {"normals": _normals([1, 0, 0], 1, 2)}
    assert MultiTaskLoss({"normals": 1.0}, normal_loss="angular")(pred, batch)[0].item() == pytest.approx(math.pi / 2)
    assert MultiTaskLoss({"normals": 1.0})(pred, batch)[0].item() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="normal_loss"):
        MultiTaskLoss({"normals": 1.0}, normal_loss="l2")
