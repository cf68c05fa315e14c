# Loop skeletons of the core, instantiated for each scheme in the module the build generates from
# the scheme's declaration (sphcore.plugin_build): the generated module defines `SchemeFields`,
# `SchemeParams`, `Ctx` (context.pxi), `fill_scheme_fields`, `fill_scheme_params`,
# `KEEP_DENSITY_LISTS` and `after_density`, includes the scheme's hooks (its hydro.pxi), then this
# file. The hooks, with their signatures, are listed in sphcore.plugin_build.HOOKS.
#
# Rules the hooks rely on: the one-sided loops accumulate into the active particle i only (no
# atomics, and results do not depend on the thread count); a pair function may read neighbour
# fields only if no hook of the same pass writes them.

from cython.parallel cimport parallel, prange, threadid
from libc.math cimport fabs, fmod, log, sqrt, INFINITY, NAN
from libc.stdlib cimport free, malloc, realloc
from libc.string cimport memcmp, memcpy
cimport numpy as cnp
import numpy as np

from sphcore.core_fields cimport CORE_ABI_VERSION, CoreFields, CoreParams, fill_core_fields
from sphcore.core_fields import core_abi_version
from sphcore.openmp import max_threads
from sphcore.kernels cimport Kernel, KernelFunction, kernel_deval, pow_dim, dmax, dmin
from sphcore.neighbours cimport (Candidates, Neighbours, Tree, TreeData, TreeNode, candidates_free,
                                 candidates_init, find_neighbours, group_candidates,
                                 neighbours_free, neighbours_init, neighbours_reserve)

cnp.import_array()

cdef extern from "float.h":
    double FLT_MIN

cdef signed char MIN_NGB_BIN_UNSET = 57      # N_BINS + 1: no neighbour with a step


# The gather lists of the last density call, kept for the gradient loop (which needs exactly those
# pairs: same positions, same h) when the scheme has one (the generated KEEP_DENSITY_LISTS).

ctypedef struct ListArena:     # one thread's neighbour indices, list after list
    int* data
    long long size
    long long capacity

ctypedef struct DensityLists:
    ListArena* arenas          # one per thread
    int n_arenas
    long long* offset          # per particle: its list's start in arenas[arena[i]]
    int* count
    int* arena
    double* H                  # the support radius the list is for (NaN: no list)
    double* x_copy             # positions when the density call ended
    int n
    int valid                  # 1 after a density call; x_copy tells whether a position changed


cdef void density_lists_free(DensityLists* d) noexcept nogil:
    cdef int k
    if d.arenas != NULL:
        for k in range(d.n_arenas):
            free(d.arenas[k].data)
    free(d.arenas)
    free(d.offset)
    free(d.count)
    free(d.arena)
    free(d.H)
    free(d.x_copy)
    d.arenas = NULL
    d.offset = NULL
    d.count = NULL
    d.arena = NULL
    d.H = NULL
    d.x_copy = NULL
    d.n_arenas = 0
    d.n = 0
    d.valid = 0


cdef int density_lists_start(DensityLists* d, int n, int n_threads) noexcept nogil:
    """Empty lists for n particles and n_threads threads. Returns -1 on allocation failure."""
    cdef int k
    if d.n != n or d.n_arenas < n_threads:
        density_lists_free(d)
        d.arenas = <ListArena*> malloc(n_threads * sizeof(ListArena))
        d.offset = <long long*> malloc(n * sizeof(long long))
        d.count = <int*> malloc(n * sizeof(int))
        d.arena = <int*> malloc(n * sizeof(int))
        d.H = <double*> malloc(n * sizeof(double))
        d.x_copy = <double*> malloc(3 * n * sizeof(double))
        if d.arenas == NULL or d.offset == NULL or d.count == NULL or d.arena == NULL or \
                d.H == NULL or d.x_copy == NULL:
            free(d.arenas)
            d.arenas = NULL
            density_lists_free(d)
            return -1
        for k in range(n_threads):
            d.arenas[k].data = NULL
            d.arenas[k].capacity = 0
        d.n_arenas = n_threads
        d.n = n
    for k in range(d.n_arenas):
        d.arenas[k].size = 0
    for k in prange(n, schedule="static"):
        d.H[k] = NAN
    d.valid = 0
    return 0


