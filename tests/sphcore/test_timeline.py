"""Integer time-line arithmetic and the constraints on the time-step bins."""
import numpy as np

from sphcore.timeline import MAX_NR_TIMESTEPS, TimeLine, bin_of_dti, constrain_bins, dti_of_bin, max_active_bin


def test_bins_and_steps_are_inverse():
    """bin(dti(b)) = b for every bin; bin 0 has no step."""
    b = np.arange(1, 56)
    assert np.array_equal(bin_of_dti(dti_of_bin(b)), b)
    assert dti_of_bin(0) == 0 and dti_of_bin(1) == 4


def test_max_active_bin():
    """Multiples of 2^(b+1) activate bin b and below; ti = 0 activates everything."""
    for b in range(1, 50):
        ti = 3 * (1 << (b + 1))
        assert max_active_bin(ti) >= b
        assert max_active_bin(1 << (b + 1)) == b
    assert max_active_bin(0) == 56


def test_alignment_and_doubling_spec_example():
    """Spec section 7: old bin 3 (dti 16) ending at ti = 48 asking for bin 5: doubling allows 4,
    but 48 is not a multiple of 32, so the step stays bin 3; ending at ti = 64 it becomes bin 4.
    (The spec's alignment is on 2^57 - ti_end; 2^57 is a multiple of every step.)"""
    assert constrain_bins([5], [3], MAX_NR_TIMESTEPS - 48)[0] == 3
    assert constrain_bins([5], [3], MAX_NR_TIMESTEPS - 64)[0] == 4
    assert constrain_bins([5], [3], 48)[0] == 3 and constrain_bins([5], [3], 64)[0] == 4


def test_neighbour_cap_and_first_step():
    """An active particle's bin is at most its smallest force neighbour's + 2; with no previous step
    (bin 0) neither the doubling limit nor the alignment applies."""
    assert constrain_bins([20], [10], 0, ngb_cap=[5])[0] == 7
    assert constrain_bins([20], [0], 12345)[0] == 20
    assert constrain_bins([2], [10], 0)[0] == 2          # shorter steps always allowed


def test_time_line_conversion():
    """dt -> bin truncates onto powers of two; a step below dt_min is an error naming the particle."""
    tl = TimeLine(0.0, 1.0, 1e-10, 0.1)
    b = tl.bins_from_dt(np.array([0.1, 0.05, 0.0124]), np.arange(3))
    dt_bins = dti_of_bin(b) * tl.time_base
    assert np.all(dt_bins <= [0.1, 0.05, 0.0124]) and np.all(dt_bins > 0.5 * np.array([0.1, 0.05, 0.0124]))
    try:
        tl.bins_from_dt(np.array([1e-12]), np.array([42]))
    except FloatingPointError as exc:
        assert "42" in str(exc) and "dt_min" in str(exc)
    else:
        raise AssertionError("dt below dt_min accepted")
