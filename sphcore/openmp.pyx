"""Thread control of the compiled loops (OpenMP when the extensions were built with it)."""

cdef extern from *:
    """
    #ifdef _OPENMP
    #include <omp.h>
    static void sph_set_threads(int n) { omp_set_num_threads(n); }
    static int sph_max_threads(void) { return omp_get_max_threads(); }
    static int sph_has_openmp(void) { return 1; }
    #else
    static void sph_set_threads(int n) { (void)n; }
    static int sph_max_threads(void) { return 1; }
    static int sph_has_openmp(void) { return 0; }
    #endif
    """
    void sph_set_threads(int n)
    int sph_max_threads()
    int sph_has_openmp()


def set_num_threads(int n):
    """Threads used by every following parallel loop (n >= 1)."""
    if n < 1:
        raise ValueError(f"the number of threads must be at least 1, got {n}")
    sph_set_threads(n)


def max_threads():
    return sph_max_threads()


def has_openmp():
    return bool(sph_has_openmp())
