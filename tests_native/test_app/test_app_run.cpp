// Runs: the reply, the torque-on sequence, events, the run log, refusals,
// stop, faults and telemetry.
#include <algorithm>
#include <cmath>

#include "app_rig.h"
#include "perseus_version.h"

namespace apptest {
namespace {

using chaintest::A_GOAL;
using chaintest::A_TORQUE;
using chaintest::WriteRec;

// The "* run ..." events on the console since line index from.
// The run's events without the figures line that comes before its end.
std::vector<std::string> run_events(AppRig& rig, size_t from) {
  std::vector<std::string> all = rig.lines_since(from, "* run "), out;
  for (size_t i = 0; i < all.size(); ++i)
    if (all[i].compare(0, 12, "* run report") != 0) out.push_back(all[i]);
  return out;
}

TEST_F(AppTest, RunRepliesThenTorqueOnThenStartedApproachedFinished) {
  boot_with_wave();
  FakeBus& b = rig.board.servo_bus;
  size_t writes_before = b.writes.size();
  size_t from = rig.con.lines().size();
  Reply r = rig.command("run WAVE");
  EXPECT_EQ("ok run WAVE mode=smooth waypoints=3 planned_ms=2000 torque=ok (worst R1 10%) log=R00001", r.final_line);

  std::string end = rig.wait_event("run finished", 1000);
  ASSERT_FALSE(end.empty()) << "no finish; events:\n" << ::testing::PrintToString(run_events(rig, from));
  EXPECT_TRUE(has(end, "name=WAVE")) << end;
  EXPECT_TRUE(has(end, "planned_ms=2000")) << end;
  EXPECT_TRUE(has(end, "waypoints=3/3")) << end;
  EXPECT_TRUE(has(end, "log=R00001")) << end;

  // the events, in order
  std::vector<std::string> ev = run_events(rig, from);
  ASSERT_GE(ev.size(), 3u);
  EXPECT_TRUE(starts(ev[0], "* run started name=WAVE mode=smooth waypoints=3 planned_ms=2000")) << ev[0];
  EXPECT_TRUE(starts(ev[1], "* run approached name=WAVE approach_ms=")) << ev[1];
  EXPECT_NE("0", ev[1].substr(ev[1].rfind('=') + 1)) << "the arm was 100 counts away: an approach";
  EXPECT_TRUE(starts(ev.back(), "* run finished")) << ev.back();
  for (size_t i = 2; i + 1 < ev.size(); ++i) EXPECT_TRUE(starts(ev[i], "* run waypoint name=WAVE index=")) << ev[i];
  EXPECT_EQ(3u + 3u, ev.size()) << "started, approached, 3 waypoints, finished";

  // torque-on first: for every actuator goal := present, then torque on; no jump
  for (uint8_t id = 1; id <= 4; ++id) {
    int t_on = b.first_write(id, A_TORQUE, 1);
    ASSERT_GE(t_on, static_cast<int>(writes_before)) << "ID " << int(id) << " torque never enabled";
    int32_t rest = id == 4 ? 500 + 1024 : 2048;
    int goal = b.first_write(id, A_GOAL, rest);
    EXPECT_GE(goal, static_cast<int>(writes_before)) << "ID " << int(id);
    EXPECT_LT(goal, t_on) << "ID " << int(id) << ": goal := present comes before torque on";
    EXPECT_EQ(0, b.servo(id).torque_jump) << "ID " << int(id);
    // no trajectory goal before the torque was on
    for (int k = static_cast<int>(writes_before); k < t_on; ++k)
      if (b.writes[k].sync && b.writes[k].addr == A_GOAL && b.writes[k].id == id)
        ADD_FAILURE() << "ID " << int(id) << " got a trajectory goal before torque on";
  }
  // R0 went out to 2348 and back to 2148; the others held
  int32_t top = 0;
  std::vector<WriteRec> g = b.writes_to(A_GOAL, 1);
  for (size_t i = 0; i < g.size(); ++i) top = g[i].value > top ? g[i].value : top;
  EXPECT_EQ(2348, top);
  EXPECT_EQ(2148, b.servo(1).goal());
  EXPECT_EQ(2048, b.servo(2).goal());
  EXPECT_EQ(500 + 1024, b.servo(4).goal());
  EXPECT_TRUE(b.servo(1).torque()) << "the arm holds after the run";

  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("last_run=WAVE result=finished planned_ms=2000")) << st.all();
  EXPECT_TRUE(st.has("phase=hold")) << st.all();
  EXPECT_TRUE(st.has("torque=on")) << st.all();
}

TEST_F(AppTest, RunLogIsListedAndReadable) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run finished", 1000).empty());
  rig.run(50);  // the log drains to the card
  Reply l = rig.command("log");
  ASSERT_TRUE(l.ok()) << l.all();
  EXPECT_EQ("ok 1 log", l.final_line);
  ASSERT_EQ(1u, l.data.size());
  EXPECT_TRUE(starts(l.data[0], "R00001 size=")) << l.data[0];
  EXPECT_NE("R00001 size=0", l.data[0]);

