"""Sequence adaptation (adapt_to_sequence): one network fitted to the raw depth of every frame of a room."""
import numpy as np
import pytest
import torch

from depthfill.errors import InputError
from depthfill.model import ModelConfig, Predictor, build_model
from depthfill.model.adapt import adapt_predictor, adapt_to_sequence
from depthfill.types import Intrinsics

K = Intrinsics(fx=60.0, fy=60.0, cx=31.5, cy=23.5)
H, W = 48, 64


def _room():
    """Two views of one scene: a floor-like plane (blue-green) and a red patch that is a plane tilted ~31 degrees
    about the y axis. The red patch is a hole in view A and observed in view B."""
    v, u = np.mgrid[0:H, 0:W].astype(np.float32)
    color = np.zeros((H, W, 3), np.uint8)
    color[..., 1], color[..., 2] = 120, 200
    depth = np.full((H, W), 1.5, np.float32)
    patch = (slice(12, 36), slice(16, 48))
    color[patch] = (220, 30, 30)
    depth[patch] = 1.5 + 0.01 * (u[patch] - 32)
    a = depth.copy()
    a[patch] = 0
    b = depth.copy()
    b[:, :8] = 0
    return (color, a), (color, b), patch


def _predictor(seed=0):
    torch.manual_seed(seed)
    cfg = ModelConfig(width=4, levels=2, native_width=64)
    return Predictor(build_model(cfg), cfg, precision="fp32")


def _patch_angle(pred, color, patch):
    """Median angle (degrees) to the patch's true normal inside the patch, 4 px in from its edges."""
    inner = tuple(slice(s.start + 4, s.stop - 4) for s in patch)
    n = pred.predict(color)["normals"][inner].reshape(-1, 3)
    true = np.array([0.01 * K.fx, 0.0, -1.0])
    true /= np.linalg.norm(true)
    return float(np.median(np.degrees(np.arccos(np.clip(n @ true, -1, 1)))))


def test_a_surface_missing_in_one_view_is_learnt_from_another():
    (ca, ra), (cb, rb), patch = _room()
    pred = _predictor()
    before = {k: v.clone() for k, v in pred.model.state_dict().items()}
    seq, info = adapt_to_sequence(pred, [(ca, ra, K), (cb, rb, K)], steps=60, batch_size=2, lr=3e-3, seed=0)
    alone, _ = adapt_predictor(pred, ca, ra, K, steps=60, lr=3e-3)  # view A alone has no target on the patch
    assert info.losses[-1] < 0.5 * info.losses[0]
    a_seq, a_alone, a0 = (_patch_angle(p, ca, patch) for p in (seq, alone, pred))
    assert a_seq < 20.0  # from 86 degrees
    assert a_seq < 0.5 * min(a_alone, a0)
    for k, v in pred.model.state_dict().items():  # the input network is untouched
        assert torch.equal(v, before[k]), k


def test_same_seed_same_network_and_bad_input():
    (ca, ra), (cb, rb), _ = _room()
    frames = [(ca, ra, K), (cb, rb, K)]
    p1, _ = adapt_to_sequence(_predictor(), frames, steps=3, batch_size=1, seed=5)
    p2, _ = adapt_to_sequence(_predictor(), frames, steps=3, batch_size=1, seed=5)
    for (k, v), w in zip(p1.model.state_dict().items(), p2.model.state_dict().values()):
        assert torch.equal(v, w), k
    with pytest.raises(InputError, match="at least one frame"):
        adapt_to_sequence(_predictor(), [], steps=1)
    with pytest.raises(InputError, match="every frame"):
        adapt_to_sequence(_predictor(), [frames[0], (ca[:40], ra[:40], K)], steps=1)


class _Recording(list):
    """A list that records which items were read."""

    def __init__(self, *a):
        super().__init__(*a)
        self.read = []

    def __getitem__(self, i):
        self.read.append(i)
        return super().__getitem__(i)


def test_completer_adapts_once_and_completes_with_the_adapted_network():
    from depthfill import Completer
    from depthfill.pipeline import BORDER_BAND_ADAPTED

    (ca, ra), (cb, rb), _ = _room()
    pred = _predictor()
    w0 = next(pred.model.parameters()).detach().clone()
    frames = _Recording([(ca, ra), (cb, rb), (ca, ra)])
    c = Completer(K, predictor=pred, threads=1).adapt_to_sequence(frames, steps=3, max_frames=2)
    assert sorted(frames.read) == [0, 2]  # evenly spaced, the others never read
    assert c.predictor is not pred and torch.equal(next(pred.model.parameters()).detach(), w0)
    assert c.options["border_band"] == BORDER_BAND_ADAPTED
    out = c(ca, ra)
    assert out.depth.shape == (H, W) and np.all(out.depth > 0)
    ref = Completer(K, predictor=c.predictor, threads=1, border_band=BORDER_BAND_ADAPTED)(ca, ra)
    np.testing.assert_array_equal(out.depth, ref.depth)
    with pytest.raises(InputError, match="'ours'"):
        Completer(K, method="smooth").adapt_to_sequence(frames, steps=1)
    empty = np.zeros_like(ra)
    with pytest.raises(InputError, match="observed depth"):
        Completer(K, predictor=pred).adapt_to_sequence([(ca, empty)], steps=1)
    Completer(K, predictor=pred).adapt_to_sequence([(ca, empty), (cb, rb)], steps=1)  # the empty frame left out


