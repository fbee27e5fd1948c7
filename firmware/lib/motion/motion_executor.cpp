#include "motion_executor.h"

#include <string.h>

// Microseconds from then to now; 0 if now is (slightly) before then, as when
// start() read the clock after the cycle that follows it did.
static uint32_t since(uint32_t now_us, uint32_t then_us) {
  uint32_t d = now_us - then_us;
  return (int32_t)d < 0 ? 0 : d;
}

void motion_default_settings(MotionSettings* s) {
  s->period_us = 1000000UL / PERSEUS_DEFAULT_CONTROL_HZ;
  s->approach_velocity_cps = PERSEUS_APPROACH_VELOCITY_CPS;
  s->approach_accel_cps2 = MOTION_APPROACH_ACCEL_CPS2;
  s->step_tolerance = PERSEUS_STEP_TOLERANCE;
  s->step_timeout_ms = PERSEUS_STEP_TIMEOUT_MS;
  s->settle_timeout_ms = PERSEUS_STEP_TIMEOUT_MS;
  s->tracking_limit = PERSEUS_TRACKING_LIMIT;
  s->tracking_lag_cycles = MOTION_TRACKING_LAG_CYCLES;
  s->max_missed = PERSEUS_MAX_MISSED_REPLIES;
  s->feedback_timeout_ms = MOTION_FEEDBACK_TIMEOUT_MS;
  s->late_limit_ms = MOTION_LATE_LIMIT_MS;
  s->stall_current = PERSEUS_STALL_CURRENT;
  s->stall_error = PERSEUS_STALL_ERROR;
  s->stall_motion = PERSEUS_STALL_MOTION;
  s->stall_ms = PERSEUS_STALL_MS;
}

bool motion_check_settings(const MotionSettings& s, const char** reason) {
  const char* why = 0;
  if (s.period_us < 1000000UL / PERSEUS_MAX_CONTROL_HZ || s.period_us > 1000000UL / PERSEUS_MIN_CONTROL_HZ)
    why = "period_us out of range (1000..100000 us, i.e. 10..1000 Hz)";
  else if (s.approach_velocity_cps < 1 || s.approach_velocity_cps > PERSEUS_MAX_VELOCITY_CPS)
    why = "approach_velocity_cps out of range (1..2389 counts/s)";
  else if (s.approach_accel_cps2 < 1 || s.approach_accel_cps2 > PERSEUS_MAX_ACCEL_CPS2)
    why = "approach_accel_cps2 out of range (1..20000 counts/s^2)";
  else if (s.step_tolerance < 1 || s.step_tolerance > 200)
    why = "step_tolerance out of range (1..200 counts)";
  else if (s.step_timeout_ms < 1 || s.step_timeout_ms > MOTION_MAX_TIMEOUT_MS)
    why = "step_timeout_ms out of range (1..600000 ms)";
  else if (s.settle_timeout_ms < 1 || s.settle_timeout_ms > MOTION_MAX_TIMEOUT_MS)
    why = "settle_timeout_ms out of range (1..600000 ms)";
  else if (s.tracking_limit <= s.step_tolerance || s.tracking_limit >= PERSEUS_COUNTS_PER_REV)
    why = "tracking_limit out of range (above step_tolerance, below 4096 counts)";
  else if (s.tracking_lag_cycles < 1 || s.tracking_lag_cycles >= MOTION_GOAL_HISTORY)
    why = "tracking_lag_cycles out of range (1..7 cycles)";
  else if (s.max_missed > 250)
    why = "max_missed out of range (0..250 replies)";
  else if (s.feedback_timeout_ms * 1000ULL < 2ULL * s.period_us || s.feedback_timeout_ms > MOTION_MAX_TIMEOUT_MS)
    why = "feedback_timeout_ms out of range (at least 2 control periods, at most 600000 ms)";
  else if (s.late_limit_ms * 1000ULL < 2ULL * s.period_us || s.late_limit_ms > MOTION_MAX_TIMEOUT_MS)
    why = "late_limit_ms out of range (at least 2 control periods, at most 600000 ms)";
  else if (s.stall_current < 1 || s.stall_current > 2000)
    why = "stall_current out of range (1..2000 units of 2.69 mA)";
  else if (s.stall_error < 1 || s.stall_error >= PERSEUS_COUNTS_PER_REV)
    why = "stall_error out of range (1..4095 counts)";
  else if (s.stall_motion >= s.stall_error)
    why = "stall_motion out of range (below stall_error)";
  else if (s.stall_ms * 1000ULL < 2ULL * s.period_us || s.stall_ms > MOTION_MAX_TIMEOUT_MS)
    why = "stall_ms out of range (at least 2 control periods, at most 600000 ms)";
  if (reason) *reason = why ? why : "ok";
  return why == 0;
}

