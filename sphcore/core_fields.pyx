"""Filling the C view of a ParticleSet (see core_fields.pxd)."""
cimport numpy as cnp
import numpy as np

cnp.import_array()


def core_abi_version():
    """Layout version of the core's C structs, compiled into every scheme plugin."""
    return CORE_ABI_VERSION


cdef double* field_ptr(object particles, str name, int components) except NULL:
    """Pointer to a float64 field after checking dtype, shape and contiguity."""
    arr = particles[name]
    if arr.dtype != np.float64 or not arr.flags.c_contiguous:
        raise TypeError(f"field {name!r} must be a C-contiguous float64 array")
    expected = (particles.n,) if components == 1 else (particles.n, components)
    if arr.shape != expected:
        raise ValueError(f"field {name!r} has shape {arr.shape}, expected {expected}")
    if particles.n == 0:
        raise ValueError("empty particle set")
    return <double*> cnp.PyArray_DATA(arr)


cdef int fill_core_fields(CoreFields* c, object particles, double gamma) except -1:
    c.n = particles.n
    c.dim = particles.dim
    c.x = field_ptr(particles, "x", 3)
    c.v = field_ptr(particles, "v", 3)
    c.v_full = field_ptr(particles, "v_full", 3)
    c.a = field_ptr(particles, "a_hydro", 3)
    c.m = field_ptr(particles, "m", 1)
    c.h = field_ptr(particles, "h", 1)
    c.u = field_ptr(particles, "u", 1)
    c.rho = field_ptr(particles, "rho", 1)
    c.P = field_ptr(particles, "P", 1)
    c.c = field_ptr(particles, "c", 1)
    c.vsig = field_ptr(particles, "vsig", 1)
    c.dh_dt = field_ptr(particles, "dh_dt", 1)
    c.wcount = field_ptr(particles, "n", 1)
    c.wcount_dh = field_ptr(particles, "dn_dh", 1)
    c.rho_dh = field_ptr(particles, "drho_dh", 1)
    c.time_bin = <signed char*> cnp.PyArray_DATA(particles["time_bin"])
    c.min_ngb_bin = <signed char*> cnp.PyArray_DATA(particles["min_ngb_bin"])
    for k in range(3):
        c.box[k] = particles.box_size[k]
        c.half_box[k] = 0.5 * particles.box_size[k]
        c.periodic[k] = 1 if particles.periodic[k] else 0
    c.gamma = gamma
    return 0
