"""Lattice builders: point counts, cell-centre placement, BCC geometry, periodic tiling."""
import numpy as np
import pytest

from sphcore.problems import lattices


def _sorted_rows(x):
    return x[np.lexsort(x.T[::-1])]


def test_cubic_points_at_cell_centres():
    """x_i = lo + (i + 1/2) L/n along each axis (SWIFT's makeIC convention), nothing outside [lo, hi).

    Positions are sums of a few doubles: exact to round-off (1e-15)."""
    x = lattices.cubic([5], [1.0], [2.0])
    assert x.shape == (5, 3)
    np.testing.assert_allclose(x[:, 0], 1.0 + (np.arange(5) + 0.5) / 5, rtol=0, atol=1e-15)
    assert np.all(x[:, 1:] == 0)

    x = lattices.cubic([4, 2, 3], [0, 0, 0], [2.0, 0.5, 0.75])
    assert x.shape == (24, 3)
    for k, (n, side) in enumerate([(4, 2.0), (2, 0.5), (3, 0.75)]):
        np.testing.assert_allclose(np.unique(x[:, k]), (np.arange(n) + 0.5) * side / n, atol=1e-15)
    assert len(np.unique(x, axis=0)) == 24


def test_two_dimensional_lattice_pads_third_axis():
    """A 2D lattice has zero z, as InitialConditions requires for unused axes."""
    x = lattices.cubic([3, 4], [0, 0], [1, 1])
    assert x.shape == (12, 3) and np.all(x[:, 2] == 0)


def _min_image_distances(x, box):
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.round(d / box)
    return np.linalg.norm(d, axis=2)


def test_bcc_geometry_in_periodic_box():
    """A BCC lattice of cell a: every point has 8 nearest neighbours at sqrt(3)/2 a and 6 next ones
    at a (minimum-image distances in the periodic box). Distances agree to round-off (1e-12)."""
    n, a = 4, 0.25
    x = lattices.bcc([n, n, n], [0, 0, 0], [1, 1, 1])
    assert x.shape == (2 * n ** 3, 3)
    assert np.all((x >= 0) & (x < 1))
    r = np.sort(_min_image_distances(x, 1.0), axis=1)[:, 1:15]
    np.testing.assert_allclose(r[:, :8], np.sqrt(3) / 2 * a, rtol=1e-12)
    np.testing.assert_allclose(r[:, 8:14], a, rtol=1e-12)


def test_lattices_tile_periodically():
    """Two adjacent regions each holding n cells continue the lattice of 2n cells on their union:
    the density contrast of a problem can then be built region by region without seams."""
    for build in (lattices.cubic, lattices.bcc):
        whole = build([8, 2], [0, 0], [2, 0.5])
        halves = np.concatenate([build([4, 2], [0, 0], [1, 0.5]), build([4, 2], [1, 0], [2, 0.5])])
        np.testing.assert_allclose(_sorted_rows(whole), _sorted_rows(halves), atol=1e-15)


def test_points_per_side_convention():
    """'n points per side': n^d cubic points, 2 (n/2)^d BCC points."""
    assert len(lattices.lattice("cubic", (6, 6, 6), [0] * 3, [1] * 3)) == 216
    assert len(lattices.lattice("bcc", (32, 32, 32), [0] * 3, [1] * 3)) == 2 * 16 ** 3
    assert len(lattices.lattice("bcc", (64, 32, 32), [0] * 3, [1, .5, .5])) == 2 * 32 * 16 * 16


@pytest.mark.parametrize("args", [
    ("bcc", (5, 5, 5), [0] * 3, [1] * 3),      # odd BCC side
    ("hcp", (4, 4, 4), [0] * 3, [1] * 3),      # unknown layout
    ("cubic", (4, 4), [0] * 3, [1] * 3),       # mismatched axes
    ("cubic", (4,), [1.0], [1.0]),             # empty region
    ("cubic", (4.5,), [0.0], [1.0]),           # non-integer count
])
def test_bad_lattice_requests_raise(args):
    """Mistakes in a generator surface as ValueError, not as a silently wrong lattice."""
    with pytest.raises(ValueError):
        lattices.lattice(*args)
