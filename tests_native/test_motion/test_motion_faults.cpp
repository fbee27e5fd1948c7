// Faults end a run with the right channel and cause and hold the arm; start
// is refused when it cannot work; events, summary and telemetry.
#include <gtest/gtest.h>

#include "motion_rig.h"

static Trajectory g_traj;

// Start a smooth push at waypoint 0 and run `cycles` healthy cycles.
static void start_push(Rig* rig, int cycles, MotionMode mode = MODE_SMOOTH) {
  make_push(&g_traj);
  rig->place_at(g_traj.wp[0]);
  const char* why = 0;
  ASSERT_TRUE(rig->ex.start(g_traj, mode, rig->fb, rig->now_us, &why)) << why;
  for (int k = 0; k < cycles; k++) rig->tick();
  if (cycles > 0) {
    ASSERT_EQ(mode == MODE_SMOOTH ? PHASE_SMOOTH : PHASE_STEP, rig->ex.phase());
  }
}

// Index of the cycle in which the run failed (log size if none).
static size_t failing_cycle(const Rig& rig) {
  for (size_t k = 0; k < rig.log.size(); k++)
    if (rig.log[k].phase_after == PHASE_FAULT) return k;
  return rig.log.size();
}

// After a fault: the phase, the event, the summary, one hold write, then none.
static void expect_fault(Rig* rig, uint8_t cause, uint8_t channel) {
  ASSERT_EQ(PHASE_FAULT, rig->ex.phase()) << "expected " << Executor::cause_name(cause);
  const RunSummary& s = rig->ex.summary();
  EXPECT_EQ(RESULT_FAILED, s.result);
  EXPECT_EQ(cause, s.fail_cause) << Executor::cause_name(s.fail_cause);
  EXPECT_EQ(channel, s.fail_channel);
  std::vector<MotionEvent> f = rig->events_of(EV_FAILED);
  ASSERT_EQ(1u, f.size());
  EXPECT_EQ(cause, f[0].cause);
  EXPECT_EQ(channel, f[0].channel);
  EXPECT_EQ(0u, rig->events_of(EV_FINISHED).size());
  // the failing cycle wrote the hold goals: the last good present positions
  size_t k = failing_cycle(*rig);
  ASSERT_LT(k, rig->log.size());
  const CycleRecord& failing = rig->log[k];
  EXPECT_TRUE(failing.out.write_goals);
  // the cycle before it was still moving
  ASSERT_GT(k, 0u);
  EXPECT_NE(PHASE_FAULT, rig->log[k - 1].phase_after);
  // then nothing more is written, whatever the feedback says
  uint32_t writes = rig->writes;
  for (int n = 0; n < 20; n++) {
    CycleRecord r = rig->tick();
    EXPECT_FALSE(r.out.write_goals);
    EXPECT_EQ(PHASE_FAULT, r.sample.phase);
  }
  EXPECT_EQ(writes, rig->writes);
}

// Run until the run ends, at most max cycles.
static void run_out(Rig* rig, int max) {
  for (int k = 0; k < max && rig->ex.running(); k++) rig->tick();
}

TEST(MotionFault, NoReplyAfterMaxMissed) {
  Rig rig;
  start_push(&rig, 50);
  ChainFeedback before = rig.fb;
  rig.faults.silent[1] = true;
  // max_missed (3) misses are tolerated, the 4th is a fault
  for (int k = 0; k < 4; k++) {
    rig.tick();
    EXPECT_EQ(PHASE_SMOOTH, rig.ex.phase()) << k;
  }
  rig.tick();
  expect_fault(&rig, CAUSE_NO_REPLY, 1);
  EXPECT_EQ(4, rig.ex.summary().fail_detail);
  // R1's hold goal is its last good position (no reply since)
  size_t k = failing_cycle(rig);
  ASSERT_LT(k, rig.log.size());
  EXPECT_EQ(before.present[1], rig.fb.present[1]);   // the chain keeps the last good value
  EXPECT_EQ((uint16_t)before.present[1], rig.log[k].out.goal[1]);
}

