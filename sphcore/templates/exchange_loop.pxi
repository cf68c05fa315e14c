# The pair-exchange loop of conservative schemes, whose pairs exchange conserved quantities:
# included by the generated module after loops.pxi when the scheme's last loop is "exchange".
#
# Every unordered pair (l, r) with |x_l - x_r| < max(H_l, H_r) and at least one active particle is
# evaluated by the scheme's exchange_pair in one canonical order: l is the lower array index (the
# curve order, the same in every run), dx = x_l - x_r. Both particles of the pair, the inactive
# one included, sum its increment into their own accumulator, l with sign +1 and r with sign -1,
# over their neighbours in array order. So the two increments of a pair are equal and opposite to
# the bit, and a particle's sum depends neither on the thread count nor on the tree; each particle
# writes only its own fields (no atomics). Its hooks: reset_exchange, exchange_pair (which may read
# the neighbours' fields that no hook of the pass writes), end_exchange (called for a particle that
# took part in at least one pair).


cdef inline void exchange_particle(Ctx* x, const TreeData* t, int k, const unsigned char* active,
                                   const Candidates* cand, Neighbours* nb) noexcept nogil:
    """The exchange sums of particle k over its pairs with an active member."""
    cdef ExchangeAcc acc       # on this thread's stack
    cdef int q, j, pairs = 0
    cdef double dx[3]
    cdef const double* d
    cdef signed char min_bin = MIN_NGB_BIN_UNSET, b
    find_neighbours(t, x.c.x, x.c.h, x.k.gamma, k, support(x, k), True, cand, nb)
    reset_exchange(x, k, &acc)
    for q in range(nb.n):
        j = nb.j[q]
        b = x.c.time_bin[j]
        if 0 < b < min_bin:
            min_bin = b
        if not (active[k] or active[j]):
            continue
        d = &nb.dx[3 * q]
        if k < j:
            exchange_pair(x, k, j, sqrt(nb.r2[q]), d, 1.0, &acc)
        else:
            dx[0] = -d[0]
            dx[1] = -d[1]
            dx[2] = -d[2]
            exchange_pair(x, j, k, sqrt(nb.r2[q]), dx, -1.0, &acc)
        pairs += 1
    if pairs:
        end_exchange(x, k, &acc)
    if active[k]:
        x.c.min_ngb_bin[k] = min_bin


cdef int mark_partners(Ctx* x, const TreeData* t, const int* groups, int n_groups,
                       const unsigned char* active, unsigned char* marks) noexcept nogil:
    """marks[tid * n + j] = 1 for every active particle and every neighbour of one (a row per
    thread, so that no two threads write one byte). Returns -1 on failure."""
    cdef int gi, i, q, tid, n = x.c.n
    cdef int failed[1]
    cdef const TreeNode* group
    cdef LoopBuffers* buf      # one per thread: assigned inside the parallel block, so private
    failed[0] = 0
    with parallel():
        buf = loop_buffers_new()
        if buf == NULL:
            failed[0] = 1
        tid = threadid()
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
                find_neighbours(t, x.c.x, x.c.h, x.k.gamma, i, support(x, i), True, &buf.group,
                                &buf.nb)
                marks[<long long> tid * n + i] = 1
                for q in range(buf.nb.n):
                    marks[<long long> tid * n + buf.nb.j[q]] = 1
        loop_buffers_free(buf)
    return -failed[0]


cdef int exchange_pass(Ctx* x, const TreeData* t, const int* groups, int n_groups,
                       const unsigned char* active, const unsigned char* involved) noexcept nogil:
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
            if start_group(x, t, group, flagged_reach(x, group, involved), True, buf) != 0:
                failed[0] = 1
                continue
            for i in range(group.start, group.start + group.count):
                if involved[i]:
                    exchange_particle(x, t, i, active, &buf.group, &buf.nb)
        loop_buffers_free(buf)
    return -failed[0]


def run_force(SchemeState state, Tree tree, cnp.ndarray[int, ndim=1] active, int first=0,
              int last=-1):
    """The pair-exchange loop for the active particles and their neighbours (refits the tree to
    the converted H first). Only particles first..last-1 (last = -1: to the end) sum their pairs:
    under MPI that is the rank's own block of its view, and `active` holds the active copies too,
    whose own inactive partners must receive their increments."""
    cdef Ctx* x = &state.x
    cdef int[::1] groups = active_groups(tree, active)
    if last < 0:
        last = x.c.n
    if groups.shape[0] == 0:
        return
    flags = state.flags
    cdef unsigned char[::1] fl = flags
    refit(state, tree)
    marks_arr = np.zeros((max_threads(), x.c.n), dtype=np.uint8)
    cdef unsigned char[:, ::1] marks = marks_arr
    cdef unsigned char[::1] inv
    flags[active] = 1
    try:
        with nogil:
            if mark_partners(x, &tree.data, &groups[0], groups.shape[0], &fl[0], &marks[0, 0]) != 0:
                with gil:
                    raise MemoryError("exchange loop: out of memory for neighbour candidates")
        involved_arr = np.ascontiguousarray(marks_arr.any(axis=0).astype(np.uint8))
        involved_arr[:first] = 0
        involved_arr[last:] = 0
        if not involved_arr.any():
            return
        inv = involved_arr
        groups = active_groups(tree, np.flatnonzero(involved_arr).astype(np.int32))
        with nogil:
            if exchange_pass(x, &tree.data, &groups[0], groups.shape[0], &fl[0], &inv[0]) != 0:
                with gil:
                    raise MemoryError("exchange loop: out of memory for neighbour candidates")
    finally:
        flags[active] = 0
