# Gradient loop skeleton (gather, r < H_i), for schemes that run one (SPHENIX, ANARCHY-*).
# Include after loops.pxi. The scheme defines `GradientAcc` and
#   scheme_gradient_begin(x, i, GradientAcc* a)            reset_gradient of i
#   scheme_gradient_pair(x, i, j, r, dx, wi, wi_du, a)     kernel values at u = r/h_i
#   scheme_end_gradient(x, i, a)                           store i's gradient results
#   scheme_prepare_force(x, i)                             switches etc.; runs in a separate pass,
#                                                          after every gradient sum is complete
# and `loops` of its Scheme descriptor lists "gradient".


cdef inline void gradient_particle(Ctx* x, const TreeData* t, int i, const Candidates* cand,
                                   Neighbours* nb) noexcept nogil:
    cdef GradientAcc acc       # on this thread's stack
    cdef CoreFields* c = &x.c
    cdef int q
    cdef double hinv = 1.0 / c.h[i], r, wi, wi_du
    find_neighbours(t, c.x, c.h, x.k.gamma, i, support(x, i), False, cand, nb)
    scheme_gradient_begin(x, i, &acc)
    for q in range(nb.n):
        r = sqrt(nb.r2[q])
        kernel_deval(&x.k, r * hinv, &wi, &wi_du)
        scheme_gradient_pair(x, i, nb.j[q], r, &nb.dx[3 * q], wi, wi_du, &acc)
    scheme_end_gradient(x, i, &acc)


cdef int gradient_pass(Ctx* x, const TreeData* t, const int* groups, int n_groups,
                       const unsigned char* active) noexcept nogil:
    cdef int gi, i
    cdef int failed[1]
    cdef const TreeNode* group
    cdef LoopBuffers* buf      # one per thread: assigned inside the parallel block, so private
    failed[0] = 0
    with parallel():
        buf = loop_buffers_new()
        if buf == NULL:
            failed[0] = 1
        for gi in prange(n_groups, schedule="dynamic", chunksize=4):
            if buf == NULL:
                continue
            group = &t.nodes[t.groups[groups[gi]]]
            if start_group(x, t, group, flagged_reach(x, group, active), False, buf) != 0:
                failed[0] = 1
                continue
            for i in range(group.start, group.start + group.count):
                if not active[i]:
                    continue
                gradient_particle(x, t, i, &buf.group, &buf.nb)
        loop_buffers_free(buf)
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
