# Adaptive neighbour search: a binary tree over particles sorted along a Morton curve.
# A query group's tree walk returns candidate *leaves* (with their particles' positions gathered
# in rows); each particle of the group then tests the leaves' boxes and scans the particles of
# those within reach (find_neighbours).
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

# Per-group candidate leaves (loops.pxi): the leaves a group's tree walk returns, in curve (array)
# order, each with its particle range and, per axis, the periodic image that the minimum-image
# convention picks for *every* pair (i in the group, j in the leaf) alike: then the pair separation
# is a plain difference (plus a constant shift), with no per-pair image test. Leaves for which the
# image differs between such pairs (small periodic boxes) keep the per-pair minimum image.
cdef enum:
    CAND_ROWS = 11       # double rows per leaf (Candidates.test)
    CAND_IROWS = 4       # int rows per leaf (Candidates.info)
    CAND_PROWS = 4       # double rows per candidate particle (Candidates.p)
    CAND_PLAIN = 0       # no shift on any axis
    CAND_SHIFTED = 1     # dx_k = (x_i,k - x_j,k) + shift_k on the axes where shift_k != 0
    CAND_GENERIC = 2     # per-pair nearest_image

ctypedef struct Candidates:
    double* test         # CAND_ROWS rows of `capacity` doubles, one column per leaf: rows 0-2 the
                         # low corner of the leaf's box as seen from the group (lo - shift), rows
                         # 3-5 the high corner, row 6 H_max^2, row 7 scratch, rows 8-10 the shift
    int* info            # CAND_IROWS rows of `capacity` ints: the leaf's first and end positions
                         # in the particle rows (the end padded to an even count), j - position,
                         # kind
    int* passing         # scratch: the leaves that pass one particle's box test
    int n
    int capacity
    double* p            # CAND_PROWS rows of `pcapacity` doubles: x, y, z of the candidate leaves'
                         # particles (leaf after leaf, so in array order) and (gamma h)^2 (symmetric
                         # walks only); padding slots hold +inf positions and H^2 = 0
    int n_particles      # positions used (with padding): a bound on any i's neighbour count
    int pcapacity

# The neighbours of one particle in array order: index, r^2 and dx = x_i - x_j (minimum image).
ctypedef struct Neighbours:
    int* j
    double* r2
    double* dx           # 3 per neighbour
    int n
    int capacity


cdef int candidates_init(Candidates* c, int capacity) noexcept nogil
cdef void candidates_free(Candidates* c) noexcept nogil
cdef int group_candidates(const TreeData* t, const double* lo, const double* hi, double reach,
                          bint symmetric, const double* x, const double* h, double gamma,
                          Candidates* out) noexcept nogil
cdef int neighbours_init(Neighbours* nb, int capacity) noexcept nogil
cdef void neighbours_free(Neighbours* nb) noexcept nogil
cdef int neighbours_reserve(Neighbours* nb, int capacity) noexcept nogil
cdef void find_neighbours(const TreeData* t, const double* x, const double* h, double gamma, int i,
                          double Hi, bint symmetric, const Candidates* cand,
                          Neighbours* out) noexcept nogil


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
