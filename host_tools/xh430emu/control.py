"""Control interface for an emulator running as a separate process.

Socket: a Unix *stream* socket at the --control PATH. Each request is one line,
each answer one line of JSON: {"ok": true, "result": ...} or
{"ok": false, "error": "what was wrong"}.

Requests, as text or JSON:
    status                              {"cmd": "status"}
    record                              {"cmd": "record"}            -> the whole record (JSON)
    record PATH.csv                     {"cmd": "record", "path": P} -> writes the CSV files
    clear                               {"cmd": "clear"}             -> forget the record so far
    fault SPEC  (see faults.py)         {"cmd": "fault", "spec": "drop:1:2"}
    read ID NAME                        {"cmd": "read", "id": 1, "name": "present_position"}
    write ID NAME VALUE [force]         {"cmd": "write", "id": 1, "name": "led", "value": 1}
    table ID                            {"cmd": "table", "id": 1}
    set_position ID COUNTS              {"cmd": "set_position", "id": 1, "counts": 100}
    block ID [POS [OVERLOAD_S]]         {"cmd": "block", "id": 1, "position": null, "overload_after": 2.0}
    drop_replies / corrupt_replies / set_latency / raise_hardware_error / remove /
    restore / unblock  (JSON, arguments named as in Chain's methods)
    stop                                {"cmd": "stop"}   -> the process writes its record and exits 0
"""

import json
import os
import socket
import threading

from .actuator import WriteRefused
from .faults import FaultSpecError


class ControlServer(object):
    def __init__(self, chain, path, on_stop=None):
        self.chain = chain
        self.path = os.path.abspath(path)
        self.on_stop = on_stop
        if os.path.exists(self.path) or os.path.islink(self.path):
            os.unlink(self.path)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.bind(self.path)
        self.sock.listen(8)
        self._stopping = False
        self._thread = threading.Thread(target=self._serve, name="xh430-control", daemon=True)
        self._thread.start()

    def close(self):
        self._stopping = True
        try:
            self.sock.close()
        except OSError:
            pass
        try:
            os.unlink(self.path)
        except OSError:
            pass

    def _serve(self):
        while not self._stopping:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self._client, args=(conn,), daemon=True).start()

    def _client(self, conn):
        f = conn.makefile("rwb")
        try:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                try:
                    result = self.handle(line.decode("utf-8", "replace"))
                    answer = {"ok": True, "result": result}
                except (ValueError, KeyError, TypeError, FaultSpecError, WriteRefused) as exc:
                    answer = {"ok": False, "error": str(exc).strip("'\"")}
                    if isinstance(exc, WriteRefused):
                        answer["code"] = exc.error
                f.write((json.dumps(answer) + "\n").encode())
                f.flush()
        except OSError:
            pass
        finally:
            try:
                f.close()
                conn.close()
            except OSError:
                pass

    def handle(self, line):
        """Run one request; returns a JSON-able result or raises ValueError."""
        if line.startswith("{"):
            req = json.loads(line)
            if not isinstance(req, dict) or "cmd" not in req:
                raise ValueError("JSON request needs a \"cmd\" field")
        else:
            req = _parse_text(line)
        cmd = req.pop("cmd")
        c = self.chain
        if cmd == "status":
            return c.status()
        if cmd == "record":
            if req.get("path"):
                return c.record.write_csv(req["path"])
            return c.record.to_dict()
        if cmd == "clear":
            c.record.clear()
            return None
        if cmd == "fault":
            c.fault(req["spec"])
            return None
        if cmd == "read":
            return c.actuator(int(req["id"])).read(req["name"])
        if cmd == "write":
            c.actuator(int(req["id"])).write(req["name"], int(req["value"]), force=bool(req.get("force")))
            return None
        if cmd == "table":
            return c.actuator(int(req["id"])).table()
        if cmd == "set_position":
            c.actuator(int(req["id"])).set_position(float(req["counts"]))
            return None
        if cmd == "stop":
            if self.on_stop:
                self.on_stop()
            return None
        simple = {
            "drop_replies": ("id", "count"), "corrupt_replies": ("id", "count"),
            "set_latency": ("id", "seconds"), "raise_hardware_error": ("id", "kind"),
            "remove": ("id",), "restore": ("id",), "unblock": ("id",),
            "block": ("id", "position", "overload_after"),
        }
        if cmd in simple:
            args = [req.get(k) for k in simple[cmd]]
            args = [a for a in args]
            while args and args[-1] is None:
                args.pop()
            args[0] = int(args[0])
            getattr(c, cmd)(*args)
            return None
        raise ValueError("unknown command %r" % cmd)


def _parse_text(line):
    words = line.split()
    cmd = words[0]
    rest = words[1:]
    try:
        if cmd == "record":
            return {"cmd": cmd, "path": rest[0] if rest else None}
        if cmd == "fault":
            return {"cmd": cmd, "spec": " ".join(rest)}
        if cmd == "read":
            return {"cmd": cmd, "id": int(rest[0]), "name": rest[1]}
        if cmd == "write":
            return {"cmd": cmd, "id": int(rest[0]), "name": rest[1], "value": int(rest[2]),
                    "force": len(rest) > 3 and rest[3] == "force"}
        if cmd == "table":
            return {"cmd": cmd, "id": int(rest[0])}
        if cmd == "set_position":
            return {"cmd": cmd, "id": int(rest[0]), "counts": float(rest[1])}
        if cmd == "block":
            return {"cmd": cmd, "id": int(rest[0]),
                    "position": int(rest[1]) if len(rest) > 1 else None,
                    "overload_after": float(rest[2]) if len(rest) > 2 else None}
    except (IndexError, ValueError):
        raise ValueError("bad arguments for %r: %r" % (cmd, line))
    return {"cmd": cmd}


class ControlClient(object):
    """Line-oriented client of ControlServer."""

    def __init__(self, path, timeout=10.0):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.settimeout(timeout)
        self.sock.connect(path)
        self.f = self.sock.makefile("rwb")
        self._lock = threading.Lock()

    def call(self, cmd, **kw):
        """Send a JSON request; returns result or raises RuntimeError/WriteRefused."""
        req = dict(kw)
        req["cmd"] = cmd
        with self._lock:
            self.f.write((json.dumps(req) + "\n").encode())
            self.f.flush()
            line = self.f.readline()
        if not line:
            raise RuntimeError("emulator control socket closed")
        ans = json.loads(line.decode())
        if not ans.get("ok"):
            if "code" in ans:
                raise WriteRefused(ans["code"], ans["error"])
            raise RuntimeError(ans.get("error", "error"))
        return ans.get("result")

    def close(self):
        try:
            self.f.close()
            self.sock.close()
        except OSError:
            pass
