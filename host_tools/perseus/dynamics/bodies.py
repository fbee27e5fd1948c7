"""The one description of the arm's rigid bodies, from params.json: what both the
MuJoCo model (model.py) and the URDF (perseus/urdf.py) are built from, so the
two cannot disagree (host-side, no device code).

Each body of the chain base -> L0 -> L1 -> L2 has its frame (the URDF's link
name), the model's body name, where its joint sits in the parent frame, its
mass, its centre of mass in its own frame and a diagonal inertia about that
centre. The model is planar: only Izz is a parameter. The other two are those
of a plate of the body's thickness with that Izz (Ixx = Iyy = Izz/2 + m t^2/12),
which keeps the triangle inequality of inertia that MuJoCo and every URDF
consumer check (Izz <= Ixx + Iyy) and never enters the planar dynamics.

The gripper (gripper_joint) is the fourth actuator's horn: it turns 0 (open) ..
90 deg (closed) and two bent linkages slide the two jaws along a track on the
actuator's front face (thesis Ch. III; spec "Limits"). Its variable is that
horn angle, the one the run logs carry (perseus.units.gripper_count_to_deg);
the jaws' stroke per degree is not known, so the joint is the horn's, about
the last link's own axis (+y), at the gripper tip. Its mass is in the last
link's (Table 2, gripper included); the moving part gets only a token mass
(GRIP_TOKEN_*), because a consumer of the URDF (MuJoCo) refuses a massless
moving body.
"""
import math
from dataclasses import dataclass
from typing import Optional, Tuple

from .. import units
from .params import load_params

PLATE_M = 0.02          # thickness of the base and links (drawn; in Ixx and Iyy)
GRIP_TOKEN_MASS_KG = 1e-6        # the horn's moving part: its real mass is link3's
GRIP_TOKEN_INERTIA_KGM2 = 1e-12


@dataclass(frozen=True)
class Body:
    """One rigid body of the arm's chain."""
    frame: str                      # URDF link / transform name
    name: str                       # MuJoCo body name
    parent: Optional[str]           # parent frame (None for the base)
    joint: Optional[str]            # the hinge that moves it (R0..R2), None for the base
    origin: Tuple[float, float, float]   # the joint's position in the parent frame, m
    mass: float
    com: Tuple[float, float, float]      # centre of mass in the body frame, m
    inertia: Tuple[float, float, float]  # Ixx, Iyy, Izz about the CoM, kg m2
    size: Tuple[float, float, float]     # drawn box (x, y, z), m
    centre: Tuple[float, float, float]   # drawn box centre in the body frame


@dataclass(frozen=True)
class GripperJoint:
    """The gripper's joint: the fourth actuator's horn, between the last link and the tip."""
    name: str                       # GRIP: the channel name of the run logs and JointStates
    parent: str
    child: str
    origin: Tuple[float, float, float]   # in the parent frame, m (the gripper tip)
    axis: Tuple[float, float, float]     # the horn's axis, along the last link
    lower_rad: float                # open
    upper_rad: float                # closed


def plate_inertia(mass, izz, thickness=PLATE_M):
    """(Ixx, Iyy, Izz) of a plate of this Izz: Izz/2 + m t^2/12 about x and y."""
    side = izz / 2.0 + mass * thickness * thickness / 12.0
    return (side, side, izz)


def chain(params=None):
    """[Body] of base, L0, L1, L2 (frames base, link1, link2, link3)."""
    p = params or load_params()
    side = p.base.side_m
    out = [Body("base", "base", None, None, (0.0, 0.0, 0.0), p.base.mass_kg, (0.0, 0.0, 0.0),
                plate_inertia(p.base.mass_kg, p.base.inertia_kgm2), (side, side, PLATE_M), (0.0, 0.0, 0.0))]
    parent = "base"
    origin = (0.0, p.base.mount_offset_m + p.arm.root_offset_m, 0.0)
    for i, link in enumerate(p.arm.links):
        frame = "link%d" % (i + 1)
        out.append(Body(frame, link.name, parent, p.joints[i].name, origin, link.mass_kg,
                        (0.0, link.com_offset_m, 0.0), plate_inertia(link.mass_kg, link.inertia_kgm2),
                        (link.width_m, link.length_m, PLATE_M), (0.0, link.length_m / 2.0, 0.0)))
        parent = frame
        origin = (0.0, link.length_m, 0.0)
    return out


def tip_origin(params=None):
    """The gripper tip in the last link's frame."""
    p = params or load_params()
    return (0.0, p.arm.links[-1].length_m, 0.0)



def gripper_joint(params=None):
    """The gripper's joint (GRIP): the horn of actuator 4, open .. closed from params.json's
    gripper limits (the system limits 0 .. 90 deg), at the tip of the last link."""
    p = params or load_params()
    g = p.gripper
    lo, hi = sorted((g.open_deg, g.closed_deg))
    return GripperJoint(units.CHANNELS[units.GRIPPER], "link%d" % len(p.arm.links), "gripper",
                        tip_origin(p), (0.0, 1.0, 0.0), math.radians(lo), math.radians(hi))
