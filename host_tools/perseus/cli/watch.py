"""`perseus watch`: the arm during a run, live (runs on the lab's PC).

It sends `watch on` and reads the `~ csv` telemetry the firmware streams
(docs/host-link.md, "Telemetry": cycle,t_ms,phase,goal x4,present x4,health)
and the `*` run events. The terminal view updates in place: phase, waypoint,
per joint goal / present / error in degrees, health. With --foxglove the same
stream is served over the Foxglove WebSocket protocol (foxglove-sdk's
server): open ws://HOST:PORT in Foxglove (perseus.armscene lists the topics).

  perseus watch [--host H --key-file K] [--until-end] [--duration S]
  perseus watch --foxglove [--ws-host 127.0.0.1] [--ws-port 8765]

Exit codes: 0 ok (the run ended, or the time was up); 1 the run failed;
2 bad input; 3 the link failed.
"""
import re
import sys
import time

from .. import units
from .arm import UsageError, connect, kv, parser, run_cmd

NAMES = ("R0", "R1", "R2", "gripper")


class WatchState(object):
    """The latest of everything the stream said."""

    def __init__(self):
        self.sample = None          # dict of the last telemetry line
        self.run = ""               # the trajectory running
        self.waypoint = None
        self.waypoints = None
        self.last_event = ""
        self.ended = None           # finished / stopped / failed / refused
        self.samples = 0

    def feed_telemetry(self, text):
        f = text.split(",")
        if len(f) < 12:
            return None
        try:
            nums = [int(x) for x in f[3:12]]
            s = {"cycle": int(f[0]), "t_ms": int(f[1]), "phase": f[2],
                 "goal": nums[0:4], "present": nums[4:8], "health": nums[8]}
        except ValueError:
            return None
        self.sample = s
        self.samples += 1
        return s

    def feed_event(self, text):
        self.last_event = text
        f = kv(text)
        if text.startswith("run started"):
            self.run, self.ended, self.waypoint = f.get("name", ""), None, 0
            self.waypoints = f.get("waypoints")
        elif text.startswith("run waypoint"):
            self.waypoint = int(f.get("index", "0") or 0)
        m = re.match(r"run (finished|stopped|failed|refused)\b", text)
        if m:
            self.ended = m.group(1)
            wp = f.get("waypoints", "")
            if "/" in wp:
                self.waypoint = int(wp.split("/")[0])

    def lines(self):
        out = ["PERSEUS arm  run %s  %s" % (self.run or "-", ("(%s)" % self.ended) if self.ended else "")]
        s = self.sample
        if s is None:
            out.append("waiting for telemetry (the firmware streams it during a run)")
        else:
            wp = "-" if self.waypoint is None else "%s/%s" % (self.waypoint, self.waypoints or "?")
            out.append("phase %-9s t %7.2f s  cycle %-7d waypoint %s" % (s["phase"], s["t_ms"] / 1000.0,
                                                                        s["cycle"], wp))
            out.append("%-8s %10s %10s %9s  %s" % ("joint", "goal", "present", "error", "health"))
            for c in range(4):
                g = units.count_to_deg(c, s["goal"][c])
                p = units.count_to_deg(c, s["present"][c])
                ok = "ok" if s["health"] >> c & 1 else "NO REPLY"
                out.append("%-8s %+9.1f° %+9.1f° %+8.2f°  %s" % (NAMES[c], g, p, p - g, ok))
        out.append("last event: %s" % (self.last_event or "-"))
        return out


class TerminalView(object):
    """Redraws in place on a terminal (at most 10 times a second); elsewhere a line a second."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty()
        self.drawn = 0
        self.last = 0.0

    def draw(self, state, force=False):
        now = time.monotonic()
        if not force and now - self.last < (0.1 if self.tty else 1.0):
            return
        self.last = now
        lines = state.lines()
        if self.tty:
            if self.drawn:
                self.stream.write("\x1b[%dA" % self.drawn)
            self.stream.write("".join("\x1b[2K" + l + "\n" for l in lines))
            self.drawn = len(lines)
        else:
            self.stream.write(" | ".join(lines[1:]) + "\n")
        self.stream.flush()


def start_foxglove(host, port):
    import foxglove
    from ..armscene import ArmScene
    ctx = foxglove.Context()
    scene = ArmScene(ctx)
    server = foxglove.start_server(name="perseus", host=host, port=port, context=ctx)
    return server, scene


class LiveFeed(object):
    """Telemetry lines and events into a WatchState and, if given, an ArmScene."""

    def __init__(self, scene=None, state=None):
        self.scene = scene
        self.state = state or WatchState()
        self.sent_any = False
        self.static_at = None

    def tick(self):
        now = time.monotonic()
        if self.scene is not None and (self.static_at is None or now - self.static_at >= 1.0):
            # a viewer that connects later gets the model and the URDF too
            self.static_at = now
            self.scene.publish_static(time.time_ns())

    def feed(self, ev):
        st = self.state
        self.tick()
        if ev.telemetry:
            s = st.feed_telemetry(ev.text)
            if s is None or self.scene is None:
                return
            # before the first goal is written the goals are no position (not -pi)
            self.sent_any = self.sent_any or s["phase"] != "approach" or any(s["goal"])
            goal = s["goal"] if self.sent_any else [None] * 4
            # live, the PC's clock stamps the messages
            self.scene.publish(time.time_ns(), goal, s["present"], s["phase"], s["cycle"], s["t_ms"],
                               s["health"], -1 if st.waypoint is None else st.waypoint)
        elif ev.kind == "*":
            st.feed_event(ev.text)


def follow(link, state, view=None, scene=None, until_end=False, duration=None):
    """Reads the stream until the run ends (until_end) or duration seconds passed."""
    t_start = time.monotonic()
    feed = LiveFeed(scene, state)
    while True:
        feed.tick()
        if duration is not None and time.monotonic() - t_start >= duration:
            return
        ev = link.read_event(timeout=0.5)
        if ev is not None:
            feed.feed(ev)
        if view is not None:
            view.draw(state, force=ev is not None and ev.kind == "*")
        if until_end and state.ended:
            return


def main(argv=None):
    def go(argv):
        p = parser("watch", __doc__.split("\n\n")[1], key=False)
        p.add_argument("--key-file", help="optional: watching needs no key")
        p.add_argument("--foxglove", action="store_true", help="also serve the stream to Foxglove (WebSocket)")
        p.add_argument("--ws-host", default="127.0.0.1", help="--foxglove: listen address (default 127.0.0.1)")
        p.add_argument("--ws-port", type=int, default=8765, help="--foxglove: port (default 8765; 0: any free)")
        p.add_argument("--until-end", action="store_true", help="return when the next run ends")
        p.add_argument("--duration", type=float, default=None, help="return after this many seconds")
        a = p.parse_args(argv)
        if a.duration is not None and a.duration <= 0:
            raise UsageError("--duration must be a positive number of seconds")
        state, view = WatchState(), TerminalView()
        server = scene = None
        with connect(a, need_key=False) as link:
            link.command("watch on")
            if a.foxglove:
                server, scene = start_foxglove(a.ws_host, a.ws_port)
                print("foxglove: open ws://%s:%d in Foxglove (Open connection > Foxglove WebSocket)"
                      % (a.ws_host, server.port), flush=True)
            try:
                follow(link, state, view, scene, a.until_end, a.duration)
            except KeyboardInterrupt:
                pass
            finally:
                if server is not None:
                    server.stop()
            view.draw(state, force=True)
        return 1 if state.ended == "failed" else 0
    return run_cmd("watch", go, argv)
