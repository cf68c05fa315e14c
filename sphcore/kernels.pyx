"""Kernel functions: coefficient tables, normalisations and Python evaluators."""
from fractions import Fraction as Fr
from math import comb, pi

import numpy as np

#: kernel name -> (branches (list of polynomials in q, highest power first), per-dimension data)
#: per-dimension data: dim -> (C_d, gamma_K); gamma_K literals as tabulated by SWIFT.


def _one_minus_q(power):
    """Coefficients of (1 - q)^power, highest power first."""
    return [Fr(comb(power, k) * (-1) ** k) for k in range(power, -1, -1)]


_CUBIC = [[Fr(3), Fr(-3), Fr(0), Fr(1, 2)], _one_minus_q(3)]
_QUARTIC_1 = [Fr(6), Fr(0), Fr(-12, 5), Fr(0), Fr(46, 125)]
_QUARTIC_2 = [Fr(-4), Fr(8), Fr(-24, 5), Fr(8, 25), Fr(44, 125)]
_QUINTIC = [
    [Fr(-10), Fr(10), Fr(0), Fr(-20, 9), Fr(0), Fr(22, 81)],
    [Fr(5), Fr(-15), Fr(50, 3), Fr(-70, 9), Fr(25, 27), Fr(17, 81)],
    _one_minus_q(5),
]
_C2_3D = [Fr(4), Fr(-15), Fr(20), Fr(-10), Fr(0), Fr(1)]
_C2_1D = [Fr(-3), Fr(8), Fr(-6), Fr(0), Fr(1)]
_C4 = [Fr(35, 3), Fr(-64), Fr(140), Fr(-448, 3), Fr(70), Fr(0), Fr(-28, 3), Fr(0), Fr(1)]
_C6 = [Fr(32), Fr(-231), Fr(704), Fr(-1155), Fr(1056), Fr(-462), Fr(0), Fr(66), Fr(0), Fr(-11), Fr(0), Fr(1)]

KERNELS = {
    "cubic_spline": (lambda d: _CUBIC,
                     {1: (8.0 / 3.0, 1.732051), 2: (80 / (7 * pi), 1.778002), 3: (16 / pi, 1.825742)}),
    "quartic_spline": (lambda d: [_QUARTIC_1, _QUARTIC_2, _QUARTIC_2, _one_minus_q(4), _one_minus_q(4)],
                       {1: (3125.0 / 768.0, 1.936492), 2: (46875 / (2398 * pi), 1.977173),
                        3: (15625 / (512 * pi), 2.018932)}),
    "quintic_spline": (lambda d: _QUINTIC,
                       {1: (243.0 / 40.0, 2.121321), 2: (15309 / (478 * pi), 2.158131),
                        3: (2187 / (40 * pi), 2.195775)}),
    "wendland_c2": (lambda d: [_C2_1D if d == 1 else _C2_3D],
                    {1: (5.0 / 4.0, 1.620185), 2: (7 / pi, 1.897367), 3: (21 / (2 * pi), 1.936492)}),
    "wendland_c4": (lambda d: [_C4], {2: (9 / pi, 2.171239), 3: (495 / (32 * pi), 2.207940)}),
    "wendland_c6": (lambda d: [_C6], {2: (78 / (7 * pi), 2.415230), 3: (1365 / (64 * pi), 2.449490)}),
}

#: Volume of the unit ball V_d.
UNIT_BALL_VOLUME = {1: 2.0, 2: pi, 3: 4.0 * pi / 3.0}


class KernelError(ValueError):
    """Unknown kernel or a kernel/dimension combination that does not exist."""


def kernel_branches(str name, int dim):
    """Exact rational coefficients (highest power first) of each branch of w(q)."""
    if name not in KERNELS:
        raise KernelError(f"unknown kernel {name!r}; choose one of {', '.join(KERNELS)}")
    branches, per_dim = KERNELS[name]
    if dim not in per_dim:
        raise KernelError(f"kernel {name!r} is not defined in {dim}D (SWIFT refuses it too); "
                          f"use it in {' or '.join(str(d) + 'D' for d in per_dim)} or choose another kernel")
    return branches(dim), per_dim[dim]


cdef class KernelFunction:
    """One kernel in one dimension; holds the C table used inline by the loops.

    name: one of KERNELS; dim: 1, 2 or 3; eta: resolution_eta (sets the neighbour-number target).
    """

    def __init__(self, str name, int dim, double eta=1.2348):
        branches, (norm, gamma) = kernel_branches(name, dim)
        degree = len(branches[0]) - 1
        if any(len(b) - 1 != degree for b in branches):
            raise AssertionError("all branches must have one degree")
        self.name = name
        self.k.dim = dim
        self.k.degree = degree
        self.k.n_branches = len(branches)
        for i in range(KERNEL_MAX_BRANCHES * KERNEL_MAX_COEFFS):
            self.k.coeffs[i] = 0.0
        for b, coeffs in enumerate(branches):
            for p, value in enumerate(coeffs):
                self.k.coeffs[b * (degree + 1) + p] = float(value)
        self.k.gamma = gamma
        self.k.inv_gamma = 1.0 / gamma
        self.k.w_factor = norm * gamma ** (-dim)
        self.k.dw_factor = norm * gamma ** (-(dim + 1))
        self.k.w_root = float(branches[0][degree]) * self.k.w_factor
        self.k.eta_d = eta ** dim

    @property
    def dim(self):
        return self.k.dim

    @property
    def gamma(self):
        """Ratio H/h of compact support to smoothing length."""
        return self.k.gamma

    @property
    def w_root(self):
        """Wt(0), the self contribution in units of h^-d."""
        return self.k.w_root

    @property
    def eta_d(self):
        return self.k.eta_d

    def neighbour_number(self, double eta):
        """Reported neighbour number N_ngb = V_d (gamma_K eta)^d."""
        return UNIT_BALL_VOLUME[self.k.dim] * (self.k.gamma * eta) ** self.k.dim

    def evaluate(self, u):
        """(Wt(u), Wt'(u)) for an array of u = r/h."""
        uu = np.ascontiguousarray(u, dtype=np.float64).ravel()
        w = np.empty_like(uu)
        dw = np.empty_like(uu)
        cdef double[::1] uv = uu, wv = w, dwv = dw
        cdef Py_ssize_t i
        for i in range(uv.shape[0]):
            kernel_deval(&self.k, uv[i], &wv[i], &dwv[i])
        shape = np.shape(u)
        return w.reshape(shape), dw.reshape(shape)

    def W(self, r, double h):
        """W(r, h) = h^-d Wt(r/h) [1/length^d]."""
        w, _ = self.evaluate(np.asarray(r) / h)
        return w / h ** self.k.dim

    def dW_dr(self, r, double h):
        _, dw = self.evaluate(np.asarray(r) / h)
        return dw / h ** (self.k.dim + 1)

    def dW_dh(self, r, double h):
        """dW/dh = -h^-(d+1) [d Wt(u) + u Wt'(u)]."""
        u = np.asarray(r) / h
        w, dw = self.evaluate(u)
        return -(self.k.dim * w + u * dw) / h ** (self.k.dim + 1)
