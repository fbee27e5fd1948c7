// Edges: runs that cannot start, a run after a fault, uploads during a run,
// and replies and events that must stay whole.
#include "app_rig.h"

namespace apptest {
namespace {

using chaintest::A_GOAL;
using chaintest::A_TORQUE;

// Cycle until the run ends (finished, stopped, failed or refused): that event, or "".
std::string wait_run_end(AppRig& rig, int max_cycles = 1000) {
  for (;;) {
    std::string e = rig.wait_event("run ", max_cycles);
    if (e.empty() || starts(e, "* run finished") || starts(e, "* run stopped") || starts(e, "* run failed") ||
        starts(e, "* run refused"))
      return e;
  }
}

TEST_F(AppTest, RunWhoseTorqueOnFailsIsRefusedAndTheNextRunIsAccepted) {
  boot_with_wave();
  FakeBus& b = rig.board.servo_bus;
  b.unplug(3);
  Reply r = rig.command("run WAVE");
  EXPECT_TRUE(r.ok()) << r.final_line;  // the chain looked online when asked
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(starts(end, "* run refused name=WAVE reason=")) << end;
  for (size_t k = 0; k < b.writes.size(); ++k)
    EXPECT_FALSE(b.writes[k].sync && b.writes[k].addr == A_GOAL) << "no trajectory goal was sent";
  // the actuator is back: the next run is accepted and finishes
  b.plug(3, 1000000);
  Reply again = rig.command("run WAVE");
  EXPECT_TRUE(again.ok()) << again.final_line;
  EXPECT_TRUE(starts(wait_run_end(rig), "* run finished name=WAVE"));
}

TEST_F(AppTest, StopBeforeTheRunStartedRefusesItAndNothingMoves) {
  boot_with_wave();
  FakeBus& b = rig.board.servo_bus;
  Reply r = rig.command("run WAVE");  // replied in loop(); no control cycle has seen it yet
  ASSERT_TRUE(r.ok()) << r.final_line;
  rig.board.console_stream.input += "stop\n";
  for (int i = 0; i < 3; ++i) rig.app->loop();
  std::string end = wait_run_end(rig);
  EXPECT_EQ("* run refused name=WAVE reason=\"stopped before it started\"", end);
  rig.run(50);
  for (size_t k = 0; k < b.writes.size(); ++k)
    EXPECT_FALSE(b.writes[k].sync && b.writes[k].addr == A_GOAL) << "no trajectory goal was sent";
  EXPECT_EQ(2048, b.servo(1).present_position());
  EXPECT_TRUE(rig.command("run WAVE").ok()) << "a new run is accepted";
}

TEST_F(AppTest, RunAfterAFaultWorksOnceTheServoIsBack) {
  boot_with_wave();
  FakeBus& b = rig.board.servo_bus;
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  b.unplug(2);
  ASSERT_TRUE(starts(wait_run_end(rig), "* run failed"));
  rig.run(30);  // longer than the bus watchdog: the servos' watchdog has fired
  b.plug(2, 1000000);
  rig.run(5);
  Reply r = rig.command("run WAVE");
  ASSERT_TRUE(r.ok()) << r.final_line;
  EXPECT_TRUE(has(r.final_line, "log=R00002")) << r.final_line;
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(starts(end, "* run finished name=WAVE")) << end;
  EXPECT_EQ(2148, b.servo(1).goal());
  EXPECT_EQ(2048, b.servo(2).goal());
}

TEST_F(AppTest, UploadDuringARunLeavesTheRunAlone) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  std::string v2 = ptrj({{0, 2048, 2048, 2048, 500}, {1500, 1948, 2048, 2048, 500}});
  std::string r = rig.put_replace("WAVE", v2);
  EXPECT_TRUE(has(r, "version=2")) << r;
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(starts(end, "* run finished name=WAVE")) << end;
  EXPECT_TRUE(has(end, "waypoints=3/3")) << "the run kept the version it started with: " << end;
  EXPECT_EQ(2148, rig.board.servo_bus.servo(1).goal());
}

// docs/host-link.md: the failed event ends in `late_cycles= log=R0000K`; a
// script finds the run's log from it. Device lines are cut at 160 bytes.
// (Fails today: with channel, id, cause and detail the line is longer than
// 160 bytes and is cut before late_cycles and log.)
TEST_F(AppTest, FailedEventIsWholeAndNamesItsLog) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  rig.board.servo_bus.unplug(2);
  std::string end = wait_run_end(rig);
  ASSERT_TRUE(starts(end, "* run failed")) << end;
  EXPECT_FALSE(has(end, "...")) << "cut: " << end;
  EXPECT_TRUE(has(end, " log=R00001")) << end;
}

