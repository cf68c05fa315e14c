# The one-sided force loop of SPH schemes: included by the generated module after loops.pxi when
# the scheme's last loop is "force". Its hooks: reset_acceleration, force_pair, end_force.


# ------------------------------------------------------------------------------------------------
# Force loop: neighbours with r < max(H_i, H_j), accumulating into active i only

cdef inline void force_particle(Ctx* x, const TreeData* t, int i, const Candidates* cand,
                                Neighbours* nb) noexcept nogil:
    """Force sums of active i over every j with r < max(H_i, H_j)."""
    cdef ForceAcc acc          # on this thread's stack
    cdef int q, j
    cdef signed char min_bin = MIN_NGB_BIN_UNSET, b
    find_neighbours(t, x.c.x, x.c.h, x.k.gamma, i, support(x, i), True, cand, nb)
    reset_acceleration(x, i, &acc)
    for q in range(nb.n):
        j = nb.j[q]
        force_pair(x, i, j, sqrt(nb.r2[q]), &nb.dx[3 * q], &acc)
        b = x.c.time_bin[j]
        if 0 < b < min_bin:
            min_bin = b
    end_force(x, i, &acc)
    x.c.min_ngb_bin[i] = min_bin


cdef int force_pass(Ctx* x, const TreeData* t, const int* groups, int n_groups,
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
            if start_group(x, t, group, flagged_reach(x, group, active), True, buf) != 0:
                failed[0] = 1
                continue
            for i in range(group.start, group.start + group.count):
                if not active[i]:
                    continue
                force_particle(x, t, i, &buf.group, &buf.nb)
        loop_buffers_free(buf)
    return -failed[0]


def run_force(SchemeState state, Tree tree, cnp.ndarray[int, ndim=1] active):
    """Force loop for the active particles (refits the tree to the converged H first)."""
    cdef Ctx* x = &state.x
    cdef int[::1] leaves = active_groups(tree, active)
    if leaves.shape[0] == 0:
        return
    flags = state.flags
    cdef unsigned char[::1] fl = flags
    refit(state, tree)
    flags[active] = 1
    try:
        with nogil:
            if force_pass(x, &tree.data, &leaves[0], leaves.shape[0], &fl[0]) != 0:
                with gil:
                    raise MemoryError("force loop: out of memory for neighbour candidates")
    finally:
        flags[active] = 0
