# Gradient loop skeleton (gather, r < H_i), for schemes that run one (SPHENIX, ANARCHY-*).
# Include after loops.pxi. The scheme defines `GradientAcc` and
#   scheme_gradient_begin(x, i, GradientAcc* a)            reset_gradient of i
#   scheme_gradient_pair(x, i, j, r, dx, wi, wi_du, a)     kernel values at u = r/h_i
#   scheme_end_gradient(x, i, a)                           store i's gradient results
#   scheme_prepare_force(x, i)                             switches etc.; runs in a separate pass,
#                                                          after every gradient sum is complete
# and `loops` of its Scheme descriptor lists "gradient".


cdef inline void gradient_particle(Ctx* x, const TreeData* t, int i, const IntBuffer* cand) noexcept nogil:
    cdef GradientAcc acc       # on this thread's stack
    cdef CoreFields* c = &x.c
    cdef int cl, j
    cdef const TreeNode* other
    cdef double hinv = 1.0 / c.h[i], H = support(x, i)
    cdef double H2 = H * H, r2, r, wi, wi_du, dx[3]
    scheme_gradient_begin(x, i, &acc)
    for cl in range(cand.size):
        other = &t.nodes[cand.data[cl]]
        if point_box_distance2(t, &c.x[3 * i], other) >= H2:
            continue
        for j in range(other.start, other.start + other.count):
            if j == i:
                continue
            r2 = pair_separation(c, i, j, dx)
            if r2 >= H2:
                continue
            r = sqrt(r2)
            kernel_deval(&x.k, r * hinv, &wi, &wi_du)
            scheme_gradient_pair(x, i, j, r, dx, wi, wi_du, &acc)
    scheme_end_gradient(x, i, &acc)


cdef int gradient_pass(Ctx* x, const TreeData* t, const int* groups, int n_groups,
                       const unsigned char* active) noexcept nogil:
    cdef int gi, i
    cdef int failed[1]
    cdef double reach
    cdef const TreeNode* group
    cdef IntBuffer* cand       # one per thread: assigned inside the parallel block, so private
    failed[0] = 0
    with parallel():
        cand = <IntBuffer*> malloc(sizeof(IntBuffer))
        if cand == NULL or buffer_init(cand, 1024) != 0:
            failed[0] = 1
        for gi in prange(n_groups, schedule="dynamic", chunksize=4):
            if cand == NULL:
                continue
            group = &t.nodes[t.groups[groups[gi]]]
            reach = 0.0
            for i in range(group.start, group.start + group.count):
                if active[i]:
                    reach = fmax(reach, support(x, i))
            if collect_candidates(t, group.lo, group.hi, reach, False, cand) != 0:
                failed[0] = 1
                continue
            for i in range(group.start, group.start + group.count):
                if active[i]:
                    gradient_particle(x, t, i, cand)
        if cand != NULL:
            buffer_free(cand)
            free(cand)
    return -failed[0]


def gradient(SchemeState state, Tree tree, cnp.ndarray[int, ndim=1] active):
    """Gradient loop for the active particles, then their prepare_force hook."""
    cdef Ctx* x = &state.x
    flags = np.zeros(x.c.n, dtype=np.uint8)
    flags[active] = 1
    cdef unsigned char[::1] fl = flags
    cdef int[::1] act = active
    cdef int[::1] groups = active_groups(tree, active)
    cdef int k
    if groups.shape[0] == 0:
        return
    with nogil:
        if gradient_pass(x, &tree.data, &groups[0], groups.shape[0], &fl[0]) != 0:
            with gil:
                raise MemoryError("gradient loop: out of memory for neighbour candidates")
        for k in prange(act.shape[0], schedule="static"):
            scheme_prepare_force(x, act[k])
