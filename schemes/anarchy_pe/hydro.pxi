# ANARCHY-PE: pressure-entropy SPH (SWIFT `PressureEntropy`) with the switches and dissipation of
# SWIFT `AnarchyPU`, the heating converted to an entropy rate.
#
# Equations: docs/schemes/anarchy_pe.md. Each hook below is one item of it; the item is named in
# its docstring. Non-cosmological (a = 1, H = 0): the cosmology factors are all 1 and are left out.
#
# Symbols: A the entropic function (evolved: A_full at kicks, predicted A), At = A^(1/gamma) the
# weight, Y = sum_j m_j At_j W_ij, rhobar = Y / At_i, Pbar = A rhobar^gamma (= Y^gamma), c and u from
# (A, rhobar). The core's `u` always holds u(A, rhobar), `P` holds Pbar.
#
# Start-up: until convert_quantities the weights are provisional, At = u^(1/gamma). The field `At`
# starts at -1 ("not converted"; its FieldSpec's initial value) and the density pass then takes the
# weight from the IC `u`; convert_quantities sets A from (u, rhobar) and the true At, after which the
# core reruns the density loop (Scheme.extra_init_density). prepare_gradient does nothing for a
# particle that is not yet converted (it would otherwise overwrite the IC `u` with u(A = 0)).
#
# Guards added where the formulas would give 0/0 (they do not change any finite result):
# * alpha_loc = 0 when the source S = 0 (else 0/0 if vsig = 0);
# * the alpha_D growth term is 0 when u_i = 0 (division by sqrt(u));
# * rhobar = rho and the pressure factor K = 0 for a particle with A = 0 (weight 0).
from libc.math cimport INFINITY, pow, sqrt
from sphcore.hydro_blocks cimport (DivCurl, PairGeometry, balsara, diffusion_source, div_curl_end,
                                   div_curl_init, div_curl_pair, div_v_rate, drift_h_rho,
                                   gather_signal_velocity, laplacian_u_pair, local_viscosity_alpha,
                                   no_neighbour_densities, pair_dvdr, pair_geometry,
                                   signal_velocity_floor, store_acceleration, viscosity_switch,
                                   zero3, zero_div_curl)
from sphcore.kernels cimport dmax, dmin, pow_dim

#: alpha_V and alpha_D given to a particle heated by feedback (SWIFT AnarchyPU constants).
cdef double ALPHA_V_FEEDBACK_RESET = 2.0
cdef double ALPHA_D_FEEDBACK_RESET = 0.0

ctypedef struct DensityAcc:
    DivCurl dc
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


cdef inline double weight(const Ctx* x, int j) noexcept nogil:
    """At_j = A_j^(1/gamma), or the provisional u_j^(1/gamma) before convert_quantities."""
    cdef double At = x.s.At[j]
    if At < 0.0:
        return pow(x.c.u[j], 1.0 / x.c.gamma)
    return At


cdef inline void set_thermo(Ctx* x, int i) noexcept nogil:
    """Derived quantities from (A, rhobar): At, Pbar = A rhobar^gamma, c = sqrt(gamma Pbar/rhobar),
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
    """A_min = (gamma-1) u_min rhobar^(1-gamma) (the energy floor at rhobar)."""
    if x.cp.u_min <= 0.0:
        return 0.0
    return (x.c.gamma - 1.0) * x.cp.u_min * pow(x.s.rhobar[i], 1.0 - x.c.gamma)


cdef inline double entropy_of(const Ctx* x, int i, double u) noexcept nogil:
    """A = (gamma-1) u rhobar^(1-gamma) of specific energy u at i's current rhobar."""
    return (x.c.gamma - 1.0) * u * pow(x.s.rhobar[i], 1.0 - x.c.gamma)


cdef inline double energy_of(const Ctx* x, int i, double A) noexcept nogil:
    """u (or du/dt) = A (or dA/dt) rhobar^(gamma-1)/(gamma-1) at i's current rhobar."""
    return A * pow(x.s.rhobar[i], x.c.gamma - 1.0) / (x.c.gamma - 1.0)


