"""Tree construction, refitting and neighbour queries (compiled; see neighbours.pxd)."""
from libc.stdlib cimport free, malloc, realloc
from libc.math cimport sqrt
from sphcore.kernels cimport dmax as fmax, dmin as fmin
from cython.parallel cimport parallel, prange

import numpy as np

cdef int MORTON_BITS = 21


cdef int buffer_init(IntBuffer* b, int capacity) noexcept nogil:
    b.data = <int*> malloc(capacity * sizeof(int))
    b.size = 0
    b.capacity = capacity
    return 0 if b.data != NULL else -1


cdef void buffer_free(IntBuffer* b) noexcept nogil:
    free(b.data)
    b.data = NULL
    b.size = 0
    b.capacity = 0


cdef inline int buffer_push(IntBuffer* b, int value) noexcept nogil:
    cdef int* grown
    if b.size == b.capacity:
        grown = <int*> realloc(b.data, 2 * (b.size + 16) * sizeof(int))
        if grown == NULL:
            return -1
        b.data = grown
        b.capacity = 2 * (b.size + 16)
    b.data[b.size] = value
    b.size += 1
    return 0


cdef inline double box_distance2(const TreeData* t, const double* alo, const double* ahi,
                                 const TreeNode* node) noexcept nogil:
    """Squared distance between two axis-aligned boxes (minimum image on periodic axes)."""
    cdef double d2 = 0.0, gap, g, L
    cdef int k
    for k in range(3):
        gap = fmax(0.0, fmax(node.lo[k] - ahi[k], alo[k] - node.hi[k]))
        if t.periodic[k] and gap > 0.0:
            L = t.box[k]
            g = fmax(0.0, fmax(node.lo[k] + L - ahi[k], alo[k] - node.hi[k] - L))
            gap = fmin(gap, g)
            g = fmax(0.0, fmax(node.lo[k] - L - ahi[k], alo[k] - node.hi[k] + L))
            gap = fmin(gap, g)
        d2 += gap * gap
    return d2


cdef int collect_candidates(const TreeData* t, const double* lo, const double* hi, double reach,
                            bint symmetric, IntBuffer* out) noexcept nogil:
    """Fill `out` with the node index of every leaf whose box lies within `reach` of the box
    [lo, hi] (within max(reach, leaf H_max) when `symmetric`). Returns -1 on allocation failure."""
    cdef int stack[128]
    cdef int top = 0, ni
    cdef double r
    cdef const TreeNode* node
    out.size = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        ni = stack[top]
        node = &t.nodes[ni]
        r = fmax(reach, node.hmax) if symmetric else reach
        if box_distance2(t, lo, hi, node) >= r * r:
            continue
        if node.left < 0:
            if buffer_push(out, ni) != 0:
                return -1
        else:
            stack[top] = node.right
            stack[top + 1] = node.left
            top += 2
    return 0


def morton_frame(double[:, ::1] x, box_size, periodic, int dim):
    """Origin and extent (3,) of the Morton grid: the box on periodic axes, the particles' range on
    open ones (an MPI run passes the global range instead, see `morton_keys`)."""
    lo = np.zeros(3)
    span = np.ones(3)
    xa = np.asarray(x)
    for k in range(dim):
        if periodic[k]:
            lo[k], span[k] = 0.0, box_size[k]
        elif len(xa):
            lo[k] = xa[:, k].min()
            span[k] = max(xa[:, k].max() - lo[k], 1e-300)
    return lo, span


def morton_keys(double[:, ::1] x, lo, span, int dim):
    """Morton (Z-order) keys, MORTON_BITS bits per axis, of positions in the frame (lo, span)."""
    xa = np.asarray(x)
    cells = 1 << MORTON_BITS
    keys = np.zeros(len(xa), dtype=np.uint64)
    for k in range(dim):
        c = np.clip(((xa[:, k] - lo[k]) / span[k] * cells).astype(np.int64), 0, cells - 1).astype(np.uint64)
        part = np.zeros_like(keys)
        for b in range(MORTON_BITS):
            part |= ((c >> np.uint64(b)) & np.uint64(1)) << np.uint64(dim * b + k)
        keys |= part
    return keys


def curve_order(keys, ids):
    """Permutation sorting by Morton key, equal keys by particle id: the order depends only on the
    particles, never on how they were stored, so every MPI decomposition sees the same order."""
    return np.lexsort((ids, keys))


def morton_order(double[:, ::1] x, box_size, periodic, int dim, ids=None):
    """Permutation sorting positions along a Morton (Z-order) curve (ties by `ids` when given,
    else by index), and the sorted keys."""
    lo, span = morton_frame(x, box_size, periodic, dim)
    keys = morton_keys(x, lo, span, dim)
    perm = curve_order(keys, np.arange(len(keys)) if ids is None else ids)
    return perm, keys[perm]


