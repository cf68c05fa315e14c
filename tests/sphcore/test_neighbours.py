"""Neighbour search against brute force: random points, h varying 30x, periodic and open, 1/2/3D."""
from pathlib import Path

import numpy as np
import pytest

from sphcore.neighbours import Tree, curve_order, morton_order

SOD_3D = Path(__file__).resolve().parents[2] / "configs" / "sod_shock_3d.yml"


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


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("symmetric", [False, True])
def test_lists_in_array_order_whatever_the_tree(periodic, symmetric):
    """Each particle's neighbours come in increasing index order, the same sequence for any leaf and
    group size (the loops' sums must not depend on the tree: MPI reproduces them bit for bit).
    A small periodic box makes some candidate leaves need the per-pair minimum image."""
    rng = np.random.default_rng(7 + periodic + 2 * symmetric)
    n, box = 1200, np.array([1.0, 0.4, 0.6])
    per = np.array([periodic] * 3)
    x = rng.random((n, 3)) * box
    H = 0.05 * np.exp(rng.uniform(np.log(0.5), np.log(4.0), n))
    perm, keys = morton_order(x, box, per, 3)
    x, H = np.ascontiguousarray(x[perm]), np.ascontiguousarray(H[perm])
    lists = []
    for leaf, group in ((8, 32), (1, 1), (4, 16), (16, 256)):
        offsets, idx = Tree(x, H, keys, box, per, leaf_size=leaf, group_size=group).neighbour_lists(x, H, symmetric)
        for i in range(0, n, 7):
            assert np.all(np.diff(idx[offsets[i]:offsets[i + 1]]) > 0)
        lists.append((offsets, idx))
    for offsets, idx in lists[1:]:
        np.testing.assert_array_equal(offsets, lists[0][0])
        np.testing.assert_array_equal(idx, lists[0][1])