cdef inline void density_lists_record(DensityLists* d, int tid, int i, double H,
                                      const Neighbours* nb) noexcept nogil:
    """Keep i's gather list (found for support H) in thread tid's arena (none if out of memory)."""
    cdef ListArena* a = &d.arenas[tid]
    cdef long long cap
    cdef int* grown
    d.H[i] = NAN
    if a.size + nb.n > a.capacity:
        cap = 2 * (a.size + nb.n) + 4096
        grown = <int*> realloc(a.data, cap * sizeof(int))
        if grown == NULL:
            return
        a.data = grown
        a.capacity = cap
    memcpy(a.data + a.size, nb.j, nb.n * sizeof(int))
    d.offset[i] = a.size
    d.count[i] = nb.n
    d.arena[i] = tid
    d.H[i] = H
    a.size += nb.n


cdef class SchemeState:
    """Compiled state of one scheme bound to one particle set: C views of its fields and params."""
    cdef Ctx x
    cdef DensityLists lists
    cdef readonly object particles
    cdef readonly object kernel
    # per-particle scratch of the loops, kept between calls so that a call costs what its active
    # particles need: flags all zero between calls; left/right are read for active particles only
    cdef object flags
    cdef object left
    cdef object right

    def __cinit__(self):
        self.lists.arenas = NULL
        self.lists.offset = NULL
        self.lists.count = NULL
        self.lists.arena = NULL
        self.lists.H = NULL
        self.lists.x_copy = NULL
        self.lists.n_arenas = 0
        self.lists.n = 0
        self.lists.valid = 0

    def __dealloc__(self):
        density_lists_free(&self.lists)

    def __init__(self, particles, KernelFunction kernel, dict core_params, dict scheme_params,
                 double gamma):
        if CORE_ABI_VERSION != core_abi_version():
            raise ImportError(f"this scheme module was compiled against core ABI {CORE_ABI_VERSION}, "
                              f"the installed core is ABI {core_abi_version()}: rebuild the plugin")
        self.particles = particles
        self.kernel = kernel
        self.flags = np.zeros(particles.n, dtype=np.uint8)
        self.left = np.zeros(particles.n)
        self.right = np.zeros(particles.n)
        fill_core_fields(&self.x.c, particles, gamma)
        self.x.k = kernel.k
        self.x.cp.eta_d = kernel.k.eta_d
        self.x.cp.h_tolerance = core_params["h_tolerance"]
        self.x.cp.h_max = core_params["h_max"]
        self.x.cp.h_min = core_params["h_min"]
        self.x.cp.cfl = core_params["CFL_condition"]
        self.x.cp.log_volume_change = log(core_params["max_volume_change"]) / particles.dim
        self.x.cp.u_min = core_params["u_min"]
        self.x.cp.time_base = core_params.get("time_base", 0.0)
        self.x.cp.max_iterations = core_params["max_ghost_iterations"]
        self.x.cp.mass_weighted_ngb = 1 if core_params["use_mass_weighted_num_ngb"] else 0
        fill_scheme_fields(&self.x.s, particles)
        fill_scheme_params(&self.x.sp, scheme_params)

    def set_time_base(self, double time_base):
        self.x.cp.time_base = time_base


ctypedef struct LoopBuffers:
    Candidates group     # the current group's candidate leaves (and their particles' rows)
    Neighbours nb        # the current particle's neighbours


cdef inline LoopBuffers* loop_buffers_new() noexcept nogil:
    """A thread's candidate and neighbour buffers, or NULL when out of memory."""
    cdef LoopBuffers* b = <LoopBuffers*> malloc(sizeof(LoopBuffers))
    if b == NULL:
        return NULL
    if candidates_init(&b.group, 256) != 0:
        free(b)
        return NULL
    if neighbours_init(&b.nb, 1024) != 0:
        candidates_free(&b.group)
        free(b)
        return NULL
    return b


cdef inline void loop_buffers_free(LoopBuffers* b) noexcept nogil:
    if b != NULL:
        candidates_free(&b.group)
        neighbours_free(&b.nb)
        free(b)


