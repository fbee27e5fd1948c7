// What the motion executor exchanges with the rest of the firmware: the
// chain's feedback in, the goals out, settings, events and the run summary.
// All positions and goals are FILE counts (the chain adds the gripper offset
// on the wire).
#ifndef MOTION_TYPES_H
#define MOTION_TYPES_H

#include <stdint.h>
#include "perseus_config.h"

enum MotionPhase : uint8_t {
  PHASE_IDLE,       // no run since power-up
  PHASE_APPROACH,   // moving from the present pose to waypoint 0
  PHASE_SMOOTH,     // timed, interpolated trajectory
  PHASE_STEP,       // the original behaviour: one waypoint at a time
  PHASE_HOLD,       // finished or stopped; the servos keep their last goal
  PHASE_FAULT       // a fault ended the run; the arm holds where it was
};

enum MotionMode : uint8_t { MODE_SMOOTH, MODE_STEP };

enum FaultCause : uint8_t {
  CAUSE_NONE,
  CAUSE_NO_REPLY,         // an actuator missed more than max_missed replies in a row
  CAUSE_CORRUPT_REPLY,    // more than max_missed CRC/malformed replies in a row
  CAUSE_ALERT,            // alert bit: a hardware error is latched (address 70)
  CAUSE_SERVO_ERROR,      // result code != 0 in a status packet
  CAUSE_TRACKING,         // present position too far from the (delayed) goal
  CAUSE_STEP_TIMEOUT,     // step mode: a waypoint not reached in step_timeout_ms
  CAUSE_SETTLE_TIMEOUT,   // approach end / last waypoint not reached in settle_timeout_ms
  CAUSE_STALE_FEEDBACK,   // no bus exchange completed for feedback_timeout_ms
  CAUSE_LATE_CYCLE,       // a control cycle came more than late_limit_ms after the last
  CAUSE_STALL,            // a joint not following its goal at high current (blocked)
  CAUSE_COUNT
};

// Channel value of a fault not tied to one actuator (the whole chain).
#define MOTION_CHANNEL_NONE 0xFF

// Filled by the chain after each bus exchange.
struct ChainFeedback {
  bool fresh;                           // a new exchange completed since the last cycle
  bool read_ok[PERSEUS_CHANNELS];       // good reply from channel i in that exchange
  int32_t present[PERSEUS_CHANNELS];    // file counts, last good value
  int16_t current[PERSEUS_CHANNELS];    // Present Current, last good value (2.69 mA units, signed)
  uint8_t misses[PERSEUS_CHANNELS];     // consecutive exchanges with no reply (time-out)
  uint8_t corrupt[PERSEUS_CHANNELS];    // consecutive exchanges with a CRC/malformed reply
  uint8_t error[PERSEUS_CHANNELS];      // raw error byte of the last reply (bit 7 = alert, 0..6 result code)
  bool valid;                           // every channel has been read at least once
};

// motion_link_fault()'s answer for a feedback, when the caller already has it.
struct MotionLinkVerdict {
  uint8_t cause;
  uint8_t channel;
  int32_t detail;
};

// What the chain writes this cycle.
struct MotionOutput {
  bool write_goals;                     // false: read positions only (feeds the bus watchdog)
  uint16_t goal[PERSEUS_CHANNELS];      // file counts
};

// The drive limits bring-up writes to every actuator (ChainConfig) and the
// stall check derives its threshold from (XH430-W210 e-manual factory values:
// PWM Limit 885 = 100 %, Current Limit 648 x 2.69 mA, Position P Gain 900).
#ifndef PERSEUS_PWM_LIMIT
#define PERSEUS_PWM_LIMIT 885
#endif
#ifndef PERSEUS_CURRENT_LIMIT
#define PERSEUS_CURRENT_LIMIT 648
#endif
#ifndef PERSEUS_POSITION_P_GAIN
#define PERSEUS_POSITION_P_GAIN 900
#endif
// A horn held still at full PWM draws the stall current, 1.3 A at 12 V =
// 483 units of 2.69 mA (datasheet); PWM 885 is full scale.
#define MOTION_PWM_FULL_SCALE 885
#define MOTION_STALL_DRAW_FULL 483

