"""The velocities a snapshot writes at an output time that is not a synchronisation point: every
particle is in the middle of its step there, and the written velocity must be its velocity at the
output time (the leapfrog's prediction v(t0) + a(t0) (t - t0) from the start t0 of its step), not
the half-step-kicked v_full nor the value at either end of the step."""
import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem, lattices
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation
from sphcore.snapshot import read_snapshot
from sphcore.timeline import MAX_NR_TIMESTEPS, dti_of_bin, max_active_bin

SCHEMES = sorted(registry())
BASE = "configs/sod_shock_1d.yml"


def scene(*overrides, scheme):
    return load_scene(BASE, list(overrides), scheme, scheme_lookup=get_scheme, problem_lookup=get_problem)


def cold_line(n=64, v0=0.5, u_cold=1e-20, u_hot=4e-20):
    """1D periodic unit line, uniform lattice, rho = 1, all moving at v0; u alternates between u_cold
    and u_hot, both so small (c ~ 1e-10) that pressure forces are ~1e-20 and the gas is in free
    fall under an external acceleration."""
    x = lattices.cubic(np.array([n]), np.zeros(1), np.ones(1))
    v = np.zeros((n, 3))
    v[:, 0] = v0
    u = np.where(np.arange(n) % 2 == 0, u_cold, u_hot)
    return InitialConditions(x=x, v=v, m=np.full(n, 1.0 / n), u=u, h=np.full(n, 1.2348 / n),
                             ids=np.arange(1, n + 1, dtype=np.int64), box_size=np.ones(3),
                             periodic=np.array([True, False, False]), dim=1, source="cold line")


def non_synchronised(snap, time_end):
    """True if the snapshot's time lies strictly inside every particle's step (TimeBins written)."""
    t = float(np.ravel(snap["header"]["Time"])[0])
    ti = round(t / time_end * MAX_NR_TIMESTEPS)
    return bool(np.all(ti % dti_of_bin(snap["fields"]["TimeBins"].astype(np.int64)) != 0))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_constant_acceleration_snapshots_write_v0_plus_g_t(scheme, tmp_path):
    """Uniform constant acceleration g = -2 on cold gas moving at v0 = 0.5 (cold_line),
    individual time-steps, outputs every 0.02 to t = 0.2 (end 0.21: no output at a dyadic fraction
    of the run), none of them a synchronisation point, and SWIFT's final snapshot at time_end: a
    constant acceleration is integrated exactly by the leapfrog, so every written velocity is
    v0 + g t to round-off. The time-steps differ through a constant cooling rate (1e-21, no floor)
    whose step limit 4e-5 u/rate puts the particles on 4e-4 and 1.6e-3, two bins apart (the CFL
    step of this cold gas is far longer). Tolerance 1e-12 (round-off of the ~500 kicks and drifts;
    the hydro forces are ~1e-20): a velocity half a step off (v_full, or the value at the step's
    start or end) differs by |g| dt/2 >= 4e-4."""
    v0, g, t_end = 0.5, -2.0, 0.21
    cfg = scene(f"TimeIntegration:time_end={t_end}", "TimeIntegration:dt_max=0.05",
                "Snapshots:time_first=0.02", "Snapshots:delta_time=0.02", "Statistics:delta_time=0.02",
                "ExternalPotential:type=constant", f"ExternalPotential:acceleration_x={g}",
                "Cooling:model=constant", "Cooling:cooling_rate=1e-21", "Cooling:minimal_temperature=0",
                "Cooling:timestep_factor=4e-5", scheme=scheme)
    sim = Simulation(cfg, tmp_path, progress=False, ics=cold_line(v0=v0))
    summary = sim.run()
    assert len(summary["snapshots"]) == 11      # ten outputs, and the final one at time_end
    for k, path in enumerate(summary["snapshots"]):
        snap = read_snapshot(path)
        t = float(np.ravel(snap["header"]["Time"])[0])
        bins = snap["fields"]["TimeBins"]
        assert bins.max() > bins.min(), "the particles should be on different time-step bins"
        if k < 10:
            assert non_synchronised(snap, t_end), t
        else:
            assert t == pytest.approx(t_end, rel=1e-12)
        v = snap["fields"]["Velocities"]
        np.testing.assert_allclose(v[:, 0], v0 + g * t, rtol=0, atol=1e-12)
        assert np.all(v[:, 1:] == 0.0)


