# Building blocks of SPH schemes: inline functions that a scheme's hooks call for what several
# schemes share (gas relations, the force-pair geometry, div v and curl v, grad-h terms, the
# Balsara factor, the Laplacian of u, the viscosity switch, the density-energy drift and kick).
# Each block is one equation of docs/schemes; the hooks that call them are the scheme's physics.
from libc.math cimport exp, fabs, sqrt
from sphcore.core_fields cimport CoreFields, CoreParams
from sphcore.kernels cimport Kernel, dmax, kernel_dwdu, pow_dim


# gas relations -----------------------------------------------------------------------------------

cdef inline double sound_speed(double gamma, double P, double rho) noexcept nogil:
    """c = sqrt(gamma P / rho) [L/t]."""
    return sqrt(gamma * P / rho)


cdef inline double ideal_gas_thermo(CoreFields* c, int i) noexcept nogil:
    """P = (gamma - 1) rho u and c = sqrt(gamma P / rho) of particle i from its rho and u;
    returns P / rho^2 (the pressure factor of the density-energy equation of motion)."""
    c.P[i] = (c.gamma - 1.0) * c.rho[i] * c.u[i]
    c.c[i] = sound_speed(c.gamma, c.P[i], c.rho[i])
    return c.P[i] / (c.rho[i] * c.rho[i])


cdef inline void signal_velocity_floor(CoreFields* c, int i) noexcept nogil:
    """v_sig >= 2 c: a particle's signal velocity never falls below its own sound crossing."""
    c.vsig[i] = dmax(c.vsig[i], 2.0 * c.c[i])


# density loop ------------------------------------------------------------------------------------

ctypedef struct DivCurl:       # un-normalised sums of the velocity divergence and curl
    double div_v
    double curl_v[3]


cdef inline void div_curl_init(DivCurl* a) noexcept nogil:
    a.div_v = 0.0
    a.curl_v[0] = 0.0
    a.curl_v[1] = 0.0
    a.curl_v[2] = 0.0


cdef inline void div_curl_pair(const CoreFields* c, int i, int j, double r, const double* dx,
                               double wi_du, DivCurl* a) noexcept nogil:
    """div_v += m_j (v_ij . r_ij) Wt'_i / r and curl_v += m_j (v_ij x r_ij) Wt'_i / r (kernel
    units; `div_curl_end` normalises)."""
    if r <= 0.0:
        return
    cdef double f = c.m[j] * wi_du / r
    cdef double dv0 = c.v[3 * i] - c.v[3 * j]
    cdef double dv1 = c.v[3 * i + 1] - c.v[3 * j + 1]
    cdef double dv2 = c.v[3 * i + 2] - c.v[3 * j + 2]
    a.div_v += f * (dv0 * dx[0] + dv1 * dx[1] + dv2 * dx[2])
    a.curl_v[0] += f * (dv1 * dx[2] - dv2 * dx[1])
    a.curl_v[1] += f * (dv2 * dx[0] - dv0 * dx[2])
    a.curl_v[2] += f * (dv0 * dx[1] - dv1 * dx[0])


cdef inline void div_curl_end(const CoreFields* c, int i, DivCurl* a, double* div_v,
                              double* curl_v) noexcept nogil:
    """Store div v = -(1 / (rho h^(d+1))) sum and curl v = (1 / (rho h^(d+1))) sum [1/t] of i
    (curl_v: the (n, 3) field)."""
    cdef double f = 1.0 / (pow_dim(c.h[i], c.dim) * c.h[i] * c.rho[i])
    div_v[i] = -(a.div_v * f)
    curl_v[3 * i] = a.curl_v[0] * f
    curl_v[3 * i + 1] = a.curl_v[1] * f
    curl_v[3 * i + 2] = a.curl_v[2] * f


cdef inline void no_neighbour_densities(CoreFields* c, const Kernel* k, int i) noexcept nogil:
    """The fall-back of a particle that found no neighbour at h_max: its self contribution alone
    (rho = m Wt(0) h^-d, n = Wt(0) h^-d) and zero h-derivatives."""
    cdef double hd_inv = 1.0 / pow_dim(c.h[i], c.dim)
    c.rho[i] = c.m[i] * k.w_root * hd_inv
    c.wcount[i] = k.w_root * hd_inv
    c.rho_dh[i] = 0.0
    c.wcount_dh[i] = 0.0