cdef inline double flagged_reach(const Ctx* x, const TreeNode* node, const unsigned char* flags) noexcept nogil:
    """Largest support radius of the node's flagged particles (0 if none)."""
    cdef double reach = 0.0
    cdef int i
    for i in range(node.start, node.start + node.count):
        if flags[i]:
            reach = dmax(reach, support(x, i))
    return reach


cdef inline int start_group(const Ctx* x, const TreeData* t, const TreeNode* group, double reach,
                            bint symmetric, LoopBuffers* b) noexcept nogil:
    """The candidates of a group whose flagged particles reach `reach`. Returns -1 on failure."""
    if group_candidates(t, group.lo, group.hi, reach, symmetric, x.c.x, x.c.h, x.k.gamma, &b.group) != 0:
        return -1
    return neighbours_reserve(&b.nb, b.group.n_particles)


# ------------------------------------------------------------------------------------------------
# Density loop and smoothing-length iteration

cdef inline int density_update_particle(Ctx* x, const TreeData* t, int i, const Candidates* cand,
                                        Neighbours* nb, DensityLists* lists, int tid, double* left,
                                        double* right) noexcept nogil:
    """Density sums of i at its current h, then one Newton step. Returns 1 if accepted."""
    cdef CoreFields* c = &x.c
    cdef int d = c.dim, q, j
    cdef double h_old = c.h[i], hinv = 1.0 / h_old, H = x.k.gamma * h_old
    cdef double r, ui, wi, wi_du
    cdef double wc = 0.0, wc_dh = 0.0, rs = 0.0, rs_dh = 0.0, dwdh
    cdef DensityAcc acc
    find_neighbours(t, c.x, c.h, x.k.gamma, i, H, False, cand, nb)
    if lists != NULL:
        density_lists_record(lists, tid, i, H, nb)
    init(x, i, &acc)
    for q in range(nb.n):
        j = nb.j[q]
        r = sqrt(nb.r2[q])
        ui = r * hinv
        kernel_deval(&x.k, ui, &wi, &wi_du)
        dwdh = d * wi + ui * wi_du
        wc += wi
        wc_dh -= dwdh
        rs += c.m[j] * wi
        rs_dh -= c.m[j] * dwdh
        density_pair(x, i, j, r, &nb.dx[3 * q], wi, wi_du, &acc)

    cdef bint no_ngb = wc < 1e-5 * x.k.w_root
    cdef double h_new, f, fp, hd_inv, h
    cdef double eta_d = x.cp.eta_d, N
    if no_ngb:
        h_new = 2.0 * h_old
    else:
        wc += x.k.w_root
        wc_dh -= d * x.k.w_root
        rs += c.m[i] * x.k.w_root
        rs_dh -= d * c.m[i] * x.k.w_root
        hd_inv = 1.0 / pow_dim(h_old, d)
        c.rho[i] = rs * hd_inv
        c.rho_dh[i] = rs_dh * hd_inv * hinv
        c.wcount[i] = wc * hd_inv
        c.wcount_dh[i] = wc_dh * hd_inv * hinv
        if x.cp.mass_weighted_ngb:
            c.wcount[i] = c.rho[i] / c.m[i]
            c.wcount_dh[i] = c.rho_dh[i] / c.m[i]
        end_density(x, i, &acc)
        N = c.wcount[i] * pow_dim(h_old, d)
        f = N - eta_d
        fp = (c.wcount_dh[i] * h_old + d * c.wcount[i]) * pow_dim(h_old, d) * hinv
        if N < eta_d:
            left[i] = dmax(left[i], h_old)
        if N > eta_d:
            right[i] = dmin(right[i], h_old)
        if (h_old >= x.cp.h_max and f < 0.0) or (h_old <= x.cp.h_min and f > 0.0):
            return 1
        h_new = h_old - f / (fp + FLT_MIN)
        h_new = dmin(dmax(h_new, 0.5 * h_old), 2.0 * h_old)
        h_new = dmin(dmax(h_new, left[i]), right[i])

    if fabs(h_new - h_old) <= x.cp.h_tolerance * h_old:
        return 1
    if (h_new == left[i] and h_old == right[i]) or (h_old == left[i] and h_new == right[i]):
        h = ((pow_dim(left[i], d) + pow_dim(right[i], d)) * 0.5) ** (1.0 / d)
    else:
        h = h_new
    if x.cp.h_min < h < x.cp.h_max:
        c.h[i] = h
        return 0
    if h <= x.cp.h_min:
        c.h[i] = x.cp.h_min
        return 1
    c.h[i] = x.cp.h_max
    if no_ngb:
        has_no_neighbours(x, i)
    return 1


