# Include after the scheme has defined `SchemeFields` and `SchemeParams` (ctypedef structs).
# Ctx is what every per-particle hook and pair interaction of the scheme receives.
from sphcore.core_fields cimport CoreFields, CoreParams
from sphcore.kernels cimport Kernel

ctypedef struct Ctx:
    CoreFields c
    CoreParams cp
    Kernel k
    SchemeFields s
    SchemeParams sp