struct MotionSettings {
  uint32_t period_us;                   // nominal control period (late-cycle accounting)
  uint32_t approach_velocity_cps;       // peak speed of the channel that moves furthest
  uint32_t approach_accel_cps2;         // peak acceleration of the approach (short moves)
  uint16_t step_tolerance;              // counts: "arrived" in step mode, approach and settle
  uint32_t step_timeout_ms;             // per waypoint in step mode
  uint32_t settle_timeout_ms;           // to reach waypoint 0 after the approach / the last waypoint
  uint16_t tracking_limit;              // counts of following error before a fault
  uint8_t tracking_lag_cycles;          // the present position is compared with the goal this many cycles back
  uint8_t max_missed;                   // consecutive missed / corrupt replies tolerated
  uint32_t feedback_timeout_ms;         // longest time without a completed exchange while moving
  uint32_t late_limit_ms;               // longest gap between cycles that is caught up (below the bus watchdog)
  uint16_t stall_current;               // |Present Current| (2.69 mA units) of a stalled joint ...
  uint16_t stall_error;                 // ... with at least this many counts behind its (delayed) goal ...
  uint16_t stall_motion;                // ... moving no more than this ...
  uint32_t stall_ms;                    // ... for this long
  // What the actuators can draw under the limits bring-up wrote (the same
  // numbers as ChainConfig's; defaults: the chain's defaults). stall_current
  // is the threshold of a drive at full PWM; a lower PWM Limit (or a P gain
  // that cannot reach it before tracking_limit ends the run, or a Current
  // Limit below the draw) lowers it in proportion (StallWatch::threshold()).
  uint16_t drive_pwm_limit = PERSEUS_PWM_LIMIT;
  uint16_t drive_current_limit = PERSEUS_CURRENT_LIMIT;
  uint16_t drive_p_gain = PERSEUS_POSITION_P_GAIN;
};

enum MotionEventType : uint8_t { EV_STARTED, EV_APPROACHED, EV_WAYPOINT, EV_FINISHED, EV_STOPPED, EV_FAILED };

// One thing that happened in a run. detail by type:
//   EV_STARTED: mode; EV_APPROACHED: approach duration in ms (0 = skipped);
//   EV_WAYPOINT: waypoints passed in this cycle (more than 1 after a late cycle);
//   EV_FINISHED: actual trajectory duration in ms; EV_STOPPED: 0;
//   EV_FAILED: the measured value (counts of error, misses, the error byte,
//   a stalled joint's current in mA...).
struct MotionEvent {
  uint8_t type;       // MotionEventType
  uint8_t channel;    // 0..3, or MOTION_CHANNEL_NONE
  uint8_t cause;      // FaultCause (EV_FAILED)
  uint16_t waypoint;  // index of the waypoint concerned / reached last
  uint32_t t_ms;      // since start() of the run
  int32_t detail;
};

enum RunResult : uint8_t { RESULT_NONE, RESULT_RUNNING, RESULT_FINISHED, RESULT_STOPPED, RESULT_FAILED };

struct RunSummary {
  uint8_t result;                       // RunResult
  uint8_t mode;                         // MotionMode
  uint16_t waypoints;                   // in the trajectory
  uint16_t waypoints_passed;            // reached (step) or passed in time (smooth)
  uint32_t planned_ms;                  // trajectory duration from the file
  uint32_t approach_ms;                 // planned approach duration (0 = skipped)
  uint32_t actual_ms;                   // from waypoint 0 (t = 0) to the end of the run; 0 if it ended in the approach
  uint32_t run_ms;                      // from start() to the end of the run
  uint8_t fail_channel;                 // MOTION_CHANNEL_NONE if none
  uint8_t fail_cause;                   // FaultCause
  int32_t fail_detail;                  // as EV_FAILED's detail
  uint16_t max_tracking_error;          // counts, largest seen in approach/smooth
  uint8_t max_tracking_channel;
  uint16_t final_error[PERSEUS_CHANNELS];  // |present - last waypoint| when finished
  uint32_t cycles;                      // control cycles of the run
  uint32_t late_cycles;                 // cycles that came more than 1.5 periods after the last
  uint32_t max_gap_us;                  // longest time between two cycles
  uint32_t stale_cycles;                // cycles without a fresh exchange
  uint32_t events_dropped;              // events lost because the queue was full
};

#endif
