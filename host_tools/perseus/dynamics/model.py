"""The MuJoCo model of the FSS and the arm, generated from params.json.

Frame (params.json "conventions"): the world's z axis is the table normal and
there is no gravity in the plane. The PERSEUS FSS ("base") floats on two
slides and a hinge; the arm hangs off its +y face. Joint angles are the
project's compass convention: 0 points the link along +y of the body before
it, positive turns toward +x, so each arm hinge turns about -z. The base's
own rotation is about +z (counter-clockwise positive seen from above), the
usual sense for a motion-capture yaw.

The model is built at the trajectory's first pose: every arm body is placed
rotated to its start angle and its hinge's `ref` is that angle, so qpos is the
true joint angle and qpos0 is the start pose (a weld made at compile time
holds the gripper where it is). The body the gripper pushes against (the rail
or the second FSS) is put flush with the gripper's face in that pose.

Scenarios:
    free          base + arm + the other FSS held rigidly by the gripper (the
                  "end mass" of Table 2), nothing else: no external force
    rail          the gripper holds a fixed rail (weld while closed), pushes on
                  it by contact with friction after it opens
    static-fss    the same against an unpowered FSS resting on the table
                  (Coulomb friction on its slides and hinge)
    floating-fss  the same against a second floating FSS
"""
import math

import numpy as np

from . import bodies
from .params import load_params

SCENARIOS = ("free", "rail", "static-fss", "floating-fss")
CONTACT_SCENARIOS = ("rail", "static-fss", "floating-fss")
TIMESTEP_S = 0.001          # 1 kHz: ten steps per servo period of the stiffest joint
# Without contacts, RK4 keeps the free system's centre of mass still to < 1e-6 m
# over the 20 s push (semi-implicit Euler drifts 8e-5 m); with contacts the
# implicit integrator is the robust one.
INTEGRATOR = {"free": "RK4"}
RAIL_HALF = (0.30, 0.02)    # half length along the face and half thickness, m (a table rail)
HEIGHT_HALF = 0.02          # half height of every contact geometry (planar model)
# Friction torque of a square footprint under uniform pressure: mean distance
# from its centre to a point of the square is 0.3826 side (the resting FSS's hinge).
SQUARE_FRICTION_ARM = 0.3826


def _rot(deg_cw):
    """MJCF axisangle of a rotation by deg_cw clockwise (compass) about +z."""
    return "0 0 1 %.12g" % (-math.radians(deg_cw))


def tip_pose(p, q_deg):
    """Gripper tip (x, y) in the base frame and its compass direction (deg)."""
    a = np.cumsum(np.radians(q_deg))
    lengths = [link.length_m for link in p.arm.links]
    x = sum(L * math.sin(ai) for L, ai in zip(lengths, a))
    y = p.base.mount_offset_m + p.arm.root_offset_m + sum(L * math.cos(ai) for L, ai in zip(lengths, a))
    return np.array([x, y]), math.degrees(a[-1])


def _inertial(mass, inertia, pos=(0.0, 0.0, 0.0)):
    """A body's inertial from bodies.py's (Ixx, Iyy, Izz) about its CoM at pos."""
    return '<inertial pos="%.12g %.12g %.12g" mass="%.12g" diaginertia="%.12g %.12g %.12g"/>' % (
        tuple(pos) + (mass,) + tuple(inertia))


def _planar_joints(prefix, damping=0.0, rot_damping=0.0, friction=0.0, rot_friction=0.0):
    """Two slides and a hinge about +z."""
    return ('<joint name="{p}x" type="slide" axis="1 0 0" damping="{d}" frictionloss="{f}"/>'
            '<joint name="{p}y" type="slide" axis="0 1 0" damping="{d}" frictionloss="{f}"/>'
            '<joint name="{p}yaw" type="hinge" axis="0 0 1" damping="{rd}" frictionloss="{rf}"/>').format(
                p=prefix, d=damping, f=friction, rd=rot_damping, rf=rot_friction)


