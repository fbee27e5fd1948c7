#include "dxl_table.h"

namespace dxl {
namespace xh430 {

// address, size, signed, area, writable, name (e-manual spelling)
const Entry MODEL_NUMBER = {0, 2, false, EEPROM, false, "Model Number"};
const Entry FIRMWARE_VERSION = {6, 1, false, EEPROM, false, "Firmware Version"};
const Entry ID = {7, 1, false, EEPROM, true, "ID"};
const Entry BAUD_RATE = {8, 1, false, EEPROM, true, "Baud Rate"};
const Entry RETURN_DELAY_TIME = {9, 1, false, EEPROM, true, "Return Delay Time"};
const Entry DRIVE_MODE = {10, 1, false, EEPROM, true, "Drive Mode"};
const Entry OPERATING_MODE = {11, 1, false, EEPROM, true, "Operating Mode"};
const Entry SECONDARY_ID = {12, 1, false, EEPROM, true, "Secondary ID"};
const Entry PROTOCOL_TYPE = {13, 1, false, EEPROM, true, "Protocol Type"};
const Entry HOMING_OFFSET = {20, 4, true, EEPROM, true, "Homing Offset"};
const Entry MOVING_THRESHOLD = {24, 4, false, EEPROM, true, "Moving Threshold"};
const Entry TEMPERATURE_LIMIT = {31, 1, false, EEPROM, true, "Temperature Limit"};
const Entry MAX_VOLTAGE_LIMIT = {32, 2, false, EEPROM, true, "Max Voltage Limit"};
const Entry MIN_VOLTAGE_LIMIT = {34, 2, false, EEPROM, true, "Min Voltage Limit"};
const Entry PWM_LIMIT = {36, 2, false, EEPROM, true, "PWM Limit"};
const Entry CURRENT_LIMIT = {38, 2, false, EEPROM, true, "Current Limit"};
const Entry VELOCITY_LIMIT = {44, 4, false, EEPROM, true, "Velocity Limit"};
const Entry MAX_POSITION_LIMIT = {48, 4, false, EEPROM, true, "Max Position Limit"};
const Entry MIN_POSITION_LIMIT = {52, 4, false, EEPROM, true, "Min Position Limit"};
const Entry SHUTDOWN = {63, 1, false, EEPROM, true, "Shutdown"};
const Entry TORQUE_ENABLE = {64, 1, false, RAM, true, "Torque Enable"};
const Entry LED = {65, 1, false, RAM, true, "LED"};
const Entry STATUS_RETURN_LEVEL = {68, 1, false, RAM, true, "Status Return Level"};
const Entry REGISTERED_INSTRUCTION = {69, 1, false, RAM, false, "Registered Instruction"};
const Entry HARDWARE_ERROR_STATUS = {70, 1, false, RAM, false, "Hardware Error Status"};
const Entry VELOCITY_I_GAIN = {76, 2, false, RAM, true, "Velocity I Gain"};
const Entry VELOCITY_P_GAIN = {78, 2, false, RAM, true, "Velocity P Gain"};
const Entry POSITION_D_GAIN = {80, 2, false, RAM, true, "Position D Gain"};
const Entry POSITION_I_GAIN = {82, 2, false, RAM, true, "Position I Gain"};
const Entry POSITION_P_GAIN = {84, 2, false, RAM, true, "Position P Gain"};
const Entry FEEDFORWARD_2ND_GAIN = {88, 2, false, RAM, true, "Feedforward 2nd Gain"};
const Entry FEEDFORWARD_1ST_GAIN = {90, 2, false, RAM, true, "Feedforward 1st Gain"};
// reads -1 once the watchdog has fired, hence signed
const Entry BUS_WATCHDOG = {98, 1, true, RAM, true, "Bus Watchdog"};
const Entry GOAL_PWM = {100, 2, true, RAM, true, "Goal PWM"};
const Entry GOAL_CURRENT = {102, 2, true, RAM, true, "Goal Current"};
const Entry GOAL_VELOCITY = {104, 4, true, RAM, true, "Goal Velocity"};
const Entry PROFILE_ACCELERATION = {108, 4, false, RAM, true, "Profile Acceleration"};
const Entry PROFILE_VELOCITY = {112, 4, false, RAM, true, "Profile Velocity"};
// signed: extended position mode goals go below zero
const Entry GOAL_POSITION = {116, 4, true, RAM, true, "Goal Position"};
const Entry REALTIME_TICK = {120, 2, false, RAM, false, "Realtime Tick"};
const Entry MOVING = {122, 1, false, RAM, false, "Moving"};
const Entry MOVING_STATUS = {123, 1, false, RAM, false, "Moving Status"};
const Entry PRESENT_PWM = {124, 2, true, RAM, false, "Present PWM"};
const Entry PRESENT_CURRENT = {126, 2, true, RAM, false, "Present Current"};
const Entry PRESENT_VELOCITY = {128, 4, true, RAM, false, "Present Velocity"};
const Entry PRESENT_POSITION = {132, 4, true, RAM, false, "Present Position"};
const Entry VELOCITY_TRAJECTORY = {136, 4, true, RAM, false, "Velocity Trajectory"};
const Entry POSITION_TRAJECTORY = {140, 4, true, RAM, false, "Position Trajectory"};
const Entry PRESENT_INPUT_VOLTAGE = {144, 2, false, RAM, false, "Present Input Voltage"};
const Entry PRESENT_TEMPERATURE = {146, 1, false, RAM, false, "Present Temperature"};

const Entry* const ALL[] = {
    &MODEL_NUMBER, &FIRMWARE_VERSION, &ID, &BAUD_RATE, &RETURN_DELAY_TIME, &DRIVE_MODE,
    &OPERATING_MODE, &SECONDARY_ID, &PROTOCOL_TYPE, &HOMING_OFFSET, &MOVING_THRESHOLD,
    &TEMPERATURE_LIMIT, &MAX_VOLTAGE_LIMIT, &MIN_VOLTAGE_LIMIT, &PWM_LIMIT, &CURRENT_LIMIT,
    &VELOCITY_LIMIT, &MAX_POSITION_LIMIT, &MIN_POSITION_LIMIT, &SHUTDOWN, &TORQUE_ENABLE, &LED,
    &STATUS_RETURN_LEVEL, &REGISTERED_INSTRUCTION, &HARDWARE_ERROR_STATUS, &VELOCITY_I_GAIN,
    &VELOCITY_P_GAIN, &POSITION_D_GAIN, &POSITION_I_GAIN, &POSITION_P_GAIN,
    &FEEDFORWARD_2ND_GAIN, &FEEDFORWARD_1ST_GAIN, &BUS_WATCHDOG, &GOAL_PWM, &GOAL_CURRENT,
    &GOAL_VELOCITY, &PROFILE_ACCELERATION, &PROFILE_VELOCITY, &GOAL_POSITION, &REALTIME_TICK,
    &MOVING, &MOVING_STATUS, &PRESENT_PWM, &PRESENT_CURRENT, &PRESENT_VELOCITY,
    &PRESENT_POSITION, &VELOCITY_TRAJECTORY, &POSITION_TRAJECTORY, &PRESENT_INPUT_VOLTAGE,
    &PRESENT_TEMPERATURE};
const size_t ALL_COUNT = sizeof ALL / sizeof ALL[0];

// Linear search: fifty entries, called from consoles, not from the control cycle.
const Entry* find_by_address(uint16_t address) {
  for (size_t i = 0; i < ALL_COUNT; ++i)
    if (ALL[i]->address == address) return ALL[i];
  return 0;
}

// Folds case and treats '_' as ' ', so "goal_position" finds "Goal Position".
static char fold(char c) {
  if (c >= 'A' && c <= 'Z') return (char)(c - 'A' + 'a');
  if (c == '_') return ' ';
  return c;
}

// Look an entry up by its name.
const Entry* find_by_name(const char* name) {
  if (!name) return 0;
  for (size_t i = 0; i < ALL_COUNT; ++i) {
    const char* a = ALL[i]->name;
    const char* b = name;
    while (*a && *b && fold(*a) == fold(*b)) {
      ++a;
      ++b;
    }
    if (*a == 0 && *b == 0) return ALL[i];
  }
  return 0;
}

}  // namespace xh430

// Little-endian, low byte first, as every multi-byte field of the protocol.
// Assemble, then sign-extend from the entry's top bit.
int32_t get_value(const Entry& e, const uint8_t* in) {
  uint32_t v = 0;
  if (e.size == 4) return (int32_t)((uint32_t)in[0] | (uint32_t)in[1] << 8 | (uint32_t)in[2] << 16 | (uint32_t)in[3] << 24);
  if (e.size == 2) v = (uint32_t)in[0] | (uint32_t)in[1] << 8;  // positions and currents, every cycle
  else for (uint8_t i = 0; i < e.size; ++i) v |= (uint32_t)in[i] << (8 * i);
  if (e.is_signed && e.size < 4) {
    uint32_t sign = (uint32_t)1 << (8 * e.size - 1);
    if (v & sign) v |= ~((sign << 1) - 1);
  }
  return (int32_t)v;
}

// Baud Rate register table of the X series.
static const uint32_t BAUD_TABLE[8] = {9600,    57600,   115200,  1000000,
                                       2000000, 3000000, 4000000, 4500000};

// Register value to bit/s.
uint32_t baud_from_register(uint8_t reg) { return reg < 8 ? BAUD_TABLE[reg] : 0; }

// Bit/s to register value.
int baud_register(uint32_t baud) {
  for (int i = 0; i < 8; ++i)
    if (BAUD_TABLE[i] == baud) return i;
  return -1;
}

}  // namespace dxl
