"""Traditional SPH (SWIFT `Minimal`): density-energy, fixed viscosity with a Balsara switch.

Equations: spec/schemes.md section 1 (Price 2012 eqs. 27, 43-45, 101, 103, 104; beta_V = 3, no
conduction). Each hook below is one step of that section.
"""
from libc.math cimport INFINITY, sqrt
from sphcore.core_fields cimport CoreFields, CoreParams, field_ptr
from sphcore.kernels cimport Kernel, kernel_dwdu, pow_dim, dmax as fmax, dmin as fmin
from sphcore.sph_common cimport (accumulate_div_curl, balsara, drift_factor, finish_div_curl,
                                 grad_h_density_energy, kernel_dr, pair_dvdr, sound_speed)

ctypedef struct SchemeFields:
    double* u_full       # specific internal energy at the last kick [L^2/t^2]
    double* du_dt        # [L^2/t^3]
    double* div_v        # velocity divergence [1/t]
    double* curl_v       # (n, 3) velocity curl [1/t]
    double* F            # grad-h term F_i (kernels.md section 6) [M]
    double* B            # alpha * Balsara factor
    double* P_rho2       # P / rho^2, cached for the force loop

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

ctypedef struct SchemeParams:
    double alpha         # fixed viscosity alpha
    double beta_V        # signal-velocity coefficient (3)

include "sphcore/templates/context.pxi"
include "sphcore/templates/div_curl_density.pxi"


cdef int scheme_fill_fields(SchemeFields* s, object p) except -1:
    s.u_full = field_ptr(p, "u_full", 1)
    s.du_dt = field_ptr(p, "du_dt", 1)
    s.div_v = field_ptr(p, "div_v", 1)
    s.curl_v = field_ptr(p, "curl_v", 3)
    s.F = field_ptr(p, "F", 1)
    s.B = field_ptr(p, "B", 1)
    s.P_rho2 = field_ptr(p, "P_rho2", 1)
    return 0


cdef int scheme_fill_params(SchemeParams* sp, dict params) except -1:
    sp.alpha = params["viscosity_alpha"]
    sp.beta_V = 3.0
    return 0


cdef inline void set_pressure(Ctx* x, int i) noexcept nogil:
    """P = (gamma-1) rho u, c = sqrt(gamma P / rho)."""
    x.c.P[i] = (x.c.gamma - 1.0) * x.c.rho[i] * x.c.u[i]
    x.c.c[i] = sound_speed(x.c.gamma, x.c.P[i], x.c.rho[i])
    x.s.P_rho2[i] = x.c.P[i] / (x.c.rho[i] * x.c.rho[i])


# density loop ------------------------------------------------------------------------------------

cdef inline void scheme_no_neighbours(Ctx* x, int i) noexcept nogil:
    no_neighbour_densities(x, i)


cdef inline void scheme_prepare_after_density(Ctx* x, int i) noexcept nogil:
    """prepare_force (no gradient loop in this scheme); reset_acceleration is scheme_force_begin."""
    cdef double* cv = &x.s.curl_v[3 * i]
    set_pressure(x, i)
    x.s.F[i] = grad_h_density_energy(&x.c, i, x.cp.h_max)
    x.s.B[i] = x.sp.alpha * balsara(x.s.div_v[i], sqrt(cv[0] * cv[0] + cv[1] * cv[1] + cv[2] * cv[2]),
                                    x.c.c[i], x.c.h[i])


# force loop --------------------------------------------------------------------------------------

cdef inline void scheme_force_begin(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    a.a[0] = 0.0
    a.a[1] = 0.0
    a.a[2] = 0.0
    a.du_dt = 0.0
    a.dh_dt = 0.0
    a.vsig = 2.0 * x.c.c[i]
    a.h_inv = 1.0 / x.c.h[i]
    a.P_rho2 = x.s.P_rho2[i]
    a.F = x.s.F[i]
    a.B = x.s.B[i]
    a.m = x.c.m[i]
    a.c = x.c.c[i]


cdef inline void scheme_force_pair(Ctx* x, int i, int j, double r, const double* dx,
                                   ForceAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef int d = c.dim
    cdef double hj_inv = 1.0 / c.h[j]
    cdef double wi_dr = kernel_dr(&x.k, d, r, a.h_inv)
    cdef double wj_dr = kernel_dr(&x.k, d, r, hj_inv)
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double mj = c.m[j]
    cdef double f_ij = 1.0 - a.F / mj
    cdef double f_ji = 1.0 - x.s.F[j] / a.m
    cdef double dvdr = pair_dvdr(c, i, j, dx)
    cdef double mu = fmin(dvdr, 0.0) * r_inv
    cdef double vsig = a.c + c.c[j] - x.sp.beta_V * mu
    # Pi_ij = -(1/4)(B_i + B_j) vsig mu / rhobar with rhobar = (rho_i + rho_j)/2
    cdef double Pi = -0.5 * (a.B + x.s.B[j]) * vsig * mu / (c.rho[i] + c.rho[j])
    cdef double G = 0.5 * Pi * (f_ij * wi_dr + f_ji * wj_dr) * r_inv
    cdef double P_term = a.P_rho2 * f_ij * wi_dr * r_inv
    cdef double acc = P_term + x.s.P_rho2[j] * f_ji * wj_dr * r_inv + G
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.du_dt += mj * (P_term + 0.5 * G) * dvdr
    a.dh_dt -= mj * dvdr * r_inv * wi_dr * f_ij / c.rho[j]
    if vsig > a.vsig:
        a.vsig = vsig


cdef inline void scheme_end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    x.c.a[3 * i] = a.a[0]
    x.c.a[3 * i + 1] = a.a[1]
    x.c.a[3 * i + 2] = a.a[2]
    x.s.du_dt[i] = a.du_dt
    x.c.dh_dt[i] = a.dh_dt * x.c.h[i] / x.c.dim
    x.c.vsig[i] = a.vsig


# time integration --------------------------------------------------------------------------------

include "sphcore/templates/density_energy_integration.pxi"


cdef inline void scheme_convert_quantities(Ctx* x, int i) noexcept nogil:
    x.c.u[i] = fmax(x.c.u[i], x.cp.u_min)
    x.s.u_full[i] = x.c.u[i]
    set_pressure(x, i)


include "sphcore/templates/loops.pxi"


def feedback_reset(SchemeState state, int i, double u_new):
    """Energy injection into particle i: u = u_full = u_new, then P, c and vsig >= 2c (spec 1.9)."""
    cdef Ctx* x = &state.x
    x.c.u[i] = u_new
    x.s.u_full[i] = u_new
    set_pressure(x, i)
    x.c.vsig[i] = fmax(x.c.vsig[i], 2.0 * x.c.c[i])