cdef inline double grad_h_pressure_entropy(const Ctx* x, int i) noexcept nogil:
    """F_i = (h/(d n)) dY/dh / (1 + X), X = (h/(d n)) dn/dh (number-density form), with SWIFT's
    safeguards (F = 0 when h ~ h_max or X < -0.9999)."""
    cdef double h = x.c.h[i]
    cdef double X = h * x.c.wcount_dh[i] / (x.c.dim * x.c.wcount[i])
    if h > 0.9999 * x.cp.h_max or X < -0.9999:
        return 0.0
    return (h / (x.c.dim * x.c.wcount[i])) * x.s.dY_dh[i] / (1.0 + X)


# density loop ------------------------------------------------------------------------------------

cdef inline void init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    div_curl_init(&a.dc)
    a.Y = 0.0
    a.dY_dh = 0.0
    a.h_inv = 1.0 / x.c.h[i]


cdef inline void density_pair(Ctx* x, int i, int j, double r, const double* dx, double wi,
                              double wi_du, DensityAcc* a) noexcept nogil:
    """Y += m_j At_j W_ij, dY/dh += m_j At_j dW/dh (At_j: the neighbour's predicted weight)."""
    cdef double mw = x.c.m[j] * weight(x, j)
    a.Y += mw * wi
    a.dY_dh -= mw * (x.c.dim * wi + r * a.h_inv * wi_du)
    div_curl_pair(&x.c, i, j, r, dx, wi_du, &a.dc)


cdef inline void end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    """Self terms and h factors of Y, dY/dh; rhobar = Y / At_i; div v, curl v."""
    cdef int d = x.c.dim
    cdef double At = weight(x, i)
    cdef double mw = x.c.m[i] * At * x.k.w_root
    cdef double hd_inv = pow_dim(a.h_inv, d)
    x.s.Y[i] = (a.Y + mw) * hd_inv
    x.s.dY_dh[i] = (a.dY_dh - d * mw) * hd_inv * a.h_inv
    x.s.rhobar[i] = x.s.Y[i] / At if At > 0.0 else x.c.rho[i]
    div_curl_end(&x.c, i, &a.dc, x.s.div_v, x.s.curl_v)


cdef inline void has_no_neighbours(Ctx* x, int i) noexcept nogil:
    """Self-only density; Y = m At W(0,h) h^-d, dY/dh = 0, so rhobar = m W(0,h) h^-d; vsig = 0,
    lap_u = 0 (reset_gradient then sets vsig = 2c)."""
    no_neighbour_densities(&x.c, &x.k, i)
    x.s.Y[i] = weight(x, i) * x.c.rho[i]
    x.s.dY_dh[i] = 0.0
    x.s.rhobar[i] = x.c.rho[i]
    x.c.vsig[i] = 0.0
    zero_div_curl(i, x.s.div_v, x.s.curl_v)
    x.s.lap_u[i] = 0.0


cdef inline void prepare_gradient(Ctx* x, int i) noexcept nogil:
    """Pbar, c, u from (A, rhobar); Balsara b (not times alpha); F. Nothing before
    convert_quantities (the first start-up pass only provides rhobar)."""
    if x.s.At[i] < 0.0:
        return
    set_thermo(x, i)
    x.s.F[i] = grad_h_pressure_entropy(x, i)
    x.s.b[i] = balsara(x.s.div_v[i], &x.s.curl_v[3 * i], x.c.c[i], x.c.h[i])


# gradient loop -----------------------------------------------------------------------------------

