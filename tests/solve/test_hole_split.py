"""The hole split made ahead of the solve (depthfill.solve.schur.HoleSplit): the same blocks and the same answer
as the split the solve makes itself, ignored where it does not fit, and used by complete()."""
import numpy as np
import pytest

from depthfill.solve import assemble_system
from depthfill.solve import schur as schur_mod
from depthfill.solve._cholmod import HAVE_CHOLMOD
from depthfill.solve.schur import prepare_hole_split, schur_cg_solve
from depthfill.types import Intrinsics

K = Intrinsics(40.0, 40.0, 15.5, 11.5, 32, 24)


def _frame(seed=0):
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:24, 0:32].astype(np.float32)
    depth = (2.0 + 0.02 * u + 0.01 * v).astype(np.float32)
    raw = depth.copy()
    raw[5:12, 6:15] = 0
    raw[15:20, 20:30] = 0
    raw[rng.random(raw.shape) < 0.05] = 0
    n = np.zeros((24, 32, 3), np.float32)
    n[..., 2] = -1
    n[..., 0] = 0.1 * rng.standard_normal((24, 32))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return raw, n, rng.uniform(0.2, 1.0, (24, 32)).astype(np.float32)


def test_prepared_blocks_equal_the_solves_own_split():
    raw, n, w = _frame()
    S = assemble_system(raw, n, w, K)
    hole = (raw == 0).ravel()
    hs = prepare_hole_split(24, 32, hole)
    assert hs.fits(S.A, hole)
    own = schur_mod._split_blocks(S.A, hole)
    np.testing.assert_array_equal(own[0], hs.hi)
    np.testing.assert_array_equal(own[1], hs.oi)
    for a, b in zip(own[2:], hs.blocks(S.A)):
        assert a.format == b.format and a.shape == b.shape
        np.testing.assert_array_equal(a.toarray(), b.toarray())


@pytest.mark.parametrize("block_solver", ["auto", "superlu"])
def test_prepared_solve_gives_the_same_depth(block_solver):
    raw, n, w = _frame(1)
    S = assemble_system(raw, n, w, K)
    hole = (raw == 0).ravel()
    hs = prepare_hole_split(24, 32, hole)
    kw = dict(x0=raw.ravel(), rtol=1e-10, block_solver=block_solver)
    x0, i0 = schur_cg_solve(S.A, S.b, hole, **kw)
    x1, i1 = schur_cg_solve(S.A, S.b, hole, prepared=hs, **kw)
    assert not i0["prepared"] and i1["prepared"]
    np.testing.assert_allclose(x1, x0, rtol=0, atol=1e-12)
    assert (hs.symbolic is not None) == HAVE_CHOLMOD


def test_a_split_for_other_holes_is_ignored():
    raw, n, w = _frame(2)
    S = assemble_system(raw, n, w, K)
    hole = (raw == 0).ravel()
    other = hole.copy()
    other[0] = ~other[0]
    hs = prepare_hole_split(24, 32, other)
    assert not hs.fits(S.A, hole)
    x0, _ = schur_cg_solve(S.A, S.b, hole, x0=raw.ravel(), rtol=1e-10)
    x1, info = schur_cg_solve(S.A, S.b, hole, x0=raw.ravel(), rtol=1e-10, prepared=hs)
    assert not info["prepared"]
    np.testing.assert_array_equal(x1, x0)


def test_complete_prepares_the_split_beside_the_network(monkeypatch):
    pytest.importorskip("torch")
    from depthfill import complete
    from depthfill.model import ModelConfig, Predictor, build_model

    import torch

    torch.manual_seed(0)
    cfg = ModelConfig(width=4, levels=2, native_width=32)
    pred = Predictor(build_model(cfg), cfg, precision="fp32")
    raw, _, _ = _frame(3)
    color = np.random.default_rng(0).integers(0, 255, (24, 32, 3), dtype=np.uint8)
    used = []
    real = schur_mod.schur_cg_solve

    def spy(*a, **k):
        x, info = real(*a, **k)
        used.append(info["prepared"])
        return x, info

    monkeypatch.setattr("depthfill.solve.backends.schur_cg_solve", spy)
    res = complete(color, raw, K, predictor=pred)
    assert used == [HAVE_CHOLMOD]  # without scikit-sparse nothing is prepared
    assert ("prepare_wait" in res.timings) == HAVE_CHOLMOD
    monkeypatch.setattr("depthfill.core._start_hole_split", lambda *a, **k: None)
    plain = complete(color, raw, K, predictor=pred)
    np.testing.assert_array_equal(res.depth, plain.depth)