  Reply log = rig.command("log R00001");
  ASSERT_TRUE(log.ok()) << log.final_line;
  ASSERT_GT(log.data.size(), 200u) << "2 s at 100 Hz and the approach";
  EXPECT_TRUE(starts(log.data[0], "# PERSEUS run log R00001: trajectory WAVE, mode smooth")) << log.data[0];
  EXPECT_EQ("# firmware " + std::string(perseus_fw_version()), log.data[1]) << "which firmware wrote the log";
  EXPECT_TRUE(starts(log.data[2], "t_ms,cycle,phase,")) << log.data[2];
  EXPECT_TRUE(starts(log.data.back(), "# end: ")) << log.data.back();
  EXPECT_TRUE(has(log.data.back(), " 0 dropped")) << log.data.back();
  EXPECT_EQ("ok R00001: " + std::to_string(log.data.size()) + " lines", log.final_line);
  // a sample line has the 13 columns
  const std::string& row = log.data[5];
  EXPECT_EQ(12, std::count(row.begin(), row.end(), ',')) << row;
  // and the file on the card is what was shown
  std::string card = rig.board.card.text("LOGS/R00001.CSV");
  std::string shown;
  for (size_t i = 0; i < log.data.size(); ++i) shown += log.data[i] + "\n";
  EXPECT_EQ(card, shown);
}

TEST_F(AppTest, RunWhileRunningIsBusy) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run started", 100).empty());
  Reply again = rig.command("run WAVE");
  EXPECT_EQ("error busy: a run is in progress (WAVE); stop it first", again.final_line);
  Reply job = rig.command("torque off");
  EXPECT_TRUE(starts(job.final_line, "error busy:")) << job.final_line;
  EXPECT_TRUE(rig.board.servo_bus.servo(1).torque());
  Reply del = rig.command("delete WAVE");
  EXPECT_TRUE(starts(del.final_line, "error busy:")) << del.final_line;
  EXPECT_FALSE(rig.wait_event("run finished", 1000).empty()) << "the first run goes on";
}

TEST_F(AppTest, RunOfUnknownNameIsRefusedNamingIt) {
  boot_with_wave();
  Reply r = rig.command("run PUSH");
  EXPECT_TRUE(starts(r.final_line, "error ")) << r.final_line;
  EXPECT_TRUE(has(r.final_line, "PUSH")) << r.final_line;
  size_t torque_writes = rig.board.servo_bus.writes_to(A_TORQUE).size();
  rig.run(20);
  EXPECT_EQ(torque_writes, rig.board.servo_bus.writes_to(A_TORQUE).size()) << "nothing moved";
  EXPECT_TRUE(rig.lines_since(0, "* run ").empty());
}

TEST_F(AppTest, RunWithTheChainOfflineIsRefused) {
  rig.board.servo_bus.unplug(3);
  ASSERT_FALSE(rig.boot());
  ASSERT_TRUE(starts(rig.put("WAVE", wave_file()), "ok stored"));
  Reply r = rig.command("run WAVE");
  EXPECT_TRUE(starts(r.final_line, "error chain: the chain is not online")) << r.final_line;
  rig.run(20);
  for (uint8_t id = 1; id <= 4; ++id)
    EXPECT_EQ(-1, rig.board.servo_bus.first_write(id, A_TORQUE, 1)) << "ID " << int(id) << ": torque switched on";
}

// A legacy (untimed) file whose gripper closes in one state, as the lab's were.
std::string legacy_gripper_jump() {
  return "2048 2048 2048 2048 2048 2048 2048 2048 2048 500 1025 1025\n";
}

