"""Pressure-only SPH: a_i = -sum_j m_j (P_i/rho_i^2 W'_i + P_j/rho_j^2 W'_j) r_ij / r,
du_i/dt = sum_j m_j (P_i/rho_i^2) W'_i (v_ij . r_ij) / r; the core's density sums and h iteration."""
from libc.math cimport INFINITY, sqrt
# context.pxi uses CoreFields, CoreParams and Kernel without cimporting them: the scheme must.
from sphcore.core_fields cimport CoreFields, CoreParams, field_ptr
from sphcore.kernels cimport Kernel, kernel_dwdu, pow_dim, dmax as fmax

ctypedef struct SchemeFields:
    double* u_full
    double* du_dt
    double* P_rho2

ctypedef struct SchemeParams:
    double unused        # a struct needs a member; the toy has no parameters

ctypedef struct DensityAcc:
    double unused        # the core's density sums are all this scheme needs

ctypedef struct ForceAcc:
    double a[3]
    double du_dt
    double dh_dt
    double vsig
    double h_inv
    double P_rho2
    double c

include "sphcore/templates/context.pxi"


cdef int scheme_fill_fields(SchemeFields* s, object p) except -1:
    s.u_full = field_ptr(p, "u_full", 1)
    s.du_dt = field_ptr(p, "du_dt", 1)
    s.P_rho2 = field_ptr(p, "P_rho2", 1)
    return 0


cdef int scheme_fill_params(SchemeParams* sp, dict params) except -1:
    sp.unused = 0.0
    return 0


cdef inline void set_pressure(Ctx* x, int i) noexcept nogil:
    x.c.P[i] = (x.c.gamma - 1.0) * x.c.rho[i] * x.c.u[i]
    x.c.c[i] = sqrt(x.c.gamma * x.c.P[i] / x.c.rho[i])
    x.s.P_rho2[i] = x.c.P[i] / (x.c.rho[i] * x.c.rho[i])


cdef inline void scheme_density_init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    a.unused = 0.0


cdef inline void scheme_density_pair(Ctx* x, int i, int j, double r, const double* dx,
                                     double wi, double wi_du, DensityAcc* a) noexcept nogil:
    pass


cdef inline void scheme_end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    pass


cdef inline void scheme_no_neighbours(Ctx* x, int i) noexcept nogil:
    cdef double hd_inv = 1.0 / pow_dim(x.c.h[i], x.c.dim)
    x.c.rho[i] = x.c.m[i] * x.k.w_root * hd_inv
    x.c.wcount[i] = x.k.w_root * hd_inv
    x.c.rho_dh[i] = 0.0
    x.c.wcount_dh[i] = 0.0


cdef inline void scheme_prepare_after_density(Ctx* x, int i) noexcept nogil:
    set_pressure(x, i)


cdef inline void scheme_force_begin(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    a.a[0] = 0.0
    a.a[1] = 0.0
    a.a[2] = 0.0
    a.du_dt = 0.0
    a.dh_dt = 0.0
    a.vsig = 2.0 * x.c.c[i]
    a.h_inv = 1.0 / x.c.h[i]
    a.P_rho2 = x.s.P_rho2[i]
    a.c = x.c.c[i]


cdef inline void scheme_force_pair(Ctx* x, int i, int j, double r, const double* dx,
                                   ForceAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef int d = c.dim
    cdef double hj_inv = 1.0 / c.h[j]
    cdef double wi_dr = kernel_dwdu(&x.k, r * a.h_inv) * pow_dim(a.h_inv, d) * a.h_inv
    cdef double wj_dr = kernel_dwdu(&x.k, r * hj_inv) * pow_dim(hj_inv, d) * hj_inv
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double mj = c.m[j]
    cdef double dvdr = ((c.v[3 * i] - c.v[3 * j]) * dx[0] + (c.v[3 * i + 1] - c.v[3 * j + 1]) * dx[1]
                        + (c.v[3 * i + 2] - c.v[3 * j + 2]) * dx[2])
    cdef double P_term = a.P_rho2 * wi_dr * r_inv
    cdef double acc = P_term + x.s.P_rho2[j] * wj_dr * r_inv
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.du_dt += mj * P_term * dvdr
    a.dh_dt -= mj * dvdr * r_inv * wi_dr / c.rho[j]
    a.vsig = fmax(a.vsig, a.c + c.c[j])


cdef inline void scheme_end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    x.c.a[3 * i] = a.a[0]
    x.c.a[3 * i + 1] = a.a[1]
    x.c.a[3 * i + 2] = a.a[2]
    x.s.du_dt[i] = a.du_dt
    x.c.dh_dt[i] = a.dh_dt * x.c.h[i] / x.c.dim
    x.c.vsig[i] = a.vsig


cdef inline void scheme_predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    x.c.u[i] = fmax(x.c.u[i] + x.s.du_dt[i] * dt, x.cp.u_min)
    set_pressure(x, i)


cdef inline void scheme_kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    x.s.u_full[i] = fmax(fmax(x.s.u_full[i] + x.s.du_dt[i] * dt, 0.5 * x.s.u_full[i]), x.cp.u_min)


cdef inline void scheme_reset_predicted(Ctx* x, int i) noexcept nogil:
    x.c.u[i] = x.s.u_full[i]
    set_pressure(x, i)


cdef inline double scheme_timestep(Ctx* x, int i) noexcept nogil:
    return INFINITY


cdef inline void scheme_convert_quantities(Ctx* x, int i) noexcept nogil:
    x.c.u[i] = fmax(x.c.u[i], x.cp.u_min)
    x.s.u_full[i] = x.c.u[i]
    set_pressure(x, i)


include "sphcore/templates/loops.pxi"
