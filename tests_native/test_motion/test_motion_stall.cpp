// The stall check: a joint pushing against an obstacle (position not
// following, Present Current high) ends the run within a few hundred ms,
// holding, and names the joint; a loaded joint that follows, a current spike,
// or the gripper squeezing what it holds do not.
#include <gtest/gtest.h>

#include "motion_rig.h"

static Trajectory g_traj;

namespace {

void start_push(Rig* rig, int cycles, MotionMode mode = MODE_SMOOTH) {
  make_push(&g_traj);
  rig->place_at(g_traj.wp[0]);
  const char* why = 0;
  ASSERT_TRUE(rig->ex.start(g_traj, mode, rig->fb, rig->now_us, &why)) << why;
  for (int k = 0; k < cycles; k++) rig->tick();
}

void run_out(Rig* rig, int max) {
  for (int k = 0; k < max && rig->ex.running(); k++) rig->tick();
}

}  // namespace

// The issue: pushing against an obstacle was caught only by the tracking
// limit, 3.8 s later on the slow approach. Here R1 is blocked mid-run.
TEST(MotionStall, BlockedJointIsCaughtWithinAFewHundredMsAndHolds) {
  Rig rig;
  start_push(&rig, 30);
  rig.plant.ax[1].blocked = true;
  uint32_t t_block = rig.now_us;
  int32_t blocked_at = (int32_t)lround(rig.plant.ax[1].pos);
  run_out(&rig, 300);
  ASSERT_EQ(PHASE_FAULT, rig.ex.phase());
  const RunSummary& s = rig.ex.summary();
  EXPECT_EQ(CAUSE_STALL, s.fail_cause) << Executor::cause_name(s.fail_cause);
  EXPECT_EQ(1, s.fail_channel);
  EXPECT_GE(s.fail_detail, PERSEUS_STALL_CURRENT * 269 / 100) << "detail: the current in mA";
  EXPECT_LE(s.fail_detail, 1300 + 5);
  uint32_t took_ms = (rig.log.back().now_us - t_block) / 1000;
  EXPECT_GE(took_ms, (uint32_t)PERSEUS_STALL_MS);
  EXPECT_LT(took_ms, 400u);
  std::vector<MotionEvent> f = rig.events_of(EV_FAILED);
  ASSERT_EQ(1u, f.size());
  EXPECT_EQ(1, f[0].channel);
  // the hold: R1's goal is where it stands, so it stops pushing
  rig.tick();
  EXPECT_NEAR(blocked_at, rig.plant.ax[1].target, 2.0);
  EXPECT_LE(abs(rig.plant.current(1)), 5);
}

// On the slow approach (R0's goal creeps at <= 200 counts/s) the tracking
// limit takes long; the stall check holds the arm well before.
static uint32_t approach_blocked_ms(bool current, uint8_t* cause) {
  Rig rig;
  rig.plant.report_current = current;
  make_push(&g_traj);
  const double pose[4] = {2048, 2048, 2048, 1025};
  rig.place(pose);
  rig.plant.ax[0].blocked = true;
  EXPECT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  uint32_t t0 = rig.now_us;
  run_out(&rig, 1000);
  EXPECT_EQ(PHASE_FAULT, rig.ex.phase());
  EXPECT_EQ(0, rig.ex.summary().fail_channel);
  *cause = rig.ex.summary().fail_cause;
  return (rig.log.back().now_us - t0) / 1000;
}

TEST(MotionStall, BlockedDuringTheApproachIsCaughtLongBeforeTheTrackingLimit) {
  uint8_t with_current = CAUSE_NONE, without = CAUSE_NONE;
  uint32_t stall_ms = approach_blocked_ms(true, &with_current);
  uint32_t tracking_ms = approach_blocked_ms(false, &without);
  EXPECT_EQ(CAUSE_STALL, with_current) << Executor::cause_name(with_current);
  EXPECT_EQ(CAUSE_TRACKING, without) << Executor::cause_name(without);
  EXPECT_LT(stall_ms + 300, tracking_ms) << "stall after " << stall_ms << " ms, tracking after " << tracking_ms;
  // the drive reaches 60 % at ~85 counts of error; then PERSEUS_STALL_MS
  EXPECT_LT(stall_ms, 1300u);
}