class SyncRecorder:
    """Wraps a Simulation's advance() to keep, for every step end, the ids, velocities and
    accelerations of the particles whose step ended there (their synchronised state)."""

    def __init__(self, sim):
        self.sim = sim
        self.records = []            # (t, ids, v, a)
        self._advance = sim.advance
        sim.advance = self.advance

    def _record(self, idx):
        p = self.sim.particles
        t = self.sim.timeline.time(self.sim.ti_current)
        self.records.append((t, p.ids[idx].copy(), p.v[idx, 0].copy(), p.a_hydro[idx, 0].copy()))

    def advance(self, ti_next=None):
        if not self.records:
            self._record(np.arange(self.sim.particles.n))        # the start: everyone synchronised
        if ti_next is None:
            ti_next = self.sim.next_step_end()
        p = self.sim.particles
        active = np.flatnonzero(p.time_bin <= max_active_bin(ti_next))
        ids = p.ids[active].copy()
        out = self._advance(ti_next)
        self._record(np.flatnonzero(np.isin(p.ids, ids)))
        return out

    def bracket(self, ids, t):
        """For each id: (t0, v0, a0) of its last synchronised state before t, (t1, v1, a1) of its
        first after t."""
        n = int(ids.max()) + 1
        before = np.full((n, 3), np.nan)
        after = np.full((n, 3), np.nan)
        for t_rec, rid, v, a in self.records:
            rows = np.c_[np.full(len(rid), t_rec), v, a]
            if t_rec < t:
                before[rid] = rows
            else:
                fresh = np.isnan(after[rid, 0])
                after[rid[fresh]] = rows[fresh]
        return before[ids], after[ids]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_shock_tube_non_synchronised_velocities_agree_with_synchronised_ones(scheme, tmp_path):
    """Sod 1D (96 + 12 particles) with individual time-steps, output at t = 0.03 (not a
    synchronisation point of any particle). For a particle whose step runs from t0 to t1, the
    synchronised velocities v(t0), v(t1) bracket the output time; the leapfrog's velocity at t
    differs from their linear interpolation by at most (t - t0) |a(t1) - a(t0)| / 2 (the step's
    truncation error: the kick2 at t1 uses a(t1), the prediction a(t0)). Every written velocity
    must satisfy that bound (plus 1e-12 round-off); the half-step-kicked v_full, which a writer
    could write instead, breaks it for a good share of the particles (checked too, so that the
    test can tell them apart). SWIFT's expression v_full + a (t - t_mid), evaluated on the same
    state, gives the written velocities to round-off (measured 1.1e-16, against |v_full - v| up to
    0.011, 1.3 per cent of the largest |v|)."""
    t_out = 0.03
    cfg = scene("InitialConditions:resolution=96", "TimeIntegration:time_end=0.05",
                "TimeIntegration:dt_max=0.01", "Snapshots:time_first=0.03", "Snapshots:delta_time=1",
                "Statistics:delta_time=0.05", scheme=scheme)
    sim = Simulation(cfg, tmp_path, progress=False)
    recorder = SyncRecorder(sim)
    kept = {}
    write = sim.write_snapshot

    def write_and_keep_the_kick_state(index, t):
        p = sim.particles
        dti = dti_of_bin(p.time_bin.astype(np.int64))
        ti = sim.timeline.integer_time(t)
        t_mid = sim.timeline.time(0) + ((ti // dti) * dti + dti // 2) * sim.timeline.time_base
        kept[index] = {"v_full": dict(zip(p.ids.tolist(), p.v_full[:, 0].tolist())),
                       "swift": dict(zip(p.ids.tolist(), (p.v_full[:, 0] + p.a_hydro[:, 0] * (t - t_mid)).tolist()))}
        return write(index, t)

    sim.write_snapshot = write_and_keep_the_kick_state
    summary = sim.run()
    snap = read_snapshot(summary["snapshots"][0])
    assert float(np.ravel(snap["header"]["Time"])[0]) == pytest.approx(t_out)
    assert non_synchronised(snap, 0.05)
    bins = snap["fields"]["TimeBins"]
    assert bins.max() > bins.min()
    ids = snap["fields"]["ParticleIDs"]
    v = snap["fields"]["Velocities"][:, 0]
    (t0, v0, a0), (t1, v1, a1) = (b.T for b in recorder.bracket(ids, t_out))
    assert np.all(t0 < t_out) and np.all(t1 > t_out)
    interpolated = v0 + (t_out - t0) / (t1 - t0) * (v1 - v0)
    bound = 0.5 * (t_out - t0) * np.abs(a1 - a0) * (1 + 1e-9) + 1e-12
    assert np.all(np.abs(v - interpolated) <= bound)
    kicked = np.array([kept[0]["v_full"][i] for i in ids.tolist()])
    moving = np.abs(a0) > 1e-3
    assert np.mean(np.abs(kicked - interpolated)[moving] > bound[moving]) > 0.5
    # SWIFT's expression v_full + a (t - t_mid), t_mid the middle of the particle's current step,
    # is the same prediction written another way: equal on the same state to round-off
    swift = np.array([kept[0]["swift"][i] for i in ids.tolist()])
    np.testing.assert_allclose(swift, v, rtol=0, atol=1e-12)
