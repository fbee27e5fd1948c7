// The trajectory as the firmware holds it in RAM: timed waypoints of the four
// channels in file counts. Filled by the parser, read by the executor.
#ifndef TRAJ_TYPES_H
#define TRAJ_TYPES_H

#include <stdint.h>
#include "perseus_config.h"

struct Waypoint {
  uint32_t t_ms;                      // from the start of the maneuver
  uint16_t goal[PERSEUS_CHANNELS];    // file counts: R0, R1, R2, gripper
};

// The host's torque verdict a file carries (traj_torque.h).
// What the line says about the rows it was made for, once all are read.
enum TorqueKind : uint8_t {
  TORQUE_NONE = 0,     // no torque-check line (hand-made, legacy)
  TORQUE_OK,           // the host's check passed, for exactly these rows
  TORQUE_FAIL,         // the host's check failed (FAIL), for these rows
  TORQUE_STALE,        // a verdict, but the rows differ (edited after the check)
  TORQUE_MALFORMED     // a line starting '# torque-check' not of the form
};

// What is wrong with a malformed line.
enum TorqueFault : uint8_t {
  TORQUE_FAULT_FIELDS = 0,  // not 7 fields
  TORQUE_FAULT_TAG,         // 'torque-check' followed by more letters
  TORQUE_FAULT_VERDICT,     // not ok or FAIL
  TORQUE_FAULT_WORST,       // 'worst' missing
  TORQUE_FAULT_JOINT,       // not R0 R1 R2 gripper
  TORQUE_FAULT_PERCENT,     // not digits and '%'
  TORQUE_FAULT_CRC,         // 'crc' and 8 hex digits missing
  TORQUE_FAULT_TWICE        // a second torque-check line
};

// The verdict as the Trajectory keeps it (4 bytes).
struct TorqueVerdict {
  uint8_t kind;        // TorqueKind
  uint8_t detail;      // OK/FAIL/STALE: the worst joint (channel 0..3); MALFORMED: a TorqueFault
  uint16_t percent;    // OK/FAIL/STALE: the worst joint's share of the servo's curve
};

// What a file says besides its waypoints.
struct TrajHeader {
  uint16_t count;                     // waypoints so far
  uint8_t ids[PERSEUS_CHANNELS];      // actuator ID of each channel
  bool legacy;                        // read from the legacy format
  char name[PERSEUS_NAME_MAX + 1];    // from the header, may be empty
  TorqueVerdict torque;               // its torque-check line (set at the end of the file)
};

struct Trajectory {
  uint16_t count;                     // waypoints in use
  uint8_t ids[PERSEUS_CHANNELS];      // actuator ID of each channel
  bool legacy;                        // read from the legacy format
  char name[PERSEUS_NAME_MAX + 1];    // from the header, may be empty
  TorqueVerdict torque;               // its torque-check line (set at the end of the file)
  Waypoint wp[PERSEUS_MAX_WAYPOINTS];
};

#endif
