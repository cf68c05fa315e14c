# Include after the scheme has defined `SchemeFields` and `SchemeParams` (ctypedef structs).
# Ctx is what every per-particle hook and pair interaction of the scheme receives.

ctypedef struct Ctx:
    CoreFields c
    CoreParams cp
    Kernel k
    SchemeFields s
    SchemeParams sp
