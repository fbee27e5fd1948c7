"""The control interrupt's budget on the Due image, for every cycle kind and every workload the
firmware accepts: scenarios run on the virtual Due (bring-up, then a smooth run uploaded over
the console), each cycle's entry-to-exit time filed by what it put on the bus
(cycle_kinds.py), at the cost model's high bound by default. Runs on the developer's PC.

    PYTHONPATH=host_tools:tools tools/virtual_due/budget.py [ELF] [--bound high|low]
        [--only push,short20,...] [--profile] [--json]

Scenarios (1 Mbps, Fast Sync Read unless said):
  push       a 2 s swing, 100 ms waypoints, control_hz 100
  short20    20 ms waypoints (the firmware accepts any), control_hz 100
  fast20     20 ms waypoints at the fastest rate the bus allows (control_hz 1000 asked)
  short1     1 ms segments (the shortest a file can have) at both ends of 20 ms ones, control_hz 100
  syncread   servos too old for Fast Sync Read: Sync Read, velocity-carrying replies
  console    the console's line full during the run (blank lines of 60 bytes every 5 ms at 115 200
             baud) and a status command every 200 ms
  faults     corrupt and lost replies mid-run, then a servo removed: the run fails, the arm holds
The budget: 8 400 cycles (10 % of 84 MHz at 1 kHz), PERSEUS_CYCLE_CPU_US's 100 us.
Exit status: 0 every kind within it, 1 one over (or a scenario failed), 2 bad argument,
3 the image is absent (make due)."""
import argparse
import json
import math
import os
import sys
import tempfile
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

from perseus import trajectory as trj  # noqa: E402
from virtual_due import sdcard  # noqa: E402
from virtual_due.machine import DueFailure, VirtualDue  # noqa: E402

BUDGET_CYCLES = 8400
REST = (2048, 2048, 2048, 1)


def swing(t_ms, amp=1.0):
    """The rig's gentle swing from rest (bench.py's): joints on 1 - cos, the gripper slower."""
    w = 2 * math.pi / 2000.0
    x = amp * (1 - math.cos(w * t_ms))
    return (int(round(2048 + 350 * x)), int(round(2048 - 175 * x)), int(round(2048 - 100 * x)),
            int(round(1 + 125 * amp * (1 - math.cos(w * t_ms / 2)))))


def ptj(times, amp=1.0):
    """A PTRJ file (docs/trajectory-format.md) of the swing at these times, ms."""
    t = trj.Trajectory(t_ms=list(times), counts=[list(swing(x, amp)) for x in times], name="BUDGET")
    return trj.write_ptrj(t, comments=["tools/virtual_due/budget.py"]).encode()


def waypoint_times(step_ms, total_ms=2000, extra_1ms=False):
    ts = list(range(0, total_ms + 1, step_ms))
    if extra_1ms:   # 1 ms segments where the arm is at rest (a faster move would be refused)
        ts = sorted(set(ts + list(range(0, 11)) + list(range(total_ms - 10, total_ms + 1))))
    return ts


SCENARIOS = {
    "push": dict(hz=100, times=waypoint_times(100)),
    "short20": dict(hz=100, times=waypoint_times(20)),
    "fast20": dict(hz=1000, times=waypoint_times(20)),
    "short1": dict(hz=100, times=waypoint_times(20, extra_1ms=True), amp=0.1),
    "syncread": dict(hz=100, times=waypoint_times(20), firmware=44),
    "console": dict(hz=100, times=waypoint_times(20), console=True),
    "faults": dict(hz=100, times=waypoint_times(20, total_ms=4000), faults=True),
}


def run_scenario(elf, name, bound="high", work=None, seconds=20.0, profile=False):
    """Runs one scenario; returns {"kinds": [(kind, n, longest, at)], "console": text, "ended": line}."""
    from xh430emu.simtime import SimChain
    sc = SCENARIOS[name]
    work = work or tempfile.mkdtemp(prefix="vdue-budget-")
    os.makedirs(work, exist_ok=True)
    card = os.path.join(work, "card_%s.img" % name)
    if os.path.exists(card):
        os.remove(card)
    sdcard.make_image(card, {"PERSEUS.CFG": "# tools/virtual_due/budget.py\ncontrol_hz = %d\nbus_baud = 1000000\n"
                                            "torque_check = warn\n" % sc["hz"]})
    chain = SimChain(start_s=1.0, ids=(1, 2, 3, 4), baud=1000000, positions=dict(zip((1, 2, 3, 4), REST)))
    if sc.get("firmware"):
        for i in (1, 2, 3, 4):
            chain.set_firmware(i, sc["firmware"])
    due = VirtualDue(elf, chain=chain, card=card, bound=bound, profile_isr=profile)
    data = ptj(sc["times"], sc.get("amp", 1.0))
    state = {"step": "boot", "t_run": None, "next_status": None, "fault_step": 0}

    def seen(text):
        return text.encode() in due.console_out

    def poll(d):
        s = state
        if s["step"] == "boot" and seen("bring-up: done"):
            d.type("put BUDGET %d %08x\n" % (len(data), zlib.crc32(data) & 0xFFFFFFFF))
            d.type(data)
            s["step"] = "put"
        elif s["step"] == "put" and seen("stored BUDGET"):
            d.type("run BUDGET\n")
            s["step"] = "run"
        elif s["step"] == "run" and seen("run BUDGET mode=smooth"):
            s["step"] = "running"
            s["t_run"] = d.sim_s()
            s["next_status"] = d.sim_s()
        if s["step"] == "running":
            t = d.sim_s() - s["t_run"]
            if sc.get("console") and d.sim_s() >= s["next_status"]:
                k = s.setdefault("typed", 0)
                d.type("status\n" if k % 40 == 0 else " " * 59 + "\n")
                s["typed"] = k + 1
                s["next_status"] += 0.005
            if sc.get("faults"):
                if s["fault_step"] == 0 and t > 0.8:
                    chain.corrupt_replies(3, 3)
                    s["fault_step"] = 1
                elif s["fault_step"] == 1 and t > 1.2:
                    chain.drop_replies(2, 2)
                    s["fault_step"] = 2
                elif s["fault_step"] == 2 and t > 1.6:
                    chain.remove(2)
                    s["fault_step"] = 3

    def until(d):
        return any(seen(x) for x in ("run finished name=BUDGET", "run failed name=BUDGET", "error "))

    failure = None
    try:
        due.run(until=until, max_s=seconds, poll=poll)
    except DueFailure as e:
        failure = str(e)
    # a second of the hold after the end: its cycles count too
    if failure is None:
        try:
            due.run(max_s=1.0)
        except DueFailure as e:
            failure = str(e)
    text = bytes(due.console_out).decode("latin-1")
    ended = next((ln for ln in text.splitlines() if "run finished name=BUDGET" in ln or
                  "run failed name=BUDGET" in ln), None)
    if due.card is not None:
        due.card.close()
    return {"kinds": due.kinds.table(), "profiles": due.kinds.profiles, "first_bytes": due.kinds.first_bytes,
            "console": text, "ended": ended, "failure": failure,
            "step": state["step"]}


