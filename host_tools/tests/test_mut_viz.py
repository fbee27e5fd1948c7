"""The prediction's pictures (perseus.dynamics.viz) on what `make mutants`
found untested (docs/testing.md): an animation's frames weigh a 2 cm/s change
of a body's speed as a radian of a joint."""
from types import SimpleNamespace

import numpy as np
import pytest

from perseus.dynamics import viz


def test_frames_weigh_a_2_cm_s_speed_change_as_a_radian_of_joint():
    t = np.round(np.arange(0, 2.0001, 0.01), 6)
    joints = np.zeros((len(t), 3))
    joints[:, 0] = np.clip(t, 0.0, 1.0)                    # 1 rad of R0 in the first second
    v1 = np.zeros((len(t), 3))
    late = t > 1.0
    v1[late, 0] = 0.01 * (t[late] - 1.0) ** 2              # the base speeds up by 2 cm/s in the second
    res = SimpleNamespace(t=t, joints=joints, v1=v1, v2=None)
    idx = viz.frame_indices(res, frames=61)
    first = sum(1 for i in idx if t[i] < 1.0)
    second = sum(1 for i in idx if t[i] > 1.0)
    assert abs(first - second) <= 3, (first, second)


def test_the_rail_is_drawn_across_the_last_link_at_the_gripper():
    from perseus.dynamics.params import load_params
    p = load_params()
    joints = np.array([[0.3, 0.2, 0.1]])
    res = SimpleNamespace(scenario="rail", v1=np.zeros((1, 3)), joints=joints)
    (seg,) = viz._static(res, p)
    pts = viz.arm_points(p, res.v1[0], joints[0])
    tip, d = pts[-1], pts[-1] - pts[-2]
    along = seg[1] - seg[0]
    assert np.dot(along, d) == pytest.approx(0.0, abs=1e-12)       # across the link
    assert np.linalg.norm(along) == pytest.approx(0.6)
    assert (seg[0] + seg[1]) / 2 == pytest.approx(tip)
    assert viz._static(SimpleNamespace(scenario="free", v1=res.v1, joints=joints), p) == []


def test_a_gif_has_each_frame_once_at_the_frame_rate(tmp_path):
    """animate's GIF holds exactly the frames it reports, each shown 1000/fps ms
    (the first frame is not appended a second time)."""
    from PIL import Image, ImageSequence
    from perseus.dynamics.scenarios import toro_in_world, toro_result
    path = tmp_path / "t.gif"
    n = viz.animate(toro_in_world(toro_result()), str(path), fps=10)
    assert n >= 40
    with Image.open(path) as im:
        durations = [f.info["duration"] for f in ImageSequence.Iterator(im)]
    assert len(durations) == n
    assert durations == [100] * n
