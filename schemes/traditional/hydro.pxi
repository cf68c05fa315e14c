# Traditional SPH (SWIFT `Minimal`): density-energy, fixed viscosity with a Balsara switch.
#
# Equations: docs/schemes/traditional.md (Price 2012 eqs. 27, 43-45, 101, 103, 104; beta_V = 3,
# no conduction). Each hook below is one step of it.
from libc.math cimport INFINITY
from sphcore.hydro_blocks cimport (DivCurl, PairGeometry, balsara, density_energy_drift,
                                   density_energy_kick, div_curl_end, div_curl_init, div_curl_pair,
                                   grad_h_density_energy, ideal_gas_thermo, no_neighbour_densities,
                                   pair_geometry, signal_velocity, signal_velocity_floor,
                                   store_acceleration, zero3, zero_div_curl)
from sphcore.kernels cimport dmax

ctypedef struct DensityAcc:
    DivCurl dc

ctypedef struct ForceAcc:
    double a[3]
    double du_dt
    double dh_dt
    double vsig
    double h_inv         # cached inputs of particle i
    double P_rho2
    double F
    double B
    double m
    double c


cdef inline void set_pressure(Ctx* x, int i) noexcept nogil:
    """P = (gamma-1) rho u, c = sqrt(gamma P / rho) and the cached P / rho^2."""
    x.s.P_rho2[i] = ideal_gas_thermo(&x.c, i)


# density loop ------------------------------------------------------------------------------------

cdef inline void init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    div_curl_init(&a.dc)


cdef inline void density_pair(Ctx* x, int i, int j, double r, const double* dx, double wi,
                              double wi_du, DensityAcc* a) noexcept nogil:
    div_curl_pair(&x.c, i, j, r, dx, wi_du, &a.dc)


cdef inline void end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    div_curl_end(&x.c, i, &a.dc, x.s.div_v, x.s.curl_v)


cdef inline void has_no_neighbours(Ctx* x, int i) noexcept nogil:
    """Self-only density; div v = curl v = 0."""
    no_neighbour_densities(&x.c, &x.k, i)
    zero_div_curl(i, x.s.div_v, x.s.curl_v)


cdef inline void prepare_force(Ctx* x, int i) noexcept nogil:
    """P, c, the grad-h term F and B = alpha times the Balsara factor (reset_acceleration is the
    force loop's)."""
    set_pressure(x, i)
    x.s.F[i] = grad_h_density_energy(&x.c, i, x.cp.h_max)
    x.s.B[i] = x.sp.alpha * balsara(x.s.div_v[i], &x.s.curl_v[3 * i], x.c.c[i], x.c.h[i])


# force loop --------------------------------------------------------------------------------------

cdef inline void reset_acceleration(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    zero3(a.a)
    a.du_dt = 0.0
    a.dh_dt = 0.0
    a.vsig = 2.0 * x.c.c[i]
    a.h_inv = 1.0 / x.c.h[i]
    a.P_rho2 = x.s.P_rho2[i]
    a.F = x.s.F[i]
    a.B = x.s.B[i]
    a.m = x.c.m[i]
    a.c = x.c.c[i]


cdef inline void force_pair(Ctx* x, int i, int j, double r, const double* dx,
                            ForceAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef PairGeometry g
    pair_geometry(&x.k, c, i, j, r, dx, a.h_inv, &g)
    cdef double mj = c.m[j]
    cdef double f_ij = 1.0 - a.F / mj
    cdef double f_ji = 1.0 - x.s.F[j] / a.m
    cdef double vsig = signal_velocity(a.c, c.c[j], g.mu)
    # Pi_ij = -(1/4)(B_i + B_j) vsig mu / rhobar with rhobar = (rho_i + rho_j)/2
    cdef double Pi = -0.5 * (a.B + x.s.B[j]) * vsig * g.mu / (c.rho[i] + c.rho[j])
    cdef double G = 0.5 * Pi * (f_ij * g.wi_dr + f_ji * g.wj_dr) * g.r_inv
    cdef double P_term = a.P_rho2 * f_ij * g.wi_dr * g.r_inv
    cdef double acc = P_term + x.s.P_rho2[j] * f_ji * g.wj_dr * g.r_inv + G
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.du_dt += mj * (P_term + 0.5 * G) * g.dvdr
    a.dh_dt -= mj * g.dvdr * g.r_inv * g.wi_dr * f_ij / c.rho[j]
    if vsig > a.vsig:
        a.vsig = vsig


cdef inline void end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    store_acceleration(&x.c, i, a.a, a.dh_dt)
    x.s.du_dt[i] = a.du_dt
    x.c.vsig[i] = a.vsig


# time integration --------------------------------------------------------------------------------

cdef inline void predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    """Drift u, h and rho; P, c; vsig >= 2c."""
    density_energy_drift(&x.c, &x.cp, i, dt, x.s.du_dt[i])
    set_pressure(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline void kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    density_energy_kick(x.s.u_full, x.s.du_dt, i, dt, x.cp.u_min)


cdef inline void reset_predicted_values(Ctx* x, int i) noexcept nogil:
    """u = u_full; P, c; vsig >= 2c."""
    x.c.u[i] = x.s.u_full[i]
    set_pressure(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline double compute_timestep(Ctx* x, int i) noexcept nogil:
    return INFINITY


cdef inline void convert_quantities(Ctx* x, int i) noexcept nogil:
    x.c.u[i] = dmax(x.c.u[i], x.cp.u_min)
    x.s.u_full[i] = x.c.u[i]
    set_pressure(x, i)


# feedback and the energy access of effects --------------------------------------------------------

cdef inline void feedback_reset(Ctx* x, int i, double u_new) noexcept nogil:
    """u = u_full = u_new, then P, c and vsig >= 2c."""
    x.c.u[i] = u_new
    x.s.u_full[i] = u_new
    set_pressure(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline double energy_rate(Ctx* x, int i) noexcept nogil:
    return x.s.du_dt[i]


cdef inline double full_energy(Ctx* x, int i) noexcept nogil:
    return x.s.u_full[i]


cdef inline void add_energy_rate(Ctx* x, int i, double du_dt) noexcept nogil:
    x.s.du_dt[i] += du_dt
