"""Packed particle rows (sphcore.rows) and particle-set views: what MPI refreshes rely on."""
import numpy as np
import pytest

from sphcore.fields import FieldSpec
from sphcore.particles import ParticleSet
from sphcore.rows import changed_columns, copy_rows, pack_rows, unpack_rows


def _set(n, seed):
    p = ParticleSet(n, 3, 1.0, True, [FieldSpec("flag", "u1"), FieldSpec("tag", "i4")])
    rng = np.random.default_rng(seed)
    for name in p.field_names():
        p[name] = rng.integers(0, 100, p[name].shape).astype(p[name].dtype)
    return p


def _columns(p):
    return [p[name].view(np.uint8).reshape(p.n, -1) for name in sorted(p.field_names())]


def test_pack_then_unpack_moves_exactly_the_chosen_particles():
    a, b = _set(50, 1), _set(30, 2)
    before = {name: b[name].copy() for name in b.field_names()}
    src = np.array([3, 0, 49, 7], dtype=np.int64)
    dst = np.array([29, 1, 5, 0], dtype=np.int64)
    width = sum(c.shape[1] for c in _columns(a))
    rows = np.empty((len(src), width + 8), dtype=np.uint8)    # room for an extra column
    pack_rows(_columns(a), src, rows)
    unpack_rows(_columns(b), dst, rows)
    for name in a.field_names():
        np.testing.assert_array_equal(b[name][dst], a[name][src])
        untouched = np.setdiff1d(np.arange(b.n), dst)
        np.testing.assert_array_equal(b[name][untouched], before[name][untouched])


def test_copy_rows_and_bad_input():
    a, b = _set(20, 3), _set(20, 4)
    copy_rows(_columns(a), np.array([1, 2], dtype=np.int64), _columns(b), np.array([5, 6], dtype=np.int64))
    np.testing.assert_array_equal(b.x[[5, 6]], a.x[[1, 2]])
    with pytest.raises(IndexError):
        copy_rows(_columns(a), np.array([20], dtype=np.int64), _columns(b), np.array([0], dtype=np.int64))
    with pytest.raises(ValueError):
        pack_rows(_columns(a), np.array([0, 1], dtype=np.int64), np.empty((2, 3), dtype=np.uint8))


def test_view_shares_memory_with_its_set():
    p = _set(10, 5)
    v = p.view(4, 8)
    assert v.n == 4 and sorted(v.field_names()) == sorted(p.field_names())
    v.u[:] = -1.0
    v["x"] = 0.5
    assert np.all(p.u[4:8] == -1.0) and np.all(p.x[4:8] == 0.5) and np.all(p.u[:4] != -1.0)



def test_a_strided_column_is_refused():
    """Columns must be C-contiguous (particle k's bytes at k * width): a field viewed out of a wider
    record would be read from the wrong places, so it is refused."""
    rec = np.arange(40, dtype=np.float64).reshape(20, 2)       # two doubles per particle
    strided = np.lib.stride_tricks.as_strided(rec.view(np.uint8), shape=(20, 8), strides=(16, 1))
    with pytest.raises(ValueError, match="contiguous"):
        pack_rows([strided], np.array([0], dtype=np.int64), np.empty((1, 8), dtype=np.uint8))


def test_changed_columns_flags_exactly_the_fields_that_changed():
    p = _set(30, 6)
    idx = np.array([2, 9, 17], dtype=np.int64)
    columns = _columns(p)
    rows = np.empty((3, sum(c.shape[1] for c in columns) + 8), dtype=np.uint8)
    pack_rows(columns, idx, rows)
    names = sorted(p.field_names())
    assert not changed_columns(columns, idx, rows).any()
    p.u[17] += 1.0                    # a packed particle changes
    p.rho[0] += 1.0                   # a particle that was not packed changes: not reported
    p.x[9, 2] = -p.x[9, 2] - 1.0
    changed = changed_columns(columns, idx, rows)
    assert [n for n, c in zip(names, changed) if c] == ["u", "x"]
    p.flag[2] ^= 1                    # the other widths: a byte, and 4 bytes (compared by memcmp)
    p.tag[9] += 1
    changed = changed_columns(columns, idx, rows)
    assert [n for n, c in zip(names, changed) if c] == ["flag", "tag", "u", "x"]