cdef int density_pass(Ctx* x, const TreeData* t, const int* groups, int n_groups,
                      unsigned char* pending, DensityLists* lists, double* left,
                      double* right) noexcept nogil:
    """One iteration over the pending particles of the given groups (keeping their gather lists
    in `lists` unless NULL). Returns -1 on failure."""
    cdef int gi, i, tid
    cdef int failed[1]
    cdef double reach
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
            reach = flagged_reach(x, group, pending)
            if reach == 0.0:
                continue
            if start_group(x, t, group, reach, False, buf) != 0:
                failed[0] = 1
                continue
            for i in range(group.start, group.start + group.count):
                if not pending[i]:
                    continue
                if density_update_particle(x, t, i, &buf.group, &buf.nb, lists, tid, left, right):
                    pending[i] = 0
        loop_buffers_free(buf)
    return -failed[0]


def run_density(SchemeState state, Tree tree, cnp.ndarray[int, ndim=1] active, h_seen=None):
    """Density loop with the smoothing-length iteration for the active particles (tree order
    indices), then the scheme's prepare hook (after_density). Returns the number of iterations used; raises
    RuntimeError naming the particles that did not converge. `h_seen` (optional float array over
    all particles) receives, for the active ones, the largest h at which their sums were taken
    (an MPI rank checks with it that its halo covered every iteration)."""
    pending_arr, left_arr, right_arr = state.flags, state.left, state.right
    pending_arr[active] = 1
    try:
        return _density(state, tree, active, h_seen, pending_arr, left_arr, right_arr)
    finally:
        pending_arr[active] = 0


cdef int _density(SchemeState state, Tree tree, cnp.ndarray[int, ndim=1] active, h_seen, pending_arr,
                  left_arr, right_arr) except -1:
    cdef Ctx* x = &state.x
    cdef int n = x.c.n, n_act = active.shape[0], k
    left_arr[active] = 0.0
    right_arr[active] = x.cp.h_max
    cdef unsigned char[::1] pending = pending_arr
    cdef double[::1] left = left_arr, right = right_arr
    cdef int[::1] act = active
    cdef int[::1] leaves
    cdef DensityLists* lists = NULL
    refit(state, tree)
    if KEEP_DENSITY_LISTS:
        lists = &state.lists
        if density_lists_start(lists, n, max_threads()) != 0:
            lists = NULL
    cdef int passes = 0
    todo = active if np.all(active[1:] > active[:-1]) else np.unique(active)
    h_arr = state.particles.h
    if h_seen is not None:
        h_seen[todo] = h_arr[todo]
    while todo.size and passes < x.cp.max_iterations:
        leaves = active_groups(tree, todo)
        with nogil:
            if density_pass(x, &tree.data, &leaves[0], leaves.shape[0], &pending[0], lists,
                            &left[0], &right[0]) != 0:
                with gil:
                    raise MemoryError("density loop: out of memory for neighbour candidates")
        passes += 1
        todo = todo[pending_arr[todo] != 0]
        if h_seen is not None:
            h_seen[todo] = np.maximum(h_seen[todo], h_arr[todo])
    if todo.size:
        from sphcore.run_errors import SmoothingLengthError
        ids = state.particles.ids[todo[:10]].tolist()
        raise SmoothingLengthError(
            f"smoothing-length iteration did not converge after {x.cp.max_iterations} iterations "
            f"for {todo.size} particle(s); ids {ids}, h {state.particles.h[todo[:10]].tolist()}, "
            f"n {state.particles['n'][todo[:10]].tolist()} (raise SPH:max_ghost_iterations or check the ICs)")
    with nogil:
        for k in prange(n_act, schedule="static"):
            after_density(x, act[k])
    if lists != NULL and n > 0:
        memcpy(lists.x_copy, x.c.x, 3 * n * sizeof(double))
        lists.valid = 1
    return passes