const char* motion_phase_name(uint8_t phase) {
  switch (phase) {
    case PHASE_IDLE: return "idle";
    case PHASE_APPROACH: return "approach";
    case PHASE_SMOOTH: return "smooth";
    case PHASE_STEP: return "step";
    case PHASE_HOLD: return "hold";
    case PHASE_FAULT: return "fault";
    default: return "?";
  }
}

const char* motion_event_name(uint8_t type) {
  switch (type) {
    case EV_STARTED: return "started";
    case EV_APPROACHED: return "approached";
    case EV_WAYPOINT: return "waypoint";
    case EV_FINISHED: return "finished";
    case EV_STOPPED: return "stopped";
    case EV_FAILED: return "failed";
    default: return "?";
  }
}

const char* motion_result_name(uint8_t result) {
  switch (result) {
    case RESULT_NONE: return "none";
    case RESULT_RUNNING: return "running";
    case RESULT_FINISHED: return "finished";
    case RESULT_STOPPED: return "stopped";
    case RESULT_FAILED: return "failed";
    default: return "?";
  }
}

const char* motion_channel_name(uint8_t channel) {
  static const char* const names[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "gripper"};
  if (channel < PERSEUS_CHANNELS) return names[channel];
  return "chain";
}

const char* Executor::cause_name(uint8_t cause) {
  switch (cause) {
    case CAUSE_NONE: return "none";
    case CAUSE_NO_REPLY: return "no reply";
    case CAUSE_CORRUPT_REPLY: return "corrupt reply";
    case CAUSE_ALERT: return "alert (hardware error)";
    case CAUSE_SERVO_ERROR: return "servo error (status result code)";
    case CAUSE_TRACKING: return "tracking error beyond limit";
    case CAUSE_STEP_TIMEOUT: return "step time-out (waypoint not reached)";
    case CAUSE_SETTLE_TIMEOUT: return "settle time-out (waypoint not reached)";
    case CAUSE_STALE_FEEDBACK: return "no bus exchange completed (stale feedback)";
    case CAUSE_LATE_CYCLE: return "control cycle too late";
    case CAUSE_STALL: return "stall (joint blocked: high current, not following)";
    default: return "unknown cause";
  }
}

// Why start() refuses an unhealthy chain, by cause and channel.
static const char* link_reason(uint8_t cause, uint8_t channel) {
  static const char* const reasons[4][PERSEUS_CHANNELS] = {
      {"R0 does not reply", "R1 does not reply", "R2 does not reply", "gripper does not reply"},
      {"R0 replies are corrupt", "R1 replies are corrupt", "R2 replies are corrupt",
       "gripper replies are corrupt"},
      {"R0 reports a hardware alert (reboot it first)", "R1 reports a hardware alert (reboot it first)",
       "R2 reports a hardware alert (reboot it first)", "gripper reports a hardware alert (reboot it first)"},
      {"R0 reports a servo error", "R1 reports a servo error", "R2 reports a servo error",
       "gripper reports a servo error"},
  };
  if (cause < CAUSE_NO_REPLY || cause > CAUSE_SERVO_ERROR || channel >= PERSEUS_CHANNELS)
    return "the chain is not healthy";
  return reasons[cause - CAUSE_NO_REPLY][channel];
}