def build_mjcf(scenario, q_start_deg, params=None):
    """MJCF text of the model for a scenario, built at the start pose (deg)."""
    if scenario not in SCENARIOS:
        raise ValueError("unknown scenario %r (expected one of %s)" % (scenario, ", ".join(SCENARIOS)))
    p = params or load_params()
    sv, g, tb = p.servo, p.gripper, p.table
    q0 = [float(v) for v in q_start_deg]
    links = p.arm.links
    side = p.base.side_m
    parts = ['<mujoco model="perseus-%s">' % scenario,
             '<compiler angle="radian" autolimits="true"/>',
             '<option timestep="%g" gravity="0 0 0" integrator="%s" cone="elliptic"/>' % (
                 TIMESTEP_S, INTEGRATOR.get(scenario, "implicitfast")),
             '<default><geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/></default>',
             '<worldbody>',
             '<light pos="0 0 3"/>']
    # the PERSEUS FSS and the arm
    parts.append('<body name="base" pos="0 0 0">')
    # the air bearings' Coulomb friction is a planar force over the footprint, applied by
    # simulate.footprint_friction (per-axis frictionloss would give up to sqrt(2) F diagonally)
    parts.append(_planar_joints("base_", tb.air_drag_n_s_per_m, tb.air_drag_nm_s_per_rad))
    chain = bodies.chain(p)
    parts.append(_inertial(chain[0].mass, chain[0].inertia, chain[0].com))
    parts.append('<geom name="base_box" type="box" size="%g %g %g" rgba="0.3 0.4 0.8 1"/>' % (side / 2, side / 2, HEIGHT_HALF))
    parts.append('<site name="mount" pos="0 %g 0"/>' % p.base.mount_offset_m)
    closers = []
    for i, link in enumerate(links):
        j = p.joints[i]
        b = chain[i + 1]
        parts.append('<body name="%s" pos="%.12g %.12g %.12g" axisangle="%s">' % ((b.name,) + b.origin + (_rot(q0[i]),)))
        parts.append('<joint name="%s" type="hinge" axis="0 0 -1" ref="%.12g" range="%.12g %.12g" armature="%g"/>' % (
            j.name, math.radians(q0[i]), math.radians(j.lower_deg), math.radians(j.upper_deg), sv.armature_kgm2))
        parts.append(_inertial(b.mass, b.inertia, b.com))
        parts.append('<geom type="capsule" fromto="0 0 0 0 %g 0" size="%g" rgba="0.85 0.5 0.2 1"/>' % (
            link.length_m, link.width_m / 4))
        closers.append('</body>')
    last = links[-1]
    parts.append('<geom name="pad" type="box" pos="0 %g 0" size="%g %g %g" contype="2" conaffinity="0" '
                 'friction="%g 0.005 0.0001" condim="3" rgba="0.2 0.7 0.3 1"/>' % (
                     last.length_m - g.pad_depth_m / 2, g.pad_width_m / 2, g.pad_depth_m / 2, HEIGHT_HALF,
                     g.friction_mu))
    parts.append('<site name="tip" pos="0 %g 0"/>' % last.length_m)
    if scenario == "free":
        em = p.end_mass
        parts.append('<body name="end_mass" pos="0 %g 0">' % (last.length_m + em.side_m / 2))
        parts.append(_inertial(em.mass_kg, bodies.plate_inertia(em.mass_kg, em.inertia_kgm2)))
        parts.append('<geom type="box" size="%g %g %g" rgba="0.5 0.5 0.5 0.8"/>' % (em.side_m / 2, em.side_m / 2, HEIGHT_HALF))
        parts.append('</body>')
    parts += closers
    parts.append('</body>')

    # what the gripper pushes against, flush with the pad at the start pose
    tip, direction = tip_pose(p, q0)
    d = np.array([math.sin(math.radians(direction)), math.cos(math.radians(direction))])
    if scenario == "rail":
        c = tip + d * RAIL_HALF[1]
        parts.append('<body name="rail" pos="%.12g %.12g 0" axisangle="%s">' % (c[0], c[1], _rot(direction)))
        # the pad's friction on both geoms: MuJoCo takes the larger of the two (default 1)
        parts.append('<geom name="rail" type="box" size="%g %g %g" contype="0" conaffinity="2" '
                     'friction="%g 0.005 0.0001" rgba="0.4 0.4 0.4 1"/>' % (
                         RAIL_HALF[0], RAIL_HALF[1], HEIGHT_HALF, g.friction_mu))
        parts.append('</body>')
        target = "rail"
    elif scenario in ("static-fss", "floating-fss"):
        f2 = p.fss2
        c = tip + d * f2.side_m / 2
        if scenario == "static-fss":
            n = f2.mass_kg * tb.gravity_mps2 * tb.static_fss_friction_mu
            fr, rfr, dmp, rdmp = n, n * SQUARE_FRICTION_ARM * f2.side_m, 0.0, 0.0
        else:
            # floating: the footprint friction comes from simulate.footprint_friction
            fr, rfr, dmp, rdmp = 0.0, 0.0, tb.air_drag_n_s_per_m, tb.air_drag_nm_s_per_rad
        parts.append('<body name="fss2" pos="%.12g %.12g 0" axisangle="%s">' % (c[0], c[1], _rot(direction)))
        parts.append(_planar_joints("fss2_", dmp, rdmp, fr, rfr))
        parts.append(_inertial(f2.mass_kg, bodies.plate_inertia(f2.mass_kg, f2.inertia_kgm2)))
        parts.append('<geom name="fss2_box" type="box" size="%g %g %g" contype="0" conaffinity="2" '
                     'friction="%g 0.005 0.0001" rgba="0.7 0.3 0.3 1"/>' % (
                         f2.side_m / 2, f2.side_m / 2, HEIGHT_HALF, g.friction_mu))
        parts.append('</body>')
        target = "fss2"
    else:
        target = None
    parts.append('</worldbody>')
    if target:
        parts.append('<equality><weld name="grip" body1="%s" body2="%s"/></equality>' % (last.name, target))
    parts.append('<actuator>')
    for j in p.joints:
        parts.append('<position name="servo_%s" joint="%s" kp="%g" kv="%g" forcerange="%g %g"/>' % (
            j.name, j.name, sv.kp_nm_per_rad, sv.kd_nms_per_rad, -sv.stall_torque_nm, sv.stall_torque_nm))
    parts.append('</actuator>')
    parts.append('</mujoco>')
    return "\n".join(parts)


def build_model(scenario, q_start_deg, params=None, timestep_s=None):
    """Compiled mujoco.MjModel for a scenario at the start pose."""
    import mujoco
    m = mujoco.MjModel.from_xml_string(build_mjcf(scenario, q_start_deg, params))
    if timestep_s is not None:
        m.opt.timestep = timestep_s
    return m
