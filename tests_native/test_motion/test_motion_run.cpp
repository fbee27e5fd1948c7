// Whole runs against the simulated arm: smooth and step motion, the
// approach, stop, late cycles, the gripper's schedule.
#include <gtest/gtest.h>
#include <math.h>
#include <algorithm>

#include "motion_rig.h"

static Trajectory g_traj;   // 12 KB: not on the stack

// Trajectory time (ms) of a cycle, from the telemetry of the smooth phase.
static bool in_smooth(const CycleRecord& r) { return r.sample.phase == PHASE_SMOOTH; }

TEST(MotionSmooth, PushNeverRestsBetweenFirstAndLastWaypoint) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  const char* why = 0;
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, &why)) << why;
  rig.run(400);
  ASSERT_EQ(PHASE_HOLD, rig.ex.phase());
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result);

  // the mean speed of each joint over the maneuver (counts/s)
  double mean[3];
  for (int j = 0; j < 3; j++)
    mean[j] = fabs((double)g_traj.wp[10].goal[j] - g_traj.wp[0].goal[j]) / 2.0;
  int checked = 0;
  double min_ratio = 1e9;
  for (const CycleRecord& r : rig.log) {
    if (!in_smooth(r)) continue;
    uint32_t t = r.sample.t_ms;
    // PCHIP starts and ends at rest (zero end tangents), so for the first 20 ms
    // the curve moves less than half a count and the rounded goal stays put;
    // from there to the mirror instant before the end every joint moves
    if (t < 30 || t > 1970) continue;
    for (int j = 0; j < 3; j++) {
      double ratio = fabs(r.vel[j]) / mean[j];
      EXPECT_GT(fabs(r.vel[j]), 0.01 * mean[j]) << "joint " << j << " at rest at t=" << t;
      if (t < 60 || t > 1940) continue;
      if (ratio < min_ratio) min_ratio = ratio;
      EXPECT_GT(fabs(r.vel[j]), 0.15 * mean[j]) << "joint " << j << " nearly at rest at t=" << t;
      // and at the interior waypoints the speed is the cruise speed, not a dip
      if (t >= 200 && t <= 1800 && t % 200 < 10) {
        EXPECT_GT(fabs(r.vel[j]), 0.8 * mean[j]) << "joint " << j << " slows at waypoint, t=" << t;
      }
    }
    checked++;
  }
  EXPECT_GT(checked, 180);
  EXPECT_GT(min_ratio, 0.15);
  printf("smooth push: slowest joint between 60 ms and 1940 ms at %.0f %% of its mean speed\n", min_ratio * 100);

  // ends within 10 counts of the last waypoint, on time
  for (int i = 0; i < 4; i++) EXPECT_NEAR(g_traj.wp[10].goal[i], rig.plant.ax[i].pos, 10.0);
  const RunSummary& s = rig.ex.summary();
  EXPECT_EQ(2000u, s.planned_ms);
  EXPECT_GE(s.actual_ms, 2000u);
  EXPECT_LE(s.actual_ms, 2000u + 100u);   // plus the settle of a lagging servo
  EXPECT_EQ(11, s.waypoints_passed);
  EXPECT_EQ(0u, s.approach_ms);            // started at waypoint 0: no approach
  EXPECT_EQ(0u, s.late_cycles);
  EXPECT_LT(s.max_tracking_error, PERSEUS_TRACKING_LIMIT);
  EXPECT_GT(s.max_tracking_error, 0);
  for (int i = 0; i < 4; i++) EXPECT_LE(s.final_error[i], PERSEUS_STEP_TOLERANCE);
}

TEST(MotionSmooth, GoalsAreTheInterpolationAtClockTime) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  rig.run(400);
  TrajCursor c;
  traj_cursor_reset(&c);
  int n = 0;
  uint32_t t0 = 0;
  bool have_t0 = false;
  for (const CycleRecord& r : rig.log) {
    if (r.sample.phase != PHASE_SMOOTH || !r.out.write_goals) continue;
    if (!have_t0) {
      t0 = r.now_us;
      have_t0 = true;
    }
    uint16_t want[4];
    uint32_t t = r.now_us - t0;
    if (t > 2000000) break;
    traj_sample(g_traj, &c, t, want);
    for (int i = 0; i < 4; i++) EXPECT_EQ(want[i], r.out.goal[i]) << "t_us=" << t;
    n++;
  }
  EXPECT_GE(n, 200);
}

