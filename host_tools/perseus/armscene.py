"""The arm as Foxglove messages, for a live server (`perseus watch --foxglove`)
or any other foxglove-sdk sink (runs on the lab's PC).

Topics, in the well-known Foxglove schemas:
  /arm/joint_goal, /arm/joint_present   foxglove.JointStates (radians; a goal
                                        not yet sent is left out, not drawn at -pi)
  /tf                                   foxglove.FrameTransforms, base -> ... -> gripper
                                        (the gripper frame turned by GRIP)
  /arm/model                            foxglove.SceneUpdate: the bodies, locked to their frames
  /robot_description                    JSON {"data": URDF}: the 3D panel's URDF
                                        layer loads it with source "Topic"
  /perseus/live                         JSON: the sample in degrees, with the tracking
                                        error, phase, waypoint and health (plot it)
"""
import math

from . import units, urdf

CHANNEL_NAMES = ("R0", "R1", "R2", "GRIP")
DESCRIPTION_SCHEMA = {"title": "perseus.RobotDescription", "type": "object",
                      "properties": {"data": {"type": "string", "description": "the URDF"}}}
LIVE_SCHEMA = {
    "type": "object", "title": "perseus.LiveSample",
    "properties": {
        "cycle": {"type": "integer"}, "t_ms": {"type": "integer"}, "phase": {"type": "string"},
        "waypoint": {"type": "integer"}, "health": {"type": "integer"},
        "goal_deg": {"type": "array", "items": {"type": ["number", "null"]}},
        "present_deg": {"type": "array", "items": {"type": "number"}},
        "error_deg": {"type": "array", "items": {"type": "number"}},
    },
}


def _ts(fm, ns):
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


class ArmScene(object):
    """Channels on a foxglove Context; publish_static() once, publish() per sample."""

    def __init__(self, context):
        import foxglove
        from foxglove import channels as fch
        from foxglove import messages as fm
        self.fm = fm
        self.context = context   # the channels live only as long as their context
        self.goal = fch.JointStatesChannel("/arm/joint_goal", context=context)
        self.present = fch.JointStatesChannel("/arm/joint_present", context=context)
        self.tf = fch.FrameTransformsChannel("/tf", context=context)
        self.model = fch.SceneUpdateChannel("/arm/model", context=context)
        self.description = foxglove.Channel("/robot_description", schema=DESCRIPTION_SCHEMA, context=context)
        self.live = foxglove.Channel("/perseus/live", schema=LIVE_SCHEMA, context=context)
        self.params = urdf.load_params()
        self.origins = urdf.joint_origins(self.params)
        self.urdf_xml = urdf.urdf_text(self.params)

    def publish_static(self, ns):
        fm = self.fm
        entities = []
        for frame, _, _, size, centre, rgba in urdf.bodies(self.params):
            cube = fm.CubePrimitive(pose=fm.Pose(position=fm.Vector3(x=centre[0], y=centre[1], z=centre[2]),
                                                 orientation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                                    size=fm.Vector3(x=size[0], y=size[1], z=size[2]),
                                    color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]))
            entities.append(fm.SceneEntity(timestamp=_ts(fm, ns), frame_id=frame, id=frame, frame_locked=True,
                                           cubes=[cube]))
        self.model.log(fm.SceneUpdate(entities=entities), log_time=ns)
        self.description.log({"data": self.urdf_xml}, log_time=ns)

    def publish(self, ns, goal, present, phase="", cycle=0, t_ms=0, health=0, waypoint=-1):
        """goal, present: 4 file counts (a goal None: not sent yet)."""
        fm = self.fm
        stamp = _ts(fm, ns)
        for ch, counts in ((self.goal, goal), (self.present, present)):
            joints = [fm.JointState(name=CHANNEL_NAMES[c], position=math.radians(units.count_to_deg(c, counts[c])))
                      for c in range(4) if counts[c] is not None]
            if joints:
                ch.log(fm.JointStates(timestamp=stamp, joints=joints), log_time=ns)
        transforms = []
        rotations = urdf.frame_rotations([math.radians(units.count_to_deg(c, present[c])) for c in range(4)])
        for (parent, child, xyz), q in zip(self.origins, rotations):
            transforms.append(fm.FrameTransform(
                timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                translation=fm.Vector3(x=xyz[0], y=xyz[1], z=xyz[2]),
                rotation=fm.Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))))
        self.tf.log(fm.FrameTransforms(transforms=transforms), log_time=ns)
        gd = [None if g is None else units.count_to_deg(c, g) for c, g in enumerate(goal)]
        pd = [units.count_to_deg(c, p) for c, p in enumerate(present)]
        self.live.log({"cycle": cycle, "t_ms": t_ms, "phase": phase, "waypoint": waypoint, "health": health,
                       "goal_deg": gd,   # null: not sent yet
                       "present_deg": pd,
                       "error_deg": [round(pd[c] - gd[c], 3) if gd[c] is not None else 0.0 for c in range(3)]},
                      log_time=ns)
