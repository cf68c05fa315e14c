# Kernel functions as a coefficient table evaluated inline in every pair loop.
# Wt(u) and Wt'(u) are the dimensionless kernel and its derivative in u = r/h:
#   W(r,h) = h^-d Wt(r/h),  dW/dr = h^-(d+1) Wt'(r/h).

cdef enum:
    KERNEL_MAX_BRANCHES = 6      # non-zero branches (quartic: 5) + the zero branch for q >= 1
    KERNEL_MAX_COEFFS = 12       # highest degree 11 (Wendland C6) + 1

ctypedef struct Kernel:
    int dim
    int degree                   # polynomial degree of every branch
    int n_branches               # branches of equal width 1/n_branches on q in [0, 1)
    double coeffs[KERNEL_MAX_BRANCHES * KERNEL_MAX_COEFFS]  # highest power first, row per branch
    double gamma                 # H / h
    double inv_gamma
    double w_factor              # C_d gamma^-d
    double dw_factor             # C_d gamma^-(d+1)
    double w_root                # Wt(0)
    double eta_d                 # target eta^d of sum_j Wt(r_ij/h_i)


cdef inline void kernel_deval(const Kernel* k, double u, double* w, double* dw_du) noexcept nogil:
    """Wt(u) and Wt'(u) in one Horner pass; SWIFT's clamps w >= 0, w' <= 0."""
    cdef double q = u * k.inv_gamma
    cdef int ind = <int>(q * k.n_branches)
    if ind > k.n_branches:
        ind = k.n_branches
    cdef const double* c = &k.coeffs[ind * (k.degree + 1)]
    cdef double wq, dwq
    cdef int p
    if k.degree == 4:            # quartic spline, Wendland C2 in 1D: unrolled
        wq = (((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]
        dwq = ((4.0 * c[0] * q + 3.0 * c[1]) * q + 2.0 * c[2]) * q + c[3]
    elif k.degree == 5:          # quintic spline, Wendland C2
        wq = ((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]
        dwq = (((5.0 * c[0] * q + 4.0 * c[1]) * q + 3.0 * c[2]) * q + 2.0 * c[3]) * q + c[4]
    elif k.degree == 3:          # cubic spline
        wq = ((c[0] * q + c[1]) * q + c[2]) * q + c[3]
        dwq = (3.0 * c[0] * q + 2.0 * c[1]) * q + c[2]
    else:
        wq = c[0]
        dwq = 0.0
        for p in range(1, k.degree + 1):
            dwq = dwq * q + wq
            wq = wq * q + c[p]
    if wq < 0.0:
        wq = 0.0
    if dwq > 0.0:
        dwq = 0.0
    w[0] = wq * k.w_factor
    dw_du[0] = dwq * k.dw_factor


cdef inline double kernel_dwdu(const Kernel* k, double u) noexcept nogil:
    """Wt'(u) alone (force loops)."""
    cdef double w, dw
    kernel_deval(k, u, &w, &dw)
    return dw


cdef inline double dmax(double a, double b) noexcept nogil:
    """max without libm's NaN handling (fmax is an out-of-line call without -ffast-math)."""
    return a if a > b else b


cdef inline double dmin(double a, double b) noexcept nogil:
    return a if a < b else b


cdef inline double pow_dim(double x, int dim) noexcept nogil:
    """x^dim for dim in 1..3 without pow()."""
    if dim == 3:
        return x * x * x
    if dim == 2:
        return x * x
    return x


cdef class KernelFunction:
    cdef Kernel k
    cdef readonly str name
