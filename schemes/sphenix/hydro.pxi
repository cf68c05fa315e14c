# SPHENIX (SWIFT `src/hydro/SPHENIX`): density-energy SPH with viscosity and conduction switches.
#
# Equations: docs/schemes/sphenix.md (the SWIFT code is the specification). Each hook below is one
# item of it; the item is named in its docstring. Non-cosmological (a = 1, H = 0): the cosmology
# factors are all 1 and are left out.
#
# Guards added where SWIFT would produce 0/0 (they do not change any finite result):
# * alpha_loc = 0 when the source S = 0 (SWIFT: alpha_max * 0 / (c^2 + 0), NaN only if c = 0);
# * the alpha_D growth term is 0 when u_i = 0 (SWIFT divides by sqrt(u));
# * alpha_D,ij = (alpha_D,i + alpha_D,j)/2 when P_i + P_j = 0 (then u_i = u_j = 0 and D_ij = 0).
from libc.math cimport INFINITY, fabs, sqrt
from sphcore.hydro_blocks cimport (DivCurl, PairGeometry, balsara, density_energy_drift,
                                   density_energy_kick, diffusion_source, div_curl_end,
                                   div_curl_init, div_curl_pair, div_v_rate, gather_signal_velocity,
                                   grad_h_density_energy, ideal_gas_thermo, laplacian_u_pair,
                                   local_viscosity_alpha, no_neighbour_densities, pair_dvdr,
                                   pair_geometry, signal_velocity,
                                   signal_velocity_floor, sound_speed, store_acceleration,
                                   viscosity_switch, zero3, zero_div_curl)
from sphcore.kernels cimport dmax, dmin, pow_dim

#: alpha_V and alpha_D given to a particle heated by feedback (SWIFT compile-time constants).
cdef double ALPHA_V_FEEDBACK_RESET = 2.0
cdef double ALPHA_D_FEEDBACK_RESET = 0.0

ctypedef struct DensityAcc:
    DivCurl dc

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


cdef inline void set_pressure(Ctx* x, int i) noexcept nogil:
    """P = (gamma-1) rho u, c = sqrt(gamma P / rho), cached P / rho^2."""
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
    """Self-only density, div v = curl v = 0, vsig = 0, lap_u = 0."""
    no_neighbour_densities(&x.c, &x.k, i)
    zero_div_curl(i, x.s.div_v, x.s.curl_v)
    x.c.vsig[i] = 0.0
    x.s.lap_u[i] = 0.0


cdef inline void prepare_gradient(Ctx* x, int i) noexcept nogil:
    """P, c, Balsara b (not times alpha), F."""
    set_pressure(x, i)
    x.s.F[i] = grad_h_density_energy(&x.c, i, x.cp.h_max)
    x.s.b[i] = balsara(x.s.div_v[i], &x.s.curl_v[3 * i], x.c.c[i], x.c.h[i])


# gradient loop -----------------------------------------------------------------------------------

