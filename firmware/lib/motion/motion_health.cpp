#include "motion_health.h"

// Bit 7 of a status packet's error byte: a hardware error is latched.
static const uint8_t kAlertBit = 0x80;
static const uint8_t kResultMask = 0x7F;

uint8_t motion_link_fault(const ChainFeedback& fb, uint8_t max_missed, uint8_t* channel, int32_t* detail) {
  PERSEUS_UNROLL_CHANNELS
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
    uint8_t cause = CAUSE_NONE;
    int32_t value = 0;
    if (fb.misses[i] > max_missed) {
      cause = CAUSE_NO_REPLY;
      value = fb.misses[i];
    } else if (fb.corrupt[i] > max_missed) {
      cause = CAUSE_CORRUPT_REPLY;
      value = fb.corrupt[i];
    } else if (fb.error[i] & kAlertBit) {
      cause = CAUSE_ALERT;
      value = fb.error[i];
    } else if (fb.error[i] & kResultMask) {
      cause = CAUSE_SERVO_ERROR;
      value = fb.error[i] & kResultMask;
    }
    if (cause != CAUSE_NONE) {
      *channel = i;
      *detail = value;
      return cause;
    }
  }
  *channel = MOTION_CHANNEL_NONE;
  *detail = 0;
  return CAUSE_NONE;
}

void GoalHistory::push(const uint16_t goal[PERSEUS_CHANNELS]) {
  PERSEUS_UNROLL_CHANNELS
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) goal_[head_][i] = goal[i];
  head_ = (uint8_t)((head_ + 1) % MOTION_GOAL_HISTORY);
  if (count_ < MOTION_GOAL_HISTORY) count_++;
}

bool GoalHistory::get(uint8_t lag, uint16_t out[PERSEUS_CHANNELS]) const {
  if (count_ == 0) return false;
  if (lag < 1) lag = 1;
  if (lag > count_) lag = count_;
  uint8_t slot = (uint8_t)((head_ + MOTION_GOAL_HISTORY - lag) % MOTION_GOAL_HISTORY);
  PERSEUS_UNROLL_CHANNELS
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) out[i] = goal_[slot][i];
  return true;
}

// |a - b| for a position and a goal.
static uint32_t distance(int32_t present, uint16_t goal) {
  int32_t d = present - (int32_t)goal;
  return (uint32_t)(d < 0 ? -d : d);
}

uint16_t motion_tracking_error(const ChainFeedback& fb, const uint16_t reference[PERSEUS_CHANNELS],
                               uint8_t* channel) {
  uint32_t worst = 0;
  *channel = MOTION_CHANNEL_NONE;
  PERSEUS_UNROLL_CHANNELS
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
    if (!fb.read_ok[i]) continue;
    uint32_t d = distance(fb.present[i], reference[i]);
    if (*channel == MOTION_CHANNEL_NONE || d > worst) {
      worst = d;
      *channel = i;
    }
  }
  return (uint16_t)(worst > 0xFFFF ? 0xFFFF : worst);
}

bool motion_all_within(const ChainFeedback& fb, const uint16_t target[PERSEUS_CHANNELS], uint16_t tolerance,
                       uint8_t* worst, int32_t* worst_error) {
  bool all = true;
  *worst = MOTION_CHANNEL_NONE;
  *worst_error = 0;
  for (uint8_t i = 0; i < PERSEUS_CHANNELS; i++) {
    if (!fb.read_ok[i]) {
      // an unread channel is the worst case: it cannot be said to have arrived
      if (*worst_error >= 0) {
        *worst = i;
        *worst_error = -1;
      }
      all = false;
      continue;
    }
    uint32_t d = distance(fb.present[i], target[i]);
    if (d > tolerance) {
      all = false;
      if (*worst_error >= 0 && (int32_t)d > *worst_error) {
        *worst = i;
        *worst_error = (int32_t)d;
      }
    }
  }
  return all;
}

void StallWatch::clear() {
  for (uint8_t i = 0; i < PERSEUS_JOINTS; i++) pushing_[i] = false;
}

// A blocked horn has no back-EMF: its current is the drive's PWM share of
// the stall current. The PWM is KPP/128 x error (e-manual, position mode),
// at most PWM Limit; the largest error a run reaches is the tracking limit.
// A PWM Limit of 450 (left by another program) caps a blocked joint at 246
// units, under a fixed 290: the threshold must follow the limits.
int32_t StallWatch::threshold(const MotionSettings& s) {
  uint32_t pwm = s.drive_pwm_limit < MOTION_PWM_FULL_SCALE ? s.drive_pwm_limit : MOTION_PWM_FULL_SCALE;
  const uint32_t reach = (uint32_t)s.drive_p_gain * s.tracking_limit / 128u;
  if (reach < pwm) pwm = reach;
  uint32_t draw = MOTION_STALL_DRAW_FULL * pwm / MOTION_PWM_FULL_SCALE;
  if (draw > s.drive_current_limit) draw = s.drive_current_limit;
  const int32_t t = (int32_t)((uint32_t)s.stall_current * draw / MOTION_STALL_DRAW_FULL);
  return t > 0 ? t : 1;
}

uint8_t StallWatch::update(uint32_t now_us, const ChainFeedback& fb, const uint16_t reference[PERSEUS_CHANNELS],
                           const MotionSettings& s, int32_t* current_ma) {
  *current_ma = 0;
  int32_t limit = -1;  // worked out once a joint is far enough behind (rarely: not every cycle)
  PERSEUS_UNROLL_JOINTS
  for (uint8_t i = 0; i < PERSEUS_JOINTS; i++) {
    if (!fb.read_ok[i]) continue;  // says nothing either way
    int32_t current = fb.current[i] < 0 ? -(int32_t)fb.current[i] : fb.current[i];
    bool pushing = distance(fb.present[i], reference[i]) >= s.stall_error;
    if (pushing && limit < 0) limit = threshold(s);
    pushing = pushing && current >= limit;
    if (!pushing) {
      pushing_[i] = false;
      continue;
    }
    int32_t moved = fb.present[i] - from_[i];
    if (!pushing_[i] || moved > (int32_t)s.stall_motion || -moved > (int32_t)s.stall_motion) {
      // a new window: loaded but following is not a stall
      pushing_[i] = true;
      since_us_[i] = now_us;
      from_[i] = fb.present[i];
      continue;
    }
    if (now_us - since_us_[i] >= s.stall_ms * 1000UL) {
      *current_ma = current * 269 / 100;  // 2.69 mA a unit
      return i;
    }
  }
  return MOTION_CHANNEL_NONE;
}
