cdef enum:
    # Raise whenever CoreFields, CoreParams, Kernel or TreeData change layout, the neighbour
    # search the loop templates cimport changes, or the entries of the generated module that the
    # bound scheme calls change: compiled plugins check it at run time (a plugin built against
    # older files would read wrong memory or miss functions).
    CORE_ABI_VERSION = 5

# C view of the particle set's core fields, handed to every compiled loop (raw pointers into the
# ParticleSet's arrays, which are never reallocated: reordering happens in place).

ctypedef struct CoreFields:
    int n
    int dim
    double* x            # (n, 3) positions [L]
    double* v            # (n, 3) predicted velocities [L/t]
    double* v_full       # (n, 3) half-kicked velocities [L/t]
    double* a            # (n, 3) hydro accelerations [L/t^2]
    double* m            # masses [M]
    double* h            # smoothing lengths [L]
    double* u            # predicted specific internal energies [L^2/t^2]
    double* rho          # densities [M/L^d]
    double* P            # pressures
    double* c            # sound speeds [L/t]
    double* vsig         # signal velocities [L/t]
    double* dh_dt        # [L/t]
    double* wcount       # number densities n_i [1/L^d]
    double* wcount_dh    # dn/dh
    double* rho_dh       # drho/dh
    signed char* time_bin
    signed char* min_ngb_bin  # smallest bin > 0 among force neighbours (time-step limiter)
    double box[3]
    double half_box[3]
    int periodic[3]
    double gamma         # adiabatic index


cdef int fill_core_fields(CoreFields* c, object particles, double gamma) except -1
cdef double* field_ptr(object particles, str name, int components) except NULL


ctypedef struct CoreParams:
    double eta_d                # target sum_j Wt(r_ij/h_i) = eta^d
    double h_tolerance
    double h_max
    double h_min
    double cfl                  # C_CFL
    double log_volume_change    # ln(max_volume_change^(1/d))
    double u_min                # minimal specific internal energy
    double time_base            # physical time of one integer tick
    int max_iterations
    int mass_weighted_ngb
