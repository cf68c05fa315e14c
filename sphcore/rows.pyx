"""Compiled copies between a particle set's fields and packed rows of bytes (one row per particle,
the fields side by side): what an MPI rank sends and receives when it refreshes copies of its
particles on other ranks. Each field is passed as a C-contiguous (n, bytes per particle) uint8
view; all columns of one call hold the same n particles."""
import numpy as np

from libc.string cimport memcmp, memcpy


cdef inline void copy_bytes(unsigned char* dst, const unsigned char* src, Py_ssize_t w) noexcept nogil:
    """memcpy with the common field widths (a double, a 3-vector of doubles) spelled out, so the
    compiler inlines them."""
    if w == 8:
        memcpy(dst, src, 8)
    elif w == 24:
        memcpy(dst, src, 24)
    elif w == 1:
        dst[0] = src[0]
    else:
        memcpy(dst, src, w)


cdef inline bint same_bytes(const unsigned char* a, const unsigned char* b, Py_ssize_t w) noexcept nogil:
    """memcmp(a, b, w) == 0, with the common field widths (a double, a 3-vector of doubles, a byte)
    compared as 8-byte words, which the compiler inlines."""
    cdef unsigned long long x[3]
    cdef unsigned long long y[3]
    if w == 8:
        memcpy(x, a, 8)
        memcpy(y, b, 8)
        return x[0] == y[0]
    if w == 24:
        memcpy(x, a, 24)
        memcpy(y, b, 24)
        return x[0] == y[0] and x[1] == y[1] and x[2] == y[2]
    if w == 1:
        return a[0] == b[0]
    return memcmp(a, b, w) == 0


cdef Py_ssize_t check_columns(list columns, const long long[::1] idx) except -1:
    """Raise unless the columns hold the same particles and idx indexes them; their total width."""
    cdef Py_ssize_t k, n_part, width = 0
    cdef bint bad = False
    if not columns:
        return 0
    n_part = columns[0].shape[0]
    for c in columns:
        if c.shape[0] != n_part:
            raise ValueError("rows: columns of different lengths")
        width += c.shape[1]
    with nogil:
        for k in range(idx.shape[0]):
            if idx[k] < 0 or idx[k] >= n_part:
                bad = True
    if bad:
        raise IndexError(f"rows: particle index out of range for {n_part} particles")
    return width


cdef check_rows(list columns, const long long[::1] idx, const unsigned char[:, ::1] rows):
    if check_columns(columns, idx) > rows.shape[1] or rows.shape[0] != idx.shape[0]:
        raise ValueError("rows: the rows are narrower than the columns or of the wrong number")


cdef transfer(list columns, const long long[::1] idx, const unsigned char[:, ::1] rows, bint to_rows):
    """Copy particle idx[k] of every column to row k (to_rows) or back, a row at a time (each row
    is written or read once, so the rows stream through the cache)."""
    check_rows(columns, idx, rows)
    cdef Py_ssize_t n_col = len(columns), c, off, w, k, n = idx.shape[0]
    if n == 0 or n_col == 0:
        return
    cdef unsigned char[:, ::1] col
    bases = np.empty(n_col, dtype=np.uintp)          # each column's first byte and width
    widths = np.empty(n_col, dtype=np.intp)
    cdef size_t[::1] base = bases
    cdef Py_ssize_t[::1] width = widths
    for c in range(n_col):
        col = columns[c]                              # C-contiguous: particle k at k * width
        base[c] = <size_t> &col[0, 0] if col.shape[0] > 0 else 0
        width[c] = col.shape[1]
    cdef unsigned char* row
    cdef unsigned char* field
    with nogil:
        for k in range(n):
            row = <unsigned char*> &rows[k, 0]
            off = 0
            for c in range(n_col):
                w = width[c]
                field = <unsigned char*> base[c] + idx[k] * w
                if to_rows:
                    copy_bytes(row + off, field, w)
                else:
                    copy_bytes(field, row + off, w)
                off += w


def pack_rows(list columns, const long long[::1] idx, unsigned char[:, ::1] rows):
    """rows[k] = the bytes of particle idx[k] in every column, side by side."""
    transfer(columns, idx, rows, True)


def unpack_rows(list columns, const long long[::1] idx, const unsigned char[:, ::1] rows):
    """The inverse of pack_rows: particle idx[k] of every column gets its bytes from rows[k]."""
    transfer(columns, idx, rows, False)


def copy_rows(list src, const long long[::1] src_idx, list dst, const long long[::1] dst_idx):
    """dst particle dst_idx[k] gets the bytes of src particle src_idx[k], column by column (the
    two lists hold the same fields in the same order)."""
    cdef unsigned char[:, ::1] a
    cdef unsigned char[:, ::1] b
    cdef Py_ssize_t w, k, n = src_idx.shape[0]
    if len(src) != len(dst) or dst_idx.shape[0] != n:
        raise ValueError("copy_rows: mismatched columns or indices")
    check_columns(src, src_idx)
    check_columns(dst, dst_idx)
    for c, d in zip(src, dst):
        a = c
        b = d
        w = a.shape[1]
        if b.shape[1] != w:
            raise ValueError("copy_rows: a column of a different width")
        with nogil:
            for k in range(n):
                copy_bytes(&b[dst_idx[k], 0], &a[src_idx[k], 0], w)


def changed_columns(list columns, const long long[::1] idx, const unsigned char[:, ::1] rows):
    """Per column, 1 where some particle idx[k] no longer holds the bytes pack_rows wrote to rows[k]
    (the same columns in the same order), else 0: which fields changed since the rows were packed."""
    check_rows(columns, idx, rows)
    cdef Py_ssize_t n_col = len(columns), c, k, w, off = 0, n = idx.shape[0]
    changed_arr = np.zeros(n_col, dtype=np.uint8)
    cdef unsigned char[::1] changed = changed_arr
    cdef unsigned char[:, ::1] col
    for c in range(n_col):
        col = columns[c]
        w = col.shape[1]
        with nogil:
            for k in range(n):
                if not same_bytes(&col[idx[k], 0], &rows[k, off], w):
                    changed[c] = 1
                    break
        off += w
    return changed_arr