cdef inline void reset_gradient(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """vsig = 2c, alpha_V_maxngb = own (not yet updated) alpha_V, lap_u = 0."""
    a.c = x.c.c[i]
    a.u = x.c.u[i]
    a.vsig = 2.0 * a.c
    a.alpha_max = x.s.alpha_V[i]
    a.lap_u = 0.0


cdef inline void gradient_pair(Ctx* x, int i, int j, double r, const double* dx, double wi,
                               double wi_du, GradientAcc* a) noexcept nogil:
    """vsig = max(vsig, c_i + c_j - 3 mu_ij); the Laplacian of u; the largest neighbour alpha_V."""
    cdef CoreFields* c = &x.c
    cdef double r_inv = 1.0 / r if r > 0.0 else 0.0
    cdef double vsig = gather_signal_velocity(a.c, c.c[j], pair_dvdr(c, i, j, dx), r_inv)
    if vsig > a.vsig:
        a.vsig = vsig
    a.lap_u += laplacian_u_pair(c.m[j], a.u, c.u[j], wi_du, r_inv, c.rho[j])
    if x.s.alpha_V[j] > a.alpha_max:
        a.alpha_max = x.s.alpha_V[j]


cdef inline void end_gradient(Ctx* x, int i, GradientAcc* a) noexcept nogil:
    """lap_u *= 2 h^-(d+1)."""
    cdef double h_inv = 1.0 / x.c.h[i]
    x.c.vsig[i] = a.vsig
    x.s.lap_u[i] = 2.0 * a.lap_u * pow_dim(h_inv, x.c.dim) * h_inv
    x.s.alpha_V_maxngb[i] = a.alpha_max


cdef inline void prepare_force(Ctx* x, int i) noexcept nogil:
    """The viscosity switch (an implicit decay), then the diffusion switch (forward Euler over the
    step, capped by the shock limiter)."""
    cdef double Dt = particle_dt(x, i)
    cdef double H = support(x, i)
    cdef double u = x.c.u[i]
    cdef double c = sound_speed(x.c.gamma, (x.c.gamma - 1.0) * x.c.rho[i] * u, x.c.rho[i])
    cdef double div_v = x.s.div_v[i]
    cdef double Ddiv = div_v_rate(div_v, x.s.div_v_prev[i], Dt)
    cdef double S = 0.0, alpha_loc, alpha_D, cap
    # viscosity: a source only where the flow converges
    if div_v < 0.0:
        S = H * H * dmax(0.0, -Ddiv)
    alpha_loc = local_viscosity_alpha(x.sp.alpha_V_max, S, c * c)
    x.s.alpha_V[i] = dmax(viscosity_switch(x.s.alpha_V[i], alpha_loc, x.sp.ell_V * Dt * c / H, True),
                          x.sp.alpha_V_min)
    x.s.div_v_prev[i] = div_v
    x.s.div_v_dt[i] = Ddiv
    # diffusion
    alpha_D = x.s.alpha_D[i]
    alpha_D = dmax(alpha_D + (diffusion_source(x.sp.beta_D, H, x.s.lap_u[i], u)
                              - (alpha_D - x.sp.alpha_D_min) * x.c.vsig[i] / H) * Dt,
                   x.sp.alpha_D_min)
    if x.sp.limiter:
        cap = x.sp.alpha_D_max * (1.0 - x.s.alpha_V_maxngb[i] / x.sp.alpha_V_max)
    else:
        cap = x.sp.alpha_D_max
    x.s.alpha_D[i] = dmin(alpha_D, cap)


# force loop --------------------------------------------------------------------------------------

cdef inline void reset_acceleration(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """a, du/dt, dh/dt = 0 (vsig untouched) and i's cached inputs."""
    zero3(a.a)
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


cdef inline void force_pair(Ctx* x, int i, int j, double r, const double* dx,
                            ForceAcc* a) noexcept nogil:
    cdef CoreFields* c = &x.c
    cdef PairGeometry g
    pair_geometry(&x.k, c, i, j, r, dx, a.h_inv, &g)
    cdef double mj = c.m[j]
    cdef double rho_j = c.rho[j]
    cdef double P_j = c.P[j]
    cdef double f_ij = 1.0 - a.F / mj
    cdef double f_ji = 1.0 - x.s.F[j] / a.m
    cdef double vsig = signal_velocity(a.c, c.c[j], g.mu)
    cdef double rho_sum = a.rho + rho_j
    # Pi_ij = -(1/4)(alpha_i + alpha_j)(b_i + b_j) vsig mu / (rho_i + rho_j)
    cdef double Pi = (-0.25 * (a.alpha_V + x.s.alpha_V[j]) * (a.b + x.s.b[j]) * vsig * g.mu
                      / rho_sum)
    cdef double G = 0.5 * Pi * (f_ij * g.wi_dr + f_ji * g.wj_dr) * g.r_inv
    cdef double P_term = a.P_rho2 * f_ij * g.wi_dr * g.r_inv
    cdef double acc = P_term + x.s.P_rho2[j] * f_ji * g.wj_dr * g.r_inv + G
    cdef double P_sum, alpha_D_ij, v_D, D = 0.0
    a.a[0] -= mj * acc * dx[0]
    a.a[1] -= mj * acc * dx[1]
    a.a[2] -= mj * acc * dx[2]
    # conduction: the pair coefficient alpha_D,ij (pressure-weighted, or the ablation's mean)
    # folded into v_D,ij
    P_sum = a.P + P_j
    if x.sp.pair_weight == PAIR_WEIGHT_PRESSURE and P_sum > 0.0:
        alpha_D_ij = (a.P * a.alpha_D + P_j * x.s.alpha_D[j]) / P_sum
    else:
        alpha_D_ij = 0.5 * (a.alpha_D + x.s.alpha_D[j])
    if alpha_D_ij != 0.0:
        v_D = 0.5 * alpha_D_ij * (sqrt(2.0 * fabs(a.P - P_j) / rho_sum) + fabs(g.dvdr) * g.r_inv)
        D = v_D * (a.u - c.u[j]) * (f_ij * g.wi_dr / a.rho + f_ji * g.wj_dr / rho_j)
    a.du_dt += mj * ((P_term + 0.5 * G) * g.dvdr + D)
    a.dh_dt -= mj * g.dvdr * g.r_inv * g.wi_dr / rho_j


cdef inline void end_force(Ctx* x, int i, ForceAcc* a) noexcept nogil:
    """Store; dh/dt *= h/d. vsig is not updated by the force loop."""
    store_acceleration(&x.c, i, a.a, a.dh_dt)
    x.s.du_dt[i] = a.du_dt


# time integration --------------------------------------------------------------------------------

cdef inline void predict_extra(Ctx* x, int i, double dt) noexcept nogil:
    """Drift u, h and rho; P, c; vsig >= 2c. Switches are not drifted."""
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
    """Start-up: minimal energy, initial alphas, div_v_prev = div_v_dt = 0, P, c."""
    x.c.u[i] = dmax(x.c.u[i], x.cp.u_min)
    x.s.u_full[i] = x.c.u[i]
    x.s.alpha_V[i] = x.sp.alpha_V_init
    x.s.alpha_D[i] = x.sp.alpha_D_init
    x.s.div_v_prev[i] = 0.0
    x.s.div_v_dt[i] = 0.0
    set_pressure(x, i)


# feedback and the energy access of effects --------------------------------------------------------

cdef inline void feedback_reset(Ctx* x, int i, double u_new) noexcept nogil:
    """u_full = u = u_new, P, c, vsig = max(vsig, 2c), alpha_V = 2, alpha_D = 0 (SWIFT
    set_drifted_internal_energy + diffusive_feedback_reset)."""
    x.s.u_full[i] = u_new
    x.c.u[i] = u_new
    set_pressure(x, i)
    signal_velocity_floor(&x.c, i)
    x.s.alpha_V[i] = ALPHA_V_FEEDBACK_RESET
    x.s.alpha_D[i] = ALPHA_D_FEEDBACK_RESET


cdef inline double energy_rate(Ctx* x, int i) noexcept nogil:
    return x.s.du_dt[i]


cdef inline double full_energy(Ctx* x, int i) noexcept nogil:
    return x.s.u_full[i]


cdef inline void add_energy_rate(Ctx* x, int i, double du_dt) noexcept nogil:
    x.s.du_dt[i] += du_dt