TEST(MotionStall, StepModeToo) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 3; k++) rig.tick();
  rig.plant.ax[2].blocked = true;
  // waypoint 1 is 51 counts away for R2: too little error for 60 % current;
  // make it far
  g_traj.wp[1].goal[2] = (uint16_t)(g_traj.wp[1].goal[2] + 300);
  uint32_t t0 = rig.now_us;
  run_out(&rig, 1000);
  ASSERT_EQ(PHASE_FAULT, rig.ex.phase());
  EXPECT_EQ(CAUSE_STALL, rig.ex.summary().fail_cause) << Executor::cause_name(rig.ex.summary().fail_cause);
  EXPECT_EQ(2, rig.ex.summary().fail_channel);
  EXPECT_LT((rig.log.back().now_us - t0) / 1000, (uint32_t)PERSEUS_STEP_TIMEOUT_MS / 4);
}

// Every healthy run of the suite's trajectories draws current while it
// accelerates; none is a stall.
TEST(MotionStall, LoadedButFollowingIsNotAStall) {
  Rig rig;
  rig.plant.tau_s = 0.2;    // a sluggish servo: ~100 counts behind, high current
  start_push(&rig, 0);
  int16_t peak = 0;
  for (int k = 0; k < 600 && rig.ex.running(); k++) {
    rig.tick();
    for (int i = 0; i < 3; i++) peak = rig.fb.current[i] > peak ? rig.fb.current[i] : peak;
  }
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result) << Executor::cause_name(rig.ex.summary().fail_cause);
  EXPECT_GE(peak, PERSEUS_STALL_CURRENT) << "the test did not load the servos";
}

// A short current spike with the horn stopped (a bump) shorter than stall_ms.
TEST(MotionStall, BlockShorterThanTheWindowIsNotAStall) {
  Rig rig;
  start_push(&rig, 30);
  rig.plant.ax[1].blocked = true;
  // error builds at 512 counts/s: ~150 ms to high current, then less than
  // the window of standing still
  for (int k = 0; k < 20; k++) rig.tick();
  rig.plant.ax[1].blocked = false;
  run_out(&rig, 600);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result) << Executor::cause_name(rig.ex.summary().fail_cause);
}

// The gripper closing on what it grips stands still at high current: that is
// its job (its own overload shutdown protects it), not a stall.
TEST(MotionStall, GripperSqueezingIsNotAStall) {
  Rig rig;
  start_push(&rig, 30);
  rig.plant.ax[3].blocked = true;
  rig.plant.ax[3].pos -= 150;   // it stopped on an object 150 counts short
  for (int k = 0; k < 60 && rig.ex.running(); k++) rig.tick();
  EXPECT_GE(rig.fb.current[3], PERSEUS_STALL_CURRENT);
  EXPECT_NE(CAUSE_STALL, rig.ex.summary().fail_cause);
}

TEST(MotionStall, SettingsAreChecked) {
  MotionSettings s;
  motion_default_settings(&s);
  const char* why = 0;
  EXPECT_TRUE(motion_check_settings(s, &why)) << why;
  MotionSettings bad = s;
  bad.stall_current = 0;
  EXPECT_FALSE(motion_check_settings(bad, &why));
  EXPECT_NE(nullptr, strstr(why, "stall_current"));
  bad = s;
  bad.stall_motion = bad.stall_error;
  EXPECT_FALSE(motion_check_settings(bad, &why));
  EXPECT_NE(nullptr, strstr(why, "stall_motion"));
  bad = s;
  bad.stall_ms = 0;
  EXPECT_FALSE(motion_check_settings(bad, &why));
  EXPECT_NE(nullptr, strstr(why, "stall_ms"));
  EXPECT_NE(nullptr, strstr(Executor::cause_name(CAUSE_STALL), "stall"));
}

