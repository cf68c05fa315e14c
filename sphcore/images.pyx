# cython: boundscheck=False, wraparound=False, cdivision=True, language_level=3
"""Maps of a particle set on a pixel grid over the box's x-y face, smoothed with the run's kernel:
the mass per area of a 3D set projected along z (the kernel integrated along the line of sight),
or the density of a 2D set. Each particle spreads its whole mass over the pixel centres within its
support, in proportion to the kernel there (all of it into its own pixel when no centre lies
inside), so a periodic box's map integrates to the total mass; periodic axes wrap, and what
falls beyond an open edge is outside the map."""
import numpy as np

from libc.math cimport floor, sqrt
from sphcore.kernels cimport KernelFunction

#: points of the kernel-shape table, on u = r/h in [0, gamma]
SHAPE_SAMPLES = 512
#: points of the line-of-sight quadrature per table entry
LOS_SAMPLES = 2049


def kernel_shape(KernelFunction kernel):
    """Radial shape of one particle's deposit, on SHAPE_SAMPLES points of u = r/h in [0, gamma]:
    Wt(u) in 2D, and in 3D the line-of-sight integral F(s) = int Wt(sqrt(s^2 + t^2)) dt (Simpson
    rule; the scale does not matter, each deposit is normalised to its mass)."""
    u = np.linspace(0.0, kernel.gamma, SHAPE_SAMPLES)
    if kernel.dim == 2:
        return np.ascontiguousarray(kernel.evaluate(u)[0])
    if kernel.dim != 3:
        raise ValueError(f"a map needs a 2D or 3D particle set, not {kernel.dim}D")
    half = np.sqrt(np.maximum(kernel.gamma ** 2 - u ** 2, 0.0))
    t = np.linspace(0.0, 1.0, LOS_SAMPLES)[None, :] * half[:, None]
    w = kernel.evaluate(np.sqrt(u[:, None] ** 2 + t ** 2))[0]
    weights = np.ones(LOS_SAMPLES)
    weights[1:LOS_SAMPLES - 1:2], weights[2:LOS_SAMPLES - 1:2] = 4.0, 2.0
    return np.ascontiguousarray(2.0 * (w @ weights) * half / (3.0 * (LOS_SAMPLES - 1)))


cdef inline double shape_at(const double* table, int n, double scale, double u) noexcept nogil:
    """Linear interpolation of the shape table at u (0 beyond the support); scale = (n-1)/gamma."""
    cdef double f = u * scale
    cdef int i = <int>f
    if i >= n - 1:
        return 0.0
    f -= i
    return table[i] * (1.0 - f) + table[i + 1] * f


cdef inline int wrap(int i, int n, bint periodic) noexcept nogil:
    """Pixel index i on an axis of n pixels: wrapped when periodic, -1 when outside."""
    if periodic:
        i %= n
        return i + n if i < 0 else i
    return i if 0 <= i < n else -1


def surface_density(x, m, h, KernelFunction kernel, box_size, periodic, int nx, int ny):
    """The map (ny, nx) over [0, box_x) x [0, box_y): mass per area [M / L^2] of a 3D set, density
    [M / L^2] of a 2D set. x: (n, 3) positions, m and h: (n,) masses and smoothing lengths."""
    if nx < 1 or ny < 1:
        raise ValueError(f"a map needs at least one pixel per axis, got {nx} x {ny}")
    cdef double[:, ::1] xv = np.ascontiguousarray(x, dtype=np.float64)
    cdef double[::1] mv = np.ascontiguousarray(m, dtype=np.float64)
    cdef double[::1] hv = np.ascontiguousarray(h, dtype=np.float64)
    cdef double[::1] table = kernel_shape(kernel)
    image = np.zeros((ny, nx))
    cdef double[:, ::1] img = image
    cdef double dx = float(box_size[0]) / nx, dy = float(box_size[1]) / ny
    cdef bint per_x = bool(periodic[0]), per_y = bool(periodic[1])
    cdef double gamma = kernel.gamma, scale = (table.shape[0] - 1) / kernel.gamma
    cdef int n_table = table.shape[0]
    cdef Py_ssize_t j
    cdef int ix, iy, ix0, ix1, iy0, iy1, px, py
    cdef double H, inv_h, total, w, cx, cy, r2, H2
    with nogil:
        for j in range(xv.shape[0]):
            H = gamma * hv[j]
            H2 = H * H
            inv_h = 1.0 / hv[j]
            ix0 = <int>floor((xv[j, 0] - H) / dx - 0.5) + 1
            ix1 = <int>floor((xv[j, 0] + H) / dx - 0.5)
            iy0 = <int>floor((xv[j, 1] - H) / dy - 0.5) + 1
            iy1 = <int>floor((xv[j, 1] + H) / dy - 0.5)
            total = 0.0
            for iy in range(iy0, iy1 + 1):
                cy = (iy + 0.5) * dy - xv[j, 1]
                for ix in range(ix0, ix1 + 1):
                    cx = (ix + 0.5) * dx - xv[j, 0]
                    r2 = cx * cx + cy * cy
                    if r2 < H2:
                        total += shape_at(&table[0], n_table, scale, sqrt(r2) * inv_h)
            if total <= 0.0:              # smaller than a pixel: all of it in its own pixel
                px = wrap(<int>floor(xv[j, 0] / dx), nx, per_x)
                py = wrap(<int>floor(xv[j, 1] / dy), ny, per_y)
                if px >= 0 and py >= 0:
                    img[py, px] += mv[j] / (dx * dy)
                continue
            for iy in range(iy0, iy1 + 1):
                py = wrap(iy, ny, per_y)
                if py < 0:
                    continue
                cy = (iy + 0.5) * dy - xv[j, 1]
                for ix in range(ix0, ix1 + 1):
                    px = wrap(ix, nx, per_x)
                    if px < 0:
                        continue
                    cx = (ix + 0.5) * dx - xv[j, 0]
                    r2 = cx * cx + cy * cy
                    if r2 < H2:
                        w = shape_at(&table[0], n_table, scale, sqrt(r2) * inv_h)
                        img[py, px] += mv[j] * w / (total * dx * dy)
    return image
