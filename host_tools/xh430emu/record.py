"""What the emulator saw and did: instructions, replies, events, and a time
series of every actuator's goal / present position / present velocity.

Files written by Record.write_csv(PATH) (PATH ends in .csv):
  PATH                    time series: t, id, goal_position, present_position,
                          present_velocity, moving, torque_enable, cause
                          (cause = 'tick' for the fixed-rate samples, else the
                          instruction that caused the sample)
  PATH.instructions.csv   t, t_wire, baud, instruction, id, ids, address, length,
                          values, heard_by, crc_ok, raw
  PATH.replies.csv        t, t_wire, t_sent, id, error, params, raw, fate
                          (t_wire: when the last byte is on the wire by the
                          model; t_sent: when it was written to the pty;
                          fate: sent, dropped, corrupted, collided)
  PATH.events.csv         t, t_wire, kind, id, detail
t is the actuator clock (time.monotonic() unless a test injects another
clock); t_wire is real time.monotonic() at the wire. Both in seconds.
"""

import csv
import json
import os
import threading


class Sample(tuple):
    """(t, id, goal_position, present_position, present_velocity, moving, torque_enable, cause)."""
    __slots__ = ()
    FIELDS = ("t", "id", "goal_position", "present_position", "present_velocity",
              "moving", "torque_enable", "cause")

    t = property(lambda self: self[0])
    id = property(lambda self: self[1])
    goal = property(lambda self: self[2])
    present = property(lambda self: self[3])
    velocity = property(lambda self: self[4])
    moving = property(lambda self: self[5])
    torque = property(lambda self: self[6])
    cause = property(lambda self: self[7])


INSTRUCTION_FIELDS = ("t", "t_wire", "baud", "instruction", "id", "ids", "address", "length",
                      "values", "heard_by", "crc_ok", "raw")
REPLY_FIELDS = ("t", "t_wire", "t_sent", "id", "error", "params", "raw", "fate")
EVENT_FIELDS = ("t", "t_wire", "kind", "id", "detail")


class Record(object):
    """In-memory record; lists grow while the emulator runs (append is thread-safe)."""

    def __init__(self):
        self.instructions = []
        self.replies = []
        self.events = []
        self.samples = []
        self._lock = threading.Lock()

    # --- queries used by tests -------------------------------------------------
    def samples_for(self, dxl_id):
        return [s for s in self.samples if s[1] == dxl_id]

    def events_of(self, kind):
        return [e for e in self.events if e["kind"] == kind]

    @property
    def collisions(self):
        return self.events_of("collision")

    def instructions_named(self, name):
        return [i for i in self.instructions if i["instruction"] == name]

    def clear(self):
        """Forget everything recorded so far."""
        with self._lock:
            del self.instructions[:]
            del self.replies[:]
            del self.events[:]
            del self.samples[:]

    # --- serialisation ---------------------------------------------------------
    def to_dict(self):
        return {
            "instructions": list(self.instructions),
            "replies": list(self.replies),
            "events": list(self.events),
            "samples": [list(s) for s in self.samples],
        }

    @classmethod
    def from_dict(cls, d):
        r = cls()
        r.instructions = list(d.get("instructions", []))
        r.replies = list(d.get("replies", []))
        r.events = list(d.get("events", []))
        r.samples = [Sample(tuple(s)) for s in d.get("samples", [])]
        return r

    def write_csv(self, path):
        """Write the four CSV files (see module docstring); returns their paths."""
        base = path[:-4] if path.endswith(".csv") else path
        paths = {
            "samples": base + ".csv",
            "instructions": base + ".instructions.csv",
            "replies": base + ".replies.csv",
            "events": base + ".events.csv",
        }
        d = os.path.dirname(os.path.abspath(base))
        if not os.path.isdir(d):
            os.makedirs(d)
        with open(paths["samples"], "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(Sample.FIELDS)
            for s in list(self.samples):
                w.writerow(["%.6f" % s[0]] + list(s[1:]))
        for key, fields in (("instructions", INSTRUCTION_FIELDS),
                            ("replies", REPLY_FIELDS), ("events", EVENT_FIELDS)):
            with open(paths[key], "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(fields)
                for row in list(getattr(self, key)):
                    w.writerow([_cell(row.get(k)) for k in fields])
        return paths


def _cell(v):
    if isinstance(v, float):
        return "%.6f" % v
    if isinstance(v, (list, tuple)):
        return " ".join(str(x) for x in v)
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    if v is None:
        return ""
    return v