Executor::Executor()
    : phase_(PHASE_IDLE),
      stop_request_(false),
      traj_(0),
      mode_(MODE_SMOOTH),
      run_start_us_(0),
      phase_start_us_(0),
      traj_start_us_(0),
      last_cycle_us_(0),
      last_fresh_us_(0),
      settle_start_us_(0),
      step_start_us_(0),
      traj_started_(false),
      settling_(false),
      started_reported_(true),
      tracking_paused_(false),
      tracking_resume_us_(0),
      planned_us_(0),
      next_wp_(0),
      goal_on_bus_(false),
      lag_ok_(false),
      write_(false),
      cycle_no_(0),
      shelf_(nullptr),
      shelf_tag_(0),
      shelf_req_tag_(0),
      shelf_req_seg_(TRAJ_NO_SEGMENT),
      shelf_req_t_us_(0),
      dropped_base_(0) {
  motion_default_settings(&cfg_);
  traj_cursor_reset(&cursor_);
  history_.clear();
  lag_ok_ = false;
  memset(goal_, 0, sizeof(goal_));
  memset(&summary_, 0, sizeof(summary_));
  summary_.fail_channel = MOTION_CHANNEL_NONE;
  summary_.max_tracking_channel = MOTION_CHANNEL_NONE;
}

bool Executor::configure(const MotionSettings& s, const char** reason) {
  if (running()) {
    if (reason) *reason = "settings cannot change during a run";
    return false;
  }
  const char* why = 0;
  if (!motion_check_settings(s, &why)) {
    if (reason) *reason = why;
    return false;
  }
  cfg_ = s;
  if (reason) *reason = "ok";
  return true;
}

// What start() checks itself, in bounded time (it runs in the control
// interrupt): the shape the executor's indexing relies on.
static const char* trajectory_shape_problem(const Trajectory& t) {
  if (t.count < 2) return "trajectory has fewer than 2 waypoints";
  if (t.count > PERSEUS_MAX_WAYPOINTS) return "trajectory has more waypoints than the firmware holds (1024)";
  if (t.wp[0].t_ms != 0) return "trajectory's first waypoint is not at t = 0";
  if (t.wp[t.count - 1].t_ms > PERSEUS_MAX_DURATION_MS) return "trajectory is longer than 1 hour";
  return 0;
}

// The whole file as the executor needs it (the parser has checked more): in
// the caller's context, before the run is posted. Scanning 1024 waypoints
// is 37 k instructions, more than a whole control period on the Due.
const char* Executor::trajectory_problem(const Trajectory& t) {
  const char* why = trajectory_shape_problem(t);
  if (why) return why;
  for (uint16_t k = 0; k < t.count; k++) {
    if (k > 0 && t.wp[k].t_ms <= t.wp[k - 1].t_ms) return "trajectory's waypoint times do not increase";
    for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
      if (t.wp[k].goal[i] >= PERSEUS_COUNTS_PER_REV) return "trajectory has a goal beyond 4095 counts";
    }
  }
  return 0;
}

