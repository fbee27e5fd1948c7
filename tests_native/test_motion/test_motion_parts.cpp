// The executor's parts on their own: approach profile, link and tracking
// checks, goal history, settings.
#include <gtest/gtest.h>
#include <math.h>

#include "motion_approach.h"
#include "motion_executor.h"
#include "motion_health.h"

TEST(MotionApproach, IsqrtIsFloorOfSquareRoot) {
  EXPECT_EQ(0u, motion_isqrt64(0));
  EXPECT_EQ(1u, motion_isqrt64(3));
  EXPECT_EQ(2u, motion_isqrt64(4));
  EXPECT_EQ(99999u, motion_isqrt64(9999999999ULL));
  EXPECT_EQ(100000u, motion_isqrt64(10000000000ULL));
  EXPECT_EQ(0xFFFFFFFFu, motion_isqrt64(0xFFFFFFFFFFFFFFFFULL));
}

TEST(MotionApproach, DurationFromSpeedOfFurthestChannel) {
  ApproachPlan p;
  int32_t from[4] = {2048, 2048, 2048, 500};
  uint16_t to[4] = {2560, 1024, 2560, 1025};   // furthest: R1, 1024 counts
  uint32_t d = p.plan(from, to, 400, 5000);
  EXPECT_EQ(1024u, p.distance());
  EXPECT_EQ(1500000ull * 1024 / 400, d);       // 1.5 D / v: peak 400 counts/s
}

TEST(MotionApproach, ShortMoveLimitedByAcceleration) {
  ApproachPlan p;
  int32_t from[4] = {2048, 2048, 2048, 1};
  uint16_t to[4] = {2068, 2048, 2048, 1};      // 20 counts
  uint32_t d = p.plan(from, to, 400, 5000);
  // speed alone: 75 ms; acceleration 6 D / T^2 <= 5000 needs sqrt(6*20/5000) s
  EXPECT_NEAR(sqrt(6.0 * 20 / 5000) * 1e6, (double)d, 2.0);
  EXPECT_GT(d, 75000u);
}

TEST(MotionApproach, AllChannelsArriveTogetherSmoothly) {
  ApproachPlan p;
  int32_t from[4] = {1500, 3000, 2048, 900};
  uint16_t to[4] = {2500, 2000, 2048, 400};
  uint32_t d = p.plan(from, to, 400, 5000);
  uint16_t g[4];
  p.sample(0, g);
  for (int i = 0; i < 4; i++) EXPECT_EQ((uint16_t)from[i], g[i]);
  double prev[4] = {1500, 3000, 2048, 900};
  double peak = 0;
  for (uint32_t t = 10000; t <= d + 10000; t += 10000) {
    p.sample(t, g);
    // every moving channel has covered the same fraction of its way (+-1 count)
    double f0 = (g[0] - 1500) / 1000.0;
    EXPECT_NEAR(f0, (3000 - g[1]) / 1000.0, 0.0011);
    EXPECT_NEAR(f0 * 500, 900 - g[3], 1.0);
    EXPECT_EQ(2048, g[2]);
    double v = (g[0] - prev[0]) / 0.01;
    if (v > peak) peak = v;
    EXPECT_GE(v, -0.5);   // monotone: no overshoot
    for (int i = 0; i < 4; i++) prev[i] = g[i];
  }
  p.sample(d, g);
  for (int i = 0; i < 4; i++) EXPECT_EQ(to[i], g[i]);
  EXPECT_NEAR(400, peak, 400 * 0.05);          // peak speed = the approach speed
  // at rest at both ends: the first and last 10 ms move little
  p.sample(10000, g);
  EXPECT_LE(g[0] - 1500, 1);
  p.sample(d - 10000, g);
  EXPECT_LE(2500 - g[0], 1);
}

TEST(MotionApproach, NothingToMoveIsZeroLength) {
  ApproachPlan p;
  int32_t from[4] = {2048, 2048, 2048, 1};
  uint16_t to[4] = {2048, 2048, 2048, 1};
  EXPECT_EQ(0u, p.plan(from, to, 400, 5000));
  uint16_t g[4];
  p.sample(0, g);
  EXPECT_EQ(2048, g[0]);
}

TEST(MotionApproach, ClampsGoalsToCountRange) {
  EXPECT_EQ(0, motion_clamp_goal(-7));
  EXPECT_EQ(4095, motion_clamp_goal(5000));
  EXPECT_EQ(4095, motion_clamp_goal(4096));   // one past the last count is clamped too
  EXPECT_EQ(4095, motion_clamp_goal(4095));
  EXPECT_EQ(1234, motion_clamp_goal(1234));
}

