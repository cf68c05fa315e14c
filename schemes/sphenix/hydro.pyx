"""SPHENIX (SWIFT `src/hydro/SPHENIX`): density-energy SPH with viscosity and conduction switches.

Equations: spec/schemes.md section 2 (the SWIFT code is the specification). Each hook below is one
item of that section; the section number is given in its docstring. Non-cosmological (a = 1, H = 0):
the cosmology factors of section 0 are all 1 and are left out.

Guards added where SWIFT would produce 0/0 (they do not change any finite result):
* alpha_loc = 0 when the source S = 0 (SWIFT: alpha_max * 0 / (c^2 + 0), NaN only if c = 0);
* the alpha_D growth term is 0 when u_i = 0 (SWIFT divides by sqrt(u));
* alpha_D,ij = (alpha_D,i + alpha_D,j)/2 when P_i + P_j = 0 (then u_i = u_j = 0 and D_ij = 0).
"""
import warnings

from libc.math cimport INFINITY, fabs, sqrt
from sphcore.core_fields cimport CoreFields, CoreParams, field_ptr
from sphcore.kernels cimport Kernel, kernel_dwdu, pow_dim, dmax, dmin
from sphcore.sph_common cimport (accumulate_div_curl, balsara, drift_factor, finish_div_curl,
                                 grad_h_density_energy, kernel_dr, pair_dvdr, sound_speed)

#: alpha_V and alpha_D given to a particle heated by feedback (SWIFT compile-time constants).
ALPHA_V_FEEDBACK_RESET = 2.0
ALPHA_D_FEEDBACK_RESET = 0.0
#: beta_V of the signal velocity (SWIFT const_viscosity_beta).
BETA_V = 3.0

ctypedef struct SchemeFields:
    double* u_full          # specific internal energy at the last kick [L^2/t^2]
    double* du_dt           # [L^2/t^3]
    double* div_v           # velocity divergence [1/t]
    double* div_v_prev      # div_v at the previous active step [1/t]
    double* div_v_dt        # (div_v - div_v_prev) / Dt, diagnostic [1/t^2]
    double* curl_v          # (n, 3) velocity curl [1/t]
    double* alpha_V         # viscosity coefficient
    double* alpha_D         # diffusion (conduction) coefficient
    double* lap_u           # Laplacian of u (Brookshaw form) [1/t^2]
    double* alpha_V_maxngb  # max pre-update alpha_V over self and gradient neighbours
    double* F               # grad-h term F_i (kernels.md section 6) [M]
    double* b               # Balsara factor
    double* P_rho2          # P / rho^2, cached for the force loop

ctypedef struct GradientAcc:
    double vsig             # max signal velocity over gather neighbours
    double lap_u            # sum m_j (u_i - u_j) Wt'_i / (rho_j r), kernel units
    double alpha_max        # max alpha_V over self and neighbours
    double u                # cached inputs of particle i
    double c

ctypedef struct ForceAcc:
    double a[3]
    double du_dt
    double dh_dt
    double h_inv            # cached inputs of particle i
    double P
    double rho
    double P_rho2
    double F
    double b
    double alpha_V
    double alpha_D
    double m
    double c
    double u

ctypedef struct SchemeParams:
    double alpha_V_max
    double alpha_V_min
    double ell_V            # viscosity_length
    double beta_D
    double alpha_D_max
    double alpha_D_min
    double alpha_V_init
    double alpha_D_init
    double beta_V
    int limiter             # 1: SWIFT's shock-based diffusion limiter

include "sphcore/templates/context.pxi"
include "sphcore/templates/div_curl_density.pxi"


cdef int scheme_fill_fields(SchemeFields* s, object p) except -1:
    s.u_full = field_ptr(p, "u_full", 1)
    s.du_dt = field_ptr(p, "du_dt", 1)
    s.div_v = field_ptr(p, "div_v", 1)
    s.div_v_prev = field_ptr(p, "div_v_prev", 1)
    s.div_v_dt = field_ptr(p, "div_v_dt", 1)
    s.curl_v = field_ptr(p, "curl_v", 3)
    s.alpha_V = field_ptr(p, "alpha_V", 1)
    s.alpha_D = field_ptr(p, "alpha_D", 1)
    s.lap_u = field_ptr(p, "lap_u", 1)
    s.alpha_V_maxngb = field_ptr(p, "alpha_V_maxngb", 1)
    s.F = field_ptr(p, "F", 1)
    s.b = field_ptr(p, "b", 1)
    s.P_rho2 = field_ptr(p, "P_rho2", 1)
    return 0


