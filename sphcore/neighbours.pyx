"""Tree construction, refitting and neighbour queries (compiled; see neighbours.pxd)."""
from libc.stdlib cimport free, malloc, realloc
from libc.string cimport memcpy
from libc.math cimport INFINITY, sqrt
from sphcore.kernels cimport dmax, dmin
from cython.parallel cimport parallel, prange

import numpy as np

from sphcore.timeline import NO_BIN

cdef int MORTON_BITS = 21

cdef extern from *:
    """
    #include <math.h>
    #if defined(__SSE2__)
    #include <emmintrin.h>
    #endif

    /* Squared distance from a point to each of n boxes stored as rows (lo0, lo1, lo2, hi0, hi1,
       hi2) of `stride` doubles: max(lo - x, x - hi, 0) per axis, squared and summed. The loop has
       no branches, so GCC vectorises it; its comparisons cannot trap, which GCC must be told. */
    #if defined(__GNUC__) && !defined(__clang__)
    __attribute__((optimize("no-trapping-math")))
    #endif
    static void sph_box_distance2(int n, const double* restrict box, int stride, double x0, double x1,
                                  double x2, double* restrict out)
    {
        const double *lo0 = box, *lo1 = box + stride, *lo2 = box + 2 * stride;
        const double *hi0 = box + 3 * stride, *hi1 = box + 4 * stride, *hi2 = box + 5 * stride;
        for (int l = 0; l < n; l++) {
            double g, g2, d2;
            g = lo0[l] - x0; g2 = x0 - hi0[l]; g = g > g2 ? g : g2; g = g > 0.0 ? g : 0.0;
            d2 = g * g;
            g = lo1[l] - x1; g2 = x1 - hi1[l]; g = g > g2 ? g : g2; g = g > 0.0 ? g : 0.0;
            d2 = d2 + g * g;
            g = lo2[l] - x2; g2 = x2 - hi2[l]; g = g > g2 ? g : g2; g = g > 0.0 ? g : 0.0;
            out[l] = d2 + g * g;
        }
    }

    static inline double sph_nearest_image(double dx, double box, double half_box, int periodic)
    {
        if (periodic) {
            if (dx > half_box)
                return dx - box;
            if (dx < -half_box)
                return dx + box;
        }
        return dx;
    }

    /* The hits of one particle x among the particles of the passing candidate leaves (see
       Candidates in neighbours.pxd), in order: each position m (particle j = m + off) with
       r^2 < H2, or also r^2 < H2j[m] when H2j != NULL, except j == i. Writes j, r^2 and dx = x - x_j
       with exactly the rounded operations of `dx_k = nearest_image(x_k - x_j,k)`,
       `r2 = (dx0 * dx0 + dx1 * dx1) + dx2 * dx2`; returns the number of hits. */
    static int sph_scan(int np, const int* restrict passing, const int* restrict info, int cap,
                        const double* restrict shift, const double* restrict p, int pcap,
                        const double* restrict H2j, const double* restrict x, double H2, int i,
                        const double* box, const double* half_box, const int* periodic,
                        int* restrict oj, double* restrict orr, double* restrict odx)
    {
        const double *px = p, *py = p + pcap, *pz = p + 2 * pcap;
        const int *lm0 = info, *lm1 = info + cap, *loff = info + 2 * cap, *lkind = info + 3 * cap;
        const double x0 = x[3 * i], x1 = x[3 * i + 1], x2 = x[3 * i + 2];
        int n = 0;
    #if defined(__SSE2__)
        const __m128d X0 = _mm_set1_pd(x0), X1 = _mm_set1_pd(x1), X2 = _mm_set1_pd(x2);
        const __m128d HH = _mm_set1_pd(H2);
    #endif
        for (int q = 0; q < np; q++) {
            const int l = passing[q], m1 = lm1[l], off = loff[l], kind = lkind[l];
            int m = lm0[l];
    #if defined(__SSE2__)
            if (kind == 0) {            /* CAND_PLAIN, two particles at a time: dx = x - x_j */
                for (; m < m1; m += 2) {
                    __m128d d0 = _mm_sub_pd(X0, _mm_loadu_pd(px + m));
                    __m128d d1 = _mm_sub_pd(X1, _mm_loadu_pd(py + m));
                    __m128d d2 = _mm_sub_pd(X2, _mm_loadu_pd(pz + m));
                    __m128d r2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(d0, d0), _mm_mul_pd(d1, d1)),
                                            _mm_mul_pd(d2, d2));
                    __m128d hit = _mm_cmplt_pd(r2, HH);
                    int mask;
                    if (H2j != NULL)
                        hit = _mm_or_pd(hit, _mm_cmplt_pd(r2, _mm_loadu_pd(H2j + m)));
                    mask = _mm_movemask_pd(hit);
                    if (mask) {
                        if ((mask & 1) && m + off != i) {
                            oj[n] = m + off;
                            _mm_storel_pd(orr + n, r2);
                            _mm_storel_pd(odx + 3 * n, d0);
                            _mm_storel_pd(odx + 3 * n + 1, d1);
                            _mm_storel_pd(odx + 3 * n + 2, d2);
                            n++;
                        }
                        if ((mask & 2) && m + 1 + off != i) {
                            oj[n] = m + 1 + off;
                            _mm_storeh_pd(orr + n, r2);
                            _mm_storeh_pd(odx + 3 * n, d0);
                            _mm_storeh_pd(odx + 3 * n + 1, d1);
                            _mm_storeh_pd(odx + 3 * n + 2, d2);
                            n++;
                        }
                    }
                }
                continue;
            }
    #endif
            {                           /* one at a time (shifted and generic leaves) */
                const double s0 = shift[l], s1 = shift[cap + l], s2 = shift[2 * cap + l];
                for (; m < m1; m++) {
                    double d0 = x0 - px[m], d1 = x1 - py[m], d2 = x2 - pz[m], r2;
                    if (kind == 1) {    /* CAND_SHIFTED */
                        if (s0 != 0.0) d0 = d0 + s0;
                        if (s1 != 0.0) d1 = d1 + s1;
                        if (s2 != 0.0) d2 = d2 + s2;
                    } else if (kind == 2) {  /* CAND_GENERIC */
                        d0 = sph_nearest_image(d0, box[0], half_box[0], periodic[0]);
                        d1 = sph_nearest_image(d1, box[1], half_box[1], periodic[1]);
                        d2 = sph_nearest_image(d2, box[2], half_box[2], periodic[2]);
                    }
                    r2 = d0 * d0 + d1 * d1 + d2 * d2;
                    if ((r2 < H2 || (H2j != NULL && r2 < H2j[m])) && m + off != i) {
                        oj[n] = m + off;
                        orr[n] = r2;
                        odx[3 * n] = d0;
                        odx[3 * n + 1] = d1;
                        odx[3 * n + 2] = d2;
                        n++;
                    }
                }
            }
        }
        return n;
    }
    """
    void sph_box_distance2(int n, const double* box, int stride, double x0, double x1, double x2,
                           double* out) noexcept nogil
    double sph_nearest_image(double dx, double box, double half_box, int periodic) noexcept nogil
    int sph_scan(int n_passing, const int* passing, const int* info, int cap, const double* shift,
                 const double* p, int pcap, const double* H2j, const double* x, double H2, int i,
                 const double* box, const double* half_box, const int* periodic, int* oj,
                 double* orr, double* odx) noexcept nogil


