# The context every hook and pair interaction of a scheme receives, and its accessors. Included by
# the generated module of a scheme after its `SchemeFields` and `SchemeParams` structs.
from sphcore.core_fields cimport CoreFields, CoreParams
from sphcore.kernels cimport Kernel

ctypedef struct Ctx:
    CoreFields c         # the core's fields (x.c.rho, x.c.h, ...) and gamma, box
    CoreParams cp        # the core's parameters (u_min, h_max, time_base, ...)
    Kernel k             # the kernel
    SchemeFields s       # the scheme's declared fields
    SchemeParams sp      # the scheme's declared parameters


cdef inline double particle_dt(const Ctx* x, int i) noexcept nogil:
    """Length of particle i's current time-step (0 for bin 0)."""
    cdef int b = x.c.time_bin[i]
    if b <= 0:
        return 0.0
    return (<double> (1ULL << (b + 1))) * x.cp.time_base


cdef inline double support(const Ctx* x, int i) noexcept nogil:
    """Compact support radius H_i = gamma_K h_i."""
    return x.k.gamma * x.c.h[i]