TEST_F(AppTest, LegacyGripperJumpIsUnsafeSmoothButRunsStep) {
  ASSERT_TRUE(rig.boot());
  std::string r = rig.put("LAB", legacy_gripper_jump());
  ASSERT_TRUE(starts(r, "ok stored")) << r;
  EXPECT_TRUE(has(r, "format=legacy")) << r;
  Reply smooth = rig.command("run LAB smooth");
  EXPECT_TRUE(starts(smooth.final_line, "error unsafe:")) << smooth.final_line;
  EXPECT_TRUE(has(smooth.final_line, "GRIP") || has(smooth.final_line, "grip")) << smooth.final_line;
  EXPECT_TRUE(has(smooth.final_line, "run it step")) << smooth.final_line;
  EXPECT_EQ(-1, rig.board.servo_bus.first_write(1, A_TORQUE, 1)) << "torque was not switched on";

  size_t from = rig.con.lines().size();
  Reply step = rig.command("run LAB step");
  EXPECT_TRUE(starts(step.final_line, "ok run LAB mode=step waypoints=3")) << step.final_line;
  std::string end = rig.wait_event("run ", 2000);
  std::vector<std::string> ev;
  for (int i = 0; i < 10 && !end.empty() && !starts(end, "* run finished") && !starts(end, "* run failed"); ++i)
    end = rig.wait_event("run ", 2000);
  EXPECT_TRUE(starts(end, "* run finished name=LAB")) << end << "\n"
                                                      << ::testing::PrintToString(run_events(rig, from));
  EXPECT_TRUE(has(end, "waypoints=3/3")) << end;
  EXPECT_EQ(1025 + 1024, rig.board.servo_bus.servo(4).goal()) << "the gripper closed";
}

TEST_F(AppTest, StopDuringARunWritesHoldGoalsAtTheNextCycle) {
  boot_with_wave();
  FakeBus& b = rig.board.servo_bus;
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  rig.run(30);  // well inside the swing out
  int32_t r0 = b.servo(1).present_position();
  ASSERT_GT(r0, 2148);
  ASSERT_LT(r0, 2348);

  // the stop line is read by loop(); no control cycle in between
  rig.board.console_stream.input += "stop\n";
  rig.con.skip_all();
  for (int i = 0; i < 5; ++i) rig.app->loop();
  const std::vector<std::string>& v = rig.con.lines();
  ASSERT_FALSE(v.empty());
  EXPECT_EQ("ok stopped: the arm holds here", v.back());

  size_t mark = b.writes.size();
  rig.control();  // the next cycle
  std::vector<WriteRec> hold;
  for (size_t k = mark; k < b.writes.size(); ++k)
    if (b.writes[k].addr == A_GOAL) hold.push_back(b.writes[k]);
  ASSERT_EQ(4u, hold.size()) << "one hold goal per actuator in that cycle";
  for (size_t k = 0; k < hold.size(); ++k) {
    EXPECT_EQ(0, hold[k].result);
    EXPECT_EQ(b.servo(hold[k].id).present_position(), hold[k].value) << "ID " << int(hold[k].id);
  }
  EXPECT_EQ(r0, b.servo(1).goal()) << "R0 holds where it was";

  std::string end = rig.wait_event("run ", 5);
  EXPECT_TRUE(starts(end, "* run stopped name=WAVE")) << end;
  size_t after = b.writes_to(A_GOAL).size();
  rig.run(50);
  EXPECT_EQ(after, b.writes_to(A_GOAL).size()) << "the hold writes nothing more";
  EXPECT_EQ(r0, b.servo(1).goal());
  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("result=stopped")) << st.all();
  // and the next run is accepted
  EXPECT_TRUE(rig.command("run WAVE").ok());
}

// Issue 21 §4: a stop on an idle arm and a run right after it, both read by
// loop() before the next control cycle: the stop applies to what was running
// or queued when it came, never to the later run (4 of 4 were refused with
// "stopped before it started").
TEST_F(AppTest, IdleStopDoesNotCancelTheRunAfterIt) {
  boot_with_wave();
  size_t from = rig.con.lines().size();
  rig.board.console_stream.input += "stop\nrun WAVE\n";
  for (int i = 0; i < 200; ++i) rig.app->loop();  // no control cycle in between
  std::string end = rig.wait_event("run finished", 1000);
  std::vector<std::string> all = rig.lines_since(from, "");
  EXPECT_TRUE(rig.lines_since(from, "* run refused").empty()) << ::testing::PrintToString(all);
  EXPECT_FALSE(rig.lines_since(from, "ok stopped").empty()) << ::testing::PrintToString(all);
  EXPECT_FALSE(rig.lines_since(from, "ok run WAVE").empty()) << ::testing::PrintToString(all);
  EXPECT_FALSE(end.empty()) << ::testing::PrintToString(all);
}

