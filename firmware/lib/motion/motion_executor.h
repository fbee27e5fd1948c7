// The motion executor: turns a stored trajectory into the four actuators'
// goals, one control cycle at a time. A pure state machine: no I/O, no
// allocation, no waiting. Every cycle the app passes the time and the
// chain's feedback of the last bus exchange and gets the goals to write.
//
//   start() -> APPROACH (present pose to waypoint 0, smooth, all channels
//              arriving together; skipped when already there)
//           -> SMOOTH (PCHIP at the control rate, time from the clock) or
//              STEP (the original: one waypoint at a time, with a time-out)
//           -> HOLD (finished or stopped) | FAULT (a fault; arm held)
//
// A cycle that comes late (more than 1.5 periods after the last) samples the
// trajectory at the clock's time, so the maneuver keeps its duration; the
// servo then gets as long as the gap to catch up before its tracking error
// is judged again. A gap beyond late_limit_ms (below the servos' bus
// watchdog) ends the run instead (CAUSE_LATE_CYCLE).
//
// Work per cycle, bounded: the link, tracking and stall checks of 4 channels,
// one approach sample (one 64-bit division, 4 multiplications) or one
// traj_sample (one cubic per channel), at most MOTION_WAYPOINTS_PER_CYCLE
// waypoint-time comparisons, at most 3 events queued. No loop depends on the
// trajectory's length or on how late the cycle is.
//
// Contexts: configure(), start() and cycle() belong to one context (or the
// app masks the control interrupt around configure/start); stop() may be
// called from anywhere; poll_event() has one consumer. summary() is
// consistent once the run has ended.
#ifndef MOTION_EXECUTOR_H
#define MOTION_EXECUTOR_H

#include <stdint.h>
#include <atomic>

#include "motion_approach.h"
#include "motion_health.h"
#include "motion_shelf.h"
#include "motion_types.h"
#include "perseus_config.h"
#include "spsc_queue.h"
#include "telemetry.h"
#include "traj_interp.h"
#include "traj_types.h"

#define MOTION_EVENT_QUEUE 16          // events waiting for the loop (power of two)
#define MOTION_WAYPOINTS_PER_CYCLE 8   // waypoint passings counted per cycle (late cycles: the rest follow)

// Run-time defaults of MotionSettings not in perseus_config.h (they only
// concern the executor; perseus_config.h's index names them).
#ifndef MOTION_APPROACH_ACCEL_CPS2
#define MOTION_APPROACH_ACCEL_CPS2 (PERSEUS_MAX_ACCEL_CPS2 / 4)   // counts/s^2: gentle start and end of the approach
#endif
#ifndef MOTION_TRACKING_LAG_CYCLES
// control cycles a servo's Present Position trails the goal the tracking
// check compares it with: the exchange's own delay (the app adds one more,
// its goals go out at the start of the next cycle); 0..255
#define MOTION_TRACKING_LAG_CYCLES 2
#endif
#ifndef MOTION_FEEDBACK_TIMEOUT_MS
#define MOTION_FEEDBACK_TIMEOUT_MS 100   // ms without fresh feedback before a fault: half the servos' bus watchdog
#endif
#ifndef MOTION_LATE_LIMIT_MS
// ms a cycle may come late: 3/4 of the servos' bus watchdog, past it they may have stopped on their own
#define MOTION_LATE_LIMIT_MS (PERSEUS_BUS_WATCHDOG_20MS * 20 * 3 / 4)
#endif
#define MOTION_MAX_TIMEOUT_MS 600000UL   // ms, the longest step timeout: 10 min; longer is a typo, not a setting

// Defaults from perseus_config.h.
void motion_default_settings(MotionSettings* s);
// True if the settings are usable; else *reason names the bad field.
bool motion_check_settings(const MotionSettings& s, const char** reason);

// Short names for logs and status lines.
const char* motion_phase_name(uint8_t phase);
const char* motion_event_name(uint8_t type);
const char* motion_result_name(uint8_t result);
const char* motion_channel_name(uint8_t channel);   // "R0" "R1" "R2" "gripper" "chain"

class Executor {
 public:
  Executor();

  // Take new settings (refused with a reason during a run or if invalid).
  bool configure(const MotionSettings& s, const char** reason = 0);
  const MotionSettings& settings() const { return cfg_; }

  // The trajectory as a run needs it (times increasing from 0, goals within a
  // revolution), or 0: the caller checks it before it posts the run, outside
  // the control interrupt (the whole file: tens of thousands of instructions).
  static const char* trajectory_problem(const Trajectory& t);
  // Start a run from the present pose (an approach move first); false and a
  // reason if not possible. t must stay unchanged until the run has ended and
  // have passed trajectory_problem(); start() checks only its shape (bounded
  // time: it runs in the control cycle).
  // shelf_tag: the tag the loop prepares t's segments under (motion_shelf.h; 0: none).
  bool start(const Trajectory& t, MotionMode m, const ChainFeedback& fb, uint32_t now_us, const char** reason,
             uint16_t shelf_tag = 0);
  // The segments loop() prepares ahead (null: the cycle works each out itself).
  void attach_shelf(const SegmentShelf* shelf) { shelf_ = shelf; }
  // loop(): what the cycle last sampled, for the shelf (tag 0: no smooth run).
  ShelfRequest shelf_request() const;
  // This run's segment entries that took a prepared segment / worked theirs out in the cycle.
  uint32_t segments_shelved() const { return cursor_.shelved; }
  uint32_t segments_worked() const { return cursor_.worked; }
  // Hold where the arm is, from the next cycle on (no effect when not running).
  void stop(uint32_t now_us);
  // One control cycle: bounded time, no I/O, no allocation. sample may be 0;
  // link: motion_link_fault()'s verdict on fb with settings().max_missed, if
  // the caller has it already.
  void cycle(uint32_t now_us, const ChainFeedback& fb, MotionOutput* out, TelemetrySample* sample,
             const MotionLinkVerdict* link = nullptr);
  // The goals of the last cycle() went on the bus (a busy bus may skip some).
  void goals_written() { goal_on_bus_ = true; }

