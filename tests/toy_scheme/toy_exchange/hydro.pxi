# Isothermal toy gas on the pair-exchange loop: pair (l, r) gives l the momentum
# F_lr min(dt_l, dt_r), F_lr = -m_l m_r (P_l/rho_l^2 W'_l + P_r/rho_r^2 W'_r) (x_l - x_r) / r, and r
# minus that; a particle's kick applies its pending momentum. u changes only through effects.
from libc.math cimport INFINITY
from sphcore.hydro_blocks cimport ideal_gas_thermo, kernel_dr, no_neighbour_densities
from sphcore.kernels cimport dmax, dmin

ctypedef struct DensityAcc:
    char nothing         # the core's density sums are all this scheme needs

ctypedef struct ExchangeAcc:
    double dp[3]
    double vsig


cdef inline void set_pressure(Ctx* x, int i) noexcept nogil:
    x.s.P_rho2[i] = ideal_gas_thermo(&x.c, i)


cdef inline void init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    pass


cdef inline void density_pair(Ctx* x, int i, int j, double r, const double* dx, double wi,
                              double wi_du, DensityAcc* a) noexcept nogil:
    pass


cdef inline void end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    pass


cdef inline void has_no_neighbours(Ctx* x, int i) noexcept nogil:
    no_neighbour_densities(&x.c, &x.k, i)


cdef inline void prepare_force(Ctx* x, int i) noexcept nogil:
    set_pressure(x, i)


cdef inline void reset_exchange(Ctx* x, int k, ExchangeAcc* a) noexcept nogil:
    a.dp[0] = 0.0
    a.dp[1] = 0.0
    a.dp[2] = 0.0
    a.vsig = 2.0 * x.c.c[k]


cdef inline void exchange_pair(Ctx* x, int l, int r, double dist, const double* dx, double sign,
                               ExchangeAcc* a) noexcept nogil:
    cdef int d = x.c.dim
    cdef double dt = dmin(particle_dt(x, l), particle_dt(x, r))
    cdef double r_inv = 1.0 / dist if dist > 0.0 else 0.0
    cdef double f = (-x.c.m[l] * x.c.m[r] * dt * r_inv
                     * (x.s.P_rho2[l] * kernel_dr(&x.k, d, dist, 1.0 / x.c.h[l])
                        + x.s.P_rho2[r] * kernel_dr(&x.k, d, dist, 1.0 / x.c.h[r])))
    a.dp[0] += sign * (f * dx[0])
    a.dp[1] += sign * (f * dx[1])
    a.dp[2] += sign * (f * dx[2])
    a.vsig = dmax(a.vsig, x.c.c[l] + x.c.c[r])


cdef inline void end_exchange(Ctx* x, int k, ExchangeAcc* a) noexcept nogil:
    x.s.dp[3 * k] += a.dp[0]
    x.s.dp[3 * k + 1] += a.dp[1]
    x.s.dp[3 * k + 2] += a.dp[2]
    x.c.vsig[k] = a.vsig


cdef inline void predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    x.c.u[i] = dmax(x.c.u[i] + x.s.du_dt[i] * dt, x.cp.u_min)
    set_pressure(x, i)


cdef inline void kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    """Apply the pending momentum (the core's acceleration is zero) and the effects' du/dt."""
    cdef int k
    for k in range(3):
        x.c.v_full[3 * i + k] += x.s.dp[3 * i + k] / x.c.m[i]
        x.s.dp[3 * i + k] = 0.0
    x.s.u_full[i] = dmax(x.s.u_full[i] + x.s.du_dt[i] * dt, x.cp.u_min)


cdef inline void reset_predicted_values(Ctx* x, int i) noexcept nogil:
    x.c.u[i] = x.s.u_full[i]
    set_pressure(x, i)


cdef inline double compute_timestep(Ctx* x, int i) noexcept nogil:
    return INFINITY


cdef inline void convert_quantities(Ctx* x, int i) noexcept nogil:
    x.c.u[i] = dmax(x.c.u[i], x.cp.u_min)
    x.s.u_full[i] = x.c.u[i]
    set_pressure(x, i)


cdef inline void feedback_reset(Ctx* x, int i, double u_new) noexcept nogil:
    x.c.u[i] = u_new
    x.s.u_full[i] = u_new
    set_pressure(x, i)


cdef inline double energy_rate(Ctx* x, int i) noexcept nogil:
    return x.s.du_dt[i]


cdef inline double full_energy(Ctx* x, int i) noexcept nogil:
    return x.s.u_full[i]


cdef inline void add_energy_rate(Ctx* x, int i, double du_dt) noexcept nogil:
    x.s.du_dt[i] += du_dt
