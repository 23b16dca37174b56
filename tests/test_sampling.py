"""depthfill._sampling.evenly_spaced: the frames a sequence cap keeps."""
import numpy as np

from depthfill._sampling import evenly_spaced


def test_evenly_spaced_exact():
    assert evenly_spaced(10, 4).tolist() == [0, 3, 6, 9]
    assert evenly_spaced(5, 3).tolist() == [0, 2, 4]
    assert evenly_spaced(3, 1).tolist() == [0]


def test_evenly_spaced_keeps_all_when_k_covers_n():
    assert evenly_spaced(4, None).tolist() == [0, 1, 2, 3]
    assert evenly_spaced(4, 4).tolist() == [0, 1, 2, 3]
    assert evenly_spaced(4, 99).tolist() == [0, 1, 2, 3]
    assert evenly_spaced(0, 3).size == 0
    assert evenly_spaced(5, 0).size == 0


def test_evenly_spaced_never_collides():
    for n in range(1, 60):
        for k in range(1, n + 1):
            idx = evenly_spaced(n, k)
            assert idx.size == k and idx[0] == 0 and idx[-1] == (n - 1 if k > 1 else 0)
            assert np.all(np.diff(idx) > 0)
