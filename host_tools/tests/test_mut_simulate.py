"""The MuJoCo prediction's helpers (perseus.dynamics.simulate) on what `make
mutants` found untested (docs/testing.md): the servo profile's acceleration
limit when braking, the base's peaks taken over the actuation only, and a time
step coarser than the coast's sampling."""
import numpy as np
import pytest

from perseus import units
from perseus.dynamics import simulate as sim


def test_the_profile_changes_speed_by_at_most_amax_dt_per_step_either_way():
    amax, dt = 20.0, 0.001
    p = sim._Profile([0.0], vmax=5.0, amax=amax)
    p.step(np.array([-1.0]), dt)                  # from rest toward a goal below: speeding up downward
    assert p.v[0] == pytest.approx(-amax * dt)
    p.v[:] = 2.0                                  # moving up, goal below: braking
    p.step(np.array([-1.0]), dt)
    assert p.v[0] == pytest.approx(2.0 - amax * dt)


def test_the_bases_peaks_are_those_of_the_actuation_only():
    t = np.arange(0.0, 3.0, 0.001)
    v1 = np.zeros((len(t), 3))
    v1[:, 2] = 0.01 * np.sin(2 * np.pi * t)      # a gentle turn in the actuation (0..1 s)
    late = t > 1.5
    v1[late, 2] += 0.5 * (t[late] - 1.5) ** 2     # a hard turn half a second after it ended
    calm = sim.base_peaks(t, v1, 1.0)
    assert calm["ang_acc_rad_s2"] < 0.01 * (2 * np.pi) ** 2 * 1.1
    assert sim.base_peaks(t, v1, 3.0)["ang_acc_rad_s2"] > 0.9     # the late turn, when it is in


def test_a_time_step_coarser_than_the_coast_sampling_still_coasts(tmp_path):
    t = np.arange(0, 0.2, 0.001)
    g = np.tile([units.JOINT_ZERO, units.JOINT_ZERO + 300, units.JOINT_ZERO, 2000], (len(t), 1)).astype(float)
    dt = 3 * sim.COAST_SAMPLE_S                   # 30 ms: one (coast) step per recorded coast sample
    r = sim.simulate(sim.Drive("smooth", t, g, float(t[-1])), "free", coast_s=0.3, timestep_s=dt)
    coast = r.t[r.t > r.actuation_end_s + 1e-9]
    assert r.t[-1] - r.actuation_end_s == pytest.approx(0.3, abs=1e-6)
    steps = np.diff(np.concatenate([[r.actuation_end_s], coast]))
    assert len(coast) >= 2 and steps == pytest.approx(steps[0]) and steps[0] > sim.COAST_SAMPLE_S


def test_the_wall_time_is_the_simulations_own():
    import time
    t = np.arange(0, 0.05, 0.001)
    g = np.tile([units.JOINT_ZERO, units.JOINT_ZERO, units.JOINT_ZERO, 2000], (len(t), 1)).astype(float)
    t0 = time.perf_counter()
    r = sim.simulate(sim.Drive("smooth", t, g, float(t[-1])), "free", coast_s=0.05)
    outside = time.perf_counter() - t0
    assert 0.5 * outside <= r.wall_s <= outside


def test_the_coast_holds_the_last_goal_of_a_smooth_drive():
    t = np.arange(0, 0.1, 0.001)
    g = np.tile([units.JOINT_ZERO, units.JOINT_ZERO, units.JOINT_ZERO, 2000], (len(t), 1)).astype(float)
    g[-1, 0] += 40                                 # the last goal moves R0 by 40 counts
    r = sim.simulate(sim.Drive("smooth", t, g, float(t[-1])), "free", coast_s=1.0)
    r0_counts = units.JOINT_ZERO + r.joints[-1, 0] / sim.RAD_PER_COUNT
    assert r0_counts == pytest.approx(g[-1, 0], abs=10)           # the goal before it is 40 counts off


@pytest.mark.parametrize("scenario", ["rail", "static-fss"])
def test_a_gripper_open_from_the_start_never_pushes_so_the_contact_is_lost_at_once(scenario):
    """The pad resting against the FSS with no force is no contact: contact_lost_s is release_s."""
    t = np.arange(0, 0.3, 0.001)
    g = np.tile([2560, 1024, 2560, 300], (len(t), 1)).astype(float)    # the push preset's start, gripper open
    r = sim.simulate(sim.Drive("smooth", t, g, float(t[-1])), scenario, coast_s=0.3)
    assert r.release_s == 0.0
    assert r.contact_lost_s == 0.0


def test_a_phase_row_gives_its_duration_rounded_to_the_microsecond():
    """phase_row's dt_s is t1 - t0 rounded to 6 decimals (1 us), not 5."""
    t = np.array([0.0, 0.1234567, 0.2])
    z = np.zeros((3, 3))
    row = sim.phase_row("actuation", 0.0, 0.1234567, t, z, None, z[:, :2], z)
    assert row["dt_s"] == 0.123457
    assert row["name"] == "actuation" and row["v2_dx_m"] is None