cdef inline void zero_div_curl(int i, double* div_v, double* curl_v) noexcept nogil:
    div_v[i] = 0.0
    curl_v[3 * i] = 0.0
    curl_v[3 * i + 1] = 0.0
    curl_v[3 * i + 2] = 0.0


cdef inline double grad_h_density_energy(const CoreFields* c, int i, double h_max) noexcept nogil:
    """F_i = (h / (d n)) drho/dh / (1 + X), X = (h / (d n)) dn/dh [M], the density-energy grad-h
    term; 0 (no correction) when h ~ h_max or X < -0.9999."""
    cdef double h = c.h[i]
    cdef double X = h * c.wcount_dh[i] / (c.dim * c.wcount[i])
    if h > 0.9999 * h_max or X < -0.9999:
        return 0.0
    return (h / (c.dim * c.wcount[i])) * c.rho_dh[i] / (1.0 + X)


cdef inline double balsara(double div_v, const double* curl_v, double c_i, double h_i) noexcept nogil:
    """Balsara factor b = |div v| / (|div v| + |curl v| + 1e-4 c / h) (curl_v: i's 3-vector)."""
    cdef double a = fabs(div_v)
    cdef double curl = sqrt(curl_v[0] * curl_v[0] + curl_v[1] * curl_v[1] + curl_v[2] * curl_v[2])
    return a / (a + curl + 1e-4 * c_i / h_i)


# gradient and force loops ------------------------------------------------------------------------

ctypedef struct PairGeometry:  # what every force pair needs of the pair (i, j) at distance r
    double wi_dr               # dW/dr(r, h_i) [1/L^(d+1)]
    double wj_dr               # dW/dr(r, h_j)
    double r_inv               # 1 / r (0 for coincident particles)
    double dvdr                # v_ij . r_ij [L^2/t]
    double mu                  # min(v_ij . r_ij, 0) / r [L/t]


cdef inline double pair_dvdr(const CoreFields* c, int i, int j, const double* dx) noexcept nogil:
    """v_ij . r_ij with the predicted velocities."""
    return ((c.v[3 * i] - c.v[3 * j]) * dx[0] + (c.v[3 * i + 1] - c.v[3 * j + 1]) * dx[1]
            + (c.v[3 * i + 2] - c.v[3 * j + 2]) * dx[2])


cdef inline double kernel_dr(const Kernel* k, int dim, double r, double h_inv) noexcept nogil:
    """dW/dr(r, h) = h^-(d+1) Wt'(r/h), for a pair at distance r and 1/h = h_inv."""
    return kernel_dwdu(k, r * h_inv) * pow_dim(h_inv, dim) * h_inv


cdef inline void pair_geometry(const Kernel* k, const CoreFields* c, int i, int j, double r,
                               const double* dx, double hi_inv, PairGeometry* g) noexcept nogil:
    """Kernel gradients of both particles, 1/r, v_ij . r_ij and mu_ij of the pair (hi_inv = 1/h_i)."""
    g.wi_dr = kernel_dr(k, c.dim, r, hi_inv)
    g.wj_dr = kernel_dr(k, c.dim, r, 1.0 / c.h[j])
    g.r_inv = 1.0 / r if r > 0.0 else 0.0
    g.dvdr = pair_dvdr(c, i, j, dx)
    g.mu = (g.dvdr if g.dvdr < 0.0 else 0.0) * g.r_inv


cdef inline double signal_velocity(double c_i, double c_j, double mu) noexcept nogil:
    """v_sig,ij = c_i + c_j - beta_V mu_ij with beta_V = 3 [L/t]."""
    return c_i + c_j - 3.0 * mu


cdef inline double gather_signal_velocity(double c_i, double c_j, double dvdr,
                                          double r_inv) noexcept nogil:
    """v_sig,ij of a gather pair from v_ij . r_ij and 1/r (the same beta_V = 3) [L/t]."""
    return c_i + c_j - 3.0 * (dvdr if dvdr < 0.0 else 0.0) * r_inv