bool Executor::start(const Trajectory& t, MotionMode m, const ChainFeedback& fb, uint32_t now_us,
                     const char** reason, uint16_t shelf_tag) {
  const char* why = 0;
  uint8_t channel = MOTION_CHANNEL_NONE;
  int32_t detail = 0;
  if (running()) {
    why = "a run is in progress: stop it first";
  } else if (m != MODE_SMOOTH && m != MODE_STEP) {
    why = "unknown motion mode";
  } else if (!fb.valid) {
    why = "no position read from every actuator yet";
  } else if ((why = trajectory_shape_problem(t)) != 0) {
    // why is set
  } else {
    uint8_t cause = motion_link_fault(fb, cfg_.max_missed, &channel, &detail);
    if (cause != CAUSE_NONE) why = link_reason(cause, channel);
  }
  if (why) {
    if (reason) *reason = why;
    return false;
  }

  traj_ = &t;
  mode_ = m;
  memset(&summary_, 0, sizeof(summary_));
  summary_.result = RESULT_RUNNING;
  summary_.mode = m;
  summary_.waypoints = t.count;
  summary_.planned_ms = traj_duration_ms(t);
  summary_.fail_channel = MOTION_CHANNEL_NONE;
  summary_.fail_cause = CAUSE_NONE;
  summary_.max_tracking_channel = MOTION_CHANNEL_NONE;
  summary_.events_dropped = 0;
  dropped_base_ = events_.dropped();   // the queue counts since power-up; the summary this run
  planned_us_ = summary_.planned_ms * 1000UL;

  run_start_us_ = now_us;
  phase_start_us_ = now_us;
  traj_start_us_ = now_us;
  last_cycle_us_ = now_us;
  last_fresh_us_ = now_us;
  settle_start_us_ = now_us;
  step_start_us_ = now_us;
  traj_started_ = false;
  settling_ = false;
  started_reported_ = false;
  tracking_paused_ = false;
  tracking_resume_us_ = now_us;

  // Skip the approach when every channel is already within tolerance.
  bool there = true;
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
    int32_t d = fb.present[i] - (int32_t)t.wp[0].goal[i];
    if (d < 0) d = -d;
    if (d > (int32_t)cfg_.step_tolerance) there = false;
    goal_[i] = motion_clamp_goal(fb.present[i]);
  }
  // already there: a zero-length plan (speed 0), waypoint 0 goes out at once
  approach_.plan(fb.present, t.wp[0].goal, there ? 0 : cfg_.approach_velocity_cps, cfg_.approach_accel_cps2);
  summary_.approach_ms = (approach_.duration_us() + 999) / 1000;

  traj_cursor_reset(&cursor_);
  // the loop works ahead from t = 0 (it may have begun already, under this tag)
  shelf_tag_ = m == MODE_SMOOTH ? shelf_tag : 0;
  shelf_req_seg_.store(TRAJ_NO_SEGMENT, std::memory_order_relaxed);
  shelf_req_t_us_.store(0, std::memory_order_relaxed);
  shelf_req_tag_.store(shelf_tag_, std::memory_order_release);
  next_wp_ = 0;
  history_.clear();
  lag_ok_ = false;
  stall_.clear();
  write_ = false;
  cycle_no_ = 0;
  stop_request_.store(false, std::memory_order_relaxed);
  // published last: a cycle that sees the new phase sees the whole set-up
  phase_.store(PHASE_APPROACH, std::memory_order_release);
  if (reason) *reason = "ok";
  return true;
}

void Executor::stop(uint32_t now_us) {
  (void)now_us;   // the next cycle's time is when the hold takes effect
  if (running()) stop_request_.store(true, std::memory_order_release);
}

bool Executor::poll_event(MotionEvent* e) { return events_.pop(e); }

void Executor::emit(uint8_t type, uint32_t now_us, uint8_t channel, uint8_t cause, uint16_t waypoint,
                    int32_t detail) {
  MotionEvent e;
  e.type = type;
  e.channel = channel;
  e.cause = cause;
  e.waypoint = waypoint;
  e.t_ms = since(now_us, run_start_us_) / 1000;
  e.detail = detail;
  events_.push(e);
  summary_.events_dropped = events_.dropped() - dropped_base_;
}

void Executor::set_phase(uint8_t p, uint32_t now_us) {
  phase_start_us_ = now_us;
  phase_.store(p, std::memory_order_release);
}