  MotionPhase phase() const { return (MotionPhase)phase_.load(std::memory_order_acquire); }
  bool running() const { return is_running(phase_.load(std::memory_order_acquire)); }
  // The same in the context of cycle(), which alone writes the phase: its
  // own writes need no barrier (a DMB each on the M3, several a cycle).
  MotionPhase cycle_phase() const { return (MotionPhase)phase_.load(std::memory_order_relaxed); }
  bool cycle_running() const { return is_running(phase_.load(std::memory_order_relaxed)); }
  // Oldest queued event; false when none. Overflow keeps the oldest and counts.
  bool poll_event(MotionEvent* e);
  const RunSummary& summary() const { return summary_; }
  uint16_t waypoint() const { return next_wp_; }   // next waypoint to pass / reach
  static const char* cause_name(uint8_t cause);   // "no reply", "alert (hardware error)", ...

 private:
  void cycle_approach(uint32_t now_us, const ChainFeedback& fb);
  void begin_trajectory(uint32_t now_us, const ChainFeedback& fb);
  void cycle_smooth(uint32_t now_us, const ChainFeedback& fb);
  void cycle_step(uint32_t now_us, const ChainFeedback& fb);
  void count_waypoints(uint32_t t_us, uint32_t now_us);
  bool check_tracking(uint32_t now_us, const ChainFeedback& fb);
  bool check_stall(uint32_t now_us, const ChainFeedback& fb);
  void hold(const ChainFeedback& fb);
  void fail(uint32_t now_us, const ChainFeedback& fb, uint8_t cause, uint8_t channel, int32_t detail);
  void finish(uint32_t now_us, const ChainFeedback& fb);
  void end_run(uint32_t now_us, uint8_t result);
  void emit(uint8_t type, uint32_t now_us, uint8_t channel, uint8_t cause, uint16_t waypoint, int32_t detail);
  void set_phase(uint8_t p, uint32_t now_us);
  // approach, smooth or step: goals come from the executor
  static bool is_running(uint8_t p) { return p == PHASE_APPROACH || p == PHASE_SMOOTH || p == PHASE_STEP; }

  MotionSettings cfg_;
  std::atomic<uint8_t> phase_;
  std::atomic<bool> stop_request_;
  const Trajectory* traj_;
  uint8_t mode_;

  // time
  uint32_t run_start_us_;       // start()
  uint32_t phase_start_us_;     // start of the present phase (approach, trajectory t = 0, hold)
  uint32_t traj_start_us_;      // trajectory t = 0
  uint32_t last_cycle_us_;
  uint32_t last_fresh_us_;      // last completed bus exchange
  uint32_t settle_start_us_;    // approach profile over / trajectory time over
  uint32_t step_start_us_;      // step mode: when the present waypoint was commanded
  bool traj_started_;           // t = 0 reached (approach done)
  bool settling_;               // waiting for the arm to reach the last (or first) waypoint
  bool started_reported_;
  bool tracking_paused_;        // after a late cycle, until tracking_resume_us_
  uint32_t tracking_resume_us_;

  // where
  ApproachPlan approach_;
  TrajCursor cursor_;
  uint32_t planned_us_;
  uint16_t next_wp_;            // smooth: next waypoint time to pass; step: waypoint commanded
  bool goal_on_bus_;            // step: waypoint next_wp_'s goal written; smooth: the last waypoint's, once settling
  GoalHistory history_;
  // The goal of tracking_lag_cycles ago, which the stall and tracking checks
  // both judge against: read from history_ once a cycle (lag_ok_: there was one).
  uint16_t lag_goal_[PERSEUS_CHANNELS];
  bool lag_ok_;
  StallWatch stall_;
  uint16_t goal_[PERSEUS_CHANNELS];   // goals of this cycle (or the last written)
  bool write_;                  // write goal_ this cycle
  uint32_t cycle_no_;

  const SegmentShelf* shelf_;
  uint16_t shelf_tag_;                     // this run's (0: none)
  std::atomic<uint32_t> shelf_req_tag_;   // published for loop(): shelf_tag_ while smooth can come
  std::atomic<uint32_t> shelf_req_seg_;
  std::atomic<uint32_t> shelf_req_t_us_;

  SpscQueue<MotionEvent, MOTION_EVENT_QUEUE> events_;
  uint32_t dropped_base_;       // events_.dropped() when this run started
  RunSummary summary_;
};

#endif