// --- StallWatch on its own: feedback made by hand, both directions, a joint
// that creeps, and the threshold following the drive limits (issue 21 §5).
namespace {

struct Watch {
  StallWatch w;
  MotionSettings s;
  ChainFeedback fb;
  uint16_t ref[PERSEUS_CHANNELS];
  uint32_t now_us = 5000000;
  Watch() {
    motion_default_settings(&s);
    w.clear();
    memset(&fb, 0, sizeof fb);
    for (int i = 0; i < PERSEUS_CHANNELS; i++) {
      fb.read_ok[i] = true;
      fb.present[i] = 2048;
      ref[i] = 2048;
    }
    fb.fresh = true;
  }
  // One 10 ms exchange with joint 1 at pos, its reference ref1, its current
  // cur; the channel the watch names (MOTION_CHANNEL_NONE: none).
  uint8_t step(int32_t pos, int32_t ref1, int16_t cur, int32_t* ma = nullptr) {
    now_us += 10000;
    fb.present[1] = pos;
    ref[1] = (uint16_t)ref1;
    fb.current[1] = cur;
    int32_t m = 0;
    uint8_t ch = w.update(now_us, fb, ref, s, &m);
    if (ma) *ma = m;
    return ch;
  }
  // Cycles (10 ms) until a stall is named, at most n; -1 if none.
  // pos(k), ref(k), cur(k) give joint 1's feedback at cycle k.
  template <typename P, typename R, typename C>
  int cycles_to_stall(int n, P pos, R ref1, C cur) {
    for (int k = 0; k < n; k++)
      if (step(pos(k), ref1(k), cur(k)) == 1) return k;
    return -1;
  }
};

}  // namespace

// Pushing towards lower counts: the current is negative and the reference
// below the horn. The stall is caught as in the other direction (|current|).
TEST(StallWatch, BlockedEitherWayIsCaught) {
  for (int dir = -1; dir <= 1; dir += 2) {
    Watch t;
    const int16_t cur = (int16_t)(dir * 400);
    int k = t.cycles_to_stall(100, [](int) { return 2048; }, [dir](int) { return 2048 + dir * 120; },
                              [cur](int) { return cur; });
    ASSERT_GE(k, 0) << "direction " << dir;
    // the window opens at the first pushing exchange; PERSEUS_STALL_MS later it is a stall
    EXPECT_EQ(PERSEUS_STALL_MS / 10, k) << "direction " << dir;
    int32_t ma = 0;
    Watch again;
    for (int i = 0; i <= k; i++) again.step(2048, 2048 + dir * 120, cur, &ma);
    EXPECT_EQ(400 * 269 / 100, ma) << "the current in mA, without its sign; direction " << dir;
  }
}

// A joint that creeps while pushing (an obstacle that gives a little, a
// slipping clutch): 4 counts per 100 ms, under stall_motion a window, either
// way, while its goal runs off. Still a stall.
TEST(StallWatch, CreepingJointIsCaughtEitherWay) {
  for (int dir = -1; dir <= 1; dir += 2) {
    Watch t;
    const int16_t cur = (int16_t)(dir * 350);
    int k = t.cycles_to_stall(100, [dir](int c) { return 2048 + dir * (c * 4 / 10); },
                              [dir](int c) { return 2048 + dir * (60 + 5 * c); }, [cur](int) { return cur; });
    EXPECT_GE(k, PERSEUS_STALL_MS / 10) << "direction " << dir;
    EXPECT_LE(k, PERSEUS_STALL_MS / 10 + 2) << "direction " << dir;
  }
}

// Loaded but following, either way: the horn moves more than stall_motion in
// every window (30 counts a cycle), behind its goal at high current. Not a
// stall, in the negative direction too (the motion is measured both ways).
TEST(StallWatch, LoadedJointThatFollowsEitherWayIsNotAStall) {
  for (int dir = -1; dir <= 1; dir += 2) {
    Watch t;
    const int16_t cur = (int16_t)(dir * 450);
    int k = t.cycles_to_stall(100, [dir](int c) { return 2048 + dir * 3 * c; },
                              [dir](int c) { return 2048 + dir * (3 * c + 80); }, [cur](int) { return cur; });
    EXPECT_EQ(-1, k) << "direction " << dir;
  }
}

