// Long replies (show, log NAME, status) through the one paging path: a slow
// reader gets every line, a file replaced meanwhile is never shown half old,
// half new, and every status reply is one moment.
#include "app_rig.h"

namespace apptest {
namespace {

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> v;
  size_t start = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') {
      v.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  }
  if (start < text.size()) v.push_back(text.substr(start));
  return v;
}

// A run log as the firmware writes it: a header and n CSV samples.
std::string log_file(int n) {
  std::string s = "# run PUSH mode=smooth\ncycle,t_ms,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1\n";
  for (int i = 0; i < n; ++i) {
    s += std::to_string(1000 + i) + "," + std::to_string(10 * i) + ",smooth," + std::to_string(2048 + i % 300) +
         ",2048,2048,500," + std::to_string(2040 + i % 290) + ",2047,2049,501,15\n";
  }
  return s;
}

// A PTRJ file of n waypoints with a comment line before each (lines up to 90 bytes).
std::string big_ptrj(int n, int offset) {
  std::string s = "PTRJ 1\nactuators 1 2 3 4\nunits ms count\nwaypoints " + std::to_string(n) + "\n";
  for (int i = 0; i < n; ++i) {
    s += "# waypoint " + std::to_string(i) + " of the long test maneuver, version offset " +
         std::to_string(offset) + std::string(20, '.') + "\n";
    s += std::to_string(100 * i) + " " + std::to_string(2048 + offset + (i % 100 < 50 ? i % 100 : 100 - i % 100)) + " 2048 2048 500\n";
  }
  return s + "end\n";
}

// Send a line and run only loop() until its reply ends: no control cycle
// runs, so the control side's status stays exactly as it is.
Reply loop_command(AppRig& rig, TestStream& s, Transcript& t, const std::string& line) {
  t.skip_all();
  s.input += line + "\n";
  Reply r;
  size_t k = t.cursor();
  for (int i = 0; i < 2000; ++i) {
    rig.app->loop();
    const std::vector<std::string>& v = t.lines();
    for (; k < v.size(); ++k) {
      if (starts(v[k], "| ")) {
        r.data.push_back(v[k].substr(2));
      } else if (starts(v[k], "ok ") || starts(v[k], "error ")) {
        r.final_line = v[k];
        t.set_cursor(k + 1);
        return r;
      }
    }
  }
  return r;
}

// The reply lines a transcript holds after index from (events and telemetry set aside).
Reply reply_in(Transcript& t, size_t from) {
  Reply r;
  const std::vector<std::string>& v = t.lines();
  for (size_t k = from; k < v.size(); ++k) {
    if (starts(v[k], "| ")) {
      r.data.push_back(v[k].substr(2));
    } else if (starts(v[k], "ok ") || starts(v[k], "error ")) {
      r.final_line = v[k];
      break;
    }
  }
  return r;
}

TEST_F(AppTest, LogNameToASlowReaderHasEveryLine) {
  const std::string file = log_file(802);  // 804 lines
  rig.board.card.dirs.insert("LOGS");
  rig.board.card.put("LOGS/R00001.CSV", file);
  ASSERT_TRUE(rig.boot());
  rig.board.console_stream.write_limit = 13;  // a slow reader: the output is full most of the time
  Reply r = rig.command("log R00001", 20000);
  rig.board.console_stream.write_limit = (size_t)-1;
  std::vector<std::string> want = split_lines(file);
  ASSERT_EQ(804u, want.size());
  EXPECT_EQ("ok R00001: 804 lines", r.final_line);
  ASSERT_EQ(want.size(), r.data.size()) << "lines lost";
  for (size_t i = 0; i < want.size(); ++i) ASSERT_EQ(want[i], r.data[i]) << "line " << i;
}

TEST_F(AppTest, ShowToASlowReaderHasEveryLine) {
  ASSERT_TRUE(rig.boot());
  const std::string file = big_ptrj(120, 0);
  std::string stored = rig.put("BIG", file);
  ASSERT_TRUE(starts(stored, "ok stored")) << stored;
  rig.board.console_stream.write_limit = 13;
  Reply r = rig.command("show big", 20000);
  rig.board.console_stream.write_limit = (size_t)-1;
  std::vector<std::string> want = split_lines(file);
  EXPECT_EQ("ok big: " + std::to_string(want.size()) + " lines torque=none", r.final_line);
  ASSERT_EQ(want.size(), r.data.size()) << "lines lost";
  for (size_t i = 0; i < want.size(); ++i) ASSERT_EQ(want[i], r.data[i]) << "line " << i;
}