cdef int _highest_bit(unsigned long long v) noexcept nogil:
    cdef int b = -1
    while v:
        v >>= 1
        b += 1
    return b


cdef class Tree:
    """Binary tree over particles already in Morton order (see `morton_order`).

    Nodes split a contiguous range at the highest Morton bit in which its first and last keys differ
    (octree-like cells), or at the middle for identical keys; leaves hold at most `leaf_size` particles.
    Loops walk the tree once per *group* (the largest nodes with at most `group_size` particles) and
    test each particle of the group against the candidate leaves' boxes.
    Build once after sorting; `refit` after positions or H change (boxes and H_max bottom-up).
    """

    def __init__(self, double[:, ::1] x, double[::1] H, keys, box_size, periodic, int leaf_size=8,
                 int group_size=32):
        cdef unsigned long long[::1] kv = np.ascontiguousarray(keys, dtype=np.uint64)
        cdef int n = x.shape[0]
        self.leaf_size = leaf_size
        self.group_size = max(group_size, leaf_size)
        max_nodes = max(1, 2 * n)
        self._nodes_buf = np.zeros(max_nodes * sizeof(TreeNode), dtype=np.uint8)
        self._leaf_of_buf = np.zeros(n, dtype=np.int32)
        cdef unsigned char[::1] nb = self._nodes_buf
        cdef int[::1] lof = self._leaf_of_buf
        self.data.nodes = <TreeNode*> &nb[0]
        self.data.leaf_of = &lof[0] if n > 0 else NULL
        self.data.n = n
        for k in range(3):
            self.data.box[k] = box_size[k]
            self.data.half_box[k] = 0.5 * box_size[k]
            self.data.periodic[k] = 1 if periodic[k] else 0
        # iterative pre-order build, left child first: children follow their parent, and leaves
        # and groups come out in curve order
        self._leaves_buf = np.zeros(max(1, n), dtype=np.int32)
        self._groups_buf = np.zeros(max(1, n), dtype=np.int32)
        self._group_of_buf = np.zeros(n, dtype=np.int32)
        stack_buf = np.zeros((256, 4), dtype=np.int32)     # (start, end, parent, side | grouped << 1)
        cdef int[::1] lv = self._leaves_buf
        cdef int[::1] gv = self._groups_buf
        cdef int[::1] gof = self._group_of_buf
        cdef int[:, ::1] st = stack_buf
        cdef int n_nodes = 0, n_leaves = 0, n_groups = 0, top = 1, s, e, ni, mid, bit, lo_i, hi_i, m
        cdef int parent, flags, li, ls = leaf_size, gs = self.group_size
        cdef bint grouped, overflow = False
        cdef unsigned long long mask
        cdef TreeNode* node
        st[0, 0], st[0, 1], st[0, 2], st[0, 3] = 0, n, -1, 0
        with nogil:
            while top > 0:
                top -= 1
                s, e, parent, flags = st[top, 0], st[top, 1], st[top, 2], st[top, 3]
                grouped = flags >> 1
                ni = n_nodes
                n_nodes += 1
                node = &self.data.nodes[ni]
                node.start = s
                node.count = e - s
                node.left = -1
                node.right = -1
                if parent >= 0:
                    if flags & 1 == 0:
                        self.data.nodes[parent].left = ni
                    else:
                        self.data.nodes[parent].right = ni
                if not grouped and e - s <= gs:
                    gv[n_groups] = ni
                    n_groups += 1
                    grouped = True
                if e - s <= ls:
                    lv[n_leaves] = ni
                    n_leaves += 1
                    continue
                if kv[s] == kv[e - 1]:
                    mid = (s + e) // 2
                else:
                    bit = _highest_bit(kv[s] ^ kv[e - 1])
                    mask = (<unsigned long long> 1) << bit
                    lo_i, hi_i = s, e - 1          # first index with the bit set, by bisection
                    while lo_i < hi_i:
                        m = (lo_i + hi_i) // 2
                        if kv[m] & mask:
                            hi_i = m
                        else:
                            lo_i = m + 1
                    mid = lo_i
                if top + 2 > 256:
                    overflow = True
                    break
                st[top, 0], st[top, 1], st[top, 2], st[top, 3] = mid, e, ni, 1 | (grouped << 1)
                st[top + 1, 0], st[top + 1, 1], st[top + 1, 2], st[top + 1, 3] = s, mid, ni, grouped << 1
                top += 2
            if not overflow:
                for li in range(n_leaves):
                    node = &self.data.nodes[lv[li]]
                    for m in range(node.start, node.start + node.count):
                        lof[m] = li
                for li in range(n_groups):
                    node = &self.data.nodes[gv[li]]
                    for m in range(node.start, node.start + node.count):
                        gof[m] = li
        if overflow:
            raise RuntimeError("tree deeper than 128 levels: are the particles sorted by Morton key?")
        self.data.n_nodes = n_nodes
        self.data.leaves = &lv[0]
        self.data.n_leaves = n_leaves
        self.data.groups = &gv[0]
        self.data.n_groups = n_groups
        self.data.group_of = &gof[0] if n > 0 else NULL
        self.refit(x, H)

    cpdef refit(self, double[:, ::1] x, double[::1] H):
        """Recompute every node's bounding box and H_max from the current positions and H."""
        cdef int ni, i, k, li
        cdef TreeNode* node
        cdef TreeNode* a
        cdef TreeNode* b
        if x.shape[0] != self.data.n:
            raise ValueError("refit with a different number of particles: rebuild the tree")
        with nogil:
            for li in prange(self.data.n_leaves, schedule="static"):
                node = &self.data.nodes[self.data.leaves[li]]
                for k in range(3):
                    node.lo[k] = x[node.start, k]
                    node.hi[k] = x[node.start, k]
                node.hmax = H[node.start]
                for i in range(node.start + 1, node.start + node.count):
                    for k in range(3):
                        node.lo[k] = fmin(node.lo[k], x[i, k])
                        node.hi[k] = fmax(node.hi[k], x[i, k])
                    node.hmax = fmax(node.hmax, H[i])
            for ni in range(self.data.n_nodes - 1, -1, -1):
                node = &self.data.nodes[ni]
                if node.left >= 0:
                    a = &self.data.nodes[node.left]
                    b = &self.data.nodes[node.right]
                    for k in range(3):
                        node.lo[k] = fmin(a.lo[k], b.lo[k])
                        node.hi[k] = fmax(a.hi[k], b.hi[k])
                    node.hmax = fmax(a.hmax, b.hmax)

    @property
    def n_leaves(self):
        return self.data.n_leaves

    @property
    def n_groups(self):
        return self.data.n_groups

    @property
    def n_nodes(self):
        return self.data.n_nodes

    def neighbour_lists(self, double[:, ::1] x, double[::1] H, bint symmetric=False):
        """All pairs within reach, as CSR arrays (offsets (n+1,), indices): j != i with
        r_ij < H_i (gather) or r_ij < max(H_i, H_j) (symmetric). For tests and benchmarks; the
        hydro loops query the tree directly inside their compiled loops."""
        cdef int n = self.data.n
        cdef const TreeData* t = &self.data
        counts = np.zeros(n + 1, dtype=np.int64)
        cdef long long[::1] cnt = counts
        cdef int li
        self.refit(x, H)
        with nogil:
            for li in prange(self.data.n_groups, schedule="dynamic"):
                _group_pairs(t, li, x, H, symmetric, &cnt[0], NULL, NULL)
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts[:n], out=offsets[1:])
        indices = np.empty(offsets[n], dtype=np.int32)
        cdef long long[::1] off = offsets
        cdef int[::1] idx = indices
        if offsets[n] > 0:
            with nogil:
                for li in prange(self.data.n_groups, schedule="dynamic"):
                    _group_pairs(t, li, x, H, symmetric, NULL, &off[0], &idx[0])
        return offsets, indices



