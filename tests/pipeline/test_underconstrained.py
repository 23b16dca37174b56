"""underconstrained_regions on the holes' graph equals the whole-grid definition (the reference below)."""
import numpy as np

from depthfill.pipeline import underconstrained_regions


def whole_grid_reference(raw_depth, normals, weight, *, threshold=0.05):
    """The definition on the full pixel graph: components of tangent-tied pixels without an observed pixel."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    H, W = raw_depth.shape
    strong = normals[..., 2] < 0
    if weight is not None:
        strong &= weight > threshold
    idx = np.arange(H * W).reshape(H, W)
    rows, cols = [], []
    for a, b, sa, sb in ((idx[:, :-1], idx[:, 1:], strong[:, :-1], strong[:, 1:]),
                         (idx[:-1, :], idx[1:, :], strong[:-1, :], strong[1:, :])):
        m = sa | sb
        rows.append(a[m])
        cols.append(b[m])
    G = sp.coo_matrix((np.ones(sum(r.size for r in rows), np.int8), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(H * W, H * W))
    _, label = connected_components(G, directed=False)
    anchored = np.zeros(label.max() + 1, bool)
    anchored[label[(raw_depth > 0).ravel()]] = True
    return (~anchored[label]).reshape(H, W) & (raw_depth == 0)


def test_holes_graph_equals_whole_grid_definition():
    rng = np.random.default_rng(7)
    for t in range(200):
        H, W = (int(v) for v in rng.integers(2, 24, 2))
        raw = np.where(rng.random((H, W)) < rng.random(), 0.0, 1.0 + rng.random((H, W)))
        if t % 9 == 0:
            raw[:] = 0.0
        normals = np.zeros((H, W, 3))
        normals[..., 2] = np.where(rng.random((H, W)) < 0.5, -1.0, 0.5)
        weight = rng.random((H, W)) if t % 2 else None
        np.testing.assert_array_equal(underconstrained_regions(raw, normals, weight),
                                      whole_grid_reference(raw, normals, weight), err_msg=f"case {t}")
