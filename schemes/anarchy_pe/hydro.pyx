"""ANARCHY-PE: pressure-entropy SPH (SWIFT `PressureEntropy`) + the switches and dissipation of
SWIFT `AnarchyPU`, the heating converted to an entropy rate.

Equations: spec/schemes.md section 3 (switches and dissipation: sections 4.2-4.3); grad-h term:
spec/kernels.md section 6 (pressure-entropy, number-density form). Each hook below is one item of
those sections; the section number is given in its docstring. Non-cosmological (a = 1, H = 0): the
cosmology factors of section 0 are all 1 and are left out.

Symbols: A the entropic function (evolved: A_full at kicks, predicted A), At = A^(1/gamma) the
weight, Y = sum_j m_j At_j W_ij, rhobar = Y / At_i, Pbar = A rhobar^gamma (= Y^gamma), c and u from
(A, rhobar) (3.1). The core's `u` always holds u(A, rhobar), `P` holds Pbar.

Start-up (3.4): until convert_quantities the weights are provisional, At = u^(1/gamma). The field
`At` starts at -1 ("not converted"; its FieldSpec's initial value) and the density pass then takes the
weight from the IC `u`; convert_quantities sets A from (u, rhobar) and the true At, after which the
core reruns the density loop (Scheme.extra_init_density). prepare_gradient does nothing for a
particle that is not yet converted (it would otherwise overwrite the IC `u` with u(A = 0)).

Guards added where the formulas would give 0/0 (they do not change any finite result):
* alpha_loc = 0 when the source S = 0 (else 0/0 if vsig = 0);
* the alpha_D growth term is 0 when u_i = 0 (division by sqrt(u));
* rhobar = rho and the pressure factor K = 0 for a particle with A = 0 (weight 0).
"""
from libc.math cimport INFINITY, exp, fabs, pow, sqrt
from sphcore.core_fields cimport CoreFields, CoreParams, field_ptr
from sphcore.kernels cimport Kernel, kernel_dwdu, pow_dim, dmax, dmin
from sphcore.sph_common cimport (accumulate_div_curl, balsara, drift_factor, finish_div_curl, kernel_dr,
                                 pair_dvdr)

#: alpha_V and alpha_D given to a particle heated by feedback (SWIFT AnarchyPU constants).
ALPHA_V_FEEDBACK_RESET = 2.0
ALPHA_D_FEEDBACK_RESET = 0.0
#: beta_V of the signal velocity (SWIFT const_viscosity_beta).
BETA_V = 3.0

ctypedef struct SchemeFields:
    double* A_full          # entropic function at the last kick
    double* A               # predicted entropic function
    double* dA_dt           # entropy rate (dissipation only)
    double* At              # A^(1/gamma); < 0 before convert_quantities (provisional weights)
    double* Y               # sum_j m_j At_j W_ij (incl. self)
    double* dY_dh           # dY/dh
    double* rhobar          # Y / At_i
    double* div_v           # velocity divergence [1/t]
    double* div_v_prev      # div_v at the previous active step [1/t]
    double* curl_v          # (n, 3) velocity curl [1/t]
    double* alpha_V         # viscosity coefficient
    double* alpha_D         # diffusion (conduction) coefficient
    double* lap_u           # Laplacian of u (Brookshaw form) [1/t^2]
    double* F               # grad-h term F_i, pressure-entropy form [m At]
    double* b               # Balsara factor
    double* K               # Pbar / (At rhobar^2), cached for the force loop

ctypedef struct DensityAcc:
    double div_v            # sum m_j (v_ij . r_ij) W'_i / r, kernel units
    double curl_v[3]
    double Y                # sum m_j At_j Wt_i, kernel units
    double dY_dh            # -sum m_j At_j (d Wt + u Wt'), kernel units
    double h_inv

ctypedef struct GradientAcc:
    double vsig             # max signal velocity over gather neighbours
    double lap_u            # sum m_j (u_i - u_j) Wt'_i / (rho_j r), kernel units
    double u                # cached inputs of particle i
    double c