TEST(MotionSmooth, GripperFollowsItsSchedule) {
  Rig rig;
  make_push(&g_traj);
  // closed on the rail until 400 ms, then opening to 1 by 1200 ms (1280 counts/s)
  for (int k = 0; k < 11; k++) {
    uint32_t t = g_traj.wp[k].t_ms;
    g_traj.wp[k].goal[3] = t <= 400 ? 1025 : (t >= 1200 ? 1 : (uint16_t)(1025 - (t - 400) * 1024 / 800));
  }
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  rig.run(400);
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  int seen = 0;
  for (const CycleRecord& r : rig.log) {
    if (r.sample.phase != PHASE_SMOOTH) continue;
    uint32_t t = r.sample.t_ms;
    if (t % 200 == 0 && t <= 2000) {   // at a waypoint's time the goal is the waypoint
      EXPECT_EQ(g_traj.wp[t / 200].goal[3], r.out.goal[3]) << "t=" << t;
      seen++;
    }
    if (t <= 400) {
      EXPECT_EQ(1025, r.out.goal[3]);   // holds exactly while closed
    }
  }
  EXPECT_GE(seen, 10);
  EXPECT_NEAR(1.0, rig.plant.ax[3].pos, 10.0);
}

TEST(MotionStep, StopsAtEveryWaypoint) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, nullptr));
  rig.run(2000);
  ASSERT_EQ(PHASE_HOLD, rig.ex.phase());
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  std::vector<MotionEvent> wp = rig.events_of(EV_WAYPOINT);
  ASSERT_EQ(11u, wp.size());
  for (uint16_t k = 0; k < 11; k++) EXPECT_EQ(k, wp[k].waypoint);

  // every goal sent is a waypoint, in order: no interpolation
  uint16_t k = 0;
  for (const CycleRecord& r : rig.log) {
    if (r.sample.phase != PHASE_STEP) continue;
    while (k < 10 && memcmp(r.out.goal, g_traj.wp[k].goal, sizeof(r.out.goal)) != 0) k++;
    EXPECT_EQ(0, memcmp(r.out.goal, g_traj.wp[k].goal, sizeof(r.out.goal)));
  }
  // R1 (the biggest mover) spins up and down between every pair of waypoints:
  // its speed falls to a small fraction of its peak at each arrival
  double peak = 0;
  for (const CycleRecord& r : rig.log) peak = fmax(peak, fabs(r.vel[1]));
  int dips = 0;
  bool high = false;
  for (const CycleRecord& r : rig.log) {
    if (r.sample.phase != PHASE_STEP) continue;
    double v = fabs(r.vel[1]);
    if (v > 0.5 * peak) high = true;
    if (high && v < 0.15 * peak) {
      dips++;
      high = false;
    }
  }
  EXPECT_EQ(10, dips);
  // the smooth run of the same file has no such dip (see the smooth test);
  // the arm still ends at the last waypoint
  for (int i = 0; i < 4; i++) EXPECT_NEAR(g_traj.wp[10].goal[i], rig.plant.ax[i].pos, 10.0);
}

// Waypoints closer together than the step tolerance, on a bus that is busy
// every other cycle (a loaded host): each waypoint's goal must still go on the
// bus, in order, before the next is commanded (the full loop saw one skipped).
TEST(MotionStep, EveryWaypointIsWrittenEvenWhenTheBusSkipsCycles) {
  Rig rig;
  memset(&g_traj, 0, sizeof(g_traj));
  g_traj.count = 6;
  for (int i = 0; i < PERSEUS_CHANNELS; i++) g_traj.ids[i] = (uint8_t)(i + 1);
  const uint16_t r0[6] = {2048, 2053, 2058, 2300, 2305, 2048};   // 5-count neighbours
  for (int k = 0; k < 6; k++) {
    g_traj.wp[k].t_ms = (uint32_t)(k * 200);
    g_traj.wp[k].goal[0] = r0[k];
    g_traj.wp[k].goal[1] = 2048;
    g_traj.wp[k].goal[2] = 2048;
    g_traj.wp[k].goal[3] = 1025;
  }
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, nullptr));
  std::vector<uint16_t> written;   // R0 goals the bus took in the step phase, repeats folded
  for (int n = 0; n < 3000 && rig.ex.running(); n++) {
    rig.busy = (n % 2) == 1;
    CycleRecord r = rig.tick();
    if (r.sample.phase == PHASE_STEP && r.out.write_goals && !rig.busy &&
        (written.empty() || written.back() != r.out.goal[0]))
      written.push_back(r.out.goal[0]);
  }
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  EXPECT_EQ(6u, rig.events_of(EV_WAYPOINT).size());
  std::vector<uint16_t> want(r0, r0 + 6);
  EXPECT_EQ(want, written) << "a waypoint was counted as reached without its goal on the bus";
}

