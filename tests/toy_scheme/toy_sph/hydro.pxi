# Pressure-only SPH: a_i = -sum_j m_j (P_i/rho_i^2 W'_i + P_j/rho_j^2 W'_j) r_ij / r and
# du_i/dt = sum_j m_j (P_i/rho_i^2) W'_i (v_ij . r_ij) / r, on the core's density sums and h iteration.
from libc.math cimport INFINITY
from sphcore.hydro_blocks cimport (PairGeometry, ideal_gas_thermo, no_neighbour_densities,
                                   pair_geometry, store_acceleration, zero3)
from sphcore.kernels cimport dmax

ctypedef struct DensityAcc:
    char nothing         # the core's density sums are all this scheme needs

ctypedef struct ForceAcc:
    double a[3]
    double du_dt
    double dh_dt
    double vsig
    double h_inv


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


cdef inline void reset_acceleration(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    zero3(a.a)
    a.du_dt = 0.0
    a.dh_dt = 0.0
    a.vsig = 2.0 * x.c.c[i]
    a.h_inv = 1.0 / x.c.h[i]


cdef inline void force_pair(Ctx* x, int i, int j, double r, const double* dx,
                            ForceAcc* a) noexcept nogil:
    cdef PairGeometry g
    pair_geometry(&x.k, &x.c, i, j, r, dx, a.h_inv, &g)
    cdef double mj = x.c.m[j]
    cdef double P_term = x.s.P_rho2[i] * g.wi_dr * g.r_inv
    cdef double acc = P_term + x.s.P_rho2[j] * g.wj_dr * g.r_inv
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.du_dt += mj * P_term * g.dvdr
    a.dh_dt -= mj * g.dvdr * g.r_inv * g.wi_dr / x.c.rho[j]
    a.vsig = dmax(a.vsig, x.c.c[i] + x.c.c[j])


cdef inline void end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    store_acceleration(&x.c, i, a.a, a.dh_dt)
    x.s.du_dt[i] = a.du_dt
    x.c.vsig[i] = a.vsig


cdef inline void predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    x.c.u[i] = dmax(x.c.u[i] + x.s.du_dt[i] * dt, x.cp.u_min)
    set_pressure(x, i)


cdef inline void kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    x.s.u_full[i] = dmax(dmax(x.s.u_full[i] + x.s.du_dt[i] * dt, 0.5 * x.s.u_full[i]), x.cp.u_min)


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