// ... while a stop that comes after the run was queued still cancels it.
TEST_F(AppTest, StopAfterARunWasQueuedCancelsIt) {
  boot_with_wave();
  size_t from = rig.con.lines().size();
  rig.board.console_stream.input += "run WAVE\n";
  for (int i = 0; i < 200; ++i) rig.app->loop();
  ASSERT_FALSE(rig.lines_since(from, "ok run WAVE").empty());
  rig.board.console_stream.input += "stop\n";
  for (int i = 0; i < 20; ++i) rig.app->loop();
  rig.run(200);
  EXPECT_FALSE(rig.lines_since(from, "* run refused").empty() && rig.lines_since(from, "* run stopped").empty())
      << ::testing::PrintToString(rig.lines_since(from, ""));
  EXPECT_TRUE(rig.lines_since(from, "* run finished").empty());
}

TEST_F(AppTest, StopWhileIdleIsOk) {
  ASSERT_TRUE(rig.boot());
  Reply r = rig.command("stop");
  EXPECT_EQ("ok stopped: idle; the arm holds", r.final_line);
  rig.run(5);
  EXPECT_TRUE(rig.board.servo_bus.writes_to(A_GOAL).empty()) << "no goal written while idle";
  EXPECT_TRUE(rig.lines_since(0, "* run ").empty());
}

TEST_F(AppTest, ServoUnpluggedMidRunFailsTheRunNamingIt) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  rig.run(10);
  rig.board.servo_bus.unplug(2);
  uint32_t at = rig.cycles;
  std::string end = rig.wait_event("run ", 100);
  while (starts(end, "* run waypoint")) end = rig.wait_event("run ", 100);
  EXPECT_TRUE(starts(end, "* run failed name=WAVE channel=R1 id=2 cause=\"no reply\"")) << end;
  EXPECT_LE(rig.cycles - at, 8u) << "reported within a few cycles (max_missed_replies 3)";
  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("result=failed")) << st.all();
  EXPECT_TRUE(st.has("cause=\"no reply\"")) << st.all();
  EXPECT_TRUE(st.has("R1 id=2")) << st.all();
  EXPECT_TRUE(st.line_with("R1 id=2").find("reply=bad") != std::string::npos) << st.all();
}

// The cycle sends first and computes after, but a hold that the fresh
// feedback makes due (a link fault: the third reply in a row missing) is
// computed before the send: the hold goes out in the cycle that collected
// the third missing reply, as when the cycle computed first (cycle 5 after
// the unplug), not one later (cycle 6, seen with the hold computed after the
// send).
TEST_F(AppTest, LinkFaultHoldIsWrittenInTheCycleThatSawIt) {
  boot_with_wave();
  FakeBus& b = rig.board.servo_bus;
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  rig.run(10);
  ASSERT_EQ(3, PERSEUS_MAX_MISSED_REPLIES);   // the default max_missed_replies
  b.unplug(2);
  int last_write_cycle = -1;
  for (int c = 1; c <= 12; ++c) {
    size_t mark = b.writes.size();
    rig.control();
    for (size_t k = mark; k < b.writes.size(); ++k)
      if (b.writes[k].addr == A_GOAL) last_write_cycle = c;
    rig.app->loop();
  }
  EXPECT_EQ(5, last_write_cycle) << "the hold is the last goal write, in cycle 5";
  std::string end = rig.wait_event("run failed", 20);
  EXPECT_TRUE(starts(end, "* run failed name=WAVE channel=R1 id=2 cause=\"no reply\"")) << end;
  EXPECT_EQ(b.servo(1).present_position(), b.servo(1).goal()) << "R0 holds where it was";
}

