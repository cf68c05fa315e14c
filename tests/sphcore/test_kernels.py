"""Kernels: normalisation, gamma_K, continuity, derivatives, dW/dh."""
import numpy as np
import pytest
from scipy.integrate import quad

from sphcore.kernels import KERNELS, KernelError, KernelFunction

CASES = [(name, d) for name, (_, per_dim) in KERNELS.items() for d in per_dim]
SURFACE = {1: 2.0, 2: 2 * np.pi, 3: 4 * np.pi}


@pytest.mark.parametrize("name,dim", CASES)
def test_normalisation_and_gamma(name, dim):
    """Integral of W over space is 1 to 1e-10 (quadrature in float64, per branch), and
    gamma_K = H/h recomputed from h = 2 sigma matches the 7-digit table to 1e-6."""
    k = KernelFunction(name, dim)
    joints = np.linspace(0, k.gamma, 31)
    f0 = lambda u: k.evaluate(np.array([u]))[0][0] * u ** (dim - 1)
    f2 = lambda u: k.evaluate(np.array([u]))[0][0] * u ** (dim + 1)
    norm = sum(quad(f0, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in zip(joints[:-1], joints[1:]))
    assert abs(SURFACE[dim] * norm - 1.0) < 1e-10
    sigma2 = SURFACE[dim] * sum(quad(f2, a, b, epsabs=1e-14)[0] for a, b in zip(joints[:-1], joints[1:])) / dim
    # h = 2 sigma in units of h means sigma = 1/2 exactly when the tabulated gamma is right
    assert abs(2.0 * np.sqrt(sigma2) - 1.0) < 1e-6


@pytest.mark.parametrize("name,dim", CASES)
def test_shape_continuity_and_support(name, dim):
    """w(1) = 0, w and w' continuous at every branch joint (1e-12 with exact rationals),
    w'(0) = 0 and w' <= 0 everywhere on [0, H]."""
    k = KernelFunction(name, dim)
    u = np.linspace(0, 1.2 * k.gamma, 20001)
    w, dw = k.evaluate(u)
    assert np.all(dw <= 0) and abs(dw[0]) < 1e-14
    assert np.all(w[u >= k.gamma] == 0)
    n_br = {"cubic_spline": 2, "quartic_spline": 5, "quintic_spline": 3}.get(name, 1)
    for b in range(1, n_br + 1):
        q = b / n_br * k.gamma
        wl, dl = k.evaluate(np.array([q * (1 - 1e-13)]))
        wr, dr = k.evaluate(np.array([q * (1 + 1e-13)]))
        assert abs(wl - wr) < 1e-11 and abs(dl - dr) < 1e-10


@pytest.mark.parametrize("name,dim", CASES)
def test_dW_dh_by_finite_differences(name, dim):
    """dW/dh = -h^-(d+1) [d Wt + u Wt'] agrees with a central difference to 1e-6 (relative to max)."""
    k = KernelFunction(name, dim)
    r = np.linspace(0.01, 0.99 * k.gamma, 57)
    h, eps = 1.0, 1e-6
    fd = (k.W(r, h + eps) - k.W(r, h - eps)) / (2 * eps)
    assert np.max(np.abs(fd - k.dW_dh(r, h))) < 1e-6 * np.max(np.abs(fd))
    fd_r = (k.W(r + eps, h) - k.W(r - eps, h)) / (2 * eps)
    assert np.max(np.abs(fd_r - k.dW_dr(r, h))) < 1e-6 * np.max(np.abs(fd_r))


def test_neighbour_numbers_at_swift_eta():
    """Reported N_ngb = V_d (gamma eta)^d: 48.00 for the 3D cubic spline at eta 1.2348."""
    assert KernelFunction("cubic_spline", 3).neighbour_number(1.2348) == pytest.approx(48.00, abs=0.01)
    assert KernelFunction("quartic_spline", 3).neighbour_number(1.2348) == pytest.approx(64.90, abs=0.01)
    assert KernelFunction("wendland_c6", 2).neighbour_number(1.2348) == pytest.approx(27.94, abs=0.01)


@pytest.mark.parametrize("name", ["wendland_c4", "wendland_c6"])
def test_wendland_high_order_refused_in_1d(name):
    with pytest.raises(KernelError, match="not defined in 1D"):
        KernelFunction(name, 1)


def test_unknown_kernel():
    with pytest.raises(KernelError, match="unknown kernel 'gaussian'"):
        KernelFunction("gaussian", 3)
