"""Fast Sync Read (0x8A) on the emulated chain: one combined status packet.

Written from the ROBOTIS e-manual (Protocol 2.0, "Fast Sync Read"); the wire
format is in protocol.py. What the e-manual leaves open, modelled here and
documented in docs/performance.md:
- an actuator whose firmware is older than 45 does not know the instruction
  and stays silent (it is a broadcast: no Instruction Error either);
- the first actuator that answers sends the header after its Return Delay
  Time; each next one follows on the section before it (plus its own latency);
- a dropped reply is a section nobody hears; the next actuator's CRC covers
  only what was on the line. A corrupt reply is a data byte hit on the line:
  the actuators after it hear it wrong too, so their CRCs include it.
"""

from . import protocol as pr


def answer(chain, params, by_id, t, may_reply):
    """Run the read on the listed actuators: [(actuator, error, data)] in
    list order, for those that will put a section on the line."""
    addr, n = params[0] | params[1] << 8, params[2] | params[3] << 8
    out = []
    for i in params[4:]:
        a = by_id.get(i)
        if a is None or not may_reply(a):
            continue
        if a.mem[6] < pr.FAST_SYNC_READ_MIN_FIRMWARE:
            chain._event("unsupported", a.active_id,
                         "fast sync read needs firmware %d, this one has %d"
                         % (pr.FAST_SYNC_READ_MIN_FIRMWARE, a.mem[6]))
            continue
        err, data = a.read_bytes(addr, n, t)
        if len(data) != n:
            data = bytes(n)  # a refused read still fills its section's place
        out.append((a, err | a.alert(), data))
    return out


def send(chain, t_done, params, items):
    """Put the sections on the line one after another (see the module doc)."""
    count, n = len(params) - 4, params[2] | params[3] << 8
    line = bytearray()
    chain_end = t_done
    first = True
    for a, err, data in items:
        head = pr.fast_status_header(count, n) if not line else b""
        sec = pr.fast_status_section(line + head, err, a.active_id, data)
        sent = head + sec
        fate = "sent"
        if a.drop_next > 0:
            a.drop_next -= 1
            fate = "dropped"
        elif a.corrupt_next > 0:
            a.corrupt_next -= 1
            hit = bytearray(sent)
            hit[-3] ^= 0x5A  # the last data byte
            sent = bytes(hit)
            fate = "corrupted"
        if chain.bus_timing:
            wait = (a.rdt_s if first else 0.0) + a.latency_s
            start = max(chain_end + wait, chain._wire_free)
            end = start + len(sent) * 10.0 / a.baud
            if fate != "dropped":
                if chain._master_busy_until > start:
                    chain._event("collision", a.active_id,
                                 "section of id %d starts while the controller is still sending"
                                 % a.active_id, start)
                    fate = "collided"
                chain._wire_free = end
                chain._reply_windows.append((start, end, a.active_id))
            chain_end = end
        else:
            import time
            end = time.monotonic() + a.latency_s
        if fate != "dropped":
            line += sent
            first = False
        chain._schedule_reply(end, a, err, data, sent, fate)