void Executor::cycle(uint32_t now_us, const ChainFeedback& fb, MotionOutput* out, TelemetrySample* sample,
                     const MotionLinkVerdict* link) {
  write_ = false;
  uint8_t phase = cycle_phase();
  if (phase == PHASE_APPROACH || phase == PHASE_SMOOTH || phase == PHASE_STEP) {
    uint32_t gap = since(now_us, last_cycle_us_);
    if (gap > summary_.max_gap_us) summary_.max_gap_us = gap;
    bool late = gap > cfg_.period_us + cfg_.period_us / 2;
    if (late) {
      summary_.late_cycles++;
      // the goal jumps by gap of trajectory time: give the servo as long
      // again to catch up before its following error is judged
      tracking_resume_us_ = now_us + gap;
      tracking_paused_ = true;
    }
    last_cycle_us_ = now_us;
    summary_.cycles++;
    if (!started_reported_) {
      started_reported_ = true;
      emit(EV_STARTED, now_us, MOTION_CHANNEL_NONE, CAUSE_NONE, 0, mode_);
    }
    if (fb.fresh) {
      last_fresh_us_ = now_us;
      lag_ok_ = history_.get(cfg_.tracking_lag_cycles, lag_goal_);
    } else {
      summary_.stale_cycles++;
    }

    uint8_t channel = MOTION_CHANNEL_NONE;
    int32_t detail = 0;
    uint8_t cause = CAUSE_NONE;
    if (fb.fresh && link) {  // the caller judged this feedback already (with cfg_.max_missed)
      cause = link->cause;
      channel = link->channel;
      detail = link->detail;
    } else if (fb.fresh) {
      cause = motion_link_fault(fb, cfg_.max_missed, &channel, &detail);
    }
    if (cause != CAUSE_NONE) {
      fail(now_us, fb, cause, channel, detail);
    } else if (late && gap > cfg_.late_limit_ms * 1000UL) {
      // the servos' bus watchdog may have stopped them, and catching up
      // would be one violent jump: end the run instead
      fail(now_us, fb, CAUSE_LATE_CYCLE, MOTION_CHANNEL_NONE, (int32_t)(gap / 1000));
    } else if (!fb.fresh && since(now_us, last_fresh_us_) > cfg_.feedback_timeout_ms * 1000UL) {
      fail(now_us, fb, CAUSE_STALE_FEEDBACK, MOTION_CHANNEL_NONE, (int32_t)(since(now_us, last_fresh_us_) / 1000));
    } else if (stop_request_.load(std::memory_order_acquire)) {
      hold(fb);
      end_run(now_us, RESULT_STOPPED);
      emit(EV_STOPPED, now_us, MOTION_CHANNEL_NONE, CAUSE_NONE, next_wp_, 0);
      set_phase(PHASE_HOLD, now_us);
    } else if (check_stall(now_us, fb)) {
      // failed: the arm holds
    } else if (phase == PHASE_APPROACH) {
      cycle_approach(now_us, fb);
    } else if (phase == PHASE_SMOOTH) {
      cycle_smooth(now_us, fb);
    } else {
      cycle_step(now_us, fb);
    }
    if (cycle_running()) history_.push(goal_);
  }

  if (out) {
    out->write_goals = write_;
    PERSEUS_UNROLL_CHANNELS
    for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) out->goal[i] = goal_[i];
  }
  if (sample) {
    uint8_t p = phase_.load(std::memory_order_relaxed);
    sample->t_ms = p == PHASE_IDLE ? 0 : since(now_us, phase_start_us_) / 1000;
    sample->cycle = cycle_no_;
    sample->phase = p;
    sample->health = 0;
    PERSEUS_UNROLL_CHANNELS
    for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
      sample->goal[i] = goal_[i];
      int32_t v = fb.present[i];
      if (v > 32767) v = 32767;
      if (v < -32768) v = -32768;
      sample->present[i] = (int16_t)v;
      if (fb.fresh && fb.read_ok[i]) sample->health |= (uint8_t)(1u << i);
    }
  }
  cycle_no_++;
}

void Executor::cycle_approach(uint32_t now_us, const ChainFeedback& fb) {
  uint32_t elapsed = since(now_us, phase_start_us_);
  approach_.sample(elapsed, goal_);   // waypoint 0 once the profile is over
  write_ = true;
  if (!settling_ && elapsed >= approach_.duration_us()) {
    settling_ = true;
    settle_start_us_ = now_us;
  }
  if (check_tracking(now_us, fb)) return;
  if (!settling_) return;
  uint8_t worst;
  int32_t error;
  if (motion_all_within(fb, traj_->wp[0].goal, cfg_.step_tolerance, &worst, &error)) {
    begin_trajectory(now_us, fb);
  } else if (since(now_us, settle_start_us_) > cfg_.settle_timeout_ms * 1000UL) {
    fail(now_us, fb, CAUSE_SETTLE_TIMEOUT, worst, error);
  }
}

