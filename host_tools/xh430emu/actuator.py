"""One emulated XH430-W210-R: its control table, profile generator, safety
functions (Bus Watchdog, Shutdown) and injected faults.

The chain (chain.py) owns the wire; it calls the process_* methods when an
instruction has arrived and sends the (error, params) they return. All times
are on the actuator clock (seconds). Every public method expects the chain's
lock to be held.
"""

import math

from . import control_table as ct
from . import profile as pf
from . import protocol as pr

REBOOT_TIME_S = 0.1          # the actuator is deaf this long after Reboot / Factory Reset
IN_POSITION_COUNTS = 1       # |goal - present| for Moving Status "in position"
FOLLOWING_ERROR_COUNTS = 128 # |trajectory - present| above which bit 3 is set
MULTI_TURN_CLEAR = bytes([0x01, 0x44, 0x58, 0x4C, 0x22])
STALL_CURRENT_A_12V = 1.3    # XH430-W210 datasheet: stall torque 2.5 N.m at 12 V, 1.3 A
CURRENT_UNIT_A = 0.00269     # Present Current unit (e-manual)
PWM_FULL_SCALE = 885.0       # Present PWM of 100 %


class WriteRefused(Exception):
    """A handle write that the actuator refused; .error is the status error code."""

    def __init__(self, error, message):
        Exception.__init__(self, message)
        self.error = error