// Pushing, but the current is under the threshold or the horn is close to
// its reference: not a stall, either way.
TEST(StallWatch, LowCurrentOrSmallErrorIsNotAStall) {
  for (int dir = -1; dir <= 1; dir += 2) {
    Watch low;
    EXPECT_EQ(-1, low.cycles_to_stall(100, [](int) { return 2048; }, [dir](int) { return 2048 + dir * 120; },
                                      [dir](int) { return (int16_t)(dir * (PERSEUS_STALL_CURRENT - 1)); }));
    Watch near;
    EXPECT_EQ(-1, near.cycles_to_stall(100, [](int) { return 2048; },
                                       [dir](int) { return 2048 + dir * (PERSEUS_STALL_ERROR - 1); },
                                       [dir](int) { return (int16_t)(dir * 480); }));
  }
}

// The threshold is stall_current at full drive and follows the limits the
// chain writes: PWM Limit 450 caps a blocked joint at 483 x 450 / 885 = 245
// units (the issue measured 246), so the threshold is 290 x 245 / 483 = 147;
// a P gain of 150 reaches only 150 / 128 x 200 = 234 of PWM at the tracking
// limit (127 units: threshold 76); a Current Limit under the draw caps it too.
TEST(StallWatch, ThresholdFollowsTheDriveLimits) {
  MotionSettings s;
  motion_default_settings(&s);
  EXPECT_EQ(PERSEUS_STALL_CURRENT, StallWatch::threshold(s));
  MotionSettings pwm = s;
  pwm.drive_pwm_limit = 450;
  EXPECT_EQ(290 * (483 * 450 / 885) / 483, StallWatch::threshold(pwm));
  MotionSettings gain = s;
  gain.drive_p_gain = 150;
  EXPECT_EQ(290 * (483 * (150 * 200 / 128) / 885) / 483, StallWatch::threshold(gain));
  MotionSettings cur = s;
  cur.drive_current_limit = 200;
  EXPECT_EQ(290 * 200 / 483, StallWatch::threshold(cur));
  MotionSettings none = s;
  none.drive_pwm_limit = 0;
  EXPECT_EQ(1, StallWatch::threshold(none));
  // and the watch uses it: 246 units behind a PWM Limit of 450 is a stall
  Watch t;
  t.s = pwm;
  EXPECT_GE(t.cycles_to_stall(100, [](int) { return 2048; }, [](int) { return 2300; }, [](int) { return (int16_t)-246; }), 0);
  Watch fixed;  // with the limits at full drive the same current is not
  EXPECT_EQ(-1, fixed.cycles_to_stall(100, [](int) { return 2048; }, [](int) { return 2300; }, [](int) { return (int16_t)-246; }));
}

// The case on the simulated arm: a servo whose PWM Limit is 450
// draws 246 units when blocked, under the fixed threshold of 290. With the
// settings saying what the chain wrote, the stall check catches it long
// before the tracking limit; told full drive, it does not (the old behaviour).
static RunSummary blocked_with_pwm_limit(uint16_t configured) {
  Rig rig;
  MotionSettings s;
  motion_default_settings(&s);
  s.drive_pwm_limit = configured;
  const char* why = nullptr;
  EXPECT_TRUE(rig.ex.configure(s, &why)) << why;
  rig.plant.pwm_limit = 450;
  start_push(&rig, 30);
  rig.plant.ax[1].blocked = true;
  run_out(&rig, 1000);
  return rig.ex.summary();
}

TEST(MotionStall, PwmLimitBelowTheThresholdIsStillCaught) {
  RunSummary caught = blocked_with_pwm_limit(450);
  EXPECT_EQ(CAUSE_STALL, caught.fail_cause) << Executor::cause_name(caught.fail_cause);
  EXPECT_EQ(1, caught.fail_channel);
  RunSummary told_full = blocked_with_pwm_limit(885);
  EXPECT_EQ(CAUSE_TRACKING, told_full.fail_cause) << Executor::cause_name(told_full.fail_cause);
}
