// What each chain job does, step by step (bring-up, torque on/off, reboot,
// baud move, scan), and every control-table entry bring-up writes and each
// read-back compares (kSettings). Tables and small look-ups only, in flash;
// included by chain_job.cpp alone (const tables have internal linkage).
// Context: any; read by job steps in the control cycle.
#ifndef CHAIN_PLAN_H
#define CHAIN_PLAN_H

#include <stdint.h>

#include "chain.h"
#include "dxl_table.h"

namespace chain_plan {

// What a job step does.
enum Op : uint8_t {
  OP_PING_CHECK,        // every actuator: ping, model must be an XH430-W210
  OP_WRITE,             // every actuator: write entry := value
  OP_WRITE_LENIENT,     // same, a missing reply is not an error (Status Return Level may be < 2)
  OP_WRITE_SETTINGS,    // every actuator: write every entry of kSettings, in its order
  OP_READ_PRESENT,      // sync read of Present Position into the feedback
  OP_GOAL_FROM_PRESENT, // every actuator: Goal Position := what was just read
  OP_REBOOT,            // every actuator: Reboot, then give it time to start
  OP_CHECK_BAUD,        // the new rate is a Dynamixel rate and this board can make it
  OP_SET_PORT_BAUD,     // our side of a baud move
  OP_WAIT,              // value = milliseconds
  OP_SCAN,              // ping IDs 1..PERSEUS_SCAN_MAX_ID at every Dynamixel baud
  OP_MARK_TORQUE_ON,
  OP_MARK_TORQUE_OFF,
  OP_MARK_ONLINE,
  OP_VERIFY,            // every actuator: read the configured block back, compare (value = check set)
  OP_BRINGUP,           // go on with the whole bring-up plan (after a reboot)
  OP_END,
};

// Values that come from the configuration, not the plan.
enum : int32_t {
  V_RDT = -1000,
  V_HOMING = -1001,
  V_MIN_LIMIT = -1002,
  V_MAX_LIMIT = -1003,
  V_WATCHDOG = -1004,
  V_BAUD_REG = -1005,
  V_PWM_LIMIT = -1006,
  V_CURRENT_LIMIT = -1007,
  V_VELOCITY_LIMIT = -1008,
  V_P_GAIN = -1009,
  V_I_GAIN = -1010,
  V_D_GAIN = -1011,
};

struct Step {
  uint8_t op;
  const dxl::Entry* entry;
  int32_t value;
};

using namespace dxl::xh430;

// Every control-table entry the firmware relies on, as bring-up writes it
// (in this order: EEPROM with torque off, then RAM) and every read-back
// compares it. A servo left with other values by another program (PWM Limit
// 450, P gain 150, a Secondary ID that answers for another) is rewritten,
// and one that does not keep them never reaches a run.
struct Setting {
  const dxl::Entry* entry;
  int32_t value;
};
const Setting kSettings[] = {
    {&RETURN_DELAY_TIME, V_RDT},
    {&DRIVE_MODE, 0},                 // normal direction, velocity-based profile
    {&OPERATING_MODE, 3},             // position control
    {&SECONDARY_ID, 255},             // off: no alias that a second servo could answer to
    {&HOMING_OFFSET, V_HOMING},
    {&TEMPERATURE_LIMIT, 80},         // factory: the overheating shutdown protects the servo
    {&PWM_LIMIT, V_PWM_LIMIT},        // the drive the stall check's threshold follows
    {&CURRENT_LIMIT, V_CURRENT_LIMIT},
    {&VELOCITY_LIMIT, V_VELOCITY_LIMIT},
    {&MIN_POSITION_LIMIT, V_MIN_LIMIT},
    {&MAX_POSITION_LIMIT, V_MAX_LIMIT},
    {&SHUTDOWN, 52},                  // factory: overheating, electrical shock, overload switch torque off
    {&POSITION_D_GAIN, V_D_GAIN},
    {&POSITION_I_GAIN, V_I_GAIN},
    {&POSITION_P_GAIN, V_P_GAIN},
    {&FEEDFORWARD_2ND_GAIN, 0},
    {&FEEDFORWARD_1ST_GAIN, 0},
    {&GOAL_PWM, V_PWM_LIMIT},         // limits the PWM in position mode too (RAM: another program may have lowered it)
    {&PROFILE_ACCELERATION, 0},       // no profile: the firmware's own trajectory
    {&PROFILE_VELOCITY, 0},
};
const uint8_t kSettingCount = sizeof kSettings / sizeof kSettings[0];

// Read back besides kSettings: a register that took the write but does not
// hold the value (a refused EEPROM write answered ok, a servo swapped
// meanwhile, a factory-new one) must never reach a run.
struct Check {
  const dxl::Entry* entry;
  int32_t value;
};
enum : int32_t { CHECKS_BRINGUP = 0, CHECKS_TORQUE_ON = 1 };
// after bring-up: torque off, Bus Watchdog armed
const Check kBringupChecks[] = {
    {&TORQUE_ENABLE, 0}, {&STATUS_RETURN_LEVEL, 2}, {&BUS_WATCHDOG, V_WATCHDOG},
};
// before torque on (every run): the same, the Bus Watchdog just disarmed;
// Torque Enable is not checked (a run may start with torque on)
const Check kTorqueOnChecks[] = {
    {&STATUS_RETURN_LEVEL, 2}, {&BUS_WATCHDOG, 0},
};
// The read-back in four Reads per actuator, each one cycle's work: every
// checked entry, Return Delay Time (9) to Profile Velocity (112..115), in
// exactly one of these blocks (test ReadBack.EveryCheckedEntryInOneBlock).
// One 107-byte Read took its reply and all 23 compares into one control
// interrupt: 12.2 k cycles at the cost model's high bound, over the 8 400.
struct VerifyBlock {
  uint16_t first;
  uint8_t len;
};
constexpr VerifyBlock kVerifyBlocks[] = {
    {9, 31 - 9 + 1},     // Return Delay Time .. Temperature Limit (EEPROM)
    {36, 63 - 36 + 1},   // PWM Limit .. Shutdown (EEPROM)
    {64, 99 - 64 + 1},   // Torque Enable .. Bus Watchdog (RAM)
    {100, 115 - 100 + 1} // Goal PWM .. Profile Velocity (RAM)
};
const uint8_t kVerifyBlockCount = sizeof kVerifyBlocks / sizeof kVerifyBlocks[0];
// each reply in one of the master's chunks: the whole-packet path takes it
constexpr bool blocks_fit(uint8_t i) {
  return i >= sizeof kVerifyBlocks / sizeof kVerifyBlocks[0] ||
         (dxl::STATUS_OVERHEAD + kVerifyBlocks[i].len <= DXL_RX_CHUNK && blocks_fit(static_cast<uint8_t>(i + 1)));
}
static_assert(blocks_fit(0), "every read-back reply must fit DXL_RX_CHUNK");

// The block an entry is read back in (kVerifyBlockCount: none).
inline uint8_t verify_block_of(const dxl::Entry& e) {
  for (uint8_t b = 0; b < kVerifyBlockCount; ++b)
    if (e.address >= kVerifyBlocks[b].first && e.address + e.size <= kVerifyBlocks[b].first + kVerifyBlocks[b].len)
      return b;
  return kVerifyBlockCount;
}

inline void checks_of(int32_t set, const Check** checks, uint8_t* n) {
  if (set == CHECKS_TORQUE_ON) {
    *checks = kTorqueOnChecks;
    *n = sizeof kTorqueOnChecks / sizeof kTorqueOnChecks[0];
  } else {
    *checks = kBringupChecks;
    *n = sizeof kBringupChecks / sizeof kBringupChecks[0];
  }
}

// The entry and (plan) value a step writes; item: within OP_WRITE_SETTINGS.
inline const dxl::Entry* entry_of(const Step& s, uint8_t item) {
  return s.op == OP_WRITE_SETTINGS ? kSettings[item < kSettingCount ? item : 0].entry : s.entry;
}
inline int32_t plan_value_of(const Step& s, uint8_t item) {
  return s.op == OP_WRITE_SETTINGS ? kSettings[item < kSettingCount ? item : 0].value : s.value;
}

// Bring-up: everything a safe run needs, torque left off, all of it read back.
const Step kBringup[] = {
    {OP_PING_CHECK, nullptr, 0},
    {OP_WRITE_LENIENT, &STATUS_RETURN_LEVEL, 2},
    {OP_WRITE, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, 0},
    {OP_WRITE_SETTINGS, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, V_WATCHDOG},
    {OP_VERIFY, nullptr, CHECKS_BRINGUP},
    {OP_READ_PRESENT, nullptr, 0},
    {OP_MARK_ONLINE, nullptr, 0},
    {OP_END, nullptr, 0},
};

// Torque on without a jump: hold the pose the arm is in. Every run starts
// with it, so the configuration is read back before anything moves.
const Step kTorqueOn[] = {
    {OP_WRITE, &BUS_WATCHDOG, 0},
    {OP_VERIFY, nullptr, CHECKS_TORQUE_ON},
    {OP_READ_PRESENT, nullptr, 0},
    {OP_GOAL_FROM_PRESENT, nullptr, 0},
    {OP_WRITE, &TORQUE_ENABLE, 1},
    {OP_WRITE, &BUS_WATCHDOG, V_WATCHDOG},
    {OP_MARK_TORQUE_ON, nullptr, 0},
    {OP_END, nullptr, 0},
};

const Step kTorqueOff[] = {
    {OP_WRITE, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_END, nullptr, 0},
};

// Reboot clears latched hardware errors and the RAM area, then the whole
// bring-up runs (and reads back): the way back online after any failure,
// a servo swapped or one that was missing at start.
const Step kReboot[] = {
    {OP_REBOOT, nullptr, 0},
    {OP_WAIT, nullptr, 500},
    {OP_BRINGUP, nullptr, 0},
};

// Baud move: the actuators first (each answers at the old rate, then
// switches), then the port, then prove every actuator answers.
const Step kBaud[] = {
    {OP_CHECK_BAUD, nullptr, 0},
    {OP_WRITE, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, 0},
    // the actuator switches after its reply: a lost reply is not retried at
    // the old rate (it could never be answered); the ping at the new rate decides
    {OP_WRITE_LENIENT, &BAUD_RATE, V_BAUD_REG},
    {OP_WAIT, nullptr, 20},
    {OP_SET_PORT_BAUD, nullptr, 0},
    {OP_PING_CHECK, nullptr, 0},
    {OP_WRITE, &BUS_WATCHDOG, V_WATCHDOG},
    {OP_READ_PRESENT, nullptr, 0},
    {OP_END, nullptr, 0},
};

// Away from the configured rate the Bus Watchdog would trip with torque on
// and the arm would ignore its goals afterwards: torque off first; missing
// actuators (why one scans) may not answer.
const Step kScan[] = {
    {OP_WRITE_LENIENT, &TORQUE_ENABLE, 0},
    {OP_MARK_TORQUE_OFF, nullptr, 0},
    {OP_WRITE_LENIENT, &BUS_WATCHDOG, 0},
    {OP_SCAN, nullptr, 0},
    {OP_END, nullptr, 0},
};

const uint32_t kScanBauds[] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000};
const uint8_t kScanBaudCount = sizeof kScanBauds / sizeof kScanBauds[0];

inline const Step* plan_of(uint8_t job) {
  switch (job) {
    case JOB_BRINGUP: return kBringup;
    case JOB_TORQUE_ON: return kTorqueOn;
    case JOB_TORQUE_OFF: return kTorqueOff;
    case JOB_REBOOT: return kReboot;
    case JOB_BAUD: return kBaud;
    case JOB_SCAN: return kScan;
    default: return nullptr;
  }
}

}  // namespace chain_plan

#endif
