# Pressure-energy SPH (SWIFT `PressureEnergy`, Hopkins 2013 section 2.2.2): smoothed pressure,
# fixed viscosity alpha with a Balsara switch, no conduction. Non-cosmological (a = 1, H = 0).
#
# Symbols: Pbar_i = (gamma-1) sum_j m_j u_j W_ij (self term included; stored in the core's P),
# F_i = (h_i/(d n_i)) (dPbar/dh_i)/(gamma-1) / (1 + X_i), X_i = (h_i/(d n_i)) dn/dh_i (the
# number-density grad-h form), f_ij = 1 - F_i/(m_j u_j), c_i = sqrt(gamma Pbar_i/rho_i),
# B_i = alpha b_i (Balsara b), K_i = (gamma-1)^2 u_i/Pbar_i.
#
# Equation of motion and energy equation (with f_ij u_j = u_j - F_i/m_j, so no division by u_j):
#   a_i    = -sum_j m_j [K_i (u_j - F_i/m_j) W'_i + K_j (u_i - F_j/m_i) W'_j + G_ij] r_ij / r
#   du_i/dt = sum_j m_j [K_i (u_j - F_i/m_j) W'_i / r + G_ij / 2] (v_ij . r_ij)
# with G_ij = Pi_ij (W'_i + W'_j) / 2 (no f_ij) and the pairwise Monaghan viscosity
#   Pi_ij = -(B_i + B_j) vsig_ij mu_ij / (2 (rho_i + rho_j)), vsig_ij = c_i + c_j - 3 mu_ij.
# The pressure part of a_i . v_i + du_i/dt cancels pair by pair, so energy is conserved to
# round-off with all particles active.
#
# Drift (the weighted-pressure approximation): an inactive particle cannot re-sum Pbar, so Pbar
# follows the density's factor E(-d w) and the particle's own energy ratio u_new/u_old only; the
# neighbours' energy changes reach it at its next density loop. After the second kick u = u_full
# and Pbar is not rescaled; feedback rescales Pbar by the same own-energy ratio.
#
# Guard added where the formulas would give 0/0 (it changes no finite result): K = 0 for a
# particle with Pbar = 0 (then u = 0 too), and no energy ratio for a particle with u_old = 0.
from libc.math cimport INFINITY
from sphcore.hydro_blocks cimport (DivCurl, PairGeometry, balsara, density_energy_kick, div_curl_end,
                                   div_curl_init, div_curl_pair, drift_h_rho, no_neighbour_densities,
                                   pair_geometry, signal_velocity, signal_velocity_floor,
                                   sound_speed, store_acceleration, zero3, zero_div_curl)
from sphcore.kernels cimport dmax, pow_dim

ctypedef struct DensityAcc:
    DivCurl dc
    double P                # sum m_j u_j Wt_i, kernel units
    double dP_dh            # -sum m_j u_j (d Wt + u Wt'), kernel units
    double h_inv

ctypedef struct ForceAcc:
    double a[3]
    double du_dt
    double dh_dt
    double vsig
    double h_inv            # cached inputs of particle i
    double rho
    double u
    double K
    double F
    double B
    double m
    double c


cdef inline void set_thermo(Ctx* x, int i) noexcept nogil:
    """c = sqrt(gamma Pbar / rho) and the force-loop factor K = (gamma-1)^2 u / Pbar from the
    current u and Pbar."""
    cdef double g1 = x.c.gamma - 1.0
    cdef double P = x.c.P[i]
    x.c.c[i] = sound_speed(x.c.gamma, P, x.c.rho[i])
    x.s.K[i] = g1 * g1 * x.c.u[i] / P if P > 0.0 else 0.0


cdef inline void rescale_pressure(Ctx* x, int i, double u_old) noexcept nogil:
    """Pbar *= u / u_old: the particle's own energy change, the only one it can know of."""
    if u_old > 0.0:
        x.c.P[i] *= x.c.u[i] / u_old


cdef inline double grad_h_pressure_energy(const Ctx* x, int i) noexcept nogil:
    """F_i = (h/(d n)) (dPbar/dh)/(gamma-1) / (1 + X), with the safeguards (F = 0 when
    h ~ h_max or X < -0.9999)."""
    cdef double h = x.c.h[i]
    cdef double X = h * x.c.wcount_dh[i] / (x.c.dim * x.c.wcount[i])
    if h > 0.9999 * x.cp.h_max or X < -0.9999:
        return 0.0
    return (h / (x.c.dim * x.c.wcount[i])) * x.s.dP_dh[i] / ((x.c.gamma - 1.0) * (1.0 + X))


# density loop ------------------------------------------------------------------------------------

cdef inline void init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    div_curl_init(&a.dc)
    a.P = 0.0
    a.dP_dh = 0.0
    a.h_inv = 1.0 / x.c.h[i]


cdef inline void density_pair(Ctx* x, int i, int j, double r, const double* dx, double wi,
                              double wi_du, DensityAcc* a) noexcept nogil:
    """Pbar += m_j u_j W_ij, dPbar/dh += m_j u_j dW/dh (u_j: the neighbour's predicted energy)."""
    cdef double mu = x.c.m[j] * x.c.u[j]
    a.P += mu * wi
    a.dP_dh -= mu * (x.c.dim * wi + r * a.h_inv * wi_du)
    div_curl_pair(&x.c, i, j, r, dx, wi_du, &a.dc)


