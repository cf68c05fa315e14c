# Density-loop hooks of schemes whose only extra density sums are div v and curl v (the
# density-energy schemes). Include after context.pxi; the scheme's SchemeFields must have
# `double* div_v` and `double* curl_v` ((n, 3)), and it must not define DensityAcc itself.
from sphcore.kernels cimport pow_dim
from sphcore.sph_common cimport accumulate_div_curl, finish_div_curl

ctypedef struct DensityAcc:
    double div_v         # sum m_j (v_ij . r_ij) W'_i / r, kernel units
    double curl_v[3]


cdef inline void scheme_density_init(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    a.div_v = 0.0
    a.curl_v[0] = 0.0
    a.curl_v[1] = 0.0
    a.curl_v[2] = 0.0


cdef inline void scheme_density_pair(Ctx* x, int i, int j, double r, const double* dx,
                                     double wi, double wi_du, DensityAcc* a) noexcept nogil:
    accumulate_div_curl(&x.c, i, j, r, dx, wi_du, &a.div_v, a.curl_v)


cdef inline void scheme_end_density(Ctx* x, int i, DensityAcc* a) noexcept nogil:
    finish_div_curl(&x.c, i, &a.div_v, a.curl_v)
    x.s.div_v[i] = a.div_v
    x.s.curl_v[3 * i] = a.curl_v[0]
    x.s.curl_v[3 * i + 1] = a.curl_v[1]
    x.s.curl_v[3 * i + 2] = a.curl_v[2]


cdef inline void no_neighbour_densities(Ctx* x, int i) noexcept nogil:
    """The common no-neighbour fallback of kernels.md section 5: self-only rho and n, zero
    h-derivatives, div v = curl v = 0."""
    cdef double hd_inv = 1.0 / pow_dim(x.c.h[i], x.c.dim)
    x.c.rho[i] = x.c.m[i] * x.k.w_root * hd_inv
    x.c.wcount[i] = x.k.w_root * hd_inv
    x.c.rho_dh[i] = 0.0
    x.c.wcount_dh[i] = 0.0
    x.s.div_v[i] = 0.0
    x.s.curl_v[3 * i] = 0.0
    x.s.curl_v[3 * i + 1] = 0.0
    x.s.curl_v[3 * i + 2] = 0.0
