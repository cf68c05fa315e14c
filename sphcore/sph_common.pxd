# Inline helpers shared by scheme plugins: gas relations, velocity divergence/curl, grad-h terms,
# the exponential drift factor. Symbols as in spec/schemes.md.
from libc.math cimport exp, fabs, sqrt
from sphcore.core_fields cimport CoreFields
from sphcore.kernels cimport Kernel, kernel_dwdu, pow_dim

cdef extern from "float.h":
    double FLT_MIN


cdef inline double sound_speed(double gamma, double P, double rho) noexcept nogil:
    return sqrt(gamma * P / rho)


cdef inline void accumulate_div_curl(const CoreFields* c, int i, int j, double r, const double* dx,
                                     double wi_du, double* div_v, double* curl_v) noexcept nogil:
    """Add pair j to the (un-normalised) div v and curl v sums of i: spec/schemes.md section 0.
    div_v += m_j (v_ij . r_ij) W'_i / r and curl_v += m_j (v_ij x r_ij) W'_i / r (kernel units;
    finish with `finish_div_curl`)."""
    if r <= 0.0:
        return
    cdef double f = c.m[j] * wi_du / r
    cdef double dv0 = c.v[3 * i] - c.v[3 * j]
    cdef double dv1 = c.v[3 * i + 1] - c.v[3 * j + 1]
    cdef double dv2 = c.v[3 * i + 2] - c.v[3 * j + 2]
    div_v[0] += f * (dv0 * dx[0] + dv1 * dx[1] + dv2 * dx[2])
    curl_v[0] += f * (dv1 * dx[2] - dv2 * dx[1])
    curl_v[1] += f * (dv2 * dx[0] - dv0 * dx[2])
    curl_v[2] += f * (dv0 * dx[1] - dv1 * dx[0])


cdef inline void finish_div_curl(const CoreFields* c, int i, double* div_v, double* curl_v) noexcept nogil:
    """div_v = -(1/rho) sum ... with the h^-(d+1) factor; curl likewise (3-vector)."""
    cdef double f = 1.0 / (pow_dim(c.h[i], c.dim) * c.h[i] * c.rho[i])
    div_v[0] *= -f
    curl_v[0] *= f
    curl_v[1] *= f
    curl_v[2] *= f


cdef inline double grad_h_density_energy(const CoreFields* c, int i, double h_max) noexcept nogil:
    """F_i of kernels.md section 6 (density-energy form), with SWIFT's safeguards (F = 0)."""
    cdef double h = c.h[i]
    cdef double X = h * c.wcount_dh[i] / (c.dim * c.wcount[i])
    if h > 0.9999 * h_max or X < -0.9999:
        return 0.0
    return (h / (c.dim * c.wcount[i])) * c.rho_dh[i] / (1.0 + X)


cdef inline double balsara(double div_v, double curl_norm, double c_i, double h_i) noexcept nogil:
    """b = |div v| / (|div v| + |curl v| + 1e-4 c/h)."""
    cdef double a = fabs(div_v)
    return a / (a + curl_norm + 1e-4 * c_i / h_i)


cdef inline double drift_factor(double x) noexcept nogil:
    """E(x): 4th-order Taylor for |x| < 0.2, else exp(x) (SWIFT approx_expf)."""
    if fabs(x) < 0.2:
        return 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0)))
    return exp(x)


cdef inline double pair_dvdr(const CoreFields* c, int i, int j, const double* dx) noexcept nogil:
    """v_ij . r_ij with the predicted velocities."""
    return ((c.v[3 * i] - c.v[3 * j]) * dx[0] + (c.v[3 * i + 1] - c.v[3 * j + 1]) * dx[1]
            + (c.v[3 * i + 2] - c.v[3 * j + 2]) * dx[2])


cdef inline double kernel_dr(const Kernel* k, int dim, double r, double h_inv) noexcept nogil:
    """dW/dr(r, h) = h^-(d+1) Wt'(r/h), for a pair at distance r and 1/h = h_inv."""
    return kernel_dwdu(k, r * h_inv) * pow_dim(h_inv, dim) * h_inv
