"""Issue 22 §6: the pictures. The toro plot shows the end mass and no CoM jump at
the coast's restart; an animation spends its frames where things move."""
import numpy as np
import pytest

from perseus import maneuver as man
from perseus.dynamics.params import load_params
from perseus.dynamics.scenarios import predict, toro_in_world, toro_result
from perseus.dynamics.viz import animate, frame_indices, plot_path, segments


def test_toro_picture_has_the_end_mass_and_no_jump(tmp_path):
    p = load_params()
    r = toro_in_world(toro_result(), p)
    assert r.v2 is not None
    # the end mass sits side/2 beyond the tip, on link 3's line
    from perseus.dynamics.viz import arm_points
    for k in (0, len(r.t) // 3, len(r.t) - 1):
        tip = arm_points(p, r.v1[k], r.joints[k])[-1]
        assert np.hypot(*(r.v2[k, :2] - tip)) == pytest.approx(p.end_mass.side_m / 2, abs=1e-9)
    segs = segments(r)
    assert len(segs) == 2                       # actuation, then the restarted coast
    for a, b in segs:
        assert np.max(np.hypot(*np.diff(r.com[a:b], axis=0).T)) < 0.01
    seam = segs[1][0]
    assert np.hypot(*(r.com[seam] - r.com[seam - 1])) > 0.01      # the jump that is not drawn
    plot_path(r, str(tmp_path / "toro.png"), p)
    assert (tmp_path / "toro.png").stat().st_size > 1000


def test_animation_frames_are_dense_in_the_push():
    res = predict("rail", traj=man.generate(man.preset("push")), coast_s=18.0)
    frames = frame_indices(res)
    in_push = sum(1 for k in frames if res.t[k] <= res.actuation_end_s)
    assert len(frames) >= 50
    assert in_push >= 0.5 * len(frames)          # 2 s of 20 s: the push gets most of the frames
    assert frames == sorted(frames) and res.t[frames[-1]] == res.t[-1]


def test_toro_animation_draws(tmp_path):
    r = toro_in_world(toro_result())
    n = animate(r, str(tmp_path / "t.gif"))
    assert n >= 40 and (tmp_path / "t.gif").stat().st_size > 1000