cdef object active_groups(Tree tree, active):
    """Sorted query-group numbers holding at least one of the given particles (linear time when
    the particles come in tree order, as the integrator gives them: groups are index ranges)."""
    group_of = np.asarray(<int[:tree.data.n]> tree.data.group_of)
    g = group_of[active]
    if g.size > 1 and np.all(g[1:] >= g[:-1]):
        return np.ascontiguousarray(g[np.concatenate(([True], g[1:] != g[:-1]))], dtype=np.int32)
    return np.unique(g).astype(np.int32)


def refit(SchemeState state, Tree tree):
    """Refit the tree's boxes and H_max to the current positions and smoothing lengths."""
    p = state.particles
    tree.refit(p.x, state.kernel.gamma * p.h)


# ------------------------------------------------------------------------------------------------
# Per-particle operations of the integrator

def run_drift(SchemeState state, double dt, int first=0, int last=-1):
    """Drift every particle by dt: x += v_full dt, v += a dt, the scheme's predictions; positions
    on periodic axes are wrapped back into [0, L) (a drift moves a particle less than one box).
    Returns the largest |v_full|^2 of particles first..last-1 (last = -1: to the end), which the
    drift leaves unchanged."""
    cdef Ctx* x = &state.x
    cdef CoreFields* c = &x.c
    cdef int i, k, tid
    cdef double L, xk, v2
    if last < 0:
        last = c.n
    v2_max = np.zeros(max_threads())
    cdef double[::1] vm = v2_max
    with nogil, parallel():
        tid = threadid()
        for i in prange(c.n, schedule="static"):
            if first <= i < last:
                v2 = c.v_full[3 * i] * c.v_full[3 * i] + c.v_full[3 * i + 1] * c.v_full[3 * i + 1] \
                    + c.v_full[3 * i + 2] * c.v_full[3 * i + 2]
                if v2 > vm[tid]:
                    vm[tid] = v2
            for k in range(3):
                xk = c.x[3 * i + k] + c.v_full[3 * i + k] * dt
                if c.periodic[k]:
                    L = c.box[k]
                    if xk >= L or xk < 0.0:    # what np.mod gives, without its Python cost
                        xk = fmod(xk, L)
                        if xk < 0.0:
                            xk = xk + L
                        if xk >= L:          # a tiny negative position rounds to L
                            xk = 0.0
                c.x[3 * i + k] = xk
                c.v[3 * i + k] += c.a[3 * i + k] * dt
            predict_extra(x, i, dt)
            if c.h[i] > x.cp.h_max:          # the drift may not carry h past h_max
                c.h[i] = x.cp.h_max
    return float(v2_max.max())


def run_kick(SchemeState state, cnp.ndarray[int, ndim=1] active, cnp.ndarray[double, ndim=1] dt):
    """Kick particle active[k] by dt[k] (may be negative: the limiter undoes kicks):
    v_full += a dt and the scheme's kick of its thermodynamic variable."""
    cdef Ctx* x = &state.x
    cdef CoreFields* c = &x.c
    cdef int[::1] act = active
    cdef double[::1] dtv = dt
    cdef int n_act = act.shape[0], kk, i, k
    if dt.shape[0] != n_act:
        raise ValueError("kick: one time-step per particle")
    with nogil:
        for kk in prange(n_act, schedule="static"):
            i = act[kk]
            for k in range(3):
                c.v_full[3 * i + k] += c.a[3 * i + k] * dtv[kk]
            kick_extra(x, i, dtv[kk])


def run_reset_predicted(SchemeState state, cnp.ndarray[int, ndim=1] active):
    """After kick2: predicted values become the full ones (v = v_full, scheme variables)."""
    cdef Ctx* x = &state.x
    cdef CoreFields* c = &x.c
    cdef int[::1] act = active
    cdef int n_act = act.shape[0], kk, i, k
    with nogil:
        for kk in prange(n_act, schedule="static"):
            i = act[kk]
            for k in range(3):
                c.v[3 * i + k] = c.v_full[3 * i + k]
            reset_predicted_values(x, i)


