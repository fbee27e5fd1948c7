"""The arm's rigid bodies (perseus.dynamics.bodies) on what `make mutants`
found untested (docs/testing.md): a plate's in-plane inertia."""
import pytest

from perseus.dynamics import bodies


def test_a_square_plates_inertia_is_that_of_a_box():
    # a box a x a x t of mass m: Izz = m (a^2 + a^2) / 12, Ixx = Iyy = m (a^2 + t^2) / 12
    m, a, t = 1.5, 0.30, 0.02
    izz = m * (a * a + a * a) / 12
    assert bodies.plate_inertia(m, izz, t) == pytest.approx((m * (a * a + t * t) / 12, m * (a * a + t * t) / 12, izz))


def test_the_bases_centre_of_mass_is_at_its_frames_origin():
    """The base (a square plate centred on its frame) carries its mass at (0, 0, 0), in the URDF too."""
    import xml.etree.ElementTree as ET
    from perseus import urdf
    base = bodies.chain()[0]
    assert (base.frame, base.parent, base.joint) == ("base", None, None)
    assert base.com == (0.0, 0.0, 0.0) and base.centre == (0.0, 0.0, 0.0)
    link = [x for x in ET.fromstring(urdf.urdf_text()).iter("link") if x.get("name") == "base"]
    assert len(link) == 1
    assert link[0].find("inertial").find("origin").get("xyz") == "0.0 0.0 0.0"


def test_a_body_is_immutable_and_hashable():
    """Body is a frozen dataclass: its fields cannot be reassigned and equal bodies hash alike."""
    import dataclasses
    base = bodies.chain()[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        base.mass = 0.0
    assert base.mass == bodies.chain()[0].mass
    assert hash(base) == hash(bodies.chain()[0])


def test_the_gripper_joint_is_immutable_and_hashable():
    """GripperJoint is a frozen dataclass too: the joint read from params.json cannot be changed
    by whoever holds it, and equal joints hash alike (a set or dict key)."""
    import dataclasses
    g = bodies.gripper_joint()
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.parent = "base"
    assert g.parent == bodies.gripper_joint().parent
    assert hash(g) == hash(bodies.gripper_joint())
    assert len({g, bodies.gripper_joint()}) == 1