TEST_F(AppTest, WatchOnGivesTelemetryDuringARun) {
  boot_with_wave();
  Reply w = rig.command("watch on");
  EXPECT_EQ("ok watch on", w.final_line);
  size_t from = rig.con.lines().size();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run finished", 1000).empty());
  std::vector<std::string> tel = rig.lines_since(from, "~ ");
  ASSERT_GT(tel.size(), 200u);
  bool smooth = false;
  int32_t top = 0;
  for (size_t i = 0; i < tel.size(); ++i) {
    const std::string& t = tel[i];
    ASSERT_EQ(11, std::count(t.begin(), t.end(), ',')) << t;
    std::vector<std::string> f;
    size_t s = 2;
    for (size_t k = 2; k <= t.size(); ++k)
      if (k == t.size() || t[k] == ',') {
        f.push_back(t.substr(s, k - s));
        s = k + 1;
      }
    std::string phase = f[2];
    EXPECT_TRUE(phase == "approach" || phase == "smooth" || phase == "hold") << t;
    if (phase == "smooth") {
      smooth = true;
      top = std::max<int32_t>(top, atoi(f[3].c_str()));
      EXPECT_EQ("15", f[11]) << "every channel answered: " << t;
    }
  }
  EXPECT_TRUE(smooth);
  EXPECT_EQ(2348, top) << "goal_r0 reached the trajectory's peak";
  // watch off: telemetry ends
  EXPECT_TRUE(starts(rig.command("watch off").final_line, "ok watch off")) << "";
  from = rig.con.lines().size();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run finished", 1000).empty());
  EXPECT_TRUE(rig.lines_since(from, "~ ").empty());
}

// A cycle that finds the bus busy writes nothing; the log must say what the
// servos were sent, not what the executor computed on that cycle (issue 14:
// the log held goals the emulator never received on a loaded host).
TEST_F(AppTest, RunLogHoldsOnlyGoalsTheBusCarried) {
  ASSERT_TRUE(rig.boot()) << rig.con.lines().back();
  std::string fast = ptrj({{0, 2148, 2048, 2048, 500}, {1000, 2748, 2048, 2048, 500}, {2000, 2148, 2048, 2048, 500}});
  std::string put = rig.put("FAST", fast);
  ASSERT_TRUE(starts(put, "ok stored")) << put;
  ASSERT_TRUE(rig.command("run FAST").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 1000).empty());
  FakeBus& b = rig.board.servo_bus;
  // a late host: every other cycle comes 0.4 ms after the one before, while
  // that cycle's exchange (about 1 ms at 1 Mbps) still holds the bus
  bool ended = false;
  for (int i = 0; i < 400 && !ended; ++i) {
    rig.cycle();
    b.now += 400;
    rig.app->control_cycle();
    rig.app->loop();
    for (size_t k = rig.con.cursor(); k < rig.con.lines().size(); ++k)
      if (starts(rig.con.lines()[k], "* run finished")) ended = true;
  }
  ASSERT_TRUE(ended) << "the run did not finish";
  rig.run(50);  // the log drains to the card

  std::string card = rig.board.card.text("LOGS/R00001.CSV");
  std::vector<int32_t> logged;  // goal_r0 of the smooth phase, repeats folded
  int sent = 0, unsent = 0;
  size_t pos = 0;
  bool header_seen = false;
  while (pos < card.size()) {
    size_t nl = card.find('\n', pos);
    std::string line = card.substr(pos, nl - pos);
    pos = nl == std::string::npos ? card.size() : nl + 1;
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      EXPECT_EQ("t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,"
                "present_grip,health,sent", line);
      header_seen = true;
      continue;
    }
    std::vector<long> f;
    const char* c = line.c_str();
    while (*c) {
      char* e;
      f.push_back(strtol(c, &e, 10));
      c = *e == ',' ? e + 1 : e + strlen(e);
    }
    ASSERT_EQ(13u, f.size()) << line;
    if (f[2] != 2) continue;  // the smooth phase only
    (f[12] ? sent : unsent) += 1;
    if (logged.empty() || logged.back() != f[3]) logged.push_back(static_cast<int32_t>(f[3]));
  }
  EXPECT_GT(unsent, 50) << "the late host must have made busy cycles";
  EXPECT_GT(sent, 50);
  std::vector<int32_t> heard;  // R0's goals on the bus, repeats folded
  std::vector<WriteRec> g = b.writes_to(A_GOAL, 1);
  for (size_t i = 0; i < g.size(); ++i)
    if (g[i].sync && (heard.empty() || heard.back() != g[i].value)) heard.push_back(g[i].value);
  ASSERT_GE(logged.size(), 50u);
  bool found = std::search(heard.begin(), heard.end(), logged.begin(), logged.end()) != heard.end();
  if (!found) {
    for (size_t i = 0; i < logged.size(); ++i)
      if (std::find(heard.begin(), heard.end(), logged[i]) == heard.end()) {
        ADD_FAILURE() << "goal_r0 " << logged[i] << " (the " << i << "th distinct logged goal) never went on the bus";
        break;
      }
    ADD_FAILURE() << "the logged goals are not the sequence the bus carried";
  }
}

}  // namespace
}  // namespace apptest

