# Adaptive neighbour search: a binary tree over particles sorted along a Morton curve.
# Queries return candidate *leaves*; loops then test each particle against each leaf's box.
# Each node holds its particles' bounding box and their largest support radius H, so gather
# (r < H_i) and symmetric (r < max(H_i, H_j)) queries prune correctly for any spread of h.

ctypedef struct TreeNode:
    double lo[3]
    double hi[3]
    double hmax          # largest H of the node's particles
    int start            # first particle (tree order)
    int count
    int left             # child nodes; -1 for a leaf
    int right

ctypedef struct TreeData:
    TreeNode* nodes
    int n_nodes
    int* leaves          # node index of each leaf, in curve order
    int n_leaves
    int* leaf_of         # leaf number of each particle
    int* groups          # query groups: the largest nodes holding at most group_size particles
    int n_groups
    int* group_of        # group number of each particle
    int n
    double box[3]
    double half_box[3]
    int periodic[3]

ctypedef struct IntBuffer:
    int* data
    int size
    int capacity


cdef int buffer_init(IntBuffer* b, int capacity) noexcept nogil
cdef void buffer_free(IntBuffer* b) noexcept nogil
cdef int collect_candidates(const TreeData* t, const double* lo, const double* hi, double reach,
                            bint symmetric, IntBuffer* out) noexcept nogil


cdef inline double point_box_distance2(const TreeData* t, const double* x, const TreeNode* node) noexcept nogil:
    """Squared distance from point x to a node's box (minimum image on periodic axes; x and the
    box lie in [0, L) there)."""
    cdef double d2 = 0.0, g, g2
    cdef int k
    for k in range(3):
        g = node.lo[k] - x[k]
        g2 = x[k] - node.hi[k]
        if g2 > g:
            g = g2
        if g > 0.0:
            if t.periodic[k]:
                g2 = node.lo[k] + t.box[k] - x[k]
                if g2 < g:
                    g = g2
                g2 = x[k] - node.hi[k] + t.box[k]
                if g2 < g:
                    g = g2
            d2 += g * g
    return d2


cdef inline double nearest_image(double dx, double box, double half_box, int periodic) noexcept nogil:
    """Minimum-image separation along one axis (positions lie in [0, box) on periodic axes)."""
    if periodic:
        if dx > half_box:
            return dx - box
        if dx < -half_box:
            return dx + box
    return dx


cdef class Tree:
    cdef TreeData data
    cdef object _nodes_buf
    cdef object _leaves_buf
    cdef object _leaf_of_buf
    cdef object _groups_buf
    cdef object _group_of_buf
    cdef readonly int leaf_size
    cdef readonly int group_size
    cpdef refit(self, double[:, ::1] x, double[::1] H)