cdef void _group_pairs(const TreeData* t, int li, double[:, ::1] x, double[::1] H, bint symmetric,
                       long long* counts, const long long* offsets, int* indices) noexcept nogil:
    """Count (counts != NULL) or list the pairs of one group's particles."""
    cdef const TreeNode* leaf = &t.nodes[t.groups[li]]
    cdef const TreeNode* other
    cdef IntBuffer buf
    cdef int i, j, c, k
    cdef long long pos
    cdef double dx, r2, reach = 0.0, Hij, reach_i
    for i in range(leaf.start, leaf.start + leaf.count):
        reach = fmax(reach, H[i])
    if buffer_init(&buf, 256) != 0:
        return
    collect_candidates(t, leaf.lo, leaf.hi, reach, symmetric, &buf)
    for i in range(leaf.start, leaf.start + leaf.count):
        pos = offsets[i] if offsets != NULL else 0
        for c in range(buf.size):
            other = &t.nodes[buf.data[c]]
            reach_i = fmax(H[i], other.hmax) if symmetric else H[i]
            if point_box_distance2(t, &x[i, 0], other) >= reach_i * reach_i:
                continue
            for j in range(other.start, other.start + other.count):
                if j == i:
                    continue
                r2 = 0.0
                for k in range(3):
                    dx = nearest_image(x[i, k] - x[j, k], t.box[k], t.half_box[k], t.periodic[k])
                    r2 = r2 + dx * dx
                Hij = fmax(H[i], H[j]) if symmetric else H[i]
                if r2 < Hij * Hij:
                    if counts != NULL:
                        counts[i] += 1
                    else:
                        indices[pos] = j
                        pos += 1
    buffer_free(&buf)