@pytest.mark.parametrize("scheme", ["traditional", "sphenix", "anarchy-pe"])
def test_hydro_results_do_not_depend_on_the_tree(tmp_path, monkeypatch, scheme):
    """Density, gradient and force results of a few 3D Sod steps are bit-identical for other
    leaf and group sizes."""
    from sphcore.config import load_scene
    from sphcore.problems import get_problem
    from sphcore.scheme import get_scheme
    import sphcore.domain as domain
    import sphcore.simulation as simulation

    default_tree = domain.Tree
    results = []
    for leaf, group in ((8, 32), (3, 9), (16, 128)):
        monkeypatch.setattr(domain, "Tree", lambda *a, leaf=leaf, group=group: default_tree(
            *a, leaf_size=leaf, group_size=group))
        scene = load_scene(str(SOD_3D), ["InitialConditions:resolution=20"], scheme,
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = simulation.Simulation(scene, tmp_path / f"{leaf}_{group}", overwrite=True, progress=False)
        sim.initialise()
        for _ in range(3):
            sim.advance()
        assert (sim.tree.leaf_size, sim.tree.group_size) == (leaf, group)
        results.append({k: sim.particles[k].copy() for k in sim.particles.field_names()})
    for other in results[1:]:
        for k, v in results[0].items():
            np.testing.assert_array_equal(other[k], v, err_msg=k)


@pytest.mark.parametrize("scheme", ["sphenix", "anarchy-pe"])
def test_gradient_reuses_density_lists_only_while_valid(tmp_path, scheme):
    """The gradient loop takes the density loop's gather lists where they hold (same positions and
    h) and searches the tree for the other particles: the results are bit-identical either way."""
    from sphcore.config import load_scene
    from sphcore.problems import get_problem
    from sphcore.scheme import get_scheme
    from sphcore.simulation import Simulation

    def run(name, prepare):
        scene = load_scene(str(SOD_3D), ["InitialConditions:resolution=20"], scheme,
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = Simulation(scene, tmp_path / name, overwrite=True, progress=False)
        sim.initialise()
        everyone = sim.all_active
        sim.hydro.density(sim.tree, everyone)
        prepare(sim)
        sim.hydro.gradient(sim.tree, everyone)
        return {k: sim.particles[k].copy() for k in sim.particles.field_names()}

    def drop(sim):
        sim.hydro._mod.drop_density_lists(sim.hydro._state)

    def half(sim):
        sim.hydro.density(sim.tree, np.arange(0, sim.particles.n, 2, dtype=np.int32))

    def moved(sim):
        sim.particles.x[10, 0] = (sim.particles.x[10, 0] + 0.01) % sim.particles.box_size[0]

    cases = {  # (lists where they hold, tree search everywhere)
        "all lists": (lambda sim: None, drop),
        "lists for half": (half, lambda sim: (half(sim), drop(sim))),
        "positions changed since": (moved, lambda sim: (moved(sim), drop(sim))),
    }
    for name, (with_lists, searched) in cases.items():
        a, b = run(name + " a", with_lists), run(name + " b", searched)
        for k, v in a.items():
            np.testing.assert_array_equal(v, b[k], err_msg=f"{name}: {k}")


@pytest.mark.parametrize("scheme", ["sphenix", "anarchy-pe"])
def test_gradient_in_parts_then_prepare_force_equals_one_call(tmp_path, scheme):
    """gradient(..., prepare=False) on two interleaved halves of the particles, then prepare_force
    on all (how an MPI rank sums its interior particles while the refresh travels), gives the
    one-call results bit for bit. For SPHENIX, whose gradient sums read the neighbours' viscosity
    alpha that prepare_force updates, running prepare_force inside the first part would not."""
    from sphcore.config import load_scene
    from sphcore.problems import get_problem
    from sphcore.scheme import get_scheme
    from sphcore.simulation import Simulation

    def run(name, gradient):
        scene = load_scene(str(SOD_3D), ["InitialConditions:resolution=20"], scheme,
                           scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = Simulation(scene, tmp_path / name, overwrite=True, progress=False)
        sim.initialise()
        sim.advance()                          # switches that have moved off their start values
        everyone = sim.all_active
        sim.hydro.density(sim.tree, everyone)
        gradient(sim, everyone)
        return {k: sim.particles[k].copy() for k in sim.particles.field_names()}

    def parts(sim, everyone, prepare_each):
        for part in (np.ascontiguousarray(everyone[0::2]), np.ascontiguousarray(everyone[1::2])):
            sim.hydro.gradient(sim.tree, part, prepare=prepare_each)
        if not prepare_each:
            sim.hydro.prepare_force(everyone)

    whole = run("whole", lambda sim, a: sim.hydro.gradient(sim.tree, a))
    split = run("split", lambda sim, a: parts(sim, a, False))
    for k, v in whole.items():
        np.testing.assert_array_equal(split[k], v, err_msg=k)
    if scheme == "sphenix":
        early = run("early", lambda sim, a: parts(sim, a, True))
        assert not np.array_equal(early["alpha_V_maxngb"], whole["alpha_V_maxngb"])


def _random_tree(seed, n=1200, periodic=True):
    rng = np.random.default_rng(seed)
    box = np.array([1.0, 0.8, 1.2])
    x = rng.random((n, 3)) * box
    H = 0.03 * np.exp(rng.uniform(np.log(0.5), np.log(5.0), n))
    per = np.array([periodic] * 3)
    perm, keys = morton_order(x, box, per, 3)
    x, H = np.ascontiguousarray(x[perm]), np.ascontiguousarray(H[perm])
    return Tree(x, H, keys, box, per, leaf_size=8), x, H, box, per


def _separation(a, b, box, per):
    d = a[:, None, :] - b[None, :, :]
    for k in range(3):
        if per[k]:
            d[..., k] -= box[k] * np.round(d[..., k] / box[k])
    return np.sqrt((d ** 2).sum(-1))


@pytest.mark.parametrize("periodic", [True, False])
def test_limiter_marks_against_brute_force(periodic):
    """Grouped marker walks give, for every target in the chosen range, the smallest bin of the
    markers within their H with bin + 2 < the target's bin."""
    from sphcore.neighbours import limiter_marks

    tree, x, H, box, per = _random_tree(3 + periodic, periodic=periodic)
    rng = np.random.default_rng(7)
    bins = rng.integers(20, 30, len(x)).astype(np.int8)
    markers = rng.choice(len(x), 300, replace=False)
    marker_bins = (bins[markers] - rng.integers(0, 4, markers.size)).astype(np.int8)
    t0, t1 = 200, 900
    marks = limiter_marks(tree, x, H, bins, markers, marker_bins, target_start=t0, target_stop=t1)
    r = _separation(x[markers], x, box, per)
    can = (r < H[markers][:, None]) & (bins[None, :] > marker_bins[:, None] + 2)
    expected = np.where(can, marker_bins[:, None], 127).min(axis=0).astype(np.int8)
    expected[:t0] = expected[t1:] = 127
    np.testing.assert_array_equal(marks, expected)
    assert (marks < 127).sum() > 50                      # the case is not trivial


def test_points_near_boxes_against_brute_force():
    """A particle is selected iff it lies within max(box reach, margin H + allowance) of a box."""
    from sphcore.neighbours import tree_points_near_boxes

    tree, x, H, box, per = _random_tree(11)
    rng = np.random.default_rng(5)
    lo = rng.random((40, 3)) * box * 0.9
    hi = lo + rng.random((40, 3)) * 0.1
    R = rng.uniform(0.0, 0.05, 40)
    margin, allowance = 1.25, 0.01
    got = tree_points_near_boxes(tree, x, H, margin, allowance, lo, hi, R).astype(bool)
    gap = np.maximum(0.0, np.maximum(lo[None] - x[:, None], x[:, None] - hi[None]))
    wrap = np.minimum(np.abs(lo[None] + box - x[:, None]), np.abs(x[:, None] - hi[None] + box))
    gap = np.where(gap > 0, np.minimum(gap, wrap), 0.0)
    d = np.sqrt((gap ** 2).sum(-1))
    expected = (d < np.maximum(R[None, :], margin * H[:, None] + allowance)).any(axis=1)
    np.testing.assert_array_equal(got, expected)
    assert 0 < got.sum() < len(x)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_morton_keys_interleave_the_cell_bits(dim):
    """Bit b of the cell on axis k is bit dim * b + k of the key; positions clip to the grid."""
    from sphcore.neighbours import morton_keys

    rng = np.random.default_rng(dim)
    x = np.zeros((5000, 3))
    x[:, :dim] = rng.uniform(-0.1, 1.1, (5000, dim))
    x[0, :dim], x[1, :dim] = 0.0, 1.0
    keys = morton_keys(x, np.zeros(3), np.ones(3), dim)
    cells = 1 << 21
    expected = np.zeros(len(x), dtype=np.uint64)
    for k in range(dim):
        c = np.clip((x[:, k] * cells).astype(np.int64), 0, cells - 1).astype(np.uint64)
        for b in range(21):
            expected |= ((c >> np.uint64(b)) & np.uint64(1)) << np.uint64(dim * b + k)
    np.testing.assert_array_equal(keys, expected)


@pytest.mark.parametrize("ties", [False, True])
def test_curve_order_sorts_by_key_then_id(ties):
    """The permutation is (key, id) order whatever the storage order, with and without equal keys
    (the fast path must fall back to the ids when keys repeat)."""
    rng = np.random.default_rng(3 + ties)
    n = 5000
    keys = rng.integers(0, 2**62, n, dtype=np.uint64)
    if ties:
        keys[rng.integers(0, n, 200)] = keys[0]      # 200 particles share one key
    else:
        keys = np.unique(keys)
        rng.shuffle(keys)
    ids = rng.permutation(keys.size).astype(np.int64)
    order = curve_order(keys, ids)
    assert np.array_equal(order, np.lexsort((ids, keys)))
    nearly = order.copy()
    swap = 2 * rng.choice(keys.size // 2 - 1, 50, replace=False)      # disjoint neighbour pairs
    nearly[swap], nearly[swap + 1] = order[swap + 1], order[swap]    # almost sorted input
    again = curve_order(keys[nearly], ids[nearly])
    assert np.array_equal(nearly[again], order)