TEST_F(AppTest, ShowOfAFileReplacedMeanwhileIsNeverAMixOfTwoVersions) {
  ASSERT_TRUE(rig.boot());
  const std::string v1 = big_ptrj(120, 0), v2 = big_ptrj(120, 7);
  std::string first = rig.put("BIG", v1);
  ASSERT_TRUE(starts(first, "ok stored")) << first;
  ASSERT_TRUE(starts(rig.connect(0), "* perseus link"));
  TestStream& peer = rig.board.tcp[0];
  Transcript& t = *rig.tcp[0];
  t.skip_all();
  size_t from = t.cursor();
  peer.write_limit = 0;  // the TCP reader stalls after asking
  peer.input += "show BIG\n";
  rig.run(5);
  // meanwhile the console replaces it
  std::string stored = rig.put_replace("BIG", v2);
  ASSERT_TRUE(starts(stored, "ok stored BIG")) << stored;
  ASSERT_TRUE(has(stored, "version=2")) << stored;
  peer.write_limit = (size_t)-1;
  rig.run(200);
  Reply r = reply_in(t, from);
  ASSERT_FALSE(r.final_line.empty()) << "the show reply did not end";
  std::vector<std::string> one = split_lines(v1);
  // The file is bigger than the output buffer, so the replacement came mid-reply:
  // the reply must end saying so, after a whole prefix of version 1.
  EXPECT_EQ("error changed: BIG was replaced by version 2 after " + std::to_string(r.data.size()) +
                " lines of version 1; show it again",
            r.final_line);
  ASSERT_LT(r.data.size(), one.size());
  for (size_t i = 0; i < r.data.size(); ++i) ASSERT_EQ(one[i], r.data[i]) << "line " << i << " is not version 1";
  // and a new show gets version 2, whole
  Reply again = rig.command("show BIG");
  EXPECT_EQ("ok BIG: " + std::to_string(split_lines(v2).size()) + " lines torque=none", again.final_line);
  EXPECT_EQ(split_lines(v2), again.data);
}

// reply_line gives the lines of list, log and status: the status lines only
// for a status reply with its snapshot; any other call ends the reply at once.
TEST_F(AppTest, ReplyLineShowsStatusOnlyForAStatusReplyWithItsSnapshot) {
  rig.boot_only();
  App::StatusSnapshot snap;
  memset(&snap, 0, sizeof snap);
  char buf[LINK_MAX_OUT_LINE];
  hostlink::TextBuf t(buf, sizeof buf);
  EXPECT_EQ(1, rig.app->reply_line(App::REPLY_STATUS, 0, &snap, t));
  EXPECT_TRUE(starts(t.c_str(), "board=testboard chain=offline")) << t.c_str();
  t.clear();
  EXPECT_EQ(-1, rig.app->reply_line(App::REPLY_SHOW, 0, &snap, t));  // show's lines come from its file
  EXPECT_STREQ("reply", t.c_str());
  t.clear();
  EXPECT_EQ(-1, rig.app->reply_line(App::REPLY_STATUS, 0, nullptr, t));  // no snapshot: nothing to show
  EXPECT_STREQ("reply", t.c_str());
}

TEST_F(AppTest, StatusRepliesAreEachOneSnapshotWhileAnotherSessionAsks) {
  boot_with_wave();
  ASSERT_TRUE(starts(rig.connect(0), "* perseus link"));
  TestStream& peer = rig.board.tcp[0];
  Transcript& t = *rig.tcp[0];
  ASSERT_EQ("ok watch on", rig.command_on(peer, t, "watch on").final_line);
  ASSERT_TRUE(starts(rig.command("run WAVE").final_line, "ok run WAVE"));
  ASSERT_FALSE(rig.wait_event("run approached").empty());
  // The watcher reads nothing for a while: telemetry fills its output down to
  // the room a reply needs, so its status reply can only start.
  peer.write_limit = 0;
  rig.run(20);
  t.skip_all();
  size_t from = t.cursor();
  peer.input += "status\n";
  for (int i = 0; i < 4; ++i) rig.app->loop();
  // the same moment, asked on the console (no control cycle in between)
  Reply then = loop_command(rig, rig.board.console_stream, rig.con, "status");
  ASSERT_EQ("ok status", then.final_line);
  ASSERT_TRUE(rig.app->chain_online());
  ASSERT_LT(reply_in(t, from).data.size(), then.data.size()) << "the watcher's reply was not held back";
  // the arm moves on; the console asks again
  rig.run(30);
  Reply later = loop_command(rig, rig.board.console_stream, rig.con, "status");
  ASSERT_EQ("ok status", later.final_line);
  ASSERT_NE(then.data, later.data) << "nothing changed between the two moments";
  // the watcher reads again: its reply is the moment it asked for, whole
  peer.write_limit = (size_t)-1;
  for (int i = 0; i < 50; ++i) rig.app->loop();
  Reply mine = reply_in(t, from);
  EXPECT_EQ("ok status", mine.final_line);
  EXPECT_EQ(then.data, mine.data) << "the watcher's status mixes two moments";
}

}  // namespace
}  // namespace apptest