static ChainFeedback healthy() {
  ChainFeedback fb;
  memset(&fb, 0, sizeof(fb));
  fb.fresh = true;
  fb.valid = true;
  for (int i = 0; i < 4; i++) {
    fb.read_ok[i] = true;
    fb.present[i] = 2048;
  }
  return fb;
}

TEST(MotionHealth, HealthyFeedbackHasNoFault) {
  ChainFeedback fb = healthy();
  uint8_t ch = 0;
  int32_t detail = 5;
  EXPECT_EQ(CAUSE_NONE, motion_link_fault(fb, 3, &ch, &detail));
  EXPECT_EQ(MOTION_CHANNEL_NONE, ch);
  fb.misses[1] = 3;   // at the limit is still tolerated
  fb.corrupt[2] = 3;
  EXPECT_EQ(CAUSE_NONE, motion_link_fault(fb, 3, &ch, &detail));
}

TEST(MotionHealth, EachLinkFaultNamesChannelAndValue) {
  uint8_t ch;
  int32_t detail;
  ChainFeedback fb = healthy();
  fb.misses[2] = 4;
  fb.read_ok[2] = false;
  EXPECT_EQ(CAUSE_NO_REPLY, motion_link_fault(fb, 3, &ch, &detail));
  EXPECT_EQ(2, ch);
  EXPECT_EQ(4, detail);

  fb = healthy();
  fb.corrupt[3] = 4;
  fb.read_ok[3] = false;
  EXPECT_EQ(CAUSE_CORRUPT_REPLY, motion_link_fault(fb, 3, &ch, &detail));
  EXPECT_EQ(3, ch);

  fb = healthy();
  fb.error[1] = 0x80;
  EXPECT_EQ(CAUSE_ALERT, motion_link_fault(fb, 3, &ch, &detail));
  EXPECT_EQ(1, ch);
  EXPECT_EQ(0x80, detail);

  fb = healthy();
  fb.error[0] = 0x04;   // data range error
  EXPECT_EQ(CAUSE_SERVO_ERROR, motion_link_fault(fb, 3, &ch, &detail));
  EXPECT_EQ(0, ch);
  EXPECT_EQ(4, detail);

  // the chain marks a reply with a result code as not read (no position in
  // it) but keeps its error byte: still a servo error
  fb = healthy();
  fb.error[2] = 0x07;   // access error
  fb.read_ok[2] = false;
  EXPECT_EQ(CAUSE_SERVO_ERROR, motion_link_fault(fb, 3, &ch, &detail));
  EXPECT_EQ(2, ch);
  EXPECT_EQ(7, detail);
}

TEST(MotionHealth, GoalHistoryReturnsGoalOfLagCyclesAgo) {
  GoalHistory h;
  h.clear();
  uint16_t out[4];
  EXPECT_FALSE(h.get(2, out));
  for (uint16_t k = 0; k < 20; k++) {
    uint16_t g[4] = {k, (uint16_t)(k + 100), 0, 0};
    h.push(g);
  }
  ASSERT_TRUE(h.get(1, out));
  EXPECT_EQ(19, out[0]);
  ASSERT_TRUE(h.get(2, out));
  EXPECT_EQ(18, out[0]);
  EXPECT_EQ(118, out[1]);
  ASSERT_TRUE(h.get(7, out));
  EXPECT_EQ(13, out[0]);
  GoalHistory short_h;
  short_h.clear();
  uint16_t g[4] = {5, 0, 0, 0};
  short_h.push(g);
  ASSERT_TRUE(short_h.get(3, out));   // fewer than lag: the oldest
  EXPECT_EQ(5, out[0]);
}

TEST(MotionHealth, TrackingErrorIsLargestOverChannelsRead) {
  ChainFeedback fb = healthy();
  uint16_t ref[4] = {2048, 2000, 2100, 2048};
  fb.read_ok[2] = false;   // its 52 counts do not count
  uint8_t ch;
  EXPECT_EQ(48, motion_tracking_error(fb, ref, &ch));
  EXPECT_EQ(1, ch);
}

TEST(MotionHealth, AllWithinNamesWorstChannel) {
  ChainFeedback fb = healthy();
  uint16_t target[4] = {2050, 2048, 2048, 2030};
  uint8_t worst;
  int32_t err;
  EXPECT_FALSE(motion_all_within(fb, target, 10, &worst, &err));
  EXPECT_EQ(3, worst);
  EXPECT_EQ(18, err);
  target[3] = 2040;
  EXPECT_TRUE(motion_all_within(fb, target, 10, &worst, &err));
  fb.read_ok[1] = false;   // not read cannot have arrived
  EXPECT_FALSE(motion_all_within(fb, target, 10, &worst, &err));
  EXPECT_EQ(1, worst);
  EXPECT_EQ(-1, err);
}