TEST_F(AppTest, ListOfManyTrajectoriesIsComplete) {
  ASSERT_TRUE(rig.boot());
  const int n = 30;  // the store indexes up to 64
  std::string file = ptrj({{0, 2048, 2048, 2048, 500}, {1000, 2148, 2048, 2048, 500}});
  for (int i = 0; i < n; ++i) {
    char name[9];
    snprintf(name, sizeof name, "T%02d", i);
    ASSERT_TRUE(starts(rig.put(name, file), "ok stored")) << name;
  }
  uint32_t before = rig.cycles;
  Reply l = rig.command("list", 4000);
  EXPECT_EQ("ok " + std::to_string(n) + " trajectories", l.final_line);
  EXPECT_EQ(static_cast<size_t>(n), l.data.size());
  EXPECT_LT(rig.cycles - before, 10u) << "the reply took " << (rig.cycles - before) << " control periods";
}

TEST_F(AppTest, StatusWithEveryConfigurationReportIsComplete) {
  // eight bad entries: status keeps and shows eight reports
  rig.config(
      "control_hz = 5000\nbus_baud = 12345\nids = 1 2 3\nlog_keep = 1000\n"
      "tracking_limit = 0\nstep_tolerance = 999\nreturn_delay_us = 3\nmax_accel_cps2 = 99999999\n");
  ASSERT_TRUE(rig.boot());
  Reply st = rig.command("status");
  EXPECT_EQ("ok status", st.final_line) << st.all();
  EXPECT_TRUE(st.has("config_errors=8")) << st.all();
  size_t reports = 0;
  for (size_t i = 0; i < st.data.size(); ++i) reports += starts(st.data[i], "config: ");
  EXPECT_EQ(8u, reports) << st.all();
}

TEST_F(AppTest, HelpAndUnknownCommandsOnTheConsole) {
  ASSERT_TRUE(rig.boot());
  Reply h = rig.command("help");
  EXPECT_EQ("ok help", h.final_line);
  EXPECT_TRUE(h.has("run NAME [smooth|step]")) << h.all();
  Reply u = rig.command("rnu WAVE");
  EXPECT_TRUE(starts(u.final_line, "error command: unknown command 'rnu'")) << u.final_line;
  Reply a = rig.command("run");
  EXPECT_TRUE(starts(a.final_line, "error args:")) << a.final_line;
}

}  // namespace
}  // namespace apptest

// The control cycle fills the status snapshot in place: a read while that is
// under way says the copy may be torn; one after it has the new values.
TEST(StatusBoard, ReadDuringAWriteIsFlaggedAndAfterItIsWhole) {
  StatusBoard board;
  ControlStatus st;
  ASSERT_TRUE(board.read(&st));
  EXPECT_EQ(0u, st.cycles);
  ControlStatus* w = board.begin_write();
  w->cycles = 41;
  w->baud = 1000000;
  EXPECT_FALSE(board.read(&st)) << "half written";
  w->cycles = 42;
  board.end_write();
  ASSERT_TRUE(board.read(&st));
  EXPECT_EQ(42u, st.cycles);
  EXPECT_EQ(1000000u, st.baud);
  board.begin_write()->cycles = 43;
  board.end_write();
  ASSERT_TRUE(board.read(&st));
  EXPECT_EQ(43u, st.cycles);
}