void Executor::begin_trajectory(uint32_t now_us, const ChainFeedback& fb) {
  traj_started_ = true;
  traj_start_us_ = now_us;
  settling_ = false;
  next_wp_ = 0;
  goal_on_bus_ = false;
  step_start_us_ = now_us;
  emit(EV_APPROACHED, now_us, MOTION_CHANNEL_NONE, CAUSE_NONE, 0, (int32_t)summary_.approach_ms);
  if (mode_ == MODE_STEP) {
    set_phase(PHASE_STEP, now_us);
    cycle_step(now_us, fb);
  } else {
    set_phase(PHASE_SMOOTH, now_us);
    cycle_smooth(now_us, fb);
  }
}

void Executor::count_waypoints(uint32_t t_us, uint32_t now_us) {
  // t_us / 1000 >= t_ms is t_us >= t_ms * 1000 without the overflow
  uint32_t t_ms = t_us / 1000;
  uint8_t n = 0;
  while (next_wp_ < traj_->count && n < MOTION_WAYPOINTS_PER_CYCLE && traj_->wp[next_wp_].t_ms <= t_ms) {
    next_wp_++;
    n++;
  }
  if (n > 0) {
    summary_.waypoints_passed = next_wp_;
    emit(EV_WAYPOINT, now_us, MOTION_CHANNEL_NONE, CAUSE_NONE, (uint16_t)(next_wp_ - 1), n);
  }
}

void Executor::cycle_smooth(uint32_t now_us, const ChainFeedback& fb) {
  const Waypoint& last = traj_->wp[traj_->count - 1];
  // trajectory time comes from the clock: a late cycle samples further on
  // instead of stretching the maneuver
  uint32_t t = since(now_us, traj_start_us_);
  if (!settling_) {
    if (shelf_ != nullptr && shelf_tag_ != 0) {
      const TrajShelf view = shelf_->view(shelf_tag_);
      traj_sample(*traj_, &cursor_, t, goal_, &view);
      shelf_req_seg_.store(cursor_.ready ? cursor_.seg : TRAJ_NO_SEGMENT, std::memory_order_relaxed);
      shelf_req_t_us_.store(t, std::memory_order_release);
    } else {
      traj_sample(*traj_, &cursor_, t, goal_);
    }
    if (t >= planned_us_) {
      settling_ = true;
      settle_start_us_ = now_us;
      // from here on every goal is the last waypoint's; the run ends only
      // once one of them is on the bus (a busy cycle can skip the write)
      goal_on_bus_ = false;
    }
  }
  if (settling_) {
    for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) goal_[i] = last.goal[i];
  }
  write_ = true;
  count_waypoints(t, now_us);
  if (check_tracking(now_us, fb)) return;
  if (!settling_) return;
  uint8_t worst;
  int32_t error;
  bool there = motion_all_within(fb, last.goal, cfg_.step_tolerance, &worst, &error);
  if (there && next_wp_ >= traj_->count && goal_on_bus_) {
    finish(now_us, fb);
  } else if (since(now_us, settle_start_us_) > cfg_.settle_timeout_ms * 1000UL) {
    fail(now_us, fb, CAUSE_SETTLE_TIMEOUT, worst, error);
  }
}

void Executor::cycle_step(uint32_t now_us, const ChainFeedback& fb) {
  // No tracking check here: the goal jumps by a whole waypoint, so a large
  // error is expected; the per-waypoint time-out bounds the wait instead.
  const Waypoint& w = traj_->wp[next_wp_];
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) goal_[i] = w.goal[i];
  write_ = true;
  uint8_t worst;
  int32_t error;
  // Each waypoint is commanded before it can count as reached: a neighbour
  // within the tolerance must not be skipped because a busy bus dropped it.
  bool within = motion_all_within(fb, w.goal, cfg_.step_tolerance, &worst, &error);
  if (within && goal_on_bus_) {
    summary_.waypoints_passed = (uint16_t)(next_wp_ + 1);
    emit(EV_WAYPOINT, now_us, MOTION_CHANNEL_NONE, CAUSE_NONE, next_wp_, 1);
    next_wp_++;
    goal_on_bus_ = false;
    if (next_wp_ >= traj_->count) {
      finish(now_us, fb);
      return;
    }
    // the next goal goes out in this cycle's exchange
    for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) goal_[i] = traj_->wp[next_wp_].goal[i];
    step_start_us_ = now_us;
  } else if (since(now_us, step_start_us_) > cfg_.step_timeout_ms * 1000UL) {
    fail(now_us, fb, CAUSE_STEP_TIMEOUT, worst, error);
  }
}

