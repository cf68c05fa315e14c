"""The errors a user can cause (bad scene, bad ICs, impossible run): reported in one line, no traceback."""
from .config import ConfigError
from .initial_conditions import InitialConditionsError
from .invariants import InvariantViolation
from .kernels import KernelError
from .problems import ProblemParameterError, UnknownProblemError
from .restart import RestartError
from .scheme import UnknownSchemeError
from .simulation import RunError
from .snapshot import SnapshotError

USER_ERRORS = (ConfigError, InitialConditionsError, KernelError, ProblemParameterError,
               UnknownProblemError, UnknownSchemeError, RunError, RestartError, InvariantViolation,
               FileExistsError, FileNotFoundError, IsADirectoryError, NotADirectoryError,
               PermissionError, FloatingPointError, SnapshotError)