def check(name, res):
    """Why a scenario did not do what it is for, or None."""
    if res["failure"]:
        return "the image failed: %s" % res["failure"]
    if res["ended"] is None:
        return "no run end on the console (reached: %s)" % res["step"]
    want = "run failed" if SCENARIOS[name].get("faults") else "run finished"
    if want not in res["ended"]:
        return "expected '%s', got: %s" % (want, res["ended"])
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description="The control interrupt per cycle kind on the virtual Due.")
    ap.add_argument("elf", nargs="?", default=os.path.join(ROOT, "build/due/perseus-due.elf"))
    ap.add_argument("--bound", choices=("low", "high"), default="high")
    ap.add_argument("--only", help="scenarios, comma-separated (default all: %s)" % ",".join(SCENARIOS))
    ap.add_argument("--profile", action="store_true",
                    help="say where each scenario's longest cycle spends its cycles (slower)")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout instead of the table")
    try:
        a = ap.parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    names = a.only.split(",") if a.only else list(SCENARIOS)
    bad = [n for n in names if n not in SCENARIOS]
    if bad:
        print("budget: unknown scenario %s (known: %s)" % (", ".join(bad), ", ".join(SCENARIOS)), file=sys.stderr)
        return 2
    if not os.path.isfile(a.elf):
        print("budget: no image %s (build it with make due)" % a.elf, file=sys.stderr)
        return 3
    worst = {}   # kind -> (cycles, scenario)
    first = {}   # kind -> (cycles to the first start bit, scenario)
    problems = []
    out = {"bound": a.bound, "budget_cycles": BUDGET_CYCLES, "scenarios": {}}
    for n in names:
        res = run_scenario(a.elf, n, a.bound, profile=a.profile)
        why = check(n, res)
        if why:
            problems.append("%s: %s" % (n, why))
        out["scenarios"][n] = {"kinds": res["kinds"], "ended": res["ended"], "problem": why}
        for kind, cnt, longest, at in res["kinds"]:
            if longest > worst.get(kind, (0, ""))[0]:
                worst[kind] = (longest, n)
        for kind, fb in res["first_bytes"].items():
            if fb > first.get(kind, (-1, ""))[0]:
                first[kind] = (fb, n)
        if not a.json:
            top = max(res["kinds"], key=lambda r: r[2]) if res["kinds"] else ("-", 0, 0, 0)
            print("budget: %-9s worst %5d cycles (%s)%s" % (n, top[2], top[0], "; " + why if why else ""),
                  flush=True)
            for kind, _, longest, _ in res["kinds"][:4]:
                prof = res["profiles"].get(kind)
                if prof:
                    print("budget:   %s %d: %s" % (kind, longest, ", ".join(
                        "%s %d" % (f.split("(")[0], c) for f, c in sorted(prof.items(), key=lambda kv: -kv[1])[:10])))
    over = {k: v for k, v in worst.items() if v[0] > BUDGET_CYCLES}
    out["worst"] = {k: {"cycles": v[0], "scenario": v[1], "first_byte_cycles": first.get(k, (None,))[0]}
                    for k, v in worst.items()}
    out["problems"] = problems
    if a.json:
        print(json.dumps(out))
    else:
        print("budget: the control interrupt per cycle kind, %s bound, worst over %s (budget %d cycles):" % (
            a.bound, ", ".join(names), BUDGET_CYCLES))
        print("  %-58s %13s %5s  %-4s %-9s %s" % ("cycle kind (sent before -> sent)", "longest", "", "",
                                                  "in", "first start bit"))
        for kind, (cyc, n) in sorted(worst.items(), key=lambda kv: -kv[1][0]):
            fb = first.get(kind)
            print("  %-58s %6d cycles %5.1f us  %-4s %-9s %s" % (
                kind, cyc, cyc / 84.0, "ok" if cyc <= BUDGET_CYCLES else "OVER", n,
                "%.1f us" % (fb[0] / 84.0) if fb else "-"))
        for p in problems:
            print("budget: FAILED %s" % p)
    return 1 if over or problems else 0


if __name__ == "__main__":
    sys.exit(main())
