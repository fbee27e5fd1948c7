"""The servo torque check (perseus.dynamics.torque) on what `make mutants` found
untested (docs/testing.md): the FEASIBLE verdict's percentage, the rail-carried
base pose that keeps the tip put, and the floating base's integration keeping
the system's momentum."""
import math

import mujoco
import numpy as np
import pytest

from perseus import maneuver as man
from perseus.dynamics import params as dparams
from perseus.dynamics import torque as tq


@pytest.fixture(scope="module")
def p():
    return dparams.load_params()


def _peak(joint, fraction):
    return tq.JointPeak(joint=joint, peak_torque_nm=0.5, peak_torque_t_s=0.25, peak_speed_rad_s=1.0,
                        worst_fraction=fraction, worst_t_s=0.75, worst_required_nm=0.9,
                        worst_available_nm=2.4, worst_setting="rail")


def test_feasible_verdict_gives_the_worst_joints_share_of_the_curve_in_percent():
    rep = tq.TorqueReport(joints=[_peak("R1", 0.12), _peak("R2", 0.37)], settings=("free", "rail"),
                          stall_nm=2.5, no_load_rad_s=5.24)
    assert rep.verdict() == ("FEASIBLE: every joint within the servo's torque-speed curve "
                             "(worst R2 at 37 % of it, rail, t = 0.750 s)")


def _tip_in_world(p, base, q):
    """Joint 3's position in the world for base pose (x, y, yaw) and joints q."""
    lengths = [link.length_m for link in p.arm.links]
    a = np.cumsum(q)
    local = np.array([lengths[0] * math.sin(a[0]) + lengths[1] * math.sin(a[1]),
                      p.base.mount_offset_m + p.arm.root_offset_m
                      + lengths[0] * math.cos(a[0]) + lengths[1] * math.cos(a[1])])
    c, s = math.cos(base[2]), math.sin(base[2])
    return base[:2] + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])


def test_the_rail_carried_base_keeps_the_tip_where_it_started(p):
    q0 = np.radians([10.0, 80.0, -20.0])
    q = np.array([q0, np.radians([25.0, 60.0, -5.0]), np.radians([-15.0, 95.0, 30.0])])
    base = tq._carried_base(p, q, q0)
    assert base[0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)      # at the start pose: not moved
    start = _tip_in_world(p, base[0], q0)
    for b, qq in zip(base, q):
        assert _tip_in_world(p, b, qq) == pytest.approx(start, abs=1e-12)
        assert b[2] == pytest.approx(np.sum(qq) - np.sum(q0), abs=1e-12)   # the tip body keeps its angle


def test_the_floating_base_keeps_the_systems_linear_momentum(p, monkeypatch):
    """Free setting: nothing pushes the FSS, so its linear momentum along the arm (y) stays
    what it was at the start at every state the base integration sets."""
    states = []

    class Recording(tq._Model):
        def set(self, base_q, base_v, q, qd):
            super().set(base_q, base_v, q, qd)
            states.append((self, np.array(base_q, float), np.array(base_v, float), np.array(q), np.array(qd)))
    monkeypatch.setattr(tq, "_Model", Recording)
    r = tq.inverse_dynamics(man.generate(man.preset("swing")), "free", p)
    assert len(r["t"]) == 301 and len(states) > 3 * 300
    mdl = states[0][0]
    M = np.zeros((mdl.m.nv, mdl.m.nv))
    py = []
    for _, bq, bv, q, qd in list(states):          # (set() records: a copy)
        mdl.set(bq, bv, q, qd)
        mujoco.mj_forward(mdl.m, mdl.d)
        mujoco.mj_fullM(mdl.m, mdl.d, M)
        py.append(float(M[mdl.bv[1]] @ mdl.d.qvel))
    py = np.array(py)
    assert np.max(np.abs(py - py[0])) < 2e-3, np.max(np.abs(py - py[0]))