TEST(MotionSettings, DefaultsComeFromConfigAndPass) {
  MotionSettings s;
  motion_default_settings(&s);
  EXPECT_EQ(10000u, s.period_us);
  EXPECT_EQ((uint32_t)PERSEUS_APPROACH_VELOCITY_CPS, s.approach_velocity_cps);
  EXPECT_EQ(PERSEUS_STEP_TOLERANCE, s.step_tolerance);
  EXPECT_EQ((uint32_t)PERSEUS_STEP_TIMEOUT_MS, s.step_timeout_ms);
  EXPECT_EQ(PERSEUS_TRACKING_LIMIT, s.tracking_limit);
  EXPECT_EQ(PERSEUS_MAX_MISSED_REPLIES, s.max_missed);
  EXPECT_LT(s.late_limit_ms, PERSEUS_BUS_WATCHDOG_20MS * 20u);   // below the servos' watchdog
  const char* why = 0;
  EXPECT_TRUE(motion_check_settings(s, &why));
}

TEST(MotionSettings, BadValuesAreRefusedByName) {
  struct Case {
    void (*spoil)(MotionSettings*);
    const char* field;
  };
  const Case cases[] = {
      {[](MotionSettings* s) { s->period_us = 500; }, "period_us"},
      {[](MotionSettings* s) { s->approach_velocity_cps = 0; }, "approach_velocity_cps"},
      {[](MotionSettings* s) { s->approach_velocity_cps = 5000; }, "approach_velocity_cps"},
      {[](MotionSettings* s) { s->approach_accel_cps2 = 0; }, "approach_accel_cps2"},
      {[](MotionSettings* s) { s->step_tolerance = 0; }, "step_tolerance"},
      {[](MotionSettings* s) { s->step_timeout_ms = 0; }, "step_timeout_ms"},
      {[](MotionSettings* s) { s->settle_timeout_ms = 0; }, "settle_timeout_ms"},
      {[](MotionSettings* s) { s->tracking_limit = 5; }, "tracking_limit"},
      {[](MotionSettings* s) { s->tracking_lag_cycles = 0; }, "tracking_lag_cycles"},
      {[](MotionSettings* s) { s->tracking_lag_cycles = 8; }, "tracking_lag_cycles"},
      {[](MotionSettings* s) { s->max_missed = 251; }, "max_missed"},
      {[](MotionSettings* s) { s->feedback_timeout_ms = 10; }, "feedback_timeout_ms"},
      {[](MotionSettings* s) { s->late_limit_ms = 5; }, "late_limit_ms"},
      {[](MotionSettings* s) { s->stall_ms = 15; }, "stall_ms"},   // under 2 periods of 10 ms
      {[](MotionSettings* s) { s->stall_ms = MOTION_MAX_TIMEOUT_MS + 1; }, "stall_ms"},
  };
  for (const Case& c : cases) {
    MotionSettings s;
    motion_default_settings(&s);
    c.spoil(&s);
    const char* why = 0;
    EXPECT_FALSE(motion_check_settings(s, &why)) << c.field;
    ASSERT_NE(nullptr, why);
    EXPECT_NE(nullptr, strstr(why, c.field)) << why;
    Executor ex;
    const char* why2 = 0;
    EXPECT_FALSE(ex.configure(s, &why2));
    EXPECT_EQ(10000u, ex.settings().period_us);   // old settings kept
  }
}

TEST(MotionNames, CausesPhasesEventsHaveNames) {
  EXPECT_STREQ("no reply", Executor::cause_name(CAUSE_NO_REPLY));
  EXPECT_STREQ("alert (hardware error)", Executor::cause_name(CAUSE_ALERT));
  EXPECT_NE(nullptr, strstr(Executor::cause_name(CAUSE_STEP_TIMEOUT), "time-out"));
  EXPECT_NE(nullptr, strstr(Executor::cause_name(CAUSE_TRACKING), "tracking"));
  EXPECT_STREQ("unknown cause", Executor::cause_name(200));
  EXPECT_STREQ("smooth", motion_phase_name(PHASE_SMOOTH));
  EXPECT_STREQ("failed", motion_event_name(EV_FAILED));
  EXPECT_STREQ("gripper", motion_channel_name(3));
  EXPECT_STREQ("chain", motion_channel_name(MOTION_CHANNEL_NONE));
  for (uint8_t c = 0; c < CAUSE_COUNT; c++) EXPECT_STRNE("unknown cause", Executor::cause_name(c));
}