def run_timesteps(SchemeState state, cnp.ndarray[int, ndim=1] active):
    """Time-step of each active particle: min(CFL, h-change limit, scheme limit) [time]."""
    cdef Ctx* x = &state.x
    cdef CoreFields* c = &x.c
    cdef int[::1] act = active
    cdef int n_act = act.shape[0], kk, i
    out = np.empty(n_act)
    cdef double[::1] dt = out
    cdef double dt_cfl, dt_h
    with nogil:
        for kk in prange(n_act, schedule="static"):
            i = act[kk]
            dt_cfl = 2.0 * x.cp.cfl * support(x, i) / c.vsig[i]
            dt_h = INFINITY
            if c.dh_dt[i] != 0.0:
                dt_h = fabs(x.cp.log_volume_change * c.h[i] / c.dh_dt[i])
            dt[kk] = dmin(dmin(dt_cfl, dt_h), compute_timestep(x, i))
    return out


def run_convert_quantities(SchemeState state):
    """The scheme's convert_quantities of every particle, once, after the first density pass."""
    cdef Ctx* x = &state.x
    cdef int i
    with nogil:
        for i in prange(x.c.n, schedule="static"):
            convert_quantities(x, i)


# ------------------------------------------------------------------------------------------------
# Energy access of effects (cooling, feedback, glass relaxation), in the specific internal energy u
# whatever the scheme evolves

cdef object checked_indices(SchemeState state, idx):
    """idx as a C int array after checking that it holds particle indices."""
    arr = np.ascontiguousarray(np.atleast_1d(idx), dtype=np.intc)
    if arr.ndim != 1:
        raise ValueError(f"particle indices must be one-dimensional, got shape {arr.shape}")
    if arr.size and (arr.min() < 0 or arr.max() >= state.x.c.n):
        raise IndexError(f"particle index out of range [0, {state.x.c.n}): "
                         f"{arr[(arr < 0) | (arr >= state.x.c.n)][:5].tolist()}")
    return arr


cdef object checked_energies(object idx, values, str what):
    """values broadcast to one finite float per index of idx."""
    arr = np.empty(idx.shape[0])
    arr[:] = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: values must be finite, got {arr[~np.isfinite(arr)][:5].tolist()}")
    return arr


def run_energy_rate(SchemeState state, idx):
    """du/dt of particles idx implied by the last force loop and the effects' rates [L^2/t^3]."""
    cdef Ctx* x = &state.x
    cdef int[::1] ii = checked_indices(state, idx)
    out = np.empty(ii.shape[0])
    cdef double[::1] o = out
    cdef int k
    with nogil:
        for k in range(ii.shape[0]):
            o[k] = energy_rate(x, ii[k])
    return out


def run_full_energy(SchemeState state, idx):
    """u of particles idx at their last kick (not predicted) [L^2/t^2]."""
    cdef Ctx* x = &state.x
    cdef int[::1] ii = checked_indices(state, idx)
    out = np.empty(ii.shape[0])
    cdef double[::1] o = out
    cdef int k
    with nogil:
        for k in range(ii.shape[0]):
            o[k] = full_energy(x, ii[k])
    return out


def run_add_energy_rate(SchemeState state, idx, du_dt):
    """Add an effect's du/dt [L^2/t^3] to particles idx, in the scheme's own variable."""
    cdef Ctx* x = &state.x
    arr = checked_indices(state, idx)
    cdef int[::1] ii = arr
    cdef double[::1] du = checked_energies(arr, du_dt, "add_energy_rate")
    cdef int k
    with nogil:
        for k in range(ii.shape[0]):
            add_energy_rate(x, ii[k], du[k])


def run_feedback_reset(SchemeState state, idx, u_new):
    """Inject energy: the scheme's feedback_reset of particles idx to the specific energies u_new
    [L^2/t^2] (switches, pressure, signal velocity). Flagging them for time-step synchronisation is
    the caller's job."""
    cdef Ctx* x = &state.x
    arr = checked_indices(state, idx)
    u = checked_energies(arr, u_new, "feedback_reset")
    if np.any(u < 0.0):
        raise ValueError(f"feedback_reset: u_new must be >= 0, got {u[u < 0.0][:5].tolist()}")
    cdef int[::1] ii = arr
    cdef double[::1] uu = u
    cdef int k
    with nogil:
        for k in range(ii.shape[0]):
            feedback_reset(x, ii[k], uu[k])