cdef inline double box_distance2(const TreeData* t, const double* alo, const double* ahi,
                                 const TreeNode* node) noexcept nogil:
    """Squared distance between two axis-aligned boxes (minimum image on periodic axes)."""
    cdef double d2 = 0.0, gap, g, L
    cdef int k
    for k in range(3):
        gap = dmax(0.0, dmax(node.lo[k] - ahi[k], alo[k] - node.hi[k]))
        if t.periodic[k] and gap > 0.0:
            L = t.box[k]
            g = dmax(0.0, dmax(node.lo[k] + L - ahi[k], alo[k] - node.hi[k] - L))
            gap = dmin(gap, g)
            g = dmax(0.0, dmax(node.lo[k] - L - ahi[k], alo[k] - node.hi[k] + L))
            gap = dmin(gap, g)
        d2 += gap * gap
    return d2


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


cdef inline unsigned long long spread_bits(unsigned long long v, int dim) noexcept nogil:
    """Bit b of v (b < MORTON_BITS) moved to bit dim * b."""
    if dim == 3:
        v = (v | (v << 32)) & 0x1f00000000ffffULL
        v = (v | (v << 16)) & 0x1f0000ff0000ffULL
        v = (v | (v << 8)) & 0x100f00f00f00f00fULL
        v = (v | (v << 4)) & 0x10c30c30c30c30c3ULL
        v = (v | (v << 2)) & 0x1249249249249249ULL
    elif dim == 2:
        v = (v | (v << 16)) & 0x0000ffff0000ffffULL
        v = (v | (v << 8)) & 0x00ff00ff00ff00ffULL
        v = (v | (v << 4)) & 0x0f0f0f0f0f0f0f0fULL
        v = (v | (v << 2)) & 0x3333333333333333ULL
        v = (v | (v << 1)) & 0x5555555555555555ULL
    return v


