"""Neighbour search against brute force: random points, h varying 30x, periodic and open, 1/2/3D."""
import numpy as np
import pytest

from sphcore.neighbours import Tree, morton_order


def brute_force(x, H, box, periodic, symmetric):
    dx = x[:, None, :] - x[None, :, :]
    for k in range(3):
        if periodic[k]:
            dx[..., k] -= box[k] * np.round(dx[..., k] / box[k])
    r = np.sqrt((dx ** 2).sum(-1))
    reach = np.maximum(H[:, None], H[None, :]) if symmetric else H[:, None]
    hit = r < reach
    np.fill_diagonal(hit, False)
    return [set(np.flatnonzero(row)) for row in hit]


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("symmetric", [False, True])
def test_against_brute_force(dim, periodic, symmetric):
    """Every pair within reach is found and no other: exact set equality with brute force, for
    support radii spread over a factor 30 (as in a Sedov blast) and clustered points."""
    rng = np.random.default_rng(10 * dim + periodic + 2 * symmetric)
    n = {1: 300, 2: 900, 3: 1500}[dim]
    box = np.array([1.0, 0.7, 1.3])
    box[dim:] = 1.0
    x = np.zeros((n, 3))
    x[:, :dim] = rng.random((n, dim)) * box[:dim]
    x[: n // 4, :dim] = 0.02 * rng.random((n // 4, dim)) * box[:dim] + 0.9 * box[:dim] * 0.999  # a clump near the edge
    x[:, :dim] %= box[:dim]
    spacing = (np.prod(box[:dim]) / n) ** (1 / dim)
    H = spacing * np.exp(rng.uniform(np.log(0.3), np.log(9.0), n))   # 30x range
    per = np.array([periodic] * dim + [False] * (3 - dim))
    perm, keys = morton_order(x, box, per, dim)
    x, H = np.ascontiguousarray(x[perm]), np.ascontiguousarray(H[perm])
    tree = Tree(x, H, keys, box, per, leaf_size=8)
    offsets, idx = tree.neighbour_lists(x, H, symmetric)
    expected = brute_force(x, H, box, per, symmetric)
    for i in range(n):
        assert set(idx[offsets[i]:offsets[i + 1]]) == expected[i], f"particle {i}"
    assert len(set(idx[offsets[0]:offsets[1]])) == offsets[1] - offsets[0]   # no duplicates


def test_refit_after_motion_keeps_queries_exact():
    """After particles move (no re-sort), a refit keeps the search exact."""
    rng = np.random.default_rng(3)
    n, box, per = 2000, np.ones(3), np.ones(3, dtype=bool)
    x = rng.random((n, 3))
    H = np.full(n, 0.08)
    perm, keys = morton_order(x, box, per, 3)
    x = np.ascontiguousarray(x[perm])
    tree = Tree(x, H, keys, box, per)
    x += 0.05 * rng.standard_normal((n, 3))
    x %= 1.0
    offsets, idx = tree.neighbour_lists(x, H, False)
    expected = brute_force(x, H, box, per, False)
    assert all(set(idx[offsets[i]:offsets[i + 1]]) == expected[i] for i in range(n))