bool Executor::check_tracking(uint32_t now_us, const ChainFeedback& fb) {
  // Only a new exchange says anything new; the reference is the goal of
  // tracking_lag_cycles ago, because the servo trails its goal.
  if (!fb.fresh) return false;
  if (tracking_paused_) {
    if ((int32_t)(now_us - tracking_resume_us_) < 0) return false;
    tracking_paused_ = false;
  }
  if (!lag_ok_) return false;
  uint8_t channel;
  uint16_t error = motion_tracking_error(fb, lag_goal_, &channel);
  if (channel == MOTION_CHANNEL_NONE) return false;
  if (error > summary_.max_tracking_error || summary_.max_tracking_channel == MOTION_CHANNEL_NONE) {
    summary_.max_tracking_error = error;
    summary_.max_tracking_channel = channel;
  }
  if (error > cfg_.tracking_limit) {
    fail(now_us, fb, CAUSE_TRACKING, channel, error);
    return true;
  }
  return false;
}

bool Executor::check_stall(uint32_t now_us, const ChainFeedback& fb) {
  // against the same delayed goal as the tracking check, in every mode: a
  // step's goal is far ahead too, but a horn that follows it moves
  if (!fb.fresh) return false;
  if (!lag_ok_) return false;
  int32_t current_ma = 0;
  uint8_t channel = stall_.update(now_us, fb, lag_goal_, cfg_, &current_ma);
  if (channel == MOTION_CHANNEL_NONE) return false;
  fail(now_us, fb, CAUSE_STALL, channel, current_ma);
  return true;
}

void Executor::hold(const ChainFeedback& fb) {
  // The last good present positions: the arm stops where it is (once; the
  // hold phases write nothing after this).
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) goal_[i] = motion_clamp_goal(fb.present[i]);
  write_ = true;
}

void Executor::fail(uint32_t now_us, const ChainFeedback& fb, uint8_t cause, uint8_t channel, int32_t detail) {
  hold(fb);
  summary_.fail_channel = channel;
  summary_.fail_cause = cause;
  summary_.fail_detail = detail;
  end_run(now_us, RESULT_FAILED);
  emit(EV_FAILED, now_us, channel, cause, next_wp_, detail);
  set_phase(PHASE_FAULT, now_us);
}

void Executor::finish(uint32_t now_us, const ChainFeedback& fb) {
  const Waypoint& last = traj_->wp[traj_->count - 1];
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
    goal_[i] = last.goal[i];
    int32_t d = fb.present[i] - (int32_t)last.goal[i];
    if (d < 0) d = -d;
    summary_.final_error[i] = (uint16_t)(d > 0xFFFF ? 0xFFFF : d);
  }
  write_ = true;
  summary_.waypoints_passed = traj_->count;
  end_run(now_us, RESULT_FINISHED);
  emit(EV_FINISHED, now_us, MOTION_CHANNEL_NONE, CAUSE_NONE, (uint16_t)(traj_->count - 1),
       (int32_t)summary_.actual_ms);
  set_phase(PHASE_HOLD, now_us);
}

ShelfRequest Executor::shelf_request() const {
  ShelfRequest r;
  r.tag = shelf_req_tag_.load(std::memory_order_acquire);
  r.t_us = shelf_req_t_us_.load(std::memory_order_acquire);
  r.seg = static_cast<uint16_t>(shelf_req_seg_.load(std::memory_order_relaxed));
  return r;
}

void Executor::end_run(uint32_t now_us, uint8_t result) {
  shelf_req_tag_.store(0, std::memory_order_release);
  summary_.result = result;
  summary_.run_ms = since(now_us, run_start_us_) / 1000;
  summary_.actual_ms = traj_started_ ? since(now_us, traj_start_us_) / 1000 : 0;
}