def morton_keys(double[:, ::1] x, lo, span, int dim):
    """Morton (Z-order) keys, MORTON_BITS bits per axis, of positions in the frame (lo, span):
    cell c_k = clip(int((x_k - lo_k) / span_k * 2^MORTON_BITS), 0, 2^MORTON_BITS - 1) on each
    axis, bit b of c_k going to bit dim * b + k of the key."""
    cdef Py_ssize_t n = x.shape[0], i
    cdef int k
    cdef double flo[3]
    cdef double fspan[3]
    cdef double cells = <double> (1 << MORTON_BITS)
    cdef long long c, c_max = (1 << MORTON_BITS) - 1
    cdef unsigned long long key
    keys_arr = np.zeros(n, dtype=np.uint64)
    cdef unsigned long long[::1] keys = keys_arr
    for k in range(dim):
        flo[k] = lo[k]
        fspan[k] = span[k]
    with nogil:
        for i in prange(n, schedule="static"):
            key = 0
            for k in range(dim):
                c = <long long> ((x[i, k] - flo[k]) / fspan[k] * cells)
                c = 0 if c < 0 else (c_max if c > c_max else c)
                key = key | (spread_bits(<unsigned long long> c, dim) << k)
            keys[i] = key
    return keys_arr


def curve_order(keys, ids):
    """Permutation sorting by Morton key, equal keys by particle id: the order depends only on the
    particles, never on how they were stored, so every MPI decomposition sees the same order.
    Particles arrive nearly in curve order (the last sort's, drifted), which a stable sort of the
    keys alone takes in close to linear time; only equal keys need the ids."""
    order = np.argsort(keys, kind="stable")
    k = keys[order]
    if k.size > 1 and np.any(k[1:] == k[:-1]):
        return np.lexsort((ids, keys))
    return order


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
                        node.lo[k] = dmin(node.lo[k], x[i, k])
                        node.hi[k] = dmax(node.hi[k], x[i, k])
                    node.hmax = dmax(node.hmax, H[i])
            for ni in range(self.data.n_nodes - 1, -1, -1):
                node = &self.data.nodes[ni]
                if node.left >= 0:
                    a = &self.data.nodes[node.left]
                    b = &self.data.nodes[node.right]
                    for k in range(3):
                        node.lo[k] = dmin(a.lo[k], b.lo[k])
                        node.hi[k] = dmax(a.hi[k], b.hi[k])
                    node.hmax = dmax(a.hmax, b.hmax)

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
    cdef const TreeNode* group = &t.nodes[t.groups[li]]
    cdef Candidates cand
    cdef Neighbours nb
    cdef int i, q
    cdef double reach = 0.0
    for i in range(group.start, group.start + group.count):
        reach = dmax(reach, H[i])
    if candidates_init(&cand, 256) != 0:
        return
    if neighbours_init(&nb, 256) != 0:
        candidates_free(&cand)
        return
    if group_candidates(t, group.lo, group.hi, reach, symmetric, &x[0, 0], &H[0], 1.0, &cand) == 0 \
            and neighbours_reserve(&nb, cand.n_particles) == 0:
        for i in range(group.start, group.start + group.count):
            find_neighbours(t, &x[0, 0], &H[0], 1.0, i, H[i], symmetric, &cand, &nb)
            if counts != NULL:
                counts[i] = nb.n
            else:
                for q in range(nb.n):
                    indices[offsets[i] + q] = nb.j[q]
    neighbours_free(&nb)
    candidates_free(&cand)


