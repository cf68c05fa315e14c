"""Errors that stop a run which cannot continue (reported to the user in one line)."""


class RunError(RuntimeError):
    """A run that cannot continue (non-finite values, a time-step below dt_min, ...)."""


class SmoothingLengthError(RunError):
    """The smoothing-length iteration did not converge for some particles."""
