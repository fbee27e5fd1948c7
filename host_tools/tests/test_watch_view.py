"""`perseus watch`'s terminal view from the firmware's `~ csv` telemetry and
`*` events (docs/host-link.md): phase, waypoint, per joint goal / present /
error in degrees, health; redrawn in place on a terminal."""
import io

from perseus.cli import watch


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_the_view_shows_phase_waypoint_joints_and_health():
    st = watch.WatchState()
    st.feed_event("run started name=PUSH mode=smooth waypoints=23 planned_ms=2000")
    st.feed_event("run waypoint name=PUSH index=4 t_ms=400")
    # R0 goal +45 deg (2560), present 2550; the gripper did not answer (health bit 3 clear)
    assert st.feed_telemetry("812,400,smooth,2560,2048,2048,1,2550,2048,2048,1,7") is not None
    text = "\n".join(st.lines())
    assert "PUSH" in text and "phase smooth" in text and "waypoint 4/23" in text
    r0 = [l for l in text.split("\n") if l.startswith("R0")][0]
    assert "+45.0°" in r0 and "+44.1°" in r0 and "-0.88°" in r0 and "ok" in r0
    assert "NO REPLY" in [l for l in text.split("\n") if l.startswith("gripper")][0]
    st.feed_event("run finished name=PUSH planned_ms=2000 max_error=4 actual_ms=2009 waypoints=23/23 log=R00001")
    assert st.ended == "finished" and st.waypoint == 23
    assert st.feed_telemetry("garbage") is None


def test_the_terminal_view_redraws_in_place():
    out = Tty()
    view = watch.TerminalView(out)
    st = watch.WatchState()
    st.feed_telemetry("1,10,approach,0,0,0,0,2048,2048,2048,1,15")
    view.draw(st, force=True)
    first = out.getvalue()
    view.draw(st, force=True)
    again = out.getvalue()[len(first):]
    assert again.startswith("\x1b[%dA" % len(st.lines()))     # cursor back up: the same lines redrawn
