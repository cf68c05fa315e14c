# Gradient loop skeleton (gather, r < H_i), for schemes that declare one: included by the generated
# module after loops.pxi. Its hooks: reset_gradient, gradient_pair, end_gradient, and prepare_force,
# which runs in a separate pass once every gradient sum is complete.


cdef inline double min_image(double dx, double box, double half_box, int periodic) noexcept nogil:
    """Minimum-image separation along one axis (the neighbour search's nearest_image)."""
    if periodic:
        if dx > half_box:
            return dx - box
        if dx < -half_box:
            return dx + box
    return dx


cdef inline void visit_gradient_pair(Ctx* x, int i, int j, double r2, const double* dx, double hinv,
                               GradientAcc* acc) noexcept nogil:
    cdef double r = sqrt(r2), wi, wi_du
    kernel_deval(&x.k, r * hinv, &wi, &wi_du)
    gradient_pair(x, i, j, r, dx, wi, wi_du, acc)


cdef inline void gradient_particle(Ctx* x, const TreeData* t, int i, const Candidates* cand,
                                   Neighbours* nb) noexcept nogil:
    cdef GradientAcc acc       # on this thread's stack
    cdef int q
    cdef double hinv = 1.0 / x.c.h[i]
    find_neighbours(t, x.c.x, x.c.h, x.k.gamma, i, support(x, i), False, cand, nb)
    reset_gradient(x, i, &acc)
    for q in range(nb.n):
        visit_gradient_pair(x, i, nb.j[q], nb.r2[q], &nb.dx[3 * q], hinv, &acc)
    end_gradient(x, i, &acc)


cdef inline bint has_list(const Ctx* x, const DensityLists* lists, int i) noexcept nogil:
    """Whether the density loop kept i's gather list for its current support."""
    return lists != NULL and lists.H[i] == support(x, i)


cdef inline void gradient_particle_from_list(Ctx* x, int i, const DensityLists* lists) noexcept nogil:
    """The same sums over the pairs the density loop found (r^2 and dx recomputed with the same
    rounded operations as the neighbour search)."""
    cdef GradientAcc acc
    cdef const CoreFields* c = &x.c
    cdef const int* js = lists.arenas[lists.arena[i]].data + lists.offset[i]
    cdef int q, j, k
    cdef double dx[3]
    cdef double r2, hinv = 1.0 / c.h[i]
    reset_gradient(x, i, &acc)
    for q in range(lists.count[i]):
        j = js[q]
        for k in range(3):
            dx[k] = min_image(c.x[3 * i + k] - c.x[3 * j + k], c.box[k], c.half_box[k], c.periodic[k])
        r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]
        visit_gradient_pair(x, i, j, r2, dx, hinv, &acc)
    end_gradient(x, i, &acc)


cdef int gradient_pass(Ctx* x, const TreeData* t, const int* groups, int n_groups,
                       const unsigned char* active, const DensityLists* lists) noexcept nogil:
    cdef int gi, i
    cdef int failed[1]
    cdef bint walked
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
            walked = False
            for i in range(group.start, group.start + group.count):
                if not active[i]:
                    continue
                if has_list(x, lists, i):
                    gradient_particle_from_list(x, i, lists)
                    continue
                if not walked:
                    if start_group(x, t, group, flagged_reach(x, group, active), False, buf) != 0:
                        failed[0] = 1
                        break
                    walked = True
                gradient_particle(x, t, i, &buf.group, &buf.nb)
        loop_buffers_free(buf)
    return -failed[0]


def run_gradient(SchemeState state, Tree tree, cnp.ndarray[int, ndim=1] active, bint prepare=True):
    """Gradient loop for the active particles, then (unless `prepare` is false: a caller that
    splits the active particles runs prepare_force once every part is summed) their prepare_force
    hook."""
    cdef Ctx* x = &state.x
    flags = state.flags
    cdef unsigned char[::1] fl = flags
    cdef int[::1] groups = active_groups(tree, active)
    cdef DensityLists* lists = &state.lists
    if groups.shape[0] == 0:
        return
    # a gather list depends on every position and on its own particle's support: the lists
    # hold while no position has changed (has_list checks each particle's support)
    if not (lists.valid and lists.n == x.c.n
            and memcmp(lists.x_copy, x.c.x, 3 * x.c.n * sizeof(double)) == 0):
        lists = NULL
    flags[active] = 1
    try:
        with nogil:
            if gradient_pass(x, &tree.data, &groups[0], groups.shape[0], &fl[0], lists) != 0:
                with gil:
                    raise MemoryError("gradient loop: out of memory for neighbour candidates")
    finally:
        flags[active] = 0
    if prepare:
        run_prepare_force(state, active)


def run_prepare_force(SchemeState state, cnp.ndarray[int, ndim=1] active):
    """The prepare_force hook of the active particles, once all their gradient sums are done (it
    may change fields that neighbours' gradient sums read)."""
    cdef Ctx* x = &state.x
    cdef int[::1] act = active
    cdef int k
    with nogil:
        for k in prange(act.shape[0], schedule="static"):
            prepare_force(x, act[k])


def drop_density_lists(SchemeState state):
    """Forget the density loop's gather lists: the next gradient loop searches the tree (tests)."""
    state.lists.valid = 0