cdef inline void end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    """Self terms, h factors and (gamma-1) of Pbar and dPbar/dh; div v, curl v."""
    cdef int d = x.c.dim
    cdef double g1 = x.c.gamma - 1.0
    cdef double mu = x.c.m[i] * x.c.u[i] * x.k.w_root
    cdef double hd_inv = pow_dim(a.h_inv, d)
    x.c.P[i] = g1 * (a.P + mu) * hd_inv
    x.s.dP_dh[i] = g1 * (a.dP_dh - d * mu) * hd_inv * a.h_inv
    div_curl_end(&x.c, i, &a.dc, x.s.div_v, x.s.curl_v)


cdef inline void has_no_neighbours(Ctx* x, int i) noexcept nogil:
    """Self-only density; Pbar = (gamma-1) m u W(0,h) h^-d = (gamma-1) rho u, dPbar/dh = 0;
    div v = curl v = 0."""
    no_neighbour_densities(&x.c, &x.k, i)
    x.c.P[i] = (x.c.gamma - 1.0) * x.c.rho[i] * x.c.u[i]
    x.s.dP_dh[i] = 0.0
    zero_div_curl(i, x.s.div_v, x.s.curl_v)


cdef inline void prepare_force(Ctx* x, int i) noexcept nogil:
    """c, K, the grad-h term F and B = alpha times the Balsara factor."""
    set_thermo(x, i)
    x.s.F[i] = grad_h_pressure_energy(x, i)
    x.s.B[i] = x.sp.alpha * balsara(x.s.div_v[i], &x.s.curl_v[3 * i], x.c.c[i], x.c.h[i])


# force loop --------------------------------------------------------------------------------------

cdef inline void reset_acceleration(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """a, du/dt, dh/dt = 0, vsig = 2c, and i's cached inputs."""
    zero3(a.a)
    a.du_dt = 0.0
    a.dh_dt = 0.0
    a.vsig = 2.0 * x.c.c[i]
    a.h_inv = 1.0 / x.c.h[i]
    a.rho = x.c.rho[i]
    a.u = x.c.u[i]
    a.K = x.s.K[i]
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
    cdef double P_term = a.K * (c.u[j] - a.F / mj) * g.wi_dr * g.r_inv
    cdef double vsig = signal_velocity(a.c, c.c[j], g.mu)
    cdef double Pi = -0.5 * (a.B + x.s.B[j]) * vsig * g.mu / (a.rho + c.rho[j])
    cdef double G = 0.5 * Pi * (g.wi_dr + g.wj_dr) * g.r_inv
    cdef double acc = P_term + x.s.K[j] * (a.u - x.s.F[j] / a.m) * g.wj_dr * g.r_inv + G
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    a.du_dt += mj * (P_term + 0.5 * G) * g.dvdr
    a.dh_dt -= mj * g.dvdr * g.r_inv * g.wi_dr / c.rho[j]
    if vsig > a.vsig:
        a.vsig = vsig


cdef inline void end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    store_acceleration(&x.c, i, a.a, a.dh_dt)
    x.s.du_dt[i] = a.du_dt
    x.c.vsig[i] = a.vsig


# time integration --------------------------------------------------------------------------------

cdef inline void predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    """u += du/dt dt; h, rho and Pbar drift by E(w), E(-d w); u floored at u_min; Pbar times the
    own-energy ratio; c, K; vsig >= 2c."""
    cdef double u_old = x.c.u[i]
    x.c.u[i] += x.s.du_dt[i] * dt
    x.c.P[i] *= drift_h_rho(&x.c, i, dt)
    x.c.u[i] = dmax(x.c.u[i], x.cp.u_min)
    rescale_pressure(x, i, u_old)
    set_thermo(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline void kick_extra(Ctx* x, int i, double dt) noexcept nogil:
    density_energy_kick(x.s.u_full, x.s.du_dt, i, dt, x.cp.u_min)


cdef inline void reset_predicted_values(Ctx* x, int i) noexcept nogil:
    """u = u_full (Pbar not rescaled); c, K; vsig >= 2c."""
    x.c.u[i] = x.s.u_full[i]
    set_thermo(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline double compute_timestep(Ctx* x, int i) noexcept nogil:
    return INFINITY


cdef inline void convert_quantities(Ctx* x, int i) noexcept nogil:
    """u clipped to u_min (Pbar by the same ratio); u_full = u; c, K."""
    cdef double u_old = x.c.u[i]
    x.c.u[i] = dmax(u_old, x.cp.u_min)
    rescale_pressure(x, i, u_old)
    x.s.u_full[i] = x.c.u[i]
    set_thermo(x, i)


# feedback and the energy access of effects --------------------------------------------------------

cdef inline void feedback_reset(Ctx* x, int i, double u_new) noexcept nogil:
    """u = u_full = u_new, Pbar times u_new/u_old (the drift's approximation), c, K, vsig >= 2c."""
    cdef double u_old = x.c.u[i]
    x.c.u[i] = u_new
    x.s.u_full[i] = u_new
    rescale_pressure(x, i, u_old)
    set_thermo(x, i)
    signal_velocity_floor(&x.c, i)


cdef inline double energy_rate(Ctx* x, int i) noexcept nogil:
    return x.s.du_dt[i]


cdef inline double full_energy(Ctx* x, int i) noexcept nogil:
    return x.s.u_full[i]


cdef inline void add_energy_rate(Ctx* x, int i, double du_dt) noexcept nogil:
    x.s.du_dt[i] += du_dt
