// The host's torque verdict on the device: a smooth run needs the file's
// '# torque-check' line ok for its rows (torque_check = require, the
// default), torque_check = warn runs it and says so, a step run is never
// held to it; the run reply and show's closing line say the verdict.
#include "app_rig.h"

namespace apptest {
namespace {

const std::vector<std::vector<int> > kRows = {
    {0, 2148, 2048, 2048, 500}, {1000, 2348, 2048, 2048, 500}, {2000, 2148, 2048, 2048, 500}};

std::string bare() { return ptrj(kRows, "1 2 3 4", false); }

// The stamped file with one count changed after its line was made.
std::string edited() {
  std::string f = ptrj(kRows);
  f.replace(f.find("1000 2348"), 9, "1000 2349");
  return f;
}

std::string failed() {
  std::string f = ptrj(kRows);
  f.replace(f.find("check ok"), 8, "check FAIL");
  return f;
}

// Wait for the run's end so the next command finds the arm idle.
void finish_run(AppRig& rig) { ASSERT_FALSE(rig.wait_event("run finished", 2000).empty()); }

TEST_F(AppTest, SmoothRunWithoutTheHostsCheckIsRefused) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("PUSH", bare()), "ok stored"));
  Reply r = rig.command("run PUSH");
  EXPECT_EQ("error unsafe: PUSH has no torque check (no '# torque-check' line): generate it with perseus gen, "
            "or run it step, or set torque_check = warn",
            r.final_line);
  r = rig.command("run PUSH smooth");
  EXPECT_TRUE(starts(r.final_line, "error unsafe: PUSH has no torque check")) << r.final_line;
  EXPECT_TRUE(rig.lines_since(0, "* run started").empty());   // the arm never moved
}

TEST_F(AppTest, SmoothRunOfAStaleFailedOrMalformedCheckIsRefusedNamingWhy) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("EDIT", edited()), "ok stored"));
  ASSERT_TRUE(starts(rig.put("FAIL", failed()), "ok stored"));
  std::string bad = ptrj(kRows);
  bad.replace(bad.find(" crc "), 5, " sum ");
  ASSERT_TRUE(starts(rig.put("BAD", bad), "ok stored"));
  EXPECT_EQ("error unsafe: EDIT's torque check is stale (its rows were edited after it): generate it again with "
            "perseus gen, or run it step, or set torque_check = warn",
            rig.command("run EDIT").final_line);
  EXPECT_EQ("error unsafe: FAIL failed the host's torque check (worst R1 10%): retime it (perseus gen "
            "--fit-torque) or run it step",
            rig.command("run FAIL").final_line);
  EXPECT_EQ("error unsafe: BAD's torque-check line is malformed (crc not 8 hex digits): generate it again with "
            "perseus gen, or run it step, or set torque_check = warn",
            rig.command("run BAD").final_line);
}

TEST_F(AppTest, SmoothRunWithTheHostsOkRunsAndSaysSo) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("PUSH", ptrj(kRows)), "ok stored"));
  Reply r = rig.command("run PUSH");
  EXPECT_EQ("ok run PUSH mode=smooth waypoints=3 planned_ms=2000 torque=ok (worst R1 10%) log=R00001", r.final_line);
  finish_run(rig);
}

TEST_F(AppTest, TorqueCheckWarnRunsItAndTheReplySaysTheVerdict) {
  rig.config("torque_check = warn\n");
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("PUSH", bare()), "ok stored"));
  ASSERT_TRUE(starts(rig.put("EDIT", edited()), "ok stored"));
  Reply r = rig.command("run PUSH");
  EXPECT_EQ("ok run PUSH mode=smooth waypoints=3 planned_ms=2000 torque=none log=R00001", r.final_line);
  finish_run(rig);
  r = rig.command("run EDIT");
  EXPECT_TRUE(has(r.final_line, " torque=stale (rows edited after the check) ")) << r.final_line;
  finish_run(rig);
}

TEST_F(AppTest, StepRunIsNotHeldToTheTorqueCheck) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("PUSH", bare()), "ok stored"));
  Reply r = rig.command("run PUSH step");
  EXPECT_TRUE(starts(r.final_line, "ok run PUSH mode=step waypoints=3")) << r.final_line;
  EXPECT_TRUE(has(r.final_line, " torque=none ")) << r.final_line;
}

TEST_F(AppTest, ShowClosesWithTheVerdict) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("OK", ptrj(kRows)), "ok stored"));
  ASSERT_TRUE(starts(rig.put("EDIT", edited()), "ok stored"));
  ASSERT_TRUE(starts(rig.put("BARE", bare()), "ok stored"));
  EXPECT_EQ("ok OK: 9 lines torque=ok (worst R1 10%)", rig.command("show OK").final_line);
  EXPECT_EQ("ok EDIT: 9 lines torque=stale (rows edited after the check)", rig.command("show EDIT").final_line);
  EXPECT_EQ("ok BARE: 8 lines torque=none", rig.command("show BARE").final_line);
  const std::string legacy = "2148 2348 2148 2048 2048 2048 2048 2048 2048 500 500 500\n";
  ASSERT_TRUE(starts(rig.put("OLD", legacy), "ok stored"));
  EXPECT_EQ("ok OLD: 1 lines torque=none", rig.command("show OLD").final_line);
}

// 20 ms waypoints at 100 Hz (two cycles a segment): loop() prepares every
// segment ahead (motion_shelf.h), so no entry works its segment out in the
// control cycle; the first run and the next (a new tag) alike.
TEST_F(AppTest, ShortSegmentsAreWorkedOutInTheLoopNotInTheControlCycle) {
  rig.config("torque_check = warn\n");
  ASSERT_TRUE(rig.boot());
  std::vector<std::vector<int> > rows;
  for (int k = 0; k < 60; ++k) rows.push_back({20 * k, 2048 + 2 * k, 2048 - k, 2048, 1});
  ASSERT_TRUE(starts(rig.put("SHORT", ptrj(rows, "1 2 3 4", false)), "ok stored"));
  for (int run = 0; run < 2; ++run) {
    SCOPED_TRACE(run);
    Reply r = rig.command("run SHORT");
    ASSERT_TRUE(starts(r.final_line, "ok run SHORT mode=smooth")) << r.final_line;
    finish_run(rig);
    EXPECT_EQ(0u, rig.app->segments_worked());
    EXPECT_GT(rig.app->segments_shelved(), 40u);
  }
}

}  // namespace
}  // namespace apptest