TEST(MotionFault, CorruptRepliesAfterMaxMissed) {
  Rig rig;
  start_push(&rig, 30);
  rig.faults.corrupt[3] = true;
  run_out(&rig, 10);
  expect_fault(&rig, CAUSE_CORRUPT_REPLY, 3);
}

TEST(MotionFault, AlertBitIsAHardwareError) {
  Rig rig;
  start_push(&rig, 30);
  rig.faults.error[0] = 0x80;   // e.g. overload latched
  rig.tick();                   // the exchange that carries it
  rig.tick();                   // the cycle that sees it
  expect_fault(&rig, CAUSE_ALERT, 0);
  EXPECT_EQ(0x80, rig.ex.summary().fail_detail);
}

TEST(MotionFault, ResultCodeIsAServoError) {
  Rig rig;
  start_push(&rig, 30);
  rig.faults.error[2] = 0x06;   // data limit error
  run_out(&rig, 5);
  expect_fault(&rig, CAUSE_SERVO_ERROR, 2);
  EXPECT_EQ(6, rig.ex.summary().fail_detail);
}

TEST(MotionFault, BlockedActuatorIsATrackingFault) {
  Rig rig;
  rig.plant.report_current = false;  // the stall check would see it first (MotionStall)
  start_push(&rig, 30);
  rig.plant.ax[1].blocked = true;   // R1 runs at 512 counts/s: 200 counts in ~0.4 s
  uint32_t t_block = rig.now_us;
  run_out(&rig, 200);
  expect_fault(&rig, CAUSE_TRACKING, 1);
  const RunSummary& s = rig.ex.summary();
  EXPECT_GT(s.fail_detail, PERSEUS_TRACKING_LIMIT);
  EXPECT_LE(s.fail_detail, PERSEUS_TRACKING_LIMIT + 12);   // caught the cycle it crossed
  uint32_t took_ms = (rig.log[failing_cycle(rig)].now_us - t_block) / 1000;
  EXPECT_GT(took_ms, 300u);
  EXPECT_LT(took_ms, 500u);
  EXPECT_EQ(1, s.max_tracking_channel);
  EXPECT_GT(s.max_tracking_error, PERSEUS_TRACKING_LIMIT);
}

TEST(MotionFault, TrackingCheckedDuringApproachToo) {
  Rig rig;
  make_push(&g_traj);
  const double pose[4] = {2048, 2048, 2048, 1025};
  rig.place(pose);
  rig.plant.ax[0].blocked = true;
  rig.plant.report_current = false;  // tracking, not the stall check
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  run_out(&rig, 1000);
  expect_fault(&rig, CAUSE_TRACKING, 0);
  EXPECT_EQ(0u, rig.events_of(EV_APPROACHED).size());
}

TEST(MotionFault, NoExchangeAtAllTimesOut) {
  Rig rig;
  start_push(&rig, 30);
  rig.faults.stale = true;   // the chain stopped completing exchanges
  uint32_t t_stale = rig.now_us;
  run_out(&rig, 100);
  expect_fault(&rig, CAUSE_STALE_FEEDBACK, MOTION_CHANNEL_NONE);
  uint32_t took_ms = (rig.log[failing_cycle(rig)].now_us - t_stale) / 1000;
  EXPECT_GE(took_ms, 100u);
  EXPECT_LE(took_ms, 120u);
  EXPECT_GT(rig.ex.summary().stale_cycles, 9u);
}

TEST(MotionFault, SettleTimeOutAtTheEnd) {
  // a servo that stalls 30 counts short of the last waypoint, inside the tracking limit
  Rig rig;
  MotionSettings s;
  motion_default_settings(&s);
  s.settle_timeout_ms = 500;
  ASSERT_TRUE(rig.ex.configure(s));
  start_push(&rig, 190);
  rig.plant.ax[2].blocked = true;
  run_out(&rig, 200);
  expect_fault(&rig, CAUSE_SETTLE_TIMEOUT, 2);
}