TEST(MotionStep, TimesOutOnBlockedActuatorNamingIt) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  rig.plant.ax[2].blocked = true;   // R2 jammed: the original hung here forever
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, nullptr));
  uint32_t t_start = rig.now_us;
  rig.run(1000);
  ASSERT_EQ(PHASE_FAULT, rig.ex.phase());
  const RunSummary& s = rig.ex.summary();
  EXPECT_EQ(RESULT_FAILED, s.result);
  EXPECT_EQ(CAUSE_STEP_TIMEOUT, s.fail_cause);
  EXPECT_EQ(2, s.fail_channel);
  EXPECT_NEAR(2560 - 2509, s.fail_detail, 2);   // how far R2 was from waypoint 1
  std::vector<MotionEvent> f = rig.events_of(EV_FAILED);
  ASSERT_EQ(1u, f.size());
  EXPECT_EQ(2, f[0].channel);
  EXPECT_EQ(CAUSE_STEP_TIMEOUT, f[0].cause);
  EXPECT_EQ(1, f[0].waypoint);
  // after the step time-out, not before and not much after
  uint32_t took_ms = (rig.log.back().now_us - t_start) / 1000;
  EXPECT_GE(took_ms, (uint32_t)PERSEUS_STEP_TIMEOUT_MS);
  EXPECT_LE(took_ms, (uint32_t)PERSEUS_STEP_TIMEOUT_MS + 30);
}

TEST(MotionStep, TimeOutIsPerWaypoint) {
  // a slow arm that takes 2 s per waypoint still finishes with a 3 s time-out
  Rig rig;
  const double from[3] = {0, 0, 0};
  const double to[3] = {30, 30, 30};
  make_linear(&g_traj, 4, 1500, from, to, 1025);
  rig.plant.vmax_cps = 60;   // 114 counts per step at 60 counts/s: about 2 s each
  rig.plant.report_current = false;  // slowed by its own profile: little current
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, nullptr));
  rig.run(2000);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result) << Executor::cause_name(rig.ex.summary().fail_cause) << " ch "
                                                      << int(rig.ex.summary().fail_channel) << " detail "
                                                      << rig.ex.summary().fail_detail;
  EXPECT_GT(rig.ex.summary().actual_ms, 5000u);   // longer than one time-out in total
}