cdef int leaves_near_box(const TreeData* t, const double* lo, const double* hi, double reach,
                         double hmax_factor, double hmax_add, int t0, int t1, int* out) noexcept nogil:
    """The leaves holding particles of t0..t1-1 whose box is within max(reach, hmax_factor
    H_max + hmax_add) of the box [lo, hi] (H_max: the node's), in curve order, into `out` (room
    for every leaf). Returns their number."""
    cdef int stack[256]
    cdef int top = 1, n = 0
    cdef double r
    cdef const TreeNode* node
    stack[0] = 0
    while top > 0:
        top -= 1
        node = &t.nodes[stack[top]]
        if node.start >= t1 or node.start + node.count <= t0:
            continue
        r = dmax(reach, hmax_factor * node.hmax + hmax_add)
        if box_distance2(t, lo, hi, node) >= r * r:
            continue
        if node.left >= 0:
            stack[top] = node.right
            stack[top + 1] = node.left
            top += 2
            continue
        out[n] = stack[top]
        n += 1
    return n


def limiter_marks(Tree tree, double[:, ::1] x, double[::1] H, signed char[::1] bins, markers,
                  marker_bins, int max_delta=2, target_start=None, target_stop=None):
    """Time-step limiter wake-up marks.

    Each marker i (a tree particle beginning a step now, given by its index, with its new bin in
    marker_bins) marks every tree particle j with r_ij < H_i and bins[j] > bin_i + max_delta with
    min(bin_i). A marker never marks itself (its own bin fails the test). Returns an int8 array
    over the tree particles: the smallest marking bin, or NO_BIN where unmarked. Only tree particles
    target_start..target_stop-1 (default: all) are marked, and the walks skip nodes outside them.
    The markers of one query group share one walk (the box of their positions, their largest H).
    The tree's boxes must be fitted to x (H_max is not used). Serial; its cost follows the number
    of markers.
    """
    cdef const TreeData* t = &tree.data
    cdef int n = t.n
    cdef int t0 = 0 if target_start is None else target_start
    cdef int t1 = n if target_stop is None else target_stop
    marks_arr = np.full(n, NO_BIN, dtype=np.int8)
    m_arr = np.asarray(markers, dtype=np.int64)
    if m_arr.size == 0 or n == 0:
        return marks_arr
    if m_arr.min() < 0 or m_arr.max() >= n or x.shape[0] != n or H.shape[0] != n:
        raise ValueError("limiter_marks: markers, x and H must index the tree's particles")
    order = np.argsort(m_arr, kind="stable")
    cdef long long[::1] mk = np.ascontiguousarray(m_arr[order])
    cdef signed char[::1] mb = np.ascontiguousarray(np.asarray(marker_bins, dtype=np.int8)[order])
    cdef signed char[::1] marks = marks_arr
    cdef const TreeNode* node
    cdef int[::1] leaves = np.empty(t.n_leaves, dtype=np.int32)
    cdef int n_m = mk.shape[0], a = 0, e, q, i, j, k, b, b_min, li, n_near
    cdef double dx, r2, Hg
    cdef double lo[3]
    cdef double hi[3]
    cdef int no_bin = NO_BIN
    with nogil:
        while a < n_m:
            e = a + 1            # markers a..e-1 share a query group
            while e < n_m and t.group_of[mk[e]] == t.group_of[mk[a]]:
                e += 1
            Hg = 0.0
            b_min = no_bin
            for k in range(3):
                lo[k] = x[mk[a], k]
                hi[k] = x[mk[a], k]
            for q in range(a, e):
                i = mk[q]
                Hg = dmax(Hg, H[i])
                b_min = min(b_min, <int> mb[q])
                for k in range(3):
                    lo[k] = dmin(lo[k], x[i, k])
                    hi[k] = dmax(hi[k], x[i, k])
            n_near = leaves_near_box(t, lo, hi, Hg, 0.0, 0.0, t0, t1, &leaves[0])
            for li in range(n_near):     # the leaves within Hg of the group's markers
                node = &t.nodes[leaves[li]]
                for j in range(max(node.start, t0), min(node.start + node.count, t1)):
                    if bins[j] <= b_min + max_delta or marks[j] <= b_min:
                        continue          # no marker of the group can wake j, or lower its mark
                    if _point_box_d2(&x[j, 0], lo, hi, t.box, t.periodic) >= Hg * Hg:
                        continue          # out of every marker's reach
                    for q in range(a, e):
                        b = mb[q]
                        if bins[j] <= b + max_delta or b >= marks[j]:
                            continue
                        i = mk[q]
                        r2 = 0.0
                        for k in range(3):
                            dx = sph_nearest_image(x[i, k] - x[j, k], t.box[k], t.half_box[k], t.periodic[k])
                            r2 = r2 + dx * dx
                        if r2 < H[i] * H[i]:
                            marks[j] = b
            a = e
    return marks_arr