cdef int scheme_fill_params(SchemeParams* sp, dict params) except -1:
    sp.alpha_V_init = params["viscosity_alpha"]
    sp.alpha_V_max = params["viscosity_alpha_max"]
    sp.alpha_V_min = params["viscosity_alpha_min"]
    sp.ell_V = params["viscosity_length"]
    sp.alpha_D_init = params["diffusion_alpha"]
    sp.beta_D = params["diffusion_beta"]
    sp.alpha_D_max = params["diffusion_alpha_max"]
    sp.alpha_D_min = params["diffusion_alpha_min"]
    sp.limiter = 1 if params["diffusion_limiter"] else 0
    sp.beta_V = BETA_V
    if not sp.alpha_V_max > 0.0:
        raise ValueError(f"SPH:viscosity_alpha_max must be > 0, got {sp.alpha_V_max}")
    if sp.limiter and ALPHA_V_FEEDBACK_RESET > sp.alpha_V_max:
        warnings.warn(
            f"sphenix: the feedback reset alpha_V = {ALPHA_V_FEEDBACK_RESET} exceeds "
            f"SPH:viscosity_alpha_max = {sp.alpha_V_max}; the diffusion limiter gives a negative "
            "alpha_D next to particles heated by feedback (as SWIFT does)", RuntimeWarning,
            stacklevel=2)
    return 0


cdef inline void set_pressure(Ctx* x, int i) noexcept nogil:
    """P = (gamma-1) rho u, c = sqrt(gamma P / rho), cached P / rho^2."""
    x.c.P[i] = (x.c.gamma - 1.0) * x.c.rho[i] * x.c.u[i]
    x.c.c[i] = sound_speed(x.c.gamma, x.c.P[i], x.c.rho[i])
    x.s.P_rho2[i] = x.c.P[i] / (x.c.rho[i] * x.c.rho[i])


# density loop (section 2.1) ----------------------------------------------------------------------

cdef inline void scheme_no_neighbours(Ctx* x, int i) noexcept nogil:
    """kernels.md section 5 plus vsig = 0, lap_u = 0 (section 2.6)."""
    no_neighbour_densities(x, i)
    x.c.vsig[i] = 0.0
    x.s.lap_u[i] = 0.0


cdef inline void scheme_prepare_after_density(Ctx* x, int i) noexcept nogil:
    """prepare_gradient (section 2.2): P, c, Balsara b (not times alpha), F."""
    cdef double* cv = &x.s.curl_v[3 * i]
    set_pressure(x, i)
    x.s.F[i] = grad_h_density_energy(&x.c, i, x.cp.h_max)
    x.s.b[i] = balsara(x.s.div_v[i], sqrt(cv[0] * cv[0] + cv[1] * cv[1] + cv[2] * cv[2]),
                       x.c.c[i], x.c.h[i])


# force loop (section 2.5) ------------------------------------------------------------------------