cdef inline double laplacian_u_pair(double m_j, double u_i, double u_j, double wi_du, double r_inv,
                                    double rho_j) noexcept nogil:
    """One term of the Laplacian of u, m_j (u_i - u_j) Wt'_i / (rho_j r) (kernel units: the end
    of the gradient loop multiplies the sum by 2 h^-(d+1))."""
    return m_j * (u_i - u_j) * wi_du * r_inv / rho_j


cdef inline void zero3(double* a) noexcept nogil:
    a[0] = 0.0
    a[1] = 0.0
    a[2] = 0.0


cdef inline void store_acceleration(CoreFields* c, int i, const double* a, double dh_dt) noexcept nogil:
    """End of the force sums of i: a_hydro = a and dh/dt = (h / d) dh_dt (dh_dt: the sum
    -sum_j m_j (v_ij . r_ij) W'_i / (rho_j r))."""
    c.a[3 * i] = a[0]
    c.a[3 * i + 1] = a[1]
    c.a[3 * i + 2] = a[2]
    c.dh_dt[i] = dh_dt * c.h[i] / c.dim


# switches ----------------------------------------------------------------------------------------

cdef inline double div_v_rate(double div_v, double div_v_prev, double Dt) noexcept nogil:
    """d(div v)/dt over the particle's last step Dt (0 for Dt = 0) [1/t^2]."""
    if Dt > 0.0:
        return (div_v - div_v_prev) / Dt
    return 0.0


cdef inline double local_viscosity_alpha(double alpha_max, double S, double v2) noexcept nogil:
    """alpha_loc = alpha_max S / (v2 + S) for the shock indicator S = H^2 max(0, -d(div v)/dt)
    and the squared speed v2 it is measured against (0 without a source)."""
    if S > 0.0:
        return alpha_max * S / (v2 + S)
    return 0.0


cdef inline double viscosity_switch(double alpha, double alpha_loc, double decay,
                                    bint implicit) noexcept nogil:
    """The viscosity coefficient after a step: up to alpha_loc at once, else a decay towards it
    over decay = ell_V Dt c / H, implicit (alpha + alpha_loc decay) / (1 + decay) or exponential
    alpha_loc + (alpha - alpha_loc) exp(-decay)."""
    if alpha_loc > alpha:
        return alpha_loc
    if implicit:
        return (alpha + alpha_loc * decay) / (1.0 + decay)
    return alpha_loc + (alpha - alpha_loc) * exp(-decay)


cdef inline double diffusion_source(double beta_D, double H, double lap_u, double u) noexcept nogil:
    """Growth rate beta_D H lap(u) / sqrt(u) of the conduction coefficient (0 for u = 0) [1/t]."""
    if u > 0.0:
        return beta_D * H * lap_u / sqrt(u)
    return 0.0


# time integration --------------------------------------------------------------------------------

cdef inline double drift_factor(double x) noexcept nogil:
    """E(x) = exp(x), by its 4th-order Taylor series for |x| < 0.2."""
    if fabs(x) < 0.2:
        return 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0)))
    return exp(x)


cdef inline double drift_h_rho(CoreFields* c, int i, double dt) noexcept nogil:
    """Drift h by E(w) and rho by E(-d w), w = (dh/dt) dt / h (the volume follows h^d); returns
    the density factor E(-d w)."""
    cdef double w = c.dh_dt[i] * dt / c.h[i]
    cdef double f_rho = drift_factor(-c.dim * w)
    c.h[i] *= drift_factor(w)
    c.rho[i] *= f_rho
    return f_rho


cdef inline void density_energy_drift(CoreFields* c, const CoreParams* cp, int i, double dt,
                                      double du_dt) noexcept nogil:
    """Predicted u += du/dt dt, h and rho drifted, u floored at u_min."""
    c.u[i] += du_dt * dt
    drift_h_rho(c, i, dt)
    c.u[i] = dmax(c.u[i], cp.u_min)


cdef inline void density_energy_kick(double* u_full, double* du_dt, int i, double dt,
                                     double u_min) noexcept nogil:
    """u_full += du/dt dt, losing at most half in one kick, floored at u_min (then du/dt = 0)."""
    u_full[i] = dmax(u_full[i] + du_dt[i] * dt, 0.5 * u_full[i])
    if u_full[i] < u_min:
        u_full[i] = u_min
        du_dt[i] = 0.0