cdef inline double _point_box_d2(const double* x, const double* lo, const double* hi,
                                 const double* box, const int* periodic) noexcept nogil:
    """Squared minimum-image distance from point x to the box [lo, hi] (all inside [0, L))."""
    cdef double d2 = 0.0, g
    cdef int k
    for k in range(3):
        g = dmax(lo[k] - x[k], x[k] - hi[k])
        if g > 0.0:
            if periodic[k]:
                g = dmin(g, dmin(lo[k] + box[k] - x[k], x[k] - hi[k] + box[k]))
            d2 += g * g
    return d2


def tree_points_near_boxes(Tree tree, double[:, ::1] x, double[::1] H, double margin, double allowance,
                           double[:, ::1] lo, double[:, ::1] hi, double[::1] box_reach):
    """For each tree particle j: is it within max(box_reach[b], margin H_j + allowance) of some box
    b = [lo[b], hi[b]] (minimum image on periodic axes)? Selects the particles one MPI rank sends
    another as halo: the boxes summarise the receiver's particles, H the sender's supports. The tree
    must be refitted to (x, H). Walks the tree once per box. Returns a uint8 mask."""
    cdef const TreeData* t = &tree.data
    cdef int n = t.n, nb = lo.shape[0], b, j
    mask_arr = np.zeros(n, dtype=np.uint8)
    if n == 0 or nb == 0:
        return mask_arr
    if x.shape[0] != n or H.shape[0] != n:
        raise ValueError("tree_points_near_boxes: x and H must hold the tree's particles")
    cdef unsigned char[::1] mask = mask_arr
    cdef const TreeNode* node
    cdef int[::1] leaves = np.empty(t.n_leaves, dtype=np.int32)
    cdef int li, n_near
    cdef double r
    with nogil:
        for b in range(nb):
            n_near = leaves_near_box(t, &lo[b, 0], &hi[b, 0], box_reach[b], margin, allowance, 0, n,
                                     &leaves[0])
            for li in range(n_near):
                node = &t.nodes[leaves[li]]
                for j in range(node.start, node.start + node.count):
                    if mask[j]:
                        continue
                    r = dmax(box_reach[b], margin * H[j] + allowance)
                    if _point_box_d2(&x[j, 0], &lo[b, 0], &hi[b, 0], t.box, t.periodic) < r * r:
                        mask[j] = 1
    return mask_arr


# ------------------------------------------------------------------------------------------------
# Per-group candidate leaves and per-particle neighbour lists (the compiled hydro loops)

cdef int candidates_init(Candidates* c, int capacity) noexcept nogil:
    c.test = <double*> malloc(CAND_ROWS * capacity * sizeof(double))
    c.info = <int*> malloc(CAND_IROWS * capacity * sizeof(int))
    c.passing = <int*> malloc(capacity * sizeof(int))
    c.p = <double*> malloc(CAND_PROWS * 8 * capacity * sizeof(double))
    c.n = 0
    c.capacity = capacity
    c.n_particles = 0
    c.pcapacity = 8 * capacity
    if c.test == NULL or c.info == NULL or c.passing == NULL or c.p == NULL:
        candidates_free(c)
        return -1
    return 0


cdef void candidates_free(Candidates* c) noexcept nogil:
    free(c.test)
    free(c.info)
    free(c.passing)
    free(c.p)
    c.test = NULL
    c.info = NULL
    c.passing = NULL
    c.p = NULL
    c.n = 0
    c.capacity = 0
    c.n_particles = 0
    c.pcapacity = 0


cdef int grow_rows(void** rows, int n_rows, int item, int used, int capacity,
                   int new_capacity) noexcept nogil:
    """Reallocate n_rows rows of `capacity` items of `item` bytes as rows of `new_capacity`,
    keeping the first `used` of each. Returns -1 on allocation failure (the old rows are kept)."""
    cdef char* bigger = <char*> malloc(n_rows * new_capacity * item)
    cdef char* old = <char*> rows[0]
    cdef int r
    if bigger == NULL:
        return -1
    for r in range(n_rows):
        memcpy(bigger + r * new_capacity * item, old + r * capacity * item, used * item)
    free(old)
    rows[0] = bigger
    return 0


