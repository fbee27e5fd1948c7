// Is the chain healthy? Link faults seen in one bus exchange (no reply,
// corrupt replies, alert, result codes) and the tracking check: the present
// position against the goal commanded a few cycles earlier.
#ifndef MOTION_HEALTH_H
#define MOTION_HEALTH_H

#include <stdint.h>
#include "motion_types.h"

// First fault in one exchange's feedback, channel by channel (CAUSE_NONE if
// none); detail gets the miss/corrupt count or the raw error byte. The error
// byte is the last reply's whether or not this exchange's read was good: the
// chain reports a reply with result code != 0 as not read (no position in it)
// but keeps its error byte, and only a later reply replaces it.
uint8_t motion_link_fault(const ChainFeedback& fb, uint8_t max_missed, uint8_t* channel, int32_t* detail);

#define MOTION_GOAL_HISTORY 8   // cycles of commanded goals kept (max lag + 1)

// The goals of the last few cycles. The servo lags its goal (the goal of
// cycle k is written in k's exchange, its position read in a later one, and
// the servo's own controller trails a moving goal), so the following error
// is measured against the goal of `lag` cycles ago, not the newest one.
class GoalHistory {
 public:
  void clear() { count_ = 0; head_ = 0; }
  // Remember the goals commanded this cycle.
  void push(const uint16_t goal[PERSEUS_CHANNELS]);
  // Goals of `lag` cycles ago (1 = the previous cycle's); the oldest kept if
  // fewer; false if nothing has been commanded yet.
  bool get(uint8_t lag, uint16_t out[PERSEUS_CHANNELS]) const;
  uint8_t size() const { return count_; }

 private:
  uint16_t goal_[MOTION_GOAL_HISTORY][PERSEUS_CHANNELS];
  uint8_t head_;    // next slot to write
  uint8_t count_;
};

// Largest |present - reference| over the channels read well in this
// exchange; *channel gets which (MOTION_CHANNEL_NONE if none was read).
uint16_t motion_tracking_error(const ChainFeedback& fb, const uint16_t reference[PERSEUS_CHANNELS],
                               uint8_t* channel);

// The stall check, joint by joint: |Present Current| at least the threshold
// (stall_current scaled to what the drive limits let the servo draw) and the
// position at least stall_error behind the reference (either way), while the
// horn moves no more than stall_motion (either way), for stall_ms in a row.
class StallWatch {
 public:
  void clear();
  // The |Present Current| of a pushing joint: stall_current for a drive that
  // reaches full PWM, in proportion to the share of it a blocked servo can
  // draw under the configured PWM Limit, P gain (its drive at the tracking
  // limit's error) and Current Limit; at least 1.
  static int32_t threshold(const MotionSettings& s);
  // One fresh exchange; the first joint stalled for stall_ms (*current_ma
  // gets its current) or MOTION_CHANNEL_NONE.
  uint8_t update(uint32_t now_us, const ChainFeedback& fb, const uint16_t reference[PERSEUS_CHANNELS],
                 const MotionSettings& s, int32_t* current_ma);

 private:
  bool pushing_[PERSEUS_JOINTS];
  uint32_t since_us_[PERSEUS_JOINTS];   // the window began
  int32_t from_[PERSEUS_JOINTS];        // position when it began
};

// True if every channel was read well in this exchange and is within
// tolerance of target; otherwise *worst names the channel furthest away
// (or not read) and *worst_error its distance (-1 = not read).
bool motion_all_within(const ChainFeedback& fb, const uint16_t target[PERSEUS_CHANNELS], uint16_t tolerance,
                       uint8_t* worst, int32_t* worst_error);

#endif
