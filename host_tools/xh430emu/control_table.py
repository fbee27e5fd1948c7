"""The XH430-W210-R control table (Protocol 2.0 firmware), as data.

Each entry: address, size, name, signed, access ('R' or 'RW'), EEPROM or RAM,
factory default, and the writable range [lo, hi] (None: computed at write
time from other entries, see Actuator._range_of). Taken from the ROBOTIS
e-manual for the X series and /work/shared/spec/dynamixel-xh430.md.
"""

MODEL_NUMBER_XH430_W210 = 1010
FIRMWARE_VERSION = 46  # any v38+ firmware has Bus Watchdog; 46 is a recent one

TABLE_SIZE = 148  # addresses 0..147 are defined (Backup Ready is the last)

# Baud Rate register value -> bits per second.
BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1000000, 4: 2000000,
              5: 3000000, 6: 4000000, 7: 4500000}
BAUD_CODES = {bps: code for code, bps in BAUD_RATES.items()}


class Entry(object):
    __slots__ = ("addr", "size", "name", "signed", "access", "eeprom", "default", "lo", "hi")

    def __init__(self, addr, size, name, signed, access, default, lo=None, hi=None):
        self.addr = addr
        self.size = size
        self.name = name
        self.signed = signed
        self.access = access
        self.eeprom = addr < 64
        self.default = default
        self.lo = lo
        self.hi = hi

    @property
    def writable(self):
        return self.access == "RW"

    def __repr__(self):
        return "Entry(%d,%d,%s)" % (self.addr, self.size, self.name)


_ = None  # range decided by Actuator at write time
ENTRIES = [
    # EEPROM area
    Entry(0, 2, "model_number", False, "R", MODEL_NUMBER_XH430_W210),
    Entry(2, 4, "model_information", False, "R", 0),
    Entry(6, 1, "firmware_version", False, "R", FIRMWARE_VERSION),
    Entry(7, 1, "id", False, "RW", 1, 0, 252),
    Entry(8, 1, "baud_rate", False, "RW", 1, 0, 7),
    Entry(9, 1, "return_delay_time", False, "RW", 250, 0, 254),
    Entry(10, 1, "drive_mode", False, "RW", 0, _),
    Entry(11, 1, "operating_mode", False, "RW", 3, _),
    Entry(12, 1, "secondary_id", False, "RW", 255, _),
    Entry(13, 1, "protocol_type", False, "RW", 2, 1, 2),
    Entry(20, 4, "homing_offset", True, "RW", 0, -1044479, 1044479),
    Entry(24, 4, "moving_threshold", False, "RW", 10, 0, 1023),
    Entry(31, 1, "temperature_limit", False, "RW", 80, 0, 100),
    Entry(32, 2, "max_voltage_limit", False, "RW", 160, 95, 160),
    Entry(34, 2, "min_voltage_limit", False, "RW", 95, 95, 160),
    Entry(36, 2, "pwm_limit", False, "RW", 885, 0, 885),
    Entry(38, 2, "current_limit", False, "RW", 689, 0, 689),
    Entry(44, 4, "velocity_limit", False, "RW", 330, 0, 1023),
    Entry(48, 4, "max_position_limit", False, "RW", 4095, 0, 4095),
    Entry(52, 4, "min_position_limit", False, "RW", 0, 0, 4095),
    Entry(63, 1, "shutdown", False, "RW", 52, 0, 63),
    # RAM area
    Entry(64, 1, "torque_enable", False, "RW", 0, 0, 1),
    Entry(65, 1, "led", False, "RW", 0, 0, 1),
    Entry(68, 1, "status_return_level", False, "RW", 2, 0, 2),
    Entry(69, 1, "registered_instruction", False, "R", 0),
    Entry(70, 1, "hardware_error_status", False, "R", 0),
    Entry(76, 2, "velocity_i_gain", False, "RW", 1920, 0, 16383),
    Entry(78, 2, "velocity_p_gain", False, "RW", 100, 0, 16383),
    Entry(80, 2, "position_d_gain", False, "RW", 0, 0, 16383),
    Entry(82, 2, "position_i_gain", False, "RW", 0, 0, 16383),
    Entry(84, 2, "position_p_gain", False, "RW", 800, 0, 16383),
    Entry(88, 2, "feedforward_2nd_gain", False, "RW", 0, 0, 16383),
    Entry(90, 2, "feedforward_1st_gain", False, "RW", 0, 0, 16383),
    Entry(98, 1, "bus_watchdog", True, "RW", 0, 0, 127),
    Entry(100, 2, "goal_pwm", True, "RW", 885, _),
    Entry(102, 2, "goal_current", True, "RW", 689, _),
    Entry(104, 4, "goal_velocity", True, "RW", 0, _),
    Entry(108, 4, "profile_acceleration", False, "RW", 0, 0, 32767),
    Entry(112, 4, "profile_velocity", False, "RW", 0, 0, 32767),
    Entry(116, 4, "goal_position", True, "RW", 0, _),
    Entry(120, 2, "realtime_tick", False, "R", 0),
    Entry(122, 1, "moving", False, "R", 0),
    Entry(123, 1, "moving_status", False, "R", 0),
    Entry(124, 2, "present_pwm", True, "R", 0),
    Entry(126, 2, "present_current", True, "R", 0),
    Entry(128, 4, "present_velocity", True, "R", 0),
    Entry(132, 4, "present_position", True, "R", 0),
    Entry(136, 4, "velocity_trajectory", True, "R", 0),
    Entry(140, 4, "position_trajectory", True, "R", 0),
    Entry(144, 2, "present_input_voltage", False, "R", 120),
    Entry(146, 1, "present_temperature", False, "R", 30),
    Entry(147, 1, "backup_ready", False, "R", 0),
]
del _

BY_NAME = {e.name: e for e in ENTRIES}
BY_ADDR = {e.addr: e for e in ENTRIES}

# address -> entry for every byte an entry covers
BYTE_OWNER = {}
for _e in ENTRIES:
    for _a in range(_e.addr, _e.addr + _e.size):
        BYTE_OWNER[_a] = _e
del _e, _a

# Goal values that a Bus Watchdog error turns read-only.
GOAL_VALUES = ("goal_pwm", "goal_current", "goal_velocity", "goal_position")

OPERATING_MODES = (0, 1, 3, 4, 5, 16)
DRIVE_MODE_BITS = 0x01 | 0x04 | 0x08  # reverse, time-based profile, torque-on-by-goal

# Hardware Error Status bits.
HW_ERRORS = {
    "input_voltage": 0x01,
    "overheating": 0x04,
    "encoder": 0x08,
    "electrical_shock": 0x10,
    "overload": 0x20,
}


def entry(name_or_addr):
    """Look an entry up by name (e.g. 'goal_position') or address."""
    if isinstance(name_or_addr, int):
        if name_or_addr in BY_ADDR:
            return BY_ADDR[name_or_addr]
        raise KeyError("no control table entry at address %d" % name_or_addr)
    key = str(name_or_addr).strip().lower().replace(" ", "_").replace("-", "_")
    if key in BY_NAME:
        return BY_NAME[key]
    raise KeyError("no control table entry named %r" % name_or_addr)


def encode(value, size):
    """Little-endian bytes of value (two's complement for negatives)."""
    return int(value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


def decode(data, signed):
    """Integer from little-endian bytes."""
    return int.from_bytes(bytes(data), "little", signed=signed)