cdef int candidates_grow_leaves(Candidates* c) noexcept nogil:
    """Double the room for leaves, keeping the first c.n. Returns -1 on allocation failure."""
    cdef int cap = 2 * c.capacity + 64
    cdef int* passing = <int*> realloc(c.passing, cap * sizeof(int))
    if passing == NULL:
        return -1
    c.passing = passing
    if grow_rows(<void**> &c.test, CAND_ROWS, sizeof(double), c.n, c.capacity, cap) != 0 or \
            grow_rows(<void**> &c.info, CAND_IROWS, sizeof(int), c.n, c.capacity, cap) != 0:
        return -1
    c.capacity = cap
    return 0


cdef int group_candidates(const TreeData* t, const double* lo, const double* hi, double reach,
                          bint symmetric, const double* x, const double* h, double gamma,
                          Candidates* out) noexcept nogil:
    """The leaves within `reach` of the box [lo, hi] that holds the particles of a query group
    (within max(reach, leaf H_max) when `symmetric`), in curve order, each with the image shift
    of its pairs with the group, and their particles' positions (and (gamma h)^2 when
    `symmetric`) in rows, in array order.

    On a periodic axis, dx = x_i - x_j over i in the group and j in the leaf lies in
    [fl(lo - l.hi), fl(hi - l.lo)] (rounded subtraction is monotonic). When only one periodic
    image of that interval can hold pairs closer than the reach r < L/2, that image's shift (0, -L
    or +L) gives every pair that can be a neighbour exactly nearest_image's dx, and every other
    pair a |dx| >= r, so no hit. Otherwise the leaf is CAND_GENERIC (per-pair nearest_image).
    Returns -1 on allocation failure."""
    cdef int stack[128]
    cdef int top, ni, k, kind, n = 0, cap, pcap, m, j, padded
    cdef double r, dlo, dhi, margin, far, Hj, s
    cdef int images
    cdef const TreeNode* node
    cdef double* test
    cdef double* p
    cdef int* info
    out.n = 0
    out.n_particles = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        ni = stack[top]
        node = &t.nodes[ni]
        r = dmax(reach, node.hmax) if symmetric else reach
        if box_distance2(t, lo, hi, node) >= r * r:
            continue
        if node.left >= 0:
            stack[top] = node.right
            stack[top + 1] = node.left
            top += 2
            continue
        if n == out.capacity and candidates_grow_leaves(out) != 0:
            return -1
        padded = node.count + (node.count & 1)
        if out.n_particles + padded > out.pcapacity:
            if grow_rows(<void**> &out.p, CAND_PROWS, sizeof(double), out.n_particles,
                         out.pcapacity, 2 * (out.n_particles + padded) + 256) != 0:
                return -1
            out.pcapacity = 2 * (out.n_particles + padded) + 256
        cap = out.capacity
        test = out.test
        info = out.info
        kind = CAND_PLAIN
        for k in range(3):
            test[k * cap + n] = node.lo[k]
            test[(3 + k) * cap + n] = node.hi[k]
            test[(8 + k) * cap + n] = 0.0
            if t.periodic[k]:
                # Which images can hold a pair within r (|dx| < r): raw dx in (-r, r), above
                # L - r (image dx - L) or below r - L (dx + L); margins of far more than the
                # rounding make each test err towards "can". One of them: that shift, exact for
                # every pair that can be a neighbour (nearest_image gives the same dx); any other
                # pair's |dx| comes out at least r, so it is no hit either way.
                dlo = lo[k] - node.hi[k]
                dhi = hi[k] - node.lo[k]
                margin = 1e-12 * t.box[k]
                far = (t.box[k] - r) - margin
                images = (dlo < r + margin and dhi > -r - margin) + (dhi > far) + (dlo < -far)
                if images > 1 or r >= t.half_box[k] - margin:
                    kind = CAND_GENERIC
                    continue
                if dhi > far:
                    s = -t.box[k]
                elif dlo < -far:
                    s = t.box[k]
                else:
                    continue
                if kind == CAND_PLAIN:
                    kind = CAND_SHIFTED
                test[(8 + k) * cap + n] = s
                # The image box, widened by far more than the rounding of fl(fl(x_i - x_j) + shift)
                # against the exact x_i - (x_j - shift) (a few ulp of L): the box test stays a
                # lower bound of every pair's |dx|.
                test[k * cap + n] = (node.lo[k] - s) - margin
                test[(3 + k) * cap + n] = (node.hi[k] - s) + margin
        if kind == CAND_GENERIC:           # always passes the box test; sph_scan tests its pairs
            for k in range(3):
                test[k * cap + n] = -INFINITY
                test[(3 + k) * cap + n] = INFINITY
        test[6 * cap + n] = node.hmax * node.hmax
        m = out.n_particles
        info[n] = m
        info[cap + n] = m + padded
        info[2 * cap + n] = node.start - m
        info[3 * cap + n] = kind
        pcap = out.pcapacity
        p = out.p
        for j in range(node.start, node.start + node.count):
            p[m] = x[3 * j]
            p[pcap + m] = x[3 * j + 1]
            p[2 * pcap + m] = x[3 * j + 2]
            if symmetric:
                Hj = gamma * h[j]
                p[3 * pcap + m] = Hj * Hj
            m += 1
        if node.count & 1:                 # padding: never a hit
            p[m] = INFINITY
            p[pcap + m] = INFINITY
            p[2 * pcap + m] = INFINITY
            p[3 * pcap + m] = 0.0
            m += 1
        out.n_particles = m
        n += 1
        out.n = n
    return 0


