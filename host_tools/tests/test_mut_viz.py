"""The prediction's pictures (perseus.dynamics.viz) on what `make mutants`
found untested (docs/testing.md): an animation's frames weigh a 2 cm/s change
of a body's speed as a radian of a joint."""
from types import SimpleNamespace

import numpy as np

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