class Actuator(object):
    def __init__(self, dxl_id, baud_code, t, events):
        self._events = events            # callable(kind, dxl_id, detail)
        self.mem = bytearray(ct.TABLE_SIZE)
        self._load_defaults(t, keep_id=False, keep_baud=False)
        self._set("id", dxl_id)
        self._set("baud_rate", baud_code)
        self.active_id = dxl_id
        self.active_baud_code = baud_code
        self.on_bus = True               # False: unplugged (fault injection)
        self.drop_next = 0
        self.corrupt_next = 0
        self.latency_s = 0.0
        self.block_pos = None            # horn stalled at this position
        self.block_since = None
        self.overload_after_s = None     # raise overload after stalling this long
        self.after_reply = []            # changes that take effect once the reply is out
        self.rebooting_until = None
        self.horn_p = 0.0
        self.gen = pf.hold(t, 0.0)       # profile generator output
        self.pos_reset(2048.0, t)

    # ---- table helpers -------------------------------------------------------
    def _get(self, name):
        e = ct.BY_NAME[name]
        return ct.decode(self.mem[e.addr:e.addr + e.size], e.signed)

    def _set(self, name, value):
        e = ct.BY_NAME[name]
        self.mem[e.addr:e.addr + e.size] = ct.encode(int(value), e.size)

    def _load_defaults(self, t, keep_id, keep_baud, ram_only=False):
        for e in ct.ENTRIES:
            if ram_only and e.eeprom:
                continue
            if keep_id and e.name == "id":
                continue
            if keep_baud and e.name == "baud_rate":
                continue
            self.mem[e.addr:e.addr + e.size] = ct.encode(e.default, e.size)
        self.boot_t = t
        self.last_instr_t = t
        self.hw_error = 0
        self.watchdog_error = False
        self.registered = None
        self.shutdown_latched = False

    def pos_reset(self, p, t):
        """Put the horn at p, at rest."""
        self.horn_p = float(p)
        self.gen = pf.hold(t, float(p))
        self._set("goal_position", int(round(p)))

    @property
    def torque(self):
        return self.mem[64] == 1

    @property
    def baud(self):
        return ct.BAUD_RATES.get(self.active_baud_code, 57600)

    @property
    def rdt_s(self):
        return self.mem[9] * 2e-6

    @property
    def status_return_level(self):
        return self.mem[68]

    def deaf(self, t):
        """True while unplugged or rebooting."""
        return (not self.on_bus) or (self.rebooting_until is not None and t < self.rebooting_until)

    def alert(self):
        """Alert bit for the status error field."""
        return pr.ERR_ALERT if self.hw_error else 0

    # ---- motion state ---------------------------------------------------------
    def horn(self, t):
        """(position, velocity) of the output shaft at t."""
        if self.block_pos is not None:
            return self.block_pos, 0.0
        if not self.torque:
            return self.horn_p, 0.0
        return self.gen.at(t)

    def _mode(self):
        return self.mem[11]

    def _position_mode(self):
        return self._mode() in (3, 4, 5)

    def _plan_goal(self, t):
        """Re-plan the profile generator toward Goal Position from its present state."""
        # the profile goes on from its own state, not the horn's: a blocked
        # horn leaves it (and the controller's error) running ahead
        p, v = self.gen.at(t) if self.torque else (self.horn(t)[0], 0.0)
        goal = float(self._get("goal_position"))
        pv = self._get("profile_velocity")
        pa = self._get("profile_acceleration")
        if self.mem[10] & 0x04:
            self.gen = pf.plan_time_based(t, p, v, goal, pv / 1000.0, pa / 1000.0)
            if pv == 0:
                self.gen.kind = pf.PROFILE_STEP
            return
        vlim = self._get("velocity_limit") * pf.VEL_UNIT
        vcap = min(pf.MOTOR_MAX_VEL, vlim) if vlim > 0 else pf.MOTOR_MAX_VEL
        if pv == 0:
            self.gen = pf.plan_velocity_based(t, p, v, goal, vcap, pf.MOTOR_MAX_ACC, pf.PROFILE_STEP)
        elif pa == 0:
            self.gen = pf.plan_velocity_based(t, p, v, goal, min(vcap, pv * pf.VEL_UNIT),
                                              pf.MOTOR_MAX_ACC, pf.PROFILE_RECTANGLE)
        else:
            self.gen = pf.plan_velocity_based(t, p, v, goal, min(vcap, pv * pf.VEL_UNIT),
                                              min(pf.MOTOR_MAX_ACC, pa * pf.ACC_UNIT))

    def _plan_velocity(self, t):
        p, v = self.horn(t)
        pa = self._get("profile_acceleration")
        a = min(pf.MOTOR_MAX_ACC, pa * pf.ACC_UNIT) if pa else pf.MOTOR_MAX_ACC
        vg = self._get("goal_velocity") * pf.VEL_UNIT
        vg = max(-pf.MOTOR_MAX_VEL, min(pf.MOTOR_MAX_VEL, vg))
        self.gen = pf.plan_velocity_mode(t, p, v, vg, a)

    def _stop(self, t):
        """Stop as fast as possible (Profile Acceleration/Velocity applied as 0)."""
        p, v = self.horn(t)
        self.gen = pf.plan_stop(t, p, v)
        if self._position_mode():
            self._set("goal_position", int(round(self.gen.p_end)))
        if self._mode() == 1:
            self._set("goal_velocity", 0)

    def _torque_off(self, t):
        p, _ = self.horn(t)
        self.mem[64] = 0
        self.horn_p = p
        self.gen = pf.hold(t, p)

    def _torque_on(self, t):
        p, _ = self.horn(t)
        if self._mode() == 3:
            p = float(int(round(p)) % 4096)  # position mode works within one turn
        self.horn_p = p
        self.mem[64] = 1
        self.gen = pf.hold(t, p)
        if self._position_mode():
            self._set("goal_position", int(round(p)))  # hold where it is
        if self._mode() == 1:
            self._plan_velocity(t)

    # ---- time-driven behaviour -------------------------------------------------
    def next_event(self, t):
        """Time of the next internal event after-or-at t, or None."""
        times = []
        wd = self._get("bus_watchdog")
        if self.torque and wd > 0 and not self.watchdog_error:
            times.append(self.last_instr_t + wd * 0.020)
        if self.rebooting_until is not None:
            times.append(self.rebooting_until)
        if self.block_pos is not None and self.overload_after_s is not None and self.torque:
            times.append(self.block_since + self.overload_after_s)
        return min(times) if times else None

    def advance(self, t):
        """Apply every internal event up to t, each at its exact time."""
        for _ in range(16):
            te = self.next_event(t)
            if te is None or te > t:
                return
            self._fire(te)

    def _fire(self, te):
        wd = self._get("bus_watchdog")
        if self.rebooting_until is not None and te >= self.rebooting_until:
            self.rebooting_until = None
            self._events("rebooted", self.active_id, "")
            return
        if self.torque and wd > 0 and not self.watchdog_error and te >= self.last_instr_t + wd * 0.020:
            self._stop(te)
            self.watchdog_error = True
            self._events("bus_watchdog", self.active_id,
                         "no instruction for %d ms: stopped" % (wd * 20))
            return
        if self.block_pos is not None and self.overload_after_s is not None:
            self.overload_after_s = None
            self.raise_error("overload", te)

    def on_instruction(self, t):
        """Any valid instruction heard resets the Bus Watchdog timer."""
        self.last_instr_t = t

    # ---- register refresh ----------------------------------------------------
    def refresh(self, t):
        """Write the time-varying registers for time t."""
        p, v = self.horn(t)
        gp, gv = self.gen.at(t)
        self._set("realtime_tick", int((t - self.boot_t) * 1000.0) % 32768)
        self._set("present_position", int(round(p)))
        self._set("present_velocity", int(round(v / pf.VEL_UNIT)))
        self._set("position_trajectory", int(round(gp if self.torque else p)))
        self._set("velocity_trajectory", int(round(gv / pf.VEL_UNIT)) if self.torque else 0)
        profile_on = self.torque and not self.gen.done(t)
        moving = profile_on or abs(v / pf.VEL_UNIT) > self._get("moving_threshold")
        self.mem[122] = 1 if moving else 0
        status = 0
        goal = self._get("goal_position")
        if self.torque and not profile_on and abs(goal - p) <= IN_POSITION_COUNTS \
                and self._position_mode():
            status |= 0x01
        if profile_on:
            status |= 0x02
        if self.torque and abs(gp - p) > FOLLOWING_ERROR_COUNTS:
            status |= 0x08
        status |= (self.gen.kind & 0x03) << 4
        self.mem[123] = status
        pwm, current = self.stall_drive(gp, p) if self.torque and self.block_pos is not None else (0, 0)
        self._set("present_current", current)
        self._set("present_pwm", pwm)
        self.mem[69] = 1 if self.registered is not None else 0
        self.mem[70] = self.hw_error
        self._set("bus_watchdog", -1 if self.watchdog_error else self._get("bus_watchdog"))

    def stall_drive(self, target, p):
        """(Present PWM, Present Current) of a horn held still while its
        position controller aims at target. XH430-W210 (e-manual): the
        position P gain drives PWM = KPP/128 x error, limited by PWM Limit
        (885 = 100 %); at a standstill there is no back-EMF, so the current
        is that share of the stall current, 1.3 A at 12 V (scaled with the
        supply), in units of 2.69 mA (483 at 12 V); current-based position
        mode caps it at Current Limit."""
        if not self._position_mode():
            return 0, 0
        error = target - p
        if abs(error) <= IN_POSITION_COUNTS:
            return 0, 0
        full = float(self._get("pwm_limit")) or 1.0
        pwm = max(-full, min(full, self._get("position_p_gain") / 128.0 * error))
        volts = self._get("present_input_voltage") / 10.0
        stall = STALL_CURRENT_A_12V * volts / 12.0 / CURRENT_UNIT_A
        current = stall * pwm / PWM_FULL_SCALE
        if self._mode() == 5:
            lim = self._get("current_limit")
            current = max(-lim, min(lim, current))
        return int(round(pwm)), int(round(current))

    def sample(self, t, cause):
        p, v = self.horn(t)
        return (t, self.active_id, self._get("goal_position"), int(round(p)),
                int(round(v / pf.VEL_UNIT)), 1 if (self.torque and not self.gen.done(t)) else 0,
                self.mem[64], cause)

    # ---- write validation ------------------------------------------------------
    def _range_of(self, e):
        """(lo, hi, error) allowed for entry e now."""
        n = e.name
        if n == "goal_pwm":
            lim = self._get("pwm_limit")
            return -lim, lim, pr.ERR_DATA_RANGE
        if n == "goal_current":
            lim = self._get("current_limit")
            return -lim, lim, pr.ERR_DATA_RANGE
        if n == "goal_velocity":
            lim = self._get("velocity_limit")
            return -lim, lim, pr.ERR_DATA_RANGE
        if n == "goal_position":
            if self._mode() == 3:
                return self._get("min_position_limit"), self._get("max_position_limit"), pr.ERR_DATA_LIMIT
            return -1048575, 1048575, pr.ERR_DATA_RANGE
        if n == "profile_acceleration" and self.mem[10] & 0x04:
            return 0, 32737, pr.ERR_DATA_RANGE
        return e.lo, e.hi, pr.ERR_DATA_RANGE

    def check_write(self, addr, data):
        """Validate a write; returns (error, [(entry, value)], message)."""
        n = len(data)
        if n == 0:
            return pr.ERR_DATA_LENGTH, [], "write with no data"
        if addr < 0 or addr + n > ct.TABLE_SIZE:
            return pr.ERR_ACCESS, [], "address %d..%d is outside the control table" % (addr, addr + n - 1)
        items = []
        a = addr
        while a < addr + n:
            e = ct.BYTE_OWNER.get(a)
            if e is None:
                a += 1  # undefined byte: ignored
                continue
            if e.addr < addr or e.addr + e.size > addr + n:
                return pr.ERR_DATA_LENGTH, [], "write covers only part of %s (addr %d, %d bytes)" % (
                    e.name, e.addr, e.size)
            off = e.addr - addr
            items.append((e, ct.decode(data[off:off + e.size], e.signed)))
            a = e.addr + e.size
        for e, v in items:
            if not e.writable:
                return pr.ERR_ACCESS, [], "%s (addr %d) is read-only" % (e.name, e.addr)
            if e.eeprom and self.torque:
                return pr.ERR_ACCESS, [], "%s (addr %d) is EEPROM, locked while Torque Enable = 1" % (
                    e.name, e.addr)
        for e, v in items:
            if e.name in ct.GOAL_VALUES and self.watchdog_error:
                return pr.ERR_DATA_RANGE, [], "%s is read-only after a Bus Watchdog error" % e.name
            if e.name == "bus_watchdog" and self.watchdog_error and v != 0:
                return pr.ERR_DATA_RANGE, [], "Bus Watchdog error: write 0 to clear it first"
            if e.name == "drive_mode":
                if v & ~ct.DRIVE_MODE_BITS & 0xFF:
                    return pr.ERR_DATA_RANGE, [], "drive_mode %d has undefined bits" % v
                continue
            if e.name == "operating_mode":
                if v not in ct.OPERATING_MODES:
                    return pr.ERR_DATA_RANGE, [], "operating_mode %d is not a mode" % v
                continue
            if e.name == "secondary_id":
                if not (0 <= v <= 252 or v == 255):
                    return pr.ERR_DATA_RANGE, [], "secondary_id %d out of range" % v
                continue
            if e.name == "torque_enable" and v == 1 and self.shutdown_latched:
                return pr.ERR_RESULT_FAIL, [], "torque cannot be enabled after a shutdown until Reboot"
            lo, hi, err = self._range_of(e)
            if lo is not None and not (lo <= v <= hi):
                return err, [], "%s = %d outside %d..%d" % (e.name, v, lo, hi)
        return pr.ERR_NONE, items, ""

    def apply_write(self, items, t):
        """Store validated values, with their side effects, in address order."""
        replan = False
        for e, v in items:
            n = e.name
            if n == "torque_enable":
                if v and not self.torque:
                    self._torque_on(t)
                elif not v and self.torque:
                    self._torque_off(t)
                continue
            if n == "id":
                self._set(n, v)
                self.after_reply.append(lambda v=v: setattr(self, "active_id", v))
                continue
            if n == "baud_rate":
                self._set(n, v)
                self.after_reply.append(lambda v=v: setattr(self, "active_baud_code", v))
                continue
            if n == "homing_offset":
                delta = v - self._get(n)
                self.horn_p += delta
                self.gen = pf.hold(t, self.horn_p)
            if n == "bus_watchdog" and v == 0:
                self.watchdog_error = False
            if n == "operating_mode" and v != self._mode():
                self._set(n, v)
                if v == 3:
                    self.horn_p = float(int(round(self.horn_p)) % 4096)
                self.gen = pf.hold(t, self.horn_p)
                self._set("goal_position", int(round(self.horn_p)))
                continue
            self._set(n, v)
            if n == "goal_position" and self._position_mode() and self.torque:
                replan = True
            if n == "goal_velocity" and self._mode() == 1 and self.torque:
                self._plan_velocity(t)
        if replan:
            self._plan_goal(t)

    # ---- instructions ----------------------------------------------------------
    def process_ping(self, t):
        return pr.ERR_NONE, ct.encode(ct.MODEL_NUMBER_XH430_W210, 2) + bytes([self.mem[6]])

    def read_bytes(self, addr, length, t):
        """(error, data) for a read of length bytes at addr."""
        if length == 0:
            return pr.ERR_DATA_LENGTH, b""
        if addr < 0 or addr + length > ct.TABLE_SIZE:
            return pr.ERR_ACCESS, b""
        self.refresh(t)
        return pr.ERR_NONE, bytes(self.mem[addr:addr + length])

    def process_write(self, addr, data, t):
        err, items, msg = self.check_write(addr, data)
        if err:
            self._events("write_refused", self.active_id, msg)
            return err, b""
        self.apply_write(items, t)
        return pr.ERR_NONE, b""

    def process_reg_write(self, addr, data, t):
        err, items, msg = self.check_write(addr, data)
        if err:
            self._events("write_refused", self.active_id, msg)
            return err, b""
        self.registered = (addr, bytes(data))
        return pr.ERR_NONE, b""

    def process_action(self, t):
        if self.registered is None:
            return pr.ERR_INSTRUCTION, b""
        addr, data = self.registered
        self.registered = None
        # re-check: torque or limits may have changed since Reg Write
        err, items, msg = self.check_write(addr, data)
        if err:
            self._events("write_refused", self.active_id, "action: " + msg)
            return err, b""
        self.apply_write(items, t)
        return pr.ERR_NONE, b""

    def process_reboot(self, t):
        def reboot():
            p, _ = self.horn(t)
            self._load_defaults(t, keep_id=True, keep_baud=True, ram_only=True)
            self.rebooting_until = t + REBOOT_TIME_S
            self.boot_t = t + REBOOT_TIME_S
            self.block_since = t if self.block_pos is not None else None
            self.pos_reset(float(int(round(p)) % 4096) if self._mode() == 3 else p, t)
        self.after_reply.append(reboot)
        return pr.ERR_NONE, b""

    def process_factory_reset(self, option, t):
        if option not in (0x01, 0x02, 0xFF):
            return pr.ERR_DATA_RANGE, b""

        def reset():
            p, _ = self.horn(t)
            old_id, old_baud = self.active_id, self.active_baud_code
            self._load_defaults(t, keep_id=option in (0x01, 0x02), keep_baud=option == 0x02)
            if option in (0x01, 0x02):
                self._set("id", old_id)
            if option == 0x02:
                self._set("baud_rate", old_baud)
            self.active_id = self.mem[7]
            self.active_baud_code = self.mem[8]
            self.rebooting_until = t + REBOOT_TIME_S
            self.boot_t = t + REBOOT_TIME_S
            self.pos_reset(float(int(round(p)) % 4096), t)
        self.after_reply.append(reset)
        return pr.ERR_NONE, b""

    def process_clear(self, params, t):
        if bytes(params) != MULTI_TURN_CLEAR:
            return pr.ERR_DATA_RANGE, b""
        p, v = self.horn(t)
        if abs(v) > 0 or (self.torque and not self.gen.done(t)):
            return pr.ERR_RESULT_FAIL, b""
        self.pos_reset(float(int(round(p)) % 4096), t)
        if not self.torque:
            self.horn_p = float(int(round(p)) % 4096)
        return pr.ERR_NONE, b""

    # ---- faults ----------------------------------------------------------------
    def raise_error(self, kind, t):
        """Latch a hardware error; one in the Shutdown mask switches torque off."""
        if kind not in ct.HW_ERRORS:
            raise ValueError("unknown hardware error %r (one of %s)" % (kind, ", ".join(sorted(ct.HW_ERRORS))))
        bit = ct.HW_ERRORS[kind]
        self.hw_error |= bit
        if kind == "overheating":
            self.mem[146] = self.mem[31] + 1
        if kind == "input_voltage":
            self._set("present_input_voltage", max(0, self._get("min_voltage_limit") - 5))
        shut = bool(bit & self.mem[63])
        if shut:
            self.shutdown_latched = True
            if self.torque:
                self._torque_off(t)
        self._events("hardware_error", self.active_id, "%s%s" % (kind, " -> shutdown" if shut else ""))

    def block(self, t, position=None, overload_after_s=None):
        """Stall the horn at its present position (or at `position`)."""
        p, _ = self.horn(t)
        if self.torque:
            self.gen = pf.hold(t, p) if self.gen.done(t) else self.gen
        self.block_pos = float(p if position is None else position)
        self.block_since = t
        self.overload_after_s = overload_after_s
        self._events("fault", self.active_id, "blocked at %d" % int(round(self.block_pos)))

    def unblock(self, t):
        if self.block_pos is None:
            return
        p = self.block_pos
        self.block_pos = None
        self.block_since = None
        self.overload_after_s = None
        self.horn_p = p
        self.gen = pf.hold(t, p)
        if self.torque and self._position_mode():
            self._plan_goal(t)
        self._events("fault", self.active_id, "unblocked")

    # ---- handle access (tests) ---------------------------------------------------
    def value(self, name, t):
        """Register value by name, as a read at t would return it."""
        e = ct.entry(name)
        self.refresh(t)
        return ct.decode(self.mem[e.addr:e.addr + e.size], e.signed)

    def set_value(self, name, value, t, force=False):
        """Write a register by name; force=True skips the lock and range checks."""
        e = ct.entry(name)
        data = ct.encode(int(value), e.size)
        if force:
            items = [(e, ct.decode(data, e.signed))]
            if not e.writable:
                self.mem[e.addr:e.addr + e.size] = data
                return
        else:
            err, items, msg = self.check_write(e.addr, data)
            if err:
                raise WriteRefused(err, "id %d: %s (error %s)" % (self.active_id, msg, pr.ERROR_NAMES[err]))
        self.apply_write(items, t)
        for fn in self.after_reply:
            fn()
        del self.after_reply[:]
