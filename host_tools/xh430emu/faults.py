"""Fault specifications as text, shared by --fault, the control socket and the
handle's fault() method.

    drop:ID:K            drop the next K replies of ID (default 1)
    corrupt:ID:K         send the next K replies of ID with a wrong CRC (default 1)
    latency:ID:MS        delay every reply of ID by MS milliseconds (0 = off)
    hwerror:ID:KIND      raise a hardware error: input_voltage, overheating,
                         encoder, electrical_shock, overload
    remove:ID            unplug ID from the bus (it hears and says nothing)
    restore:ID           plug it back in
    block:ID[:POS]       stall the horn (at its present position or POS): a joint
                         pushing against an obstacle; Present Current and PWM
                         show what its position controller drives into the stall
    unblock:ID           free the horn
    firmware:ID:VER      report Firmware Version VER (below 45: no Fast Sync Read)
"""

from .control_table import HW_ERRORS

KINDS = ("drop", "corrupt", "latency", "hwerror", "remove", "restore", "block", "unblock",
         "firmware")


class FaultSpecError(ValueError):
    pass


def parse(spec):
    """'drop:1:3' -> ('drop', 1, 3); raises FaultSpecError naming what is wrong."""
    text = str(spec).strip()
    parts = [p.strip() for p in text.replace(",", ":").split(":")]
    if not parts or parts[0] not in KINDS:
        raise FaultSpecError("fault %r: kind must be one of %s" % (text, ", ".join(KINDS)))
    kind = parts[0]
    if len(parts) < 2 or not parts[1]:
        raise FaultSpecError("fault %r: missing actuator id (e.g. %s:1)" % (text, kind))
    try:
        dxl_id = int(parts[1])
    except ValueError:
        raise FaultSpecError("fault %r: id %r is not a number" % (text, parts[1]))
    if not 0 <= dxl_id <= 252:
        raise FaultSpecError("fault %r: id %d outside 0..252" % (text, dxl_id))
    rest = parts[2:]
    if kind in ("drop", "corrupt"):
        k = _int(text, rest[0], "count") if rest else 1
        if k < 0:
            raise FaultSpecError("fault %r: count must be >= 0" % text)
        return (kind, dxl_id, k)
    if kind == "latency":
        if not rest:
            raise FaultSpecError("fault %r: missing milliseconds (latency:ID:MS)" % text)
        try:
            ms = float(rest[0])
        except ValueError:
            raise FaultSpecError("fault %r: %r is not a number of milliseconds" % (text, rest[0]))
        if ms < 0:
            raise FaultSpecError("fault %r: latency must be >= 0" % text)
        return (kind, dxl_id, ms)
    if kind == "hwerror":
        if not rest or rest[0] not in HW_ERRORS:
            raise FaultSpecError("fault %r: error kind must be one of %s" % (text, ", ".join(sorted(HW_ERRORS))))
        return (kind, dxl_id, rest[0])
    if kind == "firmware":
        v = _int(text, rest[0], "version") if rest else -1
        if not 0 <= v <= 255:
            raise FaultSpecError("fault %r: firmware version must be 0..255 (firmware:ID:VER)" % text)
        return (kind, dxl_id, v)
    if kind == "block":
        return (kind, dxl_id, _int(text, rest[0], "position") if rest else None)
    if rest:
        raise FaultSpecError("fault %r: %s takes only an id" % (text, kind))
    return (kind, dxl_id)


def _int(text, s, what):
    try:
        return int(s)
    except ValueError:
        raise FaultSpecError("fault %r: %s %r is not an integer" % (text, what, s))