TEST(MotionApproach, FromArbitraryPoseThenTrajectory) {
  Rig rig;
  make_push(&g_traj);
  const double pose[4] = {2048, 2048, 2048, 500};
  rig.place(pose);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  EXPECT_EQ(PHASE_APPROACH, rig.ex.phase());
  rig.run(1200);
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  const RunSummary& s = rig.ex.summary();
  // R1 moves furthest (1024 counts) at a peak of 400 counts/s: 1.5 * 1024 / 400 s
  EXPECT_EQ(3840u, s.approach_ms);

  double peak[4] = {0, 0, 0, 0};
  const CycleRecord* prev = nullptr;
  uint32_t last_approach_us = 0, first_smooth_us = 0;
  for (const CycleRecord& r : rig.log) {
    if (r.sample.phase == PHASE_APPROACH) {
      last_approach_us = r.now_us;
      // all channels arrive together: the same fraction of the way done
      double f1 = (2048.0 - r.out.goal[1]) / 1024.0;
      double f0 = (r.out.goal[0] - 2048.0) / 512.0;
      double f3 = (r.out.goal[3] - 500.0) / 525.0;
      EXPECT_NEAR(f1, f0, 0.004);
      EXPECT_NEAR(f1, f3, 0.004);
      if (prev && prev->sample.phase == PHASE_APPROACH) {
        for (int i = 0; i < 4; i++)
          peak[i] = fmax(peak[i], fabs((double)r.out.goal[i] - prev->out.goal[i]) / 0.01);
      }
    }
    if (r.sample.phase == PHASE_SMOOTH && first_smooth_us == 0) first_smooth_us = r.now_us;
    prev = &r;
  }
  EXPECT_NEAR(400, peak[1], 12);       // the furthest channel peaks at the approach speed
  EXPECT_LT(peak[0], peak[1]);
  // smooth start and end: the first and last steps of the goal are tiny
  const CycleRecord* first = nullptr;
  for (const CycleRecord& r : rig.log) {
    if (r.sample.phase == PHASE_APPROACH) {
      first = &r;
      break;
    }
  }
  ASSERT_NE(nullptr, first);
  EXPECT_LE(abs((int)first->out.goal[1] - 2048), 1);
  // the trajectory's t = 0 is the approach's end: it then takes its planned time
  EXPECT_GT(first_smooth_us, last_approach_us);
  EXPECT_GE(s.actual_ms, 2000u);
  EXPECT_LE(s.actual_ms, 2100u);
  std::vector<MotionEvent> a = rig.events_of(EV_APPROACHED);
  ASSERT_EQ(1u, a.size());
  EXPECT_EQ(3840, a[0].detail);
  EXPECT_GE(a[0].t_ms, 3840u);
  EXPECT_LE(a[0].t_ms, 3840u + 200u);
}

TEST(MotionApproach, SkippedWithinTolerance) {
  Rig rig;
  make_push(&g_traj);
  double pose[4];
  for (int i = 0; i < 4; i++) pose[i] = g_traj.wp[0].goal[i] + (i % 2 ? -7 : 7);
  rig.place(pose);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  rig.tick();
  EXPECT_EQ(PHASE_SMOOTH, rig.ex.phase());   // straight into the trajectory
  std::vector<MotionEvent> a = rig.events_of(EV_APPROACHED);
  ASSERT_EQ(1u, a.size());
  EXPECT_EQ(0, a[0].detail);
  EXPECT_EQ(0u, rig.ex.summary().approach_ms);
}

TEST(MotionApproach, SmallMoveIsStillGentle) {
  Rig rig;
  make_push(&g_traj);
  double pose[4];
  for (int i = 0; i < 4; i++) pose[i] = g_traj.wp[0].goal[i];
  pose[2] += 30;   // beyond tolerance, by little
  rig.place(pose);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  // 30 counts at 400 c/s would be 112 ms, but 6 D / T^2 <= 5000 c/s^2 needs 190 ms
  EXPECT_EQ(190u, rig.ex.summary().approach_ms);
  rig.run(400);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result);
}

TEST(MotionStop, HoldsWithinOneCycle) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 100; k++) rig.tick();   // 1 s in: moving at speed
  ASSERT_EQ(PHASE_SMOOTH, rig.ex.phase());
  rig.ex.stop(rig.now_us);
  ChainFeedback at_stop = rig.fb;
  CycleRecord r = rig.tick();
  EXPECT_EQ(PHASE_HOLD, r.phase_after);
  ASSERT_TRUE(r.out.write_goals);
  for (int i = 0; i < 4; i++) EXPECT_EQ(at_stop.present[i], r.out.goal[i]);   // where the arm is
  std::vector<MotionEvent> st = rig.events_of(EV_STOPPED);
  ASSERT_EQ(1u, st.size());
  EXPECT_EQ(RESULT_STOPPED, rig.ex.summary().result);
  EXPECT_NEAR(1000, (double)rig.ex.summary().actual_ms, 20);
  EXPECT_EQ(0u, rig.events_of(EV_FINISHED).size());
  // then no more goal writes: the servos keep the hold goal, the chain only reads
  uint32_t writes = rig.writes;
  for (int k = 0; k < 50; k++) {
    CycleRecord h = rig.tick();
    EXPECT_FALSE(h.out.write_goals);
    EXPECT_EQ(PHASE_HOLD, h.sample.phase);
  }
  EXPECT_EQ(writes, rig.writes);
  // the arm came to rest near where it was when stopped
  for (int i = 0; i < 3; i++) EXPECT_NEAR(at_stop.present[i], rig.plant.ax[i].pos, 15.0);
  // stop when not running does nothing
  rig.ex.stop(rig.now_us);
  rig.tick();
  EXPECT_EQ(1u, rig.events_of(EV_STOPPED).size());
}