ctypedef struct ForceAcc:
    double a[3]
    double Q                # dissipative heating rate [energy / mass / time]
    double dh_dt
    double h_inv            # cached inputs of particle i
    double rho
    double At
    double K
    double F
    double b
    double alpha_V
    double alpha_D
    double vsig
    double m
    double c
    double u

ctypedef struct SchemeParams:
    double alpha_V_init
    double alpha_V_min
    double alpha_V_max
    double ell_V            # viscosity_length
    double alpha_D_init
    double beta_D
    double alpha_D_min
    double alpha_D_max
    double beta_V

include "sphcore/templates/context.pxi"


cdef int scheme_fill_fields(SchemeFields* s, object p) except -1:
    s.A_full = field_ptr(p, "A_full", 1)
    s.A = field_ptr(p, "A", 1)
    s.dA_dt = field_ptr(p, "dA_dt", 1)
    s.At = field_ptr(p, "At", 1)
    s.Y = field_ptr(p, "Y", 1)
    s.dY_dh = field_ptr(p, "dY_dh", 1)
    s.rhobar = field_ptr(p, "rhobar", 1)
    s.div_v = field_ptr(p, "div_v", 1)
    s.div_v_prev = field_ptr(p, "div_v_prev", 1)
    s.curl_v = field_ptr(p, "curl_v", 3)
    s.alpha_V = field_ptr(p, "alpha_V", 1)
    s.alpha_D = field_ptr(p, "alpha_D", 1)
    s.lap_u = field_ptr(p, "lap_u", 1)
    s.F = field_ptr(p, "F", 1)
    s.b = field_ptr(p, "b", 1)
    s.K = field_ptr(p, "K", 1)
    return 0


cdef int scheme_fill_params(SchemeParams* sp, dict params) except -1:
    sp.alpha_V_init = params["viscosity_alpha"]
    sp.alpha_V_min = params["viscosity_alpha_min"]
    sp.alpha_V_max = params["viscosity_alpha_max"]
    sp.ell_V = params["viscosity_length"]
    sp.alpha_D_init = params["diffusion_alpha"]
    sp.beta_D = params["diffusion_beta"]
    sp.alpha_D_min = params["diffusion_alpha_min"]
    sp.alpha_D_max = params["diffusion_alpha_max"]
    sp.beta_V = BETA_V
    return 0


cdef inline double weight(const Ctx* x, int j) noexcept nogil:
    """At_j = A_j^(1/gamma), or the provisional u_j^(1/gamma) before convert_quantities (3.4)."""
    cdef double At = x.s.At[j]
    if At < 0.0:
        return pow(x.c.u[j], 1.0 / x.c.gamma)
    return At


cdef inline void set_thermo(Ctx* x, int i) noexcept nogil:
    """3.1 derived quantities from (A, rhobar): At, Pbar = A rhobar^gamma, c = sqrt(gamma Pbar/rhobar),
    u = Pbar/((gamma-1) rhobar), and the force-loop factor K = Pbar/(At rhobar^2)."""
    cdef double g = x.c.gamma
    cdef double A = x.s.A[i], rb = x.s.rhobar[i]
    cdef double At = pow(A, 1.0 / g) if A > 0.0 else 0.0
    cdef double Pbar = A * pow(rb, g)
    x.s.At[i] = At
    x.c.P[i] = Pbar
    x.c.c[i] = sqrt(g * Pbar / rb)
    x.c.u[i] = Pbar / ((g - 1.0) * rb)
    x.s.K[i] = Pbar / (At * rb * rb) if At > 0.0 else 0.0


cdef inline double entropy_min(const Ctx* x, int i) noexcept nogil:
    """A_min = (gamma-1) u_min rhobar^(1-gamma) (3.4, choice: rhobar). No entropy-floor module."""
    if x.cp.u_min <= 0.0:
        return 0.0
    return (x.c.gamma - 1.0) * x.cp.u_min * pow(x.s.rhobar[i], 1.0 - x.c.gamma)