TEST(MotionFault, FaultsInStepModeToo) {
  Rig rig;
  start_push(&rig, 5, MODE_STEP);
  rig.faults.silent[3] = true;
  run_out(&rig, 10);
  expect_fault(&rig, CAUSE_NO_REPLY, 3);
}

TEST(MotionFault, NewRunAllowedAfterFaultClears) {
  Rig rig;
  start_push(&rig, 30);
  rig.faults.error[1] = 0x80;
  run_out(&rig, 5);
  ASSERT_EQ(PHASE_FAULT, rig.ex.phase());
  const char* why = 0;
  EXPECT_FALSE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, &why));
  EXPECT_STREQ("R1 reports a hardware alert (reboot it first)", why);
  rig.faults.error[1] = 0;   // rebooted
  rig.tick();
  EXPECT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, &why)) << why;
  EXPECT_EQ(RESULT_RUNNING, rig.ex.summary().result);
  EXPECT_EQ(CAUSE_NONE, rig.ex.summary().fail_cause);
}

TEST(MotionStart, RefusedWithoutValidFeedback) {
  Rig rig;
  make_push(&g_traj);
  const char* why = 0;
  EXPECT_FALSE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, &why));   // never read
  ASSERT_NE(nullptr, why);
  EXPECT_NE(nullptr, strstr(why, "no position read"));
  EXPECT_EQ(PHASE_IDLE, rig.ex.phase());
  rig.faults.silent[2] = true;
  rig.place_at(g_traj.wp[0]);   // R2 never answered
  EXPECT_FALSE(rig.fb.valid);
  EXPECT_FALSE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, &why));
  EXPECT_EQ(PHASE_IDLE, rig.ex.phase());
}

TEST(MotionStart, RefusedWhileRunning) {
  Rig rig;
  start_push(&rig, 10);
  const char* why = 0;
  EXPECT_FALSE(rig.ex.start(g_traj, MODE_STEP, rig.fb, rig.now_us, &why));
  EXPECT_NE(nullptr, strstr(why, "in progress"));
  EXPECT_EQ(PHASE_SMOOTH, rig.ex.phase());
  MotionSettings s;
  motion_default_settings(&s);
  EXPECT_FALSE(rig.ex.configure(s, &why));
  EXPECT_NE(nullptr, strstr(why, "during a run"));
  run_out(&rig, 400);
  EXPECT_EQ(RESULT_FINISHED, rig.ex.summary().result);   // the refused start changed nothing
}

TEST(MotionStart, RefusedBadTrajectoryOrChain) {
  Rig rig;
  make_push(&g_traj);
  rig.place_at(g_traj.wp[0]);
  const char* why = 0;
  Trajectory* t = &g_traj;
  t->count = 1;
  EXPECT_FALSE(rig.ex.start(*t, MODE_SMOOTH, rig.fb, rig.now_us, &why));
  EXPECT_NE(nullptr, strstr(why, "fewer than 2"));
  make_push(t);
  t->wp[0].t_ms = 5;
  EXPECT_FALSE(rig.ex.start(*t, MODE_SMOOTH, rig.fb, rig.now_us, &why));
  EXPECT_NE(nullptr, strstr(why, "t = 0"));
  // the whole file is the caller's to check, before it posts the run
  make_push(t);
  EXPECT_EQ(nullptr, Executor::trajectory_problem(*t));
  t->wp[4].t_ms = t->wp[3].t_ms;
  EXPECT_NE(nullptr, strstr(Executor::trajectory_problem(*t), "times do not increase"));
  make_push(t);
  t->wp[2].goal[1] = 4096;
  EXPECT_NE(nullptr, strstr(Executor::trajectory_problem(*t), "4095"));
  EXPECT_NE(nullptr, strstr(Executor::trajectory_problem(*t = Trajectory()), "fewer than 2"));
  make_push(t);
  EXPECT_FALSE(rig.ex.start(*t, (MotionMode)7, rig.fb, rig.now_us, &why));
  EXPECT_NE(nullptr, strstr(why, "mode"));
  rig.faults.silent[0] = true;
  for (int k = 0; k < 4; k++) rig.exchange();
  EXPECT_FALSE(rig.ex.start(*t, MODE_SMOOTH, rig.fb, rig.now_us, &why));
  EXPECT_STREQ("R0 does not reply", why);
  EXPECT_EQ(PHASE_IDLE, rig.ex.phase());
}