TEST(MotionStop, StopDuringApproachAndStepMode) {
  for (int mode = 0; mode < 2; mode++) {
    Rig rig;
    make_push(&g_traj);
    const double pose[4] = {2048, 2048, 2048, 1025};
    rig.place(pose);
    ASSERT_TRUE(rig.ex.start(g_traj, mode == 0 ? MODE_SMOOTH : MODE_STEP, rig.fb, rig.now_us, nullptr));
    for (int k = 0; k < 20; k++) rig.tick();
    ASSERT_EQ(PHASE_APPROACH, rig.ex.phase());
    rig.ex.stop(rig.now_us);
    CycleRecord r = rig.tick();
    EXPECT_EQ(PHASE_HOLD, r.phase_after);
    EXPECT_TRUE(r.out.write_goals);
    EXPECT_EQ(0u, rig.ex.summary().actual_ms);   // never reached t = 0
  }
}

TEST(MotionTiming, LateCyclesCatchUpInTrajectoryTime) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  rig.tick();
  uint32_t t0 = rig.log.back().now_us;   // trajectory t = 0 (no approach)
  for (int k = 0; k < 60; k++) rig.tick();
  rig.tick(50000);                        // the loop was held up: 5 periods in one
  for (int k = 0; k < 20; k++) rig.tick();
  rig.tick(140000);                       // and once across a waypoint, near the limit
  CycleRecord after = rig.tick();
  rig.run(400);
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  const RunSummary& s = rig.ex.summary();
  EXPECT_EQ(2u, s.late_cycles);
  EXPECT_EQ(140000u, s.max_gap_us);
  // the goal after the gap is the trajectory at the clock's time, not one period on
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t want[4];
  traj_sample(g_traj, &c, after.now_us - t0, want);
  for (int i = 0; i < 4; i++) EXPECT_EQ(want[i], after.out.goal[i]);
  // so the maneuver is not stretched by the 170 ms lost
  EXPECT_LE(s.actual_ms, 2100u);
  EXPECT_EQ(11, s.waypoints_passed);
  EXPECT_LT(s.max_tracking_error, PERSEUS_TRACKING_LIMIT);
}

TEST(MotionTiming, GapBeyondLateLimitEndsTheRun) {
  // past the servos' bus watchdog they may have stopped, and the catch-up
  // would be one big jump: a fault, not a jump
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 50; k++) rig.tick();
  rig.tick(300000);
  CycleRecord r = rig.tick();
  EXPECT_EQ(PHASE_FAULT, r.phase_after);
  EXPECT_TRUE(r.out.write_goals);
  EXPECT_EQ(CAUSE_LATE_CYCLE, rig.ex.summary().fail_cause);
  EXPECT_EQ(300, rig.ex.summary().fail_detail);
  EXPECT_EQ(MOTION_CHANNEL_NONE, rig.ex.summary().fail_channel);
}

TEST(MotionTiming, BlockedServoStillCaughtAfterALateCycle) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 50; k++) rig.tick();
  rig.plant.ax[1].blocked = true;
  rig.plant.report_current = false;  // tracking, not the stall check
  rig.tick(120000);
  for (int k = 0; k < 100 && rig.ex.running(); k++) rig.tick();
  EXPECT_EQ(PHASE_FAULT, rig.ex.phase());
  EXPECT_EQ(CAUSE_TRACKING, rig.ex.summary().fail_cause);
  EXPECT_EQ(1, rig.ex.summary().fail_channel);
}