cdef inline double grad_h_pressure_entropy(const Ctx* x, int i) noexcept nogil:
    """F_i = (h/(d n)) dY/dh / (1 + X), X = (h/(d n)) dn/dh (kernels.md section 6, number-density
    form), with SWIFT's safeguards (F = 0 when h ~ h_max or X < -0.9999)."""
    cdef double h = x.c.h[i]
    cdef double X = h * x.c.wcount_dh[i] / (x.c.dim * x.c.wcount[i])
    if h > 0.9999 * x.cp.h_max or X < -0.9999:
        return 0.0
    return (h / (x.c.dim * x.c.wcount[i])) * x.s.dY_dh[i] / (1.0 + X)


# density loop (section 3.1) ----------------------------------------------------------------------

cdef inline void scheme_density_init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    a.div_v = 0.0
    a.curl_v[0] = 0.0
    a.curl_v[1] = 0.0
    a.curl_v[2] = 0.0
    a.Y = 0.0
    a.dY_dh = 0.0
    a.h_inv = 1.0 / x.c.h[i]


cdef inline void scheme_density_pair(Ctx* x, int i, int j, double r, const double* dx,
                                     double wi, double wi_du, DensityAcc* a) noexcept nogil:
    """Y += m_j At_j W_ij, dY/dh += m_j At_j dW/dh (At_j: the neighbour's predicted weight)."""
    cdef double mw = x.c.m[j] * weight(x, j)
    a.Y += mw * wi
    a.dY_dh -= mw * (x.c.dim * wi + r * a.h_inv * wi_du)
    accumulate_div_curl(&x.c, i, j, r, dx, wi_du, &a.div_v, a.curl_v)


cdef inline void scheme_end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    """Self terms and h factors of Y, dY/dh; rhobar = Y / At_i; div v, curl v."""
    cdef int d = x.c.dim
    cdef double At = weight(x, i)
    cdef double mw = x.c.m[i] * At * x.k.w_root
    cdef double hd_inv = pow_dim(a.h_inv, d)
    x.s.Y[i] = (a.Y + mw) * hd_inv
    x.s.dY_dh[i] = (a.dY_dh - d * mw) * hd_inv * a.h_inv
    x.s.rhobar[i] = x.s.Y[i] / At if At > 0.0 else x.c.rho[i]
    finish_div_curl(&x.c, i, &a.div_v, a.curl_v)
    x.s.div_v[i] = a.div_v
    x.s.curl_v[3 * i] = a.curl_v[0]
    x.s.curl_v[3 * i + 1] = a.curl_v[1]
    x.s.curl_v[3 * i + 2] = a.curl_v[2]


cdef inline void scheme_no_neighbours(Ctx* x, int i) noexcept nogil:
    """kernels.md section 5 + 3.1: Y = m At W(0,h) h^-d, dY/dh = 0, so rhobar = m W(0,h) h^-d;
    vsig = 0, lap_u = 0 (reset_gradient then sets vsig = 2c)."""
    cdef double hd_inv = 1.0 / pow_dim(x.c.h[i], x.c.dim)
    x.c.rho[i] = x.c.m[i] * x.k.w_root * hd_inv
    x.c.wcount[i] = x.k.w_root * hd_inv
    x.c.rho_dh[i] = 0.0
    x.c.wcount_dh[i] = 0.0
    x.s.Y[i] = weight(x, i) * x.c.rho[i]
    x.s.dY_dh[i] = 0.0
    x.s.rhobar[i] = x.c.rho[i]
    x.c.vsig[i] = 0.0
    x.s.div_v[i] = 0.0
    x.s.curl_v[3 * i] = 0.0
    x.s.curl_v[3 * i + 1] = 0.0
    x.s.curl_v[3 * i + 2] = 0.0
    x.s.lap_u[i] = 0.0


cdef inline void scheme_prepare_after_density(Ctx* x, int i) noexcept nogil:
    """prepare_gradient (3.1): Pbar, c, u from (A, rhobar); Balsara b (not times alpha); F.
    Nothing before convert_quantities (the first start-up pass only provides rhobar)."""
    cdef double* cv = &x.s.curl_v[3 * i]
    if x.s.At[i] < 0.0:
        return
    set_thermo(x, i)
    x.s.F[i] = grad_h_pressure_entropy(x, i)
    x.s.b[i] = balsara(x.s.div_v[i], sqrt(cv[0] * cv[0] + cv[1] * cv[1] + cv[2] * cv[2]),
                       x.c.c[i], x.c.h[i])


