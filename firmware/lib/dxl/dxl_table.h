// The control table of the XH430-W210 (X series, Protocol 2.0), typed: each
// entry knows its address, size, sign, area and access, so no caller ever
// writes a raw address or guesses a width.
#ifndef DXL_TABLE_H
#define DXL_TABLE_H

#include <stddef.h>
#include <stdint.h>

namespace dxl {

enum Area : uint8_t { EEPROM, RAM };

struct Entry {
  uint16_t address;
  uint8_t size;  // 1, 2 or 4 bytes
  bool is_signed;
  Area area;     // EEPROM entries refuse writes while torque is on
  bool writable;
  const char* name;
};

namespace xh430 {
// The entries of dynamixel-xh430.md
extern const Entry MODEL_NUMBER, FIRMWARE_VERSION, ID, BAUD_RATE, RETURN_DELAY_TIME, DRIVE_MODE,
    OPERATING_MODE, HOMING_OFFSET, MOVING_THRESHOLD, TEMPERATURE_LIMIT, MAX_VOLTAGE_LIMIT,
    MIN_VOLTAGE_LIMIT, VELOCITY_LIMIT, MAX_POSITION_LIMIT, MIN_POSITION_LIMIT, SHUTDOWN,
    TORQUE_ENABLE, LED, STATUS_RETURN_LEVEL, REGISTERED_INSTRUCTION, HARDWARE_ERROR_STATUS,
    BUS_WATCHDOG, GOAL_VELOCITY, PROFILE_ACCELERATION, PROFILE_VELOCITY, GOAL_POSITION,
    REALTIME_TICK, MOVING, MOVING_STATUS, PRESENT_CURRENT, PRESENT_VELOCITY, PRESENT_POSITION,
    VELOCITY_TRAJECTORY, POSITION_TRAJECTORY, PRESENT_INPUT_VOLTAGE, PRESENT_TEMPERATURE;
// Further X-series entries from the ROBOTIS e-manual (gains, limits, PWM/current goals)
extern const Entry SECONDARY_ID, PROTOCOL_TYPE, PWM_LIMIT, CURRENT_LIMIT, VELOCITY_I_GAIN,
    VELOCITY_P_GAIN, POSITION_D_GAIN, POSITION_I_GAIN, POSITION_P_GAIN, FEEDFORWARD_2ND_GAIN,
    FEEDFORWARD_1ST_GAIN, GOAL_PWM, GOAL_CURRENT, PRESENT_PWM;

const uint16_t MODEL_XH430_W210 = 1010;
const uint16_t MODEL_XH430_W350 = 1000;
const uint16_t MODEL_XH430_V210 = 1050;
const uint16_t MODEL_XH430_V350 = 1040;
// Fast Sync Read (0x8A) exists from this Firmware Version on (e-manual,
// Protocol 2.0: "X430/540 Series (Fw v45 or above)").
const uint8_t FAST_SYNC_READ_MIN_FIRMWARE = 45;

// Operating Mode values
const uint8_t MODE_CURRENT = 0, MODE_VELOCITY = 1, MODE_POSITION = 3,
              MODE_EXTENDED_POSITION = 4, MODE_CURRENT_POSITION = 5, MODE_PWM = 16;
// Drive Mode bits
const uint8_t DRIVE_REVERSE = 0x01, DRIVE_TIME_PROFILE = 0x04;
// Hardware Error Status bits
const uint8_t HW_INPUT_VOLTAGE = 0x01, HW_OVERHEATING = 0x04, HW_MOTOR_ENCODER = 0x08,
              HW_ELECTRICAL_SHOCK = 0x10, HW_OVERLOAD = 0x20;
// Moving Status bits
const uint8_t MOVING_IN_POSITION = 0x01, MOVING_PROFILE_ONGOING = 0x02,
              MOVING_FOLLOWING_ERROR = 0x08;

// Every entry above, in address order (for dumps and look-up by name).
extern const Entry* const ALL[];
extern const size_t ALL_COUNT;

// The entry at this address, or null.
const Entry* find_by_address(uint16_t address);
// The entry with this name (as in the e-manual, case-insensitive, spaces or
// underscores), or null.
const Entry* find_by_name(const char* name);
}  // namespace xh430

// Store value little-endian in e.size bytes (inline: the goals of every control cycle).
inline void put_value(const Entry& e, int32_t value, uint8_t* out) {
  const uint32_t v = (uint32_t)value;
  if (e.size == 4) {  // the goals: no loop
    out[0] = (uint8_t)v;
    out[1] = (uint8_t)(v >> 8);
    out[2] = (uint8_t)(v >> 16);
    out[3] = (uint8_t)(v >> 24);
    return;
  }
  for (uint8_t i = 0; i < e.size; ++i) out[i] = (uint8_t)(v >> (8 * i));
}
// Read e.size little-endian bytes, sign-extended when e.is_signed.
int32_t get_value(const Entry& e, const uint8_t* in);
// True if value is representable in the entry (its size and sign; unsigned
// 4-byte entries top out at INT32_MAX here).
inline bool value_fits(const Entry& e, int32_t value) {
  if (e.size >= 4) return e.is_signed || value >= 0;
  const int32_t span = (int32_t)1 << (8 * e.size);
  if (e.is_signed) return value >= -span / 2 && value < span / 2;
  return value >= 0 && value < span;
}

// Baud Rate register value to bit/s; 0 if unknown.
uint32_t baud_from_register(uint8_t reg);
// Bit/s to the Baud Rate register value; -1 if not a Dynamixel rate.
int baud_register(uint32_t baud);

}  // namespace dxl

#endif
