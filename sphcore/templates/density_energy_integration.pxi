# Time-integration hooks of the density-energy schemes (spec/time_integration.md sections 2, 5, 6):
# predicted u, h and rho in the drift, u_full in the kicks, the reset after kick2. Include after the
# scheme has defined `set_pressure(Ctx* x, int i)` (P, c and any cached pressure terms); the
# scheme's SchemeFields must have `double* u_full` and `double* du_dt`.
from libc.math cimport INFINITY
from sphcore.kernels cimport dmax
from sphcore.sph_common cimport drift_factor


cdef inline void scheme_predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    """Drift u, h and rho (volume follows h^d); floor u after the density drift; P, c;
    vsig >= 2c. Switches are not drifted."""
    cdef double w = x.c.dh_dt[i] * dt / x.c.h[i]
    x.c.u[i] += x.s.du_dt[i] * dt
    x.c.h[i] *= drift_factor(w)
    x.c.rho[i] *= drift_factor(-x.c.dim * w)
    x.c.u[i] = dmax(x.c.u[i], x.cp.u_min)
    set_pressure(x, i)
    x.c.vsig[i] = dmax(x.c.vsig[i], 2.0 * x.c.c[i])


cdef inline void scheme_kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    """u_full += du/dt dt, losing at most half per kick, floored at u_min (then du/dt = 0)."""
    x.s.u_full[i] = dmax(x.s.u_full[i] + x.s.du_dt[i] * dt, 0.5 * x.s.u_full[i])
    if x.s.u_full[i] < x.cp.u_min:
        x.s.u_full[i] = x.cp.u_min
        x.s.du_dt[i] = 0.0


cdef inline void scheme_reset_predicted(Ctx* x, int i) noexcept nogil:
    """After kick2: u = u_full; P, c; vsig >= 2c."""
    x.c.u[i] = x.s.u_full[i]
    set_pressure(x, i)
    x.c.vsig[i] = dmax(x.c.vsig[i], 2.0 * x.c.c[i])


cdef inline double scheme_timestep(Ctx* x, int i) noexcept nogil:
    """No limit beyond the core's CFL and h-change criteria."""
    return INFINITY