namespace apptest {
namespace {

// 60 waypoints 20 ms apart from the rest pose: R0 eases out 200 counts and stops.
std::string dense_file() {
  std::vector<std::vector<int> > rows;
  for (int k = 0; k < 60; ++k) rows.push_back({k * 20, 2048 + static_cast<int>(std::lround(100.0 * (1.0 - std::cos(3.14159265 * k / 59.0)))), 2048, 2048, 500});
  return ptrj(rows);
}

TEST_F(AppTest, EndOfRunIsToldEvenWhenLoopWasHeldUpForTheWholeRun) {
  // loop() stuck (a WiFi call) while the control interrupt runs the whole
  // trajectory: 60 waypoint notices for a queue of APP_NOTICE_QUEUE. The end
  // notice was lost, the run stayed "in progress" and every later run was busy.
  ASSERT_TRUE(rig.boot()) << rig.con.lines().back();
  std::string stored = rig.put("DENSE", dense_file());
  ASSERT_TRUE(starts(stored, "ok stored")) << stored;
  ASSERT_TRUE(rig.command("run DENSE").ok());
  ASSERT_FALSE(rig.wait_event("run started", 200).empty());
  for (int i = 0; i < 300; ++i) rig.control();  // 3 s at 100 Hz, no loop()
  std::string end = rig.wait_event("run finished", 50);
  ASSERT_FALSE(end.empty()) << "the end of the run was never told";
  EXPECT_TRUE(has(end, "waypoints=60/60")) << end;
  size_t from = 0;
  bool said = false;
  for (const std::string& l : rig.lines_since(from, "* run waypoint events not told="))
    said = said || has(l, "the run log has every cycle");
  EXPECT_TRUE(said) << "the waypoint events left out are counted";
  Reply again = rig.command("run DENSE");
  EXPECT_TRUE(again.ok()) << again.final_line;
  EXPECT_FALSE(rig.wait_event("run finished", 1000).empty());
}

// n waypoints 40 ms apart from the rest pose: R0 eases out 200 counts and stops.
std::string paced_file(int n) {
  std::vector<std::vector<int> > rows;
  for (int k = 0; k < n; ++k)
    rows.push_back({k * 40, 2048 + static_cast<int>(std::lround(100.0 * (1.0 - std::cos(3.14159265 * k / (n - 1))))),
                    2048, 2048, 500});
  return ptrj(rows);
}

// The "* run waypoint" events told for a run of `name` (the run is waited out).
size_t waypoint_events_of_run(AppRig& rig, const char* name) {
  size_t from = rig.con.lines().size();
  Reply r = rig.command(std::string("run ") + name);
  EXPECT_TRUE(r.ok()) << r.final_line;
  std::string end = rig.wait_event("run finished", 1000);
  EXPECT_FALSE(end.empty()) << "no finish";
  return rig.lines_since(from, "* run waypoint name=").size();
}

// mutant app_run.cpp#u1127: up to 50 waypoints every one is told, from 51 on none
TEST_F(AppTest, WaypointEventsAreToldUpToFiftyWaypointsOnly) {
  ASSERT_TRUE(rig.boot()) << rig.con.lines().back();
  ASSERT_TRUE(starts(rig.put("FIFTY", paced_file(50)), "ok stored"));
  ASSERT_TRUE(starts(rig.put("FIFTY1", paced_file(51)), "ok stored"));
  EXPECT_EQ(50u, waypoint_events_of_run(rig, "FIFTY"));
  EXPECT_EQ(0u, waypoint_events_of_run(rig, "FIFTY1"));
}

}  // namespace
}  // namespace apptest