cdef inline void reset_gradient(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """vsig = 2c, lap_u = 0."""
    a.c = x.c.c[i]
    a.u = x.c.u[i]
    a.vsig = 2.0 * a.c
    a.lap_u = 0.0


cdef inline void gradient_pair(Ctx* x, int i, int j, double r, const double* dx, double wi,
                               double wi_du, GradientAcc* a) noexcept nogil:
    """vsig = max(vsig, c_i + c_j - 3 mu_ij); lap_u += m_j (u_i - u_j) W'_i / (rho_j r)."""
    cdef CoreFields* c = &x.c
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double vsig = gather_signal_velocity(a.c, c.c[j], pair_dvdr(c, i, j, dx), r_inv)
    if vsig > a.vsig:
        a.vsig = vsig
    a.lap_u += laplacian_u_pair(c.m[j], a.u, c.u[j], wi_du, r_inv, c.rho[j])


cdef inline void end_gradient(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """Store vsig; lap_u *= 2 h^-(d+1)."""
    cdef double h_inv = 1.0 / x.c.h[i]
    x.c.vsig[i] = a.vsig
    x.s.lap_u[i] = 2.0 * a.lap_u * pow_dim(h_inv, x.c.dim) * h_inv


cdef inline void prepare_force(Ctx* x, int i) noexcept nogil:
    """The viscosity switch (an exponential decay, the source measured against vsig^2/4, no
    convergence condition), then the diffusion switch (forward Euler, clamped)."""
    cdef double Dt = particle_dt(x, i)
    cdef double H = support(x, i)
    cdef double c = x.c.c[i]
    cdef double vsig = x.c.vsig[i]
    cdef double div_v = x.s.div_v[i]
    cdef double S = H * H * dmax(0.0, -div_v_rate(div_v, x.s.div_v_prev[i], Dt))
    cdef double alpha_loc = local_viscosity_alpha(x.sp.alpha_V_max, S, 0.25 * vsig * vsig)
    cdef double alpha_D = x.s.alpha_D[i]
    x.s.alpha_V[i] = dmax(viscosity_switch(x.s.alpha_V[i], alpha_loc, x.sp.ell_V * Dt * c / H, False),
                          x.sp.alpha_V_min)
    x.s.div_v_prev[i] = div_v
    alpha_D += (diffusion_source(x.sp.beta_D, H, x.s.lap_u[i], x.c.u[i])
                - (alpha_D - x.sp.alpha_D_min) * vsig / H) * Dt
    x.s.alpha_D[i] = dmax(dmin(alpha_D, x.sp.alpha_D_max), x.sp.alpha_D_min)


# force loop --------------------------------------------------------------------------------------

cdef inline void reset_acceleration(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """a, dA/dt, dh/dt = 0 (vsig untouched) and i's cached inputs."""
    zero3(a.a)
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


cdef inline void force_pair(Ctx* x, int i, int j, double r, const double* dx,
                            ForceAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef PairGeometry g
    pair_geometry(&x.k, c, i, j, r, dx, a.h_inv, &g)
    cdef double mj = c.m[j]
    cdef double rho_sum = a.rho + c.rho[j]
    # Hopkins eq. 21: (At_j/At_i) f_ij Pbar_i/rhobar_i^2 = (At_j - F_i/m_j) K_i, f_ij = 1 - F_i/(m_j At_j)
    cdef double P_acc = ((x.s.At[j] - a.F / mj) * a.K * g.wi_dr
                         + (a.At - x.s.F[j] / a.m) * x.s.K[j] * g.wj_dr) * g.r_inv
    # ANARCHY-PU viscosity: mean of the stored signal velocities, no f_ij
    cdef double vsig = 0.5 * (a.vsig + c.vsig[j])
    cdef double Pi = (-0.25 * (a.alpha_V + x.s.alpha_V[j]) * (a.b + x.s.b[j]) * vsig * g.mu
                      / rho_sum)
    cdef double G = 0.5 * Pi * (g.wi_dr + g.wj_dr) * g.r_inv
    cdef double acc = P_acc + G
    # ANARCHY-PU conduction: v_D = max(c_i + c_j + mu, 0), mean alpha_D
    cdef double v_D = dmax(a.c + c.c[j] + g.mu, 0.0)
    cdef double D = (0.5 * (a.alpha_D + x.s.alpha_D[j]) * v_D * (a.u - c.u[j])
                     * (g.wi_dr + g.wj_dr) / rho_sum)
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.Q += mj * (0.5 * G * g.dvdr + D)
    a.dh_dt -= mj * g.dvdr * g.r_inv * g.wi_dr / c.rho[j]


cdef inline void end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """dh/dt *= h/d; dA/dt = (gamma-1) rhobar^(1-gamma) Q. vsig is not updated here."""
    store_acceleration(&x.c, i, a.a, a.dh_dt)
    x.s.dA_dt[i] = (x.c.gamma - 1.0) * pow(x.s.rhobar[i], 1.0 - x.c.gamma) * a.Q


# time integration --------------------------------------------------------------------------------

cdef inline void predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    """Drift A, h, rho and rhobar (same factor E(-d w); rhobar is not corrected for the change of
    the particle's own A: the weighted-pressure approximation); floor A; At, Pbar, c, u;
    vsig >= 2c. Switches are not drifted."""
    x.s.A[i] += x.s.dA_dt[i] * dt
    x.s.rhobar[i] *= drift_h_rho(&x.c, i, dt)
    x.s.A[i] = dmax(x.s.A[i], entropy_min(x, i))
    set_thermo(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline void kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    """A_full += dA/dt dt, losing at most half per kick; floored (then dA/dt = 0)."""
    cdef double A_min
    x.s.A_full[i] = dmax(x.s.A_full[i] + x.s.dA_dt[i] * dt, 0.5 * x.s.A_full[i])
    A_min = entropy_min(x, i)
    if x.s.A_full[i] < A_min:
        x.s.A_full[i] = A_min
        x.s.dA_dt[i] = 0.0


cdef inline void reset_predicted_values(Ctx* x, int i) noexcept nogil:
    """A = A_full; At, Pbar, c, u from the current rhobar; vsig unchanged."""
    x.s.A[i] = x.s.A_full[i]
    set_thermo(x, i)


cdef inline double compute_timestep(Ctx* x, int i) noexcept nogil:
    return INFINITY


cdef inline void convert_quantities(Ctx* x, int i) noexcept nogil:
    """u clipped to u_min; A = A_full = (gamma-1) u rhobar^(1-gamma) with the rhobar of the
    provisional weights; At, Pbar, c, u; initial switch state. The core then reruns the density
    loop."""
    x.s.A[i] = entropy_of(x, i, dmax(x.c.u[i], x.cp.u_min))
    x.s.A_full[i] = x.s.A[i]
    x.s.dA_dt[i] = 0.0
    set_thermo(x, i)
    x.s.alpha_V[i] = x.sp.alpha_V_init
    x.s.alpha_D[i] = x.sp.alpha_D_init
    x.s.div_v_prev[i] = 0.0


# feedback and the energy access of effects (in u: the du <-> dA conversion at fixed rhobar) -------

cdef inline void feedback_reset(Ctx* x, int i, double u_new) noexcept nogil:
    """A = A_full = (gamma-1) u_new rhobar^(1-gamma) at the current (not re-summed) rhobar; At,
    Pbar, c, u; vsig = max(vsig, 2c); alpha_V = 2, alpha_D = 0. Known limitation: at i's next
    density pass its own weight has risen, so rhobar drops and u(A, rhobar) is no longer u_new."""
    x.s.A[i] = entropy_of(x, i, u_new)
    x.s.A_full[i] = x.s.A[i]
    set_thermo(x, i)
    signal_velocity_floor(&x.c, i)
    x.s.alpha_V[i] = ALPHA_V_FEEDBACK_RESET
    x.s.alpha_D[i] = ALPHA_D_FEEDBACK_RESET


cdef inline double energy_rate(Ctx* x, int i) noexcept nogil:
    return energy_of(x, i, x.s.dA_dt[i])


cdef inline double full_energy(Ctx* x, int i) noexcept nogil:
    return energy_of(x, i, x.s.A_full[i])


cdef inline void add_energy_rate(Ctx* x, int i, double du_dt) noexcept nogil:
    x.s.dA_dt[i] += (x.c.gamma - 1.0) * pow(x.s.rhobar[i], 1.0 - x.c.gamma) * du_dt