def limiter_marks(Tree tree, double[:, ::1] x, signed char[::1] bins, double[:, ::1] marker_x,
                  double[::1] marker_H, signed char[::1] marker_bins, int max_delta=2):
    """Time-step limiter wake-up marks (time_integration.md section 4.1).

    Each marker i (a particle beginning a step now, with its new bin; it may live in another
    process) marks every tree particle j with r_ij < H_i and bins[j] > bin_i + max_delta with
    min(bin_i). A marker never marks itself (its own bin fails the test), so markers may be tree
    particles. Returns an int8 array over the tree particles: the smallest marking bin, or 127
    where unmarked. Serial; its cost is proportional to the number of markers.
    """
    cdef int n = tree.data.n
    marks_arr = np.full(n, 127, dtype=np.int8)
    cdef signed char[::1] marks = marks_arr
    cdef const TreeData* t = &tree.data
    cdef const TreeNode* other
    cdef IntBuffer buf
    cdef int kk, j, c, k, b
    cdef double dx, r2, H
    if marker_x.shape[0] == 0 or n == 0:
        return marks_arr
    if buffer_init(&buf, 256) != 0:
        raise MemoryError("limiter: out of memory")
    with nogil:
        for kk in range(marker_x.shape[0]):
            H = marker_H[kk]
            b = marker_bins[kk]
            collect_candidates(t, &marker_x[kk, 0], &marker_x[kk, 0], H, False, &buf)
            for c in range(buf.size):
                other = &t.nodes[buf.data[c]]
                for j in range(other.start, other.start + other.count):
                    if bins[j] <= b + max_delta:
                        continue
                    r2 = 0.0
                    for k in range(3):
                        dx = nearest_image(marker_x[kk, k] - x[j, k], t.box[k], t.half_box[k], t.periodic[k])
                        r2 = r2 + dx * dx
                    if r2 < H * H and b < marks[j]:
                        marks[j] = b
    buffer_free(&buf)
    return marks_arr


cdef inline double _point_box_d2(const double* x, const double* lo, const double* hi,
                                 const double* box, const int* periodic) noexcept nogil:
    """Squared minimum-image distance from point x to the box [lo, hi] (all inside [0, L))."""
    cdef double d2 = 0.0, g
    cdef int k
    for k in range(3):
        g = fmax(lo[k] - x[k], x[k] - hi[k])
        if g > 0.0:
            if periodic[k]:
                g = fmin(g, fmin(lo[k] + box[k] - x[k], x[k] - hi[k] + box[k]))
            d2 += g * g
    return d2


def points_near_boxes(double[:, ::1] x, double[::1] reach, double[:, ::1] lo, double[:, ::1] hi,
                      double[::1] box_reach, box_size, periodic):
    """For each point j: is it within max(box_reach[b], reach[j]) of some box b = [lo[b], hi[b]]?
    (minimum image on periodic axes). Selects the particles one MPI rank sends another as halo:
    boxes are the receiver's, reach the sender's particle supports. Returns a uint8 mask."""
    cdef int n = x.shape[0], nb = lo.shape[0], j, b, k
    mask_arr = np.zeros(n, dtype=np.uint8)
    if n == 0 or nb == 0:
        return mask_arr
    cdef unsigned char[::1] mask = mask_arr
    cdef double box[3]
    cdef int per[3]
    cdef double outer_lo[3]
    cdef double outer_hi[3]
    cdef double r, rmax = 0.0
    for k in range(3):
        box[k] = box_size[k]
        per[k] = 1 if periodic[k] else 0
        outer_lo[k] = lo[0, k]
        outer_hi[k] = hi[0, k]
    for b in range(nb):
        rmax = fmax(rmax, box_reach[b])
        for k in range(3):
            outer_lo[k] = fmin(outer_lo[k], lo[b, k])
            outer_hi[k] = fmax(outer_hi[k], hi[b, k])
    with nogil:
        for j in prange(n, schedule="static"):
            r = fmax(rmax, reach[j])
            if _point_box_d2(&x[j, 0], outer_lo, outer_hi, box, per) >= r * r:
                continue
            for b in range(nb):
                r = fmax(box_reach[b], reach[j])
                if _point_box_d2(&x[j, 0], &lo[b, 0], &hi[b, 0], box, per) < r * r:
                    mask[j] = 1
                    break
    return mask_arr
