// Review defects of issue 10 §6: run-log failures are told and the right log
// (or none) is named; delete's card failures and the stop note's words.
#include "app_rig.h"

namespace apptest {
namespace {

// Bytes on the fake card now.
size_t card_used(const FakeFs& card) {
  size_t n = 0;
  for (std::map<std::string, std::vector<uint8_t> >::const_iterator it = card.files.begin(); it != card.files.end();
       ++it)
    n += it->second.size();
  return n;
}

// The run's end line (finished, stopped or failed).
std::string wait_run_end(AppRig& rig) {
  for (int i = 0; i < 3000; ++i) {
    const std::vector<std::string>& v = rig.con.lines();
    for (size_t k = rig.con.cursor(); k < v.size(); ++k) {
      if (starts(v[k], "* run finished") || starts(v[k], "* run stopped") || starts(v[k], "* run failed")) {
        rig.con.set_cursor(k + 1);
        return v[k];
      }
    }
    rig.cycle();
  }
  return std::string();
}

// A full card: the run's reply says there is no log, and why; the end event
// names none; no empty log is left behind. (Was: `log=R00001`, an empty log,
// no error anywhere.)
TEST_F(AppTest, RunOnAFullCardSaysItHasNoLog) {
  boot_with_wave();
  rig.board.card.capacity = card_used(rig.board.card);  // not one byte more fits
  Reply r = rig.command("run WAVE");
  EXPECT_EQ("ok run WAVE mode=smooth waypoints=3 planned_ms=2000 torque=ok (worst R1 10%) log=none (card full: cannot write LOGS/R00001.CSV)",
            r.final_line);
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(starts(end, "* run finished name=WAVE")) << end;
  EXPECT_TRUE(has(end, " log=none")) << end;
  EXPECT_FALSE(has(end, "log=R")) << end;
  EXPECT_EQ("ok 0 logs", rig.command("log").final_line);
  EXPECT_FALSE(rig.board.card.exists("LOGS/R00001.CSV"));
}

// The card fills during the run: the first failed write is told at once,
// and what the log lost once it is closed.
TEST_F(AppTest, LogThatFillsTheCardMidRunIsTold) {
  boot_with_wave();
  size_t from = rig.con.lines().size();
  rig.board.card.capacity = card_used(rig.board.card) + 1500;  // the header and a few hundred samples' bytes
  Reply r = rig.command("run WAVE");
  ASSERT_TRUE(has(r.final_line, " log=R00001")) << r.final_line;
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(has(end, " log=R00001")) << end;
  rig.run(100);  // the log gives up on the card
  std::vector<std::string> told = rig.lines_since(from, "* log R00001 ");
  ASSERT_EQ(2u, told.size()) << ::testing::PrintToString(told);
  EXPECT_EQ("* log R00001 write failed: card full: LOGS/R00001.CSV stopped growing (the run goes on)", told[0]);
  EXPECT_TRUE(starts(told[1], "* log R00001 incomplete: ")) << told[1];
  EXPECT_TRUE(has(told[1], " bytes lost after ")) << told[1];
  EXPECT_TRUE(has(told[1], "failed writes; last: card full: LOGS/R00001.CSV stopped growing")) << told[1];
  EXPECT_EQ(1500u, rig.board.card.text("LOGS/R00001.CSV").size()) << "the log holds what fitted";
  // the next run is told the card is full from the start
  EXPECT_TRUE(has(rig.command("run WAVE").final_line, "log=none (card full: cannot write LOGS/R00002.CSV)"));
}

// A read-only card: no log, and the end event must not name the last run's.
TEST_F(AppTest, RunOnAReadOnlyCardNamesNoOtherRunsLog) {
  boot_with_wave();
  ASSERT_TRUE(has(rig.command("run WAVE").final_line, "log=R00001"));
  ASSERT_FALSE(wait_run_end(rig).empty());
  rig.run(50);
  rig.board.card.read_only = true;
  Reply r = rig.command("run WAVE");
  EXPECT_TRUE(has(r.final_line, " log=none (cannot create LOGS/R00002.CSV")) << r.final_line;
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(starts(end, "* run finished name=WAVE")) << end;
  EXPECT_TRUE(has(end, " log=none")) << end;
  EXPECT_FALSE(has(end, "R00001")) << "names the previous run's log: " << end;
}

// log_keep = 0: run logs are off, and no event names a log R00000.
TEST_F(AppTest, RunWithLogsOffNamesNoLog) {
  rig.config("log_keep = 0\n");
  boot_with_wave();
  Reply r = rig.command("run WAVE");
  EXPECT_TRUE(has(r.final_line, " log=none (run logs are off (log_keep = 0))")) << r.final_line;
  std::string end = wait_run_end(rig);
  EXPECT_TRUE(has(end, " log=none")) << end;
  EXPECT_FALSE(has(end, "R00000")) << end;
}

// A card that writes again after a failed write: the log is whole, and told so.
TEST_F(AppTest, LogWriteThatFailsOnceIsRetriedAndTold) {
  boot_with_wave();
  size_t from = rig.con.lines().size();
  Reply r = rig.command("run WAVE");
  ASSERT_TRUE(has(r.final_line, " log=R00001")) << r.final_line;
  ASSERT_FALSE(rig.wait_event("run approached", 500).empty());
  rig.board.card.fail_at = rig.board.card.ops;  // the log's next card operation fails, once
  ASSERT_FALSE(wait_run_end(rig).empty());
  rig.run(100);
  std::vector<std::string> told = rig.lines_since(from, "* log R00001 ");
  ASSERT_EQ(2u, told.size()) << ::testing::PrintToString(told);
  EXPECT_TRUE(starts(told[0], "* log R00001 write failed: ")) << told[0];
  EXPECT_TRUE(starts(told[1], "* log R00001 complete after 1 failed write; last: ")) << told[1];
  Reply log = rig.command("log R00001");
  ASSERT_TRUE(log.ok()) << log.final_line;
  EXPECT_TRUE(starts(log.data.back(), "# end: ")) << log.data.back();
  EXPECT_TRUE(has(log.data.back(), " 0 dropped, 1 write errors")) << log.data.back();
}

// A healthy log tells nothing beyond its name.
TEST_F(AppTest, HealthyLogTellsNothingMore) {
  boot_with_wave();
  size_t from = rig.con.lines().size();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(wait_run_end(rig).empty());
  rig.run(100);
  EXPECT_TRUE(rig.lines_since(from, "* log ").empty());
}

// A card failure on delete is the card's (kind store), not the name's.
TEST_F(AppTest, DeleteCardFailureIsAStoreError) {
  boot_with_wave();
  EXPECT_EQ("error name: no trajectory named 'NONE'", rig.command("delete NONE").final_line);
  EXPECT_EQ("error name: 'TOO_LONG_NAME' is longer than 8 characters", rig.command("delete TOO_LONG_NAME").final_line);
  rig.board.card.fail_at = rig.board.card.ops;  // the removal fails
  EXPECT_EQ("error store: cannot remove TRAJ/WAVE.T0", rig.command("delete WAVE").final_line);
  EXPECT_EQ("ok 1 trajectory", rig.command("list").final_line) << "still there";
  EXPECT_EQ("ok deleted WAVE", rig.command("delete WAVE").final_line);
}

// The stop note is never cut: the app's note and the hub's words note fit.
// (Was: `ok stopped: stopping: the arm holds where it is (words after s`.)
TEST_F(AppTest, StopWithWordsKeepsTheWholeNote) {
  boot_with_wave();
  EXPECT_EQ("ok stopped: idle; the arm holds (words after stop ignored)", rig.command("stop now please").final_line);
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run started", 100).empty());
  EXPECT_EQ("ok stopped: the arm holds here (words after stop ignored)", rig.command("stop it").final_line);
  EXPECT_TRUE(starts(wait_run_end(rig), "* run stopped name=WAVE"));
}

}  // namespace
}  // namespace apptest