cdef int neighbours_init(Neighbours* nb, int capacity) noexcept nogil:
    nb.n = 0
    nb.capacity = 0
    nb.j = NULL
    nb.r2 = NULL
    nb.dx = NULL
    return neighbours_reserve(nb, capacity)


cdef void neighbours_free(Neighbours* nb) noexcept nogil:
    free(nb.j)
    free(nb.r2)
    free(nb.dx)
    nb.j = NULL
    nb.r2 = NULL
    nb.dx = NULL
    nb.n = 0
    nb.capacity = 0


cdef int neighbours_reserve(Neighbours* nb, int capacity) noexcept nogil:
    """Room for `capacity` neighbours (contents are not kept). Returns -1 on allocation failure."""
    if capacity <= nb.capacity:
        return 0
    capacity = 2 * capacity + 64
    free(nb.j)
    free(nb.r2)
    free(nb.dx)
    nb.j = <int*> malloc(capacity * sizeof(int))
    nb.r2 = <double*> malloc(capacity * sizeof(double))
    nb.dx = <double*> malloc(3 * capacity * sizeof(double))
    if nb.j == NULL or nb.r2 == NULL or nb.dx == NULL:
        neighbours_free(nb)
        return -1
    nb.capacity = capacity
    return 0


cdef void find_neighbours(const TreeData* t, const double* x, const double* h, double gamma, int i,
                          double Hi, bint symmetric, const Candidates* cand,
                          Neighbours* out) noexcept nogil:
    """Every j != i of the candidate leaves with r_ij < H_i (gather) or r_ij < max(H_i, gamma h_j)
    (symmetric; the candidates must come from a symmetric walk), in increasing j, with r^2 and
    dx = x_i - x_j exactly as nearest_image gives them (the same rounded operations as
    `dx = nearest_image(x_i - x_j)`, `r2 = dx0^2 + dx1^2 + dx2^2`). `out` must have room for
    cand.n_particles neighbours."""
    cdef int cap = cand.capacity, nc = cand.n, l, np_ = 0
    cdef const double* hmax2 = cand.test + 6 * cap
    cdef double* bd2 = cand.test + 7 * cap
    cdef int* passing = cand.passing
    cdef double H2 = Hi * Hi, R2
    # 1. distance^2 from x_i to every candidate leaf's (image) box: a lower bound of its r^2
    sph_box_distance2(nc, cand.test, cap, x[3 * i], x[3 * i + 1], x[3 * i + 2], bd2)
    # 2. the leaves within reach (max(H_i, H_max)^2 = max(H_i^2, H_max^2)), in order
    if symmetric:
        for l in range(nc):
            R2 = hmax2[l] if hmax2[l] > H2 else H2
            passing[np_] = l
            np_ += bd2[l] < R2
    else:
        for l in range(nc):
            passing[np_] = l
            np_ += bd2[l] < H2
    # 3. their particles
    out.n = sph_scan(np_, passing, cand.info, cap, cand.test + 8 * cap, cand.p, cand.pcapacity,
                     cand.p + 3 * cand.pcapacity if symmetric else NULL, x, H2, i, t.box,
                     t.half_box, t.periodic, out.j, out.r2, out.dx)