TEST(MotionTiming, WaypointCountingIsBoundedPerCycle) {
  // 1001 waypoints 2 ms apart; a 140 ms gap passes 70 of them: at most
  // MOTION_WAYPOINTS_PER_CYCLE are counted a cycle, the rest follow
  Rig rig;
  const double from[3] = {0, 0, 0};
  const double to[3] = {10, 10, 10};
  make_linear(&g_traj, 1001, 2000, from, to, 1025);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 10; k++) rig.tick();
  rig.tick(140000);
  size_t before = rig.events.size();
  rig.tick();
  ASSERT_GT(rig.events.size(), before);
  EXPECT_EQ(EV_WAYPOINT, rig.events.back().type);
  EXPECT_EQ(MOTION_WAYPOINTS_PER_CYCLE, rig.events.back().detail);
  rig.run(600);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  EXPECT_EQ(1001, rig.ex.summary().waypoints_passed);
}

// R1 from -90 to +90 deg in 1.2 s: cruise 1707 counts/s, and 4/3 of that
// (2276, under the 2389 limit) in the end segments, where PCHIP's zero end
// tangent makes it catch up.
static void make_fast(Trajectory* t) {
  const double from[3] = {0, -90, 0};
  const double to[3] = {0, 90, 0};
  make_linear(t, 11, 1200, from, to, 1025);
}

TEST(MotionTracking, ErrorMeasuredAgainstTheGoalOfLagCyclesAgo) {
  // the servo trails a moving goal; the further back the reference goal,
  // the smaller the measured error: by about speed x period per cycle
  uint16_t err[3] = {0, 0, 0};
  for (uint8_t lag = 1; lag <= 2; lag++) {
    Rig rig;
    MotionSettings s;
    motion_default_settings(&s);
    s.tracking_lag_cycles = lag;
    ASSERT_TRUE(rig.ex.configure(s));
    make_fast(&g_traj);
    rig.place_at(g_traj.wp[0]);
    ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
    rig.run(300);
    ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
    EXPECT_EQ(1, rig.ex.summary().max_tracking_channel);
    err[lag] = rig.ex.summary().max_tracking_error;
  }
  // one cycle of lag is speed x 10 ms: 17 counts at cruise, 23 at the peak
  EXPECT_GE(err[1] - err[2], 15) << err[1] << " vs " << err[2];
  EXPECT_LE(err[1] - err[2], 25) << err[1] << " vs " << err[2];
  // a limit between the two: the default lag (2) passes, lag 1 would trip
  Rig rig;
  MotionSettings s;
  motion_default_settings(&s);
  s.tracking_limit = (uint16_t)((err[1] + err[2]) / 2);
  ASSERT_TRUE(rig.ex.configure(s));
  make_fast(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  rig.run(300);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result);
}

TEST(MotionTracking, CatchUpAfterLateCycleIsNotATrackingFault) {
  // a 140 ms gap at 1707 counts/s jumps R1's goal by ~240 counts, beyond the
  // tracking limit: the servo gets as long as the gap to catch up
  Rig rig;
  make_fast(&g_traj);
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 40; k++) rig.tick();
  rig.tick(140000);
  rig.run(300);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result) << Executor::cause_name(rig.ex.summary().fail_cause);
  EXPECT_EQ(1u, rig.ex.summary().late_cycles);
  EXPECT_LE(rig.ex.summary().actual_ms, 1300u);
}