def test_a_network_that_agrees_with_the_sequence_is_not_adapted():
    from depthfill import Completer

    (ca, ra), (cb, rb), _ = _room()
    pred = _predictor()
    c = Completer(K, predictor=pred, threads=1).adapt_to_sequence([(ca, ra), (cb, rb)], steps=3, threshold=179.0)
    assert not c.adapted_to_sequence and c.predictor is pred and "border_band" not in c.options
    assert 0 < c.sequence_disagreement < 179
    c = Completer(K, predictor=pred, threads=1, adapt_threshold=0.0).adapt_to_sequence([(ca, ra)], steps=1)
    assert c.adapted_to_sequence and c.predictor is not pred


def test_a_second_sequence_starts_from_the_network_given_not_from_the_first_fit():
    from depthfill import Completer

    (ca, ra), (cb, rb), _ = _room()
    pred = _predictor()
    c = Completer(K, predictor=pred, threads=1).adapt_to_sequence([(ca, ra), (cb, rb)], steps=3, threshold=0)
    first = c.predictor
    assert c.adapted_to_sequence and first is not pred
    # a second sequence the network "knows": nothing fitted, and the first fit is undone (it used to stay,
    # with adapted_to_sequence False and its border band)
    c.adapt_to_sequence([(ca, ra), (cb, rb)], steps=3, threshold=179.0)
    assert not c.adapted_to_sequence and c.predictor is pred and "border_band" not in c.options
    ref = Completer(K, predictor=pred, threads=1).adapt_to_sequence([(ca, ra), (cb, rb)], steps=3, threshold=179.0)
    assert c.sequence_disagreement == ref.sequence_disagreement   # measured on the given network
    # fitted again: from the given network, the same as a fresh Completer's fit
    c.adapt_to_sequence([(ca, ra), (cb, rb)], steps=3, threshold=0)
    fresh = Completer(K, predictor=pred, threads=1).adapt_to_sequence([(ca, ra), (cb, rb)], steps=3, threshold=0)
    for a, b in zip(c.predictor.model.parameters(), fresh.predictor.model.parameters()):
        assert torch.equal(a, b)
    own = Completer(K, predictor=pred, threads=1, border_band=0.07)   # the user's own band is kept
    own.adapt_to_sequence([(ca, ra)], steps=1, threshold=0).adapt_to_sequence([(ca, ra)], steps=1, threshold=179.0)
    assert own.options["border_band"] == 0.07 and own.predictor is pred


def test_an_iterable_of_unknown_length_is_thinned_evenly(monkeypatch):
    import depthfill.model.adapt as adapt_mod
    from depthfill import Completer

    (ca, ra), _, _ = _room()
    seen = []

    def fake(predictor, frames, **kw):  # record which frames reach the fit (their depth carries the index)
        seen.extend(int(round(float(d[0, 20]) * 100)) - 100 for _, d, _ in frames)
        return predictor, None

    monkeypatch.setattr(adapt_mod, "adapt_to_sequence", fake)

    def frames():
        for i in range(50):
            d = ra.copy()
            d[0, 20] = 1.0 + i / 100  # frame i says i
            yield ca, d

    Completer(K, predictor=_predictor(), threads=1).adapt_to_sequence(frames(), steps=1, max_frames=5, threshold=0)
    assert len(seen) == 5 and seen == sorted(seen) and seen[0] == 0 and seen[-1] >= 32


def test_the_cli_default_steps_are_the_library_default():
    from depthfill.cli import build_parser
    from depthfill.core import SEQUENCE_ADAPT_STEPS

    args = build_parser().parse_args(["complete", "--input", "i", "--out", "o", "--adapt-sequence"])
    assert args.adapt_sequence == SEQUENCE_ADAPT_STEPS


def test_the_learning_rate_follows_a_cosine_from_lr_to_lr_final():
    (ca, ra), (cb, rb), _ = _room()
    frames = [(ca, ra, K), (cb, rb, K)]
    _, info = adapt_to_sequence(_predictor(), frames, steps=5, batch_size=1, lr=1e-3, lr_final=1e-4)
    np.testing.assert_allclose(info.lrs, [1e-3, 1e-4 + 0.45e-3 * (1 + np.cos(np.pi / 4)), 5.5e-4,
                                          1e-4 + 0.45e-3 * (1 + np.cos(3 * np.pi / 4)), 1e-4], rtol=1e-9)
    _, info = adapt_to_sequence(_predictor(), frames, steps=3, batch_size=1, lr=3e-4, lr_final=None)
    assert info.lrs == [3e-4] * 3