// Issue 23 §3: the first cycle of a 1024-waypoint run re-validated the whole
// file inside the control interrupt (37 604 instructions, over a 1 ms
// period). start() checks only the shape; the scan is trajectory_problem's,
// in the caller's context: a fault deep in the file is not start()'s to see.
TEST(MotionStart, StartDoesNotScanTheWholeFile) {
  Rig rig;
  const double from[3] = {0, 0, 0};
  const double to[3] = {10, 10, 10};
  make_linear(&g_traj, PERSEUS_MAX_WAYPOINTS, 102300, from, to, 1025);
  rig.place_at(g_traj.wp[0]);
  g_traj.wp[900].goal[2] = 4096;  // only a scan sees it
  ASSERT_NE(nullptr, Executor::trajectory_problem(g_traj));
  const char* why = nullptr;
  EXPECT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, &why)) << why;
}

TEST(MotionEvents, SmoothRunEventsInOrder) {
  Rig rig;
  start_push(&rig, 0);
  run_out(&rig, 400);
  ASSERT_GE(rig.events.size(), 4u);
  EXPECT_EQ(EV_STARTED, rig.events[0].type);
  EXPECT_EQ(MODE_SMOOTH, rig.events[0].detail);
  EXPECT_EQ(EV_APPROACHED, rig.events[1].type);
  EXPECT_EQ(EV_FINISHED, rig.events.back().type);
  EXPECT_EQ(10, rig.events.back().waypoint);
  // waypoints passed in time: every index once, in order, at its time
  int passed = 0;
  uint32_t last_t = 0;
  for (size_t k = 2; k + 1 < rig.events.size(); k++) {
    const MotionEvent& e = rig.events[k];
    ASSERT_EQ(EV_WAYPOINT, e.type);
    passed += e.detail;
    EXPECT_EQ(passed - 1, e.waypoint);
    EXPECT_GE(e.t_ms, g_traj.wp[e.waypoint].t_ms);
    EXPECT_LE(e.t_ms, g_traj.wp[e.waypoint].t_ms + 10);
    EXPECT_GE(e.t_ms, last_t);
    last_t = e.t_ms;
  }
  EXPECT_EQ(11, passed);
  EXPECT_EQ((int32_t)rig.ex.summary().actual_ms, rig.events.back().detail);
}

// mutant motion_executor.cpp#u2535 (time and channel swapped in the emit)
TEST(MotionEvents, StartedEventIsStampedAtTheFirstCycleWithNoChannel) {
  Rig rig;
  start_push(&rig, 0, MODE_STEP);
  rig.tick();
  ASSERT_EQ(2u, rig.events.size());
  EXPECT_EQ(EV_APPROACHED, rig.events[1].type) << "placed at waypoint 0: no approach";
  const MotionEvent& e = rig.events[0];
  EXPECT_EQ(EV_STARTED, e.type);
  EXPECT_EQ(0u, e.t_ms) << "the first cycle runs when the run starts";
  EXPECT_EQ(MOTION_CHANNEL_NONE, e.channel);
  EXPECT_EQ(CAUSE_NONE, e.cause);
  EXPECT_EQ(0, e.waypoint);
  EXPECT_EQ(MODE_STEP, e.detail);
}

TEST(MotionEvents, SummaryOfAFinishedRun) {
  Rig rig;
  start_push(&rig, 0);
  run_out(&rig, 400);
  const RunSummary& s = rig.ex.summary();
  EXPECT_EQ(RESULT_FINISHED, s.result);
  EXPECT_EQ(MODE_SMOOTH, s.mode);
  EXPECT_EQ(11, s.waypoints);
  EXPECT_EQ(11, s.waypoints_passed);
  EXPECT_EQ(2000u, s.planned_ms);
  EXPECT_EQ(MOTION_CHANNEL_NONE, s.fail_channel);
  EXPECT_EQ(CAUSE_NONE, s.fail_cause);
  EXPECT_EQ(1, s.max_tracking_channel);   // R1 moves fastest: it lags most
  EXPECT_EQ(rig.log.size(), s.cycles);
  EXPECT_EQ(0u, s.late_cycles);
  EXPECT_EQ(10000u, s.max_gap_us);
  EXPECT_EQ(0u, s.stale_cycles);
  EXPECT_EQ(0u, s.events_dropped);
  EXPECT_GE(s.run_ms, s.actual_ms);
}