// A smooth run is finished only once the last waypoint's goal itself has gone
// on the bus. The last segment moves R1 by one count, so the arm is within the
// step tolerance of the end before the end's goal is written; the bus is busy
// from that segment's start until some cycles after the trajectory's end (a
// loaded host), at every control rate the firmware runs. The full loop saw
// `finished` with the goal one count off (2047 written, 2048 in the file).
TEST(MotionSmooth, FinishedOnlyWithTheLastWaypointsGoalOnTheBus) {
  const uint32_t periods_us[] = {1000, 2000, 5000, 10000, 20000, 50000};
  for (uint32_t period : periods_us) {
    for (uint32_t busy_after_end = 0; busy_after_end <= 4; busy_after_end++) {
      Rig rig;
      rig.period_us = period;
      const uint32_t last_ms = 1200 + 2 * period / 1000;   // the one-count segment: two cycles
      memset(&g_traj, 0, sizeof(g_traj));
      g_traj.count = 4;
      for (int i = 0; i < PERSEUS_CHANNELS; i++) g_traj.ids[i] = (uint8_t)(i + 1);
      const uint32_t t_ms[4] = {0, 1000, 1200, last_ms};
      const uint16_t r1[4] = {1800, 2047, 2047, 2048};
      for (int k = 0; k < 4; k++) {
        g_traj.wp[k].t_ms = t_ms[k];
        g_traj.wp[k].goal[0] = 2048;
        g_traj.wp[k].goal[1] = r1[k];
        g_traj.wp[k].goal[2] = 2048;
        g_traj.wp[k].goal[3] = 1025;
      }
      rig.place_at(g_traj.wp[0]);
      ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
      uint16_t on_bus[PERSEUS_CHANNELS] = {0, 0, 0, 0};
      bool in_smooth = false, finished_checked = false;
      uint32_t smooth_since = 0;
      for (int n = 0; n < 20000 && rig.ex.running(); n++) {
        uint32_t t = in_smooth ? rig.now_us - smooth_since : 0;
        rig.busy = in_smooth && t >= 1200000u && t < last_ms * 1000u + busy_after_end * period + 1;
        size_t before = rig.events.size();
        CycleRecord r = rig.tick();
        if (!in_smooth && r.phase_after == PHASE_SMOOTH) {
          in_smooth = true;
          smooth_since = r.now_us;
        }
        if (r.out.write_goals && !rig.busy) memcpy(on_bus, r.out.goal, sizeof on_bus);
        for (size_t k = before; k < rig.events.size(); k++) {
          if (rig.events[k].type != EV_FINISHED) continue;
          finished_checked = true;
          for (int i = 0; i < PERSEUS_CHANNELS; i++)
            EXPECT_EQ(g_traj.wp[3].goal[i], on_bus[i])
                << "finished with channel " << i << " of the last waypoint not on the bus; period "
                << period << " us, busy until " << busy_after_end << " cycles after the end";
        }
      }
      ASSERT_TRUE(finished_checked) << "period " << period << " busy " << busy_after_end;
      EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result);
    }
  }
}

// A step run that times out says how many waypoints it reached before the
// one it stopped at (waypoint 0 here: R2 is jammed on the way to 1).
TEST(MotionStep, ATimedOutRunCountsTheWaypointsReached) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  rig.plant.ax[2].blocked = true;
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, nullptr));
  rig.run(1000);
  ASSERT_EQ(RESULT_FAILED, rig.ex.summary().result);
  ASSERT_EQ(CAUSE_STEP_TIMEOUT, rig.ex.summary().fail_cause);
  ASSERT_EQ(1u, rig.events_of(EV_WAYPOINT).size());
  EXPECT_EQ(1, rig.ex.summary().waypoints_passed);
}

// A late cycle past the end of a smooth run leaves more waypoints to count
// than a cycle counts: the run finishes only once every one is counted,
// each with its event, even though the arm is there at once.
TEST(MotionTiming, ARunPastItsEndInOneGapFinishesAfterCountingEveryWaypoint) {
  Rig rig;
  memset(&g_traj, 0, sizeof(g_traj));
  g_traj.count = 101;   // 200 ms of standing still, a waypoint every 2 ms
  for (int i = 0; i < PERSEUS_CHANNELS; i++) g_traj.ids[i] = (uint8_t)(i + 1);
  for (int k = 0; k < 101; k++) {
    g_traj.wp[k].t_ms = (uint32_t)(2 * k);
    for (int i = 0; i < 3; i++) g_traj.wp[k].goal[i] = 2048;
    g_traj.wp[k].goal[3] = 1025;
  }
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 10; k++) rig.tick();
  rig.tick(140000);   // from about 90 ms to past the 200 ms end
  rig.run(100);
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  uint32_t counted = 0;
  bool finished = false, counted_after = false;
  for (const MotionEvent& e : rig.events) {
    if (e.type == EV_WAYPOINT) {
      counted += (uint32_t)e.detail;
      counted_after = counted_after || finished;
    }
    if (e.type == EV_FINISHED) {
      finished = true;
      EXPECT_EQ(101u, counted) << "finished with waypoints not yet counted";
    }
  }
  EXPECT_TRUE(finished);
  EXPECT_FALSE(counted_after);
  EXPECT_EQ(101, rig.ex.summary().waypoints_passed);
}