# force loop (section 3.3) ------------------------------------------------------------------------

cdef inline void scheme_force_begin(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """reset_acceleration (a, dA/dt, dh/dt = 0; vsig untouched) and i's cached inputs."""
    a.a[0] = 0.0
    a.a[1] = 0.0
    a.a[2] = 0.0
    a.Q = 0.0
    a.dh_dt = 0.0
    a.h_inv = 1.0 / x.c.h[i]
    a.rho = x.c.rho[i]
    a.At = x.s.At[i]
    a.K = x.s.K[i]
    a.F = x.s.F[i]
    a.b = x.s.b[i]
    a.alpha_V = x.s.alpha_V[i]
    a.alpha_D = x.s.alpha_D[i]
    a.vsig = x.c.vsig[i]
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
    cdef double rho_sum = a.rho + c.rho[j]
    cdef double dvdr = pair_dvdr(c, i, j, dx)
    cdef double mu = dmin(dvdr, 0.0) * r_inv
    # Hopkins eq. 21: (At_j/At_i) f_ij Pbar_i/rhobar_i^2 = (At_j - F_i/m_j) K_i, f_ij = 1 - F_i/(m_j At_j)
    cdef double P_acc = ((x.s.At[j] - a.F / mj) * a.K * wi_dr
                         + (a.At - x.s.F[j] / a.m) * x.s.K[j] * wj_dr) * r_inv
    # ANARCHY-PU viscosity: mean of the stored signal velocities, no f_ij
    cdef double vsig = 0.5 * (a.vsig + c.vsig[j])
    cdef double Pi = (-0.25 * (a.alpha_V + x.s.alpha_V[j]) * (a.b + x.s.b[j]) * vsig * mu
                      / rho_sum)
    cdef double G = 0.5 * Pi * (wi_dr + wj_dr) * r_inv
    cdef double acc = P_acc + G
    # ANARCHY-PU conduction: v_D = max(c_i + c_j + mu, 0), mean alpha_D
    cdef double v_D = dmax(a.c + c.c[j] + mu, 0.0)
    cdef double D = (0.5 * (a.alpha_D + x.s.alpha_D[j]) * v_D * (a.u - c.u[j]) * (wi_dr + wj_dr)
                     / rho_sum)
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.Q += mj * (0.5 * G * dvdr + D)
    a.dh_dt -= mj * dvdr * r_inv * wi_dr / c.rho[j]


cdef inline void scheme_end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """end_force: dh/dt *= h/d; dA/dt = (gamma-1) rhobar^(1-gamma) Q. vsig is not updated here."""
    x.c.a[3 * i] = a.a[0]
    x.c.a[3 * i + 1] = a.a[1]
    x.c.a[3 * i + 2] = a.a[2]
    x.c.dh_dt[i] = a.dh_dt * x.c.h[i] / x.c.dim
    x.s.dA_dt[i] = (x.c.gamma - 1.0) * pow(x.s.rhobar[i], 1.0 - x.c.gamma) * a.Q


# time integration (section 3.4, time_integration.md sections 2, 5 and 6) -------------------------

cdef inline void scheme_predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    """Drift A, h, rho and rhobar (same factor E(-d w); rhobar is not corrected for the change of
    the particle's own A: the weighted-pressure approximation); floor A; At, Pbar, c, u;
    vsig >= 2c. Switches are not drifted."""
    cdef double w = x.c.dh_dt[i] * dt / x.c.h[i]
    cdef double f_rho
    x.s.A[i] += x.s.dA_dt[i] * dt
    x.c.h[i] *= drift_factor(w)
    f_rho = drift_factor(-x.c.dim * w)
    x.c.rho[i] *= f_rho
    x.s.rhobar[i] *= f_rho
    x.s.A[i] = dmax(x.s.A[i], entropy_min(x, i))
    set_thermo(x, i)
    x.c.vsig[i] = dmax(x.c.vsig[i], 2.0 * x.c.c[i])


cdef inline void scheme_kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    """A_full += dA/dt dt, losing at most half per kick; floored (then dA/dt = 0)."""
    cdef double A_min
    x.s.A_full[i] = dmax(x.s.A_full[i] + x.s.dA_dt[i] * dt, 0.5 * x.s.A_full[i])
    A_min = entropy_min(x, i)
    if x.s.A_full[i] < A_min:
        x.s.A_full[i] = A_min
        x.s.dA_dt[i] = 0.0


cdef inline void scheme_reset_predicted(Ctx* x, int i) noexcept nogil:
    """After kick2: A = A_full; At, Pbar, c, u from the current rhobar (choice); vsig unchanged."""
    x.s.A[i] = x.s.A_full[i]
    set_thermo(x, i)


cdef inline double scheme_timestep(Ctx* x, int i) noexcept nogil:
    return INFINITY


cdef inline void scheme_convert_quantities(Ctx* x, int i) noexcept nogil:
    """3.4 step 3: u clipped to u_min; A = A_full = (gamma-1) u rhobar^(1-gamma) with the rhobar of
    the provisional weights; At, Pbar, c, u; initial switch state. The core then reruns the
    density loop (step 4)."""
    cdef double u = dmax(x.c.u[i], x.cp.u_min)
    x.s.A[i] = (x.c.gamma - 1.0) * u * pow(x.s.rhobar[i], 1.0 - x.c.gamma)
    x.s.A_full[i] = x.s.A[i]
    x.s.dA_dt[i] = 0.0
    set_thermo(x, i)
    x.s.alpha_V[i] = x.sp.alpha_V_init
    x.s.alpha_D[i] = x.sp.alpha_D_init
    x.s.div_v_prev[i] = 0.0


include "sphcore/templates/loops.pxi"


# gradient loop (section 3.2 = 4.2) ---------------------------------------------------------------

cdef inline void scheme_gradient_begin(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """reset_gradient: vsig = 2c, lap_u = 0."""
    a.c = x.c.c[i]
    a.u = x.c.u[i]
    a.vsig = 2.0 * a.c
    a.lap_u = 0.0


cdef inline void scheme_gradient_pair(Ctx* x, int i, int j, double r, const double* dx,
                                      double wi, double wi_du, GradientAcc* a) noexcept nogil:
    """vsig = max(vsig, c_i + c_j - 3 mu_ij); lap_u += m_j (u_i - u_j) W'_i / (rho_j r)."""
    cdef CoreFields* c = &x.c
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double dvdr = pair_dvdr(c, i, j, dx)
    cdef double vsig = a.c + c.c[j] - x.sp.beta_V * dmin(dvdr, 0.0) * r_inv
    if vsig > a.vsig:
        a.vsig = vsig
    a.lap_u += c.m[j] * (a.u - c.u[j]) * wi_du * r_inv / c.rho[j]


cdef inline void scheme_end_gradient(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """end_gradient: store vsig; lap_u *= 2 h^-(d+1)."""
    cdef double h_inv = 1.0 / x.c.h[i]
    x.c.vsig[i] = a.vsig
    x.s.lap_u[i] = 2.0 * a.lap_u * pow_dim(h_inv, x.c.dim) * h_inv


cdef inline void scheme_prepare_force(Ctx* x, int i) noexcept nogil:
    """prepare_force (4.2): viscosity switch, then the diffusion switch, over Dt = dt_alpha."""
    cdef double Dt = particle_dt(x, i)
    cdef double H = support(x, i)
    cdef double c = x.c.c[i]
    cdef double u = x.c.u[i]
    cdef double vsig = x.c.vsig[i]
    cdef double div_v = x.s.div_v[i]
    cdef double Ddiv = 0.0, S, alpha_loc = 0.0, alpha, growth = 0.0, alpha_D
    # viscosity: S = H^2 max(0, -Ddiv) (no div v < 0 condition), alpha_loc with vsig^2/4
    if Dt > 0.0:
        Ddiv = (div_v - x.s.div_v_prev[i]) / Dt
    S = H * H * dmax(0.0, -Ddiv)
    if S > 0.0:
        alpha_loc = x.sp.alpha_V_max * S / (0.25 * vsig * vsig + S)
    alpha = x.s.alpha_V[i]
    if alpha_loc > alpha:
        alpha = alpha_loc
    else:
        alpha = alpha_loc + (alpha - alpha_loc) * exp(-x.sp.ell_V * Dt * c / H)
    x.s.alpha_V[i] = dmax(alpha, x.sp.alpha_V_min)
    x.s.div_v_prev[i] = div_v
    # diffusion: forward Euler, then clamp to [alpha_D,min, alpha_D,max]
    if u > 0.0:
        growth = x.sp.beta_D * H * x.s.lap_u[i] / sqrt(u)
    alpha_D = x.s.alpha_D[i]
    alpha_D += (growth - (alpha_D - x.sp.alpha_D_min) * vsig / H) * Dt
    alpha_D = dmin(alpha_D, x.sp.alpha_D_max)
    x.s.alpha_D[i] = dmax(alpha_D, x.sp.alpha_D_min)


include "sphcore/templates/gradient_loop.pxi"


# feedback (section 3.4) --------------------------------------------------------------------------

def feedback_reset(SchemeState state, int i, double u_new):
    """Feedback energy injection into particle i (tree-order index), spec 3.4 (choice):
    A = A_full = (gamma-1) u_new rhobar^(1-gamma) at the current (not re-summed) rhobar; At, Pbar,
    c, u; vsig = max(vsig, 2c); alpha_V = 2, alpha_D = 0. Flagging i for time-step synchronisation
    is the caller's job. Known limitation: at i's next density pass its own weight has risen, so
    rhobar drops and u(A, rhobar) is no longer u_new."""
    cdef Ctx* x = &state.x
    if i < 0 or i >= x.c.n:
        raise IndexError(f"particle index {i} out of range [0, {x.c.n})")
    if not u_new >= 0.0:
        raise ValueError(f"feedback_reset: u_new must be >= 0, got {u_new}")
    if x.s.At[i] < 0.0:
        raise RuntimeError("feedback_reset: the run is not initialised (no A yet)")
    x.s.A[i] = (x.c.gamma - 1.0) * u_new * pow(x.s.rhobar[i], 1.0 - x.c.gamma)
    x.s.A_full[i] = x.s.A[i]
    set_thermo(x, i)
    x.c.vsig[i] = dmax(x.c.vsig[i], 2.0 * x.c.c[i])
    x.s.alpha_V[i] = ALPHA_V_FEEDBACK_RESET
    x.s.alpha_D[i] = ALPHA_D_FEEDBACK_RESET


# energy-variable protocol of sphcore.scheme.BoundScheme (effects such as cooling work in u) -------

def energy_rate(SchemeState state, idx):
    """du/dt of particles idx implied by the last force loop: dA/dt rhobar^(gamma-1)/(gamma-1)
    (the du <-> dA conversion at fixed rhobar of spec 3.3)."""
    p = state.particles
    g = state.x.c.gamma
    return p["dA_dt"][idx] * p["rhobar"][idx] ** (g - 1.0) / (g - 1.0)


def full_energy(SchemeState state, idx):
    """u_full of particles idx: A_full rhobar^(gamma-1)/(gamma-1) with the current rhobar."""
    p = state.particles
    g = state.x.c.gamma
    return p["A_full"][idx] * p["rhobar"][idx] ** (g - 1.0) / (g - 1.0)


def add_energy_rate(SchemeState state, idx, du_dt):
    """Add an external du/dt (cooling) to particles idx as dA/dt += (gamma-1) rhobar^(1-gamma) du/dt."""
    p = state.particles
    g = state.x.c.gamma
    p["dA_dt"][idx] += (g - 1.0) * p["rhobar"][idx] ** (1.0 - g) * np.asarray(du_dt, dtype=float)