cdef inline void scheme_force_begin(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """reset_acceleration (a, du/dt, dh/dt = 0; vsig untouched) and i's cached inputs."""
    a.a[0] = 0.0
    a.a[1] = 0.0
    a.a[2] = 0.0
    a.du_dt = 0.0
    a.dh_dt = 0.0
    a.h_inv = 1.0 / x.c.h[i]
    a.P = x.c.P[i]
    a.rho = x.c.rho[i]
    a.P_rho2 = x.s.P_rho2[i]
    a.F = x.s.F[i]
    a.b = x.s.b[i]
    a.alpha_V = x.s.alpha_V[i]
    a.alpha_D = x.s.alpha_D[i]
    a.m = x.c.m[i]
    a.c = x.c.c[i]
    a.u = x.c.u[i]


cdef inline void scheme_force_pair(Ctx* x, int i, int j, double r, const double* dx,
                                   ForceAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef int d = c.dim
    cdef double hj_inv = 1.0 / c.h[j]
    cdef double wi_dr = kernel_dr(&x.k, d, r, a.h_inv)
    cdef double wj_dr = kernel_dr(&x.k, d, r, hj_inv)
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double mj = c.m[j]
    cdef double rho_j = c.rho[j]
    cdef double P_j = c.P[j]
    cdef double f_ij = 1.0 - a.F / mj
    cdef double f_ji = 1.0 - x.s.F[j] / a.m
    cdef double dvdr = pair_dvdr(c, i, j, dx)
    cdef double mu = dmin(dvdr, 0.0) * r_inv
    cdef double vsig = a.c + c.c[j] - x.sp.beta_V * mu
    cdef double rho_sum = a.rho + rho_j
    # Pi_ij = -(1/4)(alpha_i + alpha_j)(b_i + b_j) vsig mu / (rho_i + rho_j)
    cdef double Pi = (-0.25 * (a.alpha_V + x.s.alpha_V[j]) * (a.b + x.s.b[j]) * vsig * mu
                      / rho_sum)
    cdef double G = 0.5 * Pi * (f_ij * wi_dr + f_ji * wj_dr) * r_inv
    cdef double P_term = a.P_rho2 * f_ij * wi_dr * r_inv
    cdef double acc = P_term + x.s.P_rho2[j] * f_ji * wj_dr * r_inv + G
    cdef double P_sum, alpha_D_ij, v_D, D = 0.0
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    # conduction: pressure-weighted alpha_D,ij folded into v_D,ij
    P_sum = a.P + P_j
    if P_sum > 0.0:
        alpha_D_ij = (a.P * a.alpha_D + P_j * x.s.alpha_D[j]) / P_sum
    else:
        alpha_D_ij = 0.5 * (a.alpha_D + x.s.alpha_D[j])
    if alpha_D_ij != 0.0:
        v_D = 0.5 * alpha_D_ij * (sqrt(2.0 * fabs(a.P - P_j) / rho_sum) + fabs(dvdr) * r_inv)
        D = v_D * (a.u - c.u[j]) * (f_ij * wi_dr / a.rho + f_ji * wj_dr / rho_j)
    a.du_dt += mj * ((P_term + 0.5 * G) * dvdr + D)
    a.dh_dt -= mj * dvdr * r_inv * wi_dr / rho_j


cdef inline void scheme_end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """end_force: store; dh/dt *= h/d. vsig is not updated by the force loop."""
    x.c.a[3 * i] = a.a[0]
    x.c.a[3 * i + 1] = a.a[1]
    x.c.a[3 * i + 2] = a.a[2]
    x.s.du_dt[i] = a.du_dt
    x.c.dh_dt[i] = a.dh_dt * x.c.h[i] / x.c.dim


# time integration (section 2.6, time_integration.md sections 2 and 5) ----------------------------

include "sphcore/templates/density_energy_integration.pxi"


cdef inline void scheme_convert_quantities(Ctx* x, int i) noexcept nogil:
    """Start-up: minimal energy, initial alphas, div_v_prev = div_v_dt = 0, P, c."""
    x.c.u[i] = dmax(x.c.u[i], x.cp.u_min)
    x.s.u_full[i] = x.c.u[i]
    x.s.alpha_V[i] = x.sp.alpha_V_init
    x.s.alpha_D[i] = x.sp.alpha_D_init
    x.s.div_v_prev[i] = 0.0
    x.s.div_v_dt[i] = 0.0
    set_pressure(x, i)


include "sphcore/templates/loops.pxi"


# gradient loop (section 2.3) ---------------------------------------------------------------------

cdef inline void scheme_gradient_begin(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """reset_gradient: vsig = 2c, alpha_V_maxngb = own (not yet updated) alpha_V, lap_u = 0."""
    a.c = x.c.c[i]
    a.u = x.c.u[i]
    a.vsig = 2.0 * a.c
    a.alpha_max = x.s.alpha_V[i]
    a.lap_u = 0.0


cdef inline void scheme_gradient_pair(Ctx* x, int i, int j, double r, const double* dx,
                                      double wi, double wi_du, GradientAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double dvdr = pair_dvdr(c, i, j, dx)
    cdef double vsig = a.c + c.c[j] - x.sp.beta_V * dmin(dvdr, 0.0) * r_inv
    if vsig > a.vsig:
        a.vsig = vsig
    a.lap_u += c.m[j] * (a.u - c.u[j]) * wi_du * r_inv / c.rho[j]
    if x.s.alpha_V[j] > a.alpha_max:
        a.alpha_max = x.s.alpha_V[j]


cdef inline void scheme_end_gradient(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """end_gradient: lap_u *= 2 h^-(d+1)."""
    cdef double h_inv = 1.0 / x.c.h[i]
    x.c.vsig[i] = a.vsig
    x.s.lap_u[i] = 2.0 * a.lap_u * pow_dim(h_inv, x.c.dim) * h_inv
    x.s.alpha_V_maxngb[i] = a.alpha_max


cdef inline void scheme_prepare_force(Ctx* x, int i) noexcept nogil:
    """prepare_force (section 2.4): viscosity switch (steps 1-5), then diffusion (steps 6-8)."""
    cdef double Dt = particle_dt(x, i)
    cdef double H = support(x, i)
    cdef double u = x.c.u[i]
    cdef double c = sound_speed(x.c.gamma, (x.c.gamma - 1.0) * x.c.rho[i] * u, x.c.rho[i])
    cdef double div_v = x.s.div_v[i]
    cdef double Ddiv = 0.0, S = 0.0, alpha_loc = 0.0, ratio, alpha
    cdef double growth = 0.0, dalpha_dt, alpha_D, cap
    # viscosity
    if Dt > 0.0:
        Ddiv = (div_v - x.s.div_v_prev[i]) / Dt
    if div_v < 0.0:
        S = H * H * dmax(0.0, -Ddiv)
    if S > 0.0:
        alpha_loc = x.sp.alpha_V_max * S / (c * c + S)
    alpha = x.s.alpha_V[i]
    if alpha_loc > alpha:
        alpha = alpha_loc
    else:
        ratio = x.sp.ell_V * Dt * c / H
        alpha = (alpha + alpha_loc * ratio) / (1.0 + ratio)
    x.s.alpha_V[i] = dmax(alpha, x.sp.alpha_V_min)
    x.s.div_v_prev[i] = div_v
    x.s.div_v_dt[i] = Ddiv
    # diffusion (forward Euler over Dt)
    if u > 0.0:
        growth = x.sp.beta_D * H * x.s.lap_u[i] / sqrt(u)
    alpha_D = x.s.alpha_D[i]
    dalpha_dt = growth - (alpha_D - x.sp.alpha_D_min) * x.c.vsig[i] / H
    alpha_D = dmax(alpha_D + dalpha_dt * Dt, x.sp.alpha_D_min)
    if x.sp.limiter:
        cap = x.sp.alpha_D_max * (1.0 - x.s.alpha_V_maxngb[i] / x.sp.alpha_V_max)
    else:
        cap = x.sp.alpha_D_max
    x.s.alpha_D[i] = dmin(alpha_D, cap)


include "sphcore/templates/gradient_loop.pxi"


# feedback (section 2.6) --------------------------------------------------------------------------

def feedback_reset(SchemeState state, int i, double u_new):
    """Feedback energy injection into particle i (tree-order index): u_full = u = u_new, P, c,
    vsig = max(vsig, 2c), alpha_V = 2, alpha_D = 0 (SWIFT set_drifted_internal_energy +
    diffusive_feedback_reset). Flagging i for time-step synchronisation is the caller's job."""
    cdef Ctx* x = &state.x
    if i < 0 or i >= x.c.n:
        raise IndexError(f"particle index {i} out of range [0, {x.c.n})")
    if not u_new >= 0.0:
        raise ValueError(f"feedback_reset: u_new must be >= 0, got {u_new}")
    x.s.u_full[i] = u_new
    x.c.u[i] = u_new
    set_pressure(x, i)
    x.c.vsig[i] = dmax(x.c.vsig[i], 2.0 * x.c.c[i])
    x.s.alpha_V[i] = ALPHA_V_FEEDBACK_RESET
    x.s.alpha_D[i] = ALPHA_D_FEEDBACK_RESET
