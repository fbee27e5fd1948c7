"""The FSS drawings' geometry (perseus.dynamics.viz): body outlines and the arm's
points in the world frame, against positions worked out by hand."""
import math

import numpy as np

from perseus.dynamics import viz


def test_to_world_rotates_counter_clockwise_then_moves():
    got = viz._to_world((1.0, 2.0, math.pi / 2), [(1.0, 0.0), (0.0, 1.0), (0.5, 0.25)])
    assert np.allclose(got, [(1.0, 3.0), (0.0, 2.0), (0.75, 2.5)])


def test_square_is_a_closed_outline_of_its_side():
    sq = viz.square((0.5, -1.0, 0.0), 2.0)
    assert sq.shape == (5, 2) and np.allclose(sq[0], sq[-1])
    assert np.allclose(sq[:4], [(-0.5, -2.0), (1.5, -2.0), (1.5, 0.0), (-0.5, 0.0)])
    turned = viz.square((0.0, 0.0, math.pi / 4), 2.0)
    assert np.allclose(np.hypot(turned[:, 0], turned[:, 1]), math.sqrt(2.0))   # corners on the circle
    assert np.allclose(turned[0], (0.0, -math.sqrt(2.0)))


class _Link(object):
    def __init__(self, length_m):
        self.length_m = length_m


class _P(object):
    class base(object):
        mount_offset_m = 0.25

    class arm(object):
        root_offset_m = 0.05
        links = [_Link(0.3), _Link(0.2), _Link(0.1)]


def test_arm_points_follow_the_links_from_the_mount():
    # joints 0, 90, -90 degrees: up 0.3, right 0.2, up 0.1 (joint angles add up; 0 is straight ahead, +y)
    pts = viz.arm_points(_P, (0.0, 0.0, 0.0), [0.0, math.pi / 2, -math.pi / 2])
    assert np.allclose(pts, [(0.0, 0.25), (0.0, 0.30), (0.0, 0.60), (0.2, 0.60), (0.2, 0.70)])
    # the whole arm turns and moves with the base
    moved = viz.arm_points(_P, (1.0, 1.0, math.pi), [0.0, math.pi / 2, -math.pi / 2])
    assert np.allclose(moved, [(1.0 - x, 1.0 - y) for x, y in pts])


def test_animation_frames_of_a_still_scene_are_spread_by_time():
    # nothing moves: the frames fall evenly in time, from the first sample to the last
    from types import SimpleNamespace
    import numpy as np
    from perseus.dynamics.viz import frame_indices
    n = 101
    res = SimpleNamespace(t=np.linspace(0.0, 1.0, n), joints=np.zeros((n, 3)), v1=np.zeros((n, 3)), v2=None,
                          seams=[])
    idx = frame_indices(res, frames=11)
    assert len(idx) == 11 and idx[0] == 0 and idx[-1] == n - 1
    assert all(abs(i - 10 * k) <= 1 for k, i in enumerate(idx))     # even, up to the sums' rounding
