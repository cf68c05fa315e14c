"""The integer time-line: power-of-two time-step bins."""
from __future__ import annotations

import numpy as np

N_BINS = 56
MAX_NR_TIMESTEPS = 1 << 57
#: int8 bin above every real one: "unmarked" in the time-step limiter's marks, and the smallest
#: bin of a set without particles
NO_BIN = 127


def dti_of_bin(b):
    """Integer step length of bin b >= 1 (bin 0: no step)."""
    b = np.asarray(b, dtype=np.int64)
    return np.where(b > 0, np.left_shift(np.int64(1), np.maximum(b, 0) + 1), 0)


def bin_of_dti(dti):
    """bin(dti) = floor(log2(dti)) - 1 for integer steps dti >= 4."""
    dti = np.asarray(dti, dtype=np.int64)
    return np.floor(np.log2(np.maximum(dti, 1).astype(np.float64)) + 1e-12).astype(np.int64) - 1


def max_active_bin(ti: int) -> int:
    """Largest bin active at ti: (position of the lowest set bit of ti) - 1, N_BINS at ti = 0."""
    if ti == 0:
        return N_BINS
    return (ti & -ti).bit_length() - 2


class TimeLine:
    """time_begin, time_end and the tick `time_base = (time_end - time_begin) / 2^57`."""

    def __init__(self, time_begin: float, time_end: float, dt_min: float, dt_max: float):
        if not time_end > time_begin:
            raise ValueError(f"time_end ({time_end}) must be after time_begin ({time_begin})")
        self.time_begin = time_begin
        self.time_end = time_end
        self.time_base = (time_end - time_begin) / MAX_NR_TIMESTEPS
        self.dt_min = dt_min
        self.dt_max = dt_max
        if dt_min < self.time_base:
            raise ValueError(f"TimeIntegration:dt_min = {dt_min} is below the time-line resolution "
                             f"{self.time_base:.3e}; raise dt_min")

    def time(self, ti: int) -> float:
        return self.time_begin + ti * self.time_base

    def integer_time(self, t: float) -> int:
        """Nearest tick at or before physical time t."""
        return int(np.floor((t - self.time_begin) / self.time_base + 1e-9))

    def bins_from_dt(self, dt: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Bins of requested time-steps dt (capped at dt_max; an error names particles below dt_min)."""
        dt = np.minimum(dt, self.dt_max)
        low = dt < self.dt_min
        if np.any(low):
            k = np.flatnonzero(low)[:5]
            raise FloatingPointError(
                f"time-step below TimeIntegration:dt_min = {self.dt_min} for {int(low.sum())} particle(s); "
                f"ids {ids[k].tolist()}, dt {dt[k].tolist()}")
        dti = np.minimum((dt / self.time_base).astype(np.int64), MAX_NR_TIMESTEPS)
        return bin_of_dti(dti)


def constrain_bins(requested, old, ti_end_old: int, ngb_cap=None):
    """SWIFT's constraints on the new bins (steps 2-5 of its time-step choice), on arrays of bins.

    requested   bins from the time-step criteria
    old         bins of the steps that just ended (0: no previous step, as at start-up)
    ti_end_old  integer time at which those steps ended (the current time for active particles)
    ngb_cap     smallest neighbour bins (min_ngb_bin) for the neighbour constraint, or None
    """
    bins = np.asarray(requested, dtype=np.int64)
    old = np.asarray(old, dtype=np.int64)
    if ngb_cap is not None:
        bins = np.minimum(bins, np.asarray(ngb_cap, dtype=np.int64) + 2)
    had_step = old > 0
    bins = np.where(had_step, np.minimum(bins, old + 1), bins)
    misaligned = had_step & (bins > old) & ((MAX_NR_TIMESTEPS - ti_end_old) % dti_of_bin(bins) != 0)
    return np.where(misaligned, old, bins)