TEST(MotionEvents, QueueKeepsOldestAndCountsOverflow) {
  Rig rig;
  const double from[3] = {0, 0, 0};
  const double to[3] = {20, 20, 20};
  make_linear(&g_traj, 41, 400, from, to, 1025);   // a waypoint every cycle
  rig.place_at(g_traj.wp[0]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  MotionOutput out;
  for (int k = 0; k < 100 && (k == 0 || rig.ex.running()); k++) {   // nobody polls
    rig.ex.cycle(rig.now_us, rig.fb, &out, nullptr);
    for (int i = 0; i < 4; i++) rig.plant.ax[i].target = out.goal[i];
    rig.ex.goals_written();  // the goals went on the bus
    rig.plant.advance(10000);
    rig.exchange();
    rig.now_us += 10000;
  }
  ASSERT_EQ(RESULT_FINISHED, rig.ex.summary().result);
  MotionEvent e;
  ASSERT_TRUE(rig.ex.poll_event(&e));
  EXPECT_EQ(EV_STARTED, e.type);   // the oldest is kept
  int n = 1;
  while (rig.ex.poll_event(&e)) n++;
  EXPECT_EQ(MOTION_EVENT_QUEUE, n);
  EXPECT_EQ(EV_WAYPOINT, e.type);  // the newest (finished) was dropped
  uint32_t dropped = rig.ex.summary().events_dropped;
  EXPECT_GT(dropped, 20u);
  // the next run counts its own losses only
  rig.place_at(g_traj.wp[40]);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  EXPECT_EQ(0u, rig.ex.summary().events_dropped);
}

TEST(MotionTelemetry, SampleEveryCycle) {
  Rig rig;
  make_push(&g_traj);
  const double pose[4] = {2048, 2048, 2048, 1025};
  rig.place(pose);
  TelemetrySample idle = rig.tick().sample;   // idle: filled too
  EXPECT_EQ(PHASE_IDLE, idle.phase);
  EXPECT_EQ(0x0F, idle.health);
  EXPECT_FALSE(rig.log.back().out.write_goals);
  ASSERT_TRUE(rig.ex.start(g_traj, MODE_SMOOTH, rig.fb, rig.now_us, nullptr));
  for (int k = 0; k < 30; k++) {
    ChainFeedback fb = rig.fb;
    CycleRecord r = rig.tick();
    EXPECT_EQ((uint32_t)k, r.sample.cycle);
    EXPECT_EQ(PHASE_APPROACH, r.sample.phase);
    EXPECT_EQ((uint32_t)(k * 10), r.sample.t_ms);
    for (int i = 0; i < 4; i++) {
      EXPECT_EQ(r.out.goal[i], r.sample.goal[i]);
      EXPECT_EQ(fb.present[i], r.sample.present[i]);
    }
  }
  rig.faults.silent[2] = true;   // one missed reply: its health bit clears
  rig.tick();
  TelemetrySample s = rig.tick().sample;
  EXPECT_EQ(0x0B, s.health);
  rig.faults.silent[2] = false;
  rig.tick();
  EXPECT_EQ(0x0F, rig.tick().sample.health);
}

TEST(MotionIdle, NoWritesBeforeAnyRun) {
  Rig rig;
  const double pose[4] = {2048, 2048, 2048, 1};
  rig.place(pose);
  for (int k = 0; k < 10; k++) EXPECT_FALSE(rig.tick().out.write_goals);
  EXPECT_EQ(0u, rig.writes);
  EXPECT_TRUE(rig.events.empty());
}
