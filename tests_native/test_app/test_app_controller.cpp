// Issue 21 §3: the TCP session that started a run loses control without
// giving it up (closed quiet, peer gone): the arm holds by default, runs on
// with on_controller_lost = continue, and the event says which.
#include "app_auth.h"
#include "app_rig.h"

namespace apptest {
namespace {


// 30 waypoints 1 s apart: a long, slow swing of R0 (longer than the test looks).
std::string long_file() {
  std::vector<std::vector<int> > rows;
  for (int k = 0; k < 30; ++k) rows.push_back({k * 1000, 2048 + (k % 2) * 100, 2048, 2048, 500});
  return ptrj(rows);
}

class ControllerLost : public AppTest {
 protected:
  void boot(const std::string& extra) {
    rig.config(std::string("link_key = ") + kKeyHex + "\n" + extra);
    ASSERT_TRUE(rig.boot());
    ASSERT_TRUE(starts(rig.put("LONG", long_file()), "ok stored LONG"));
  }
  Reply tcp(uint8_t slot, const std::string& line) {
    return rig.command_on(rig.board.tcp[slot], *rig.tcp[slot], line);
  }
  void tcp_auth(uint8_t slot) { apptest::tcp_auth(rig, slot); }
  // Start LONG from tcp1 and let it get going.
  void start_from_tcp() {
    tcp_auth(0);
    ASSERT_TRUE(tcp(0, "run LONG").ok());
    ASSERT_FALSE(rig.wait_event("run approached", 3000).empty());
  }
};

TEST_F(ControllerLost, PeerGoneHoldsTheArmByDefault) {
  boot("");
  start_from_tcp();
  size_t from = rig.con.lines().size();
  rig.board.tcp[0].up = false;  // the laptop left the WiFi; its connection is gone
  std::string held = rig.wait_event("run holding", 50);
  EXPECT_EQ("* run holding: tcp1, which started it, lost control (disconnected); on_controller_lost=hold", held);
  std::string end = rig.wait_event("run stopped", 50);
  EXPECT_TRUE(starts(end, "* run stopped name=LONG")) << ::testing::PrintToString(rig.lines_since(from, ""));
}

TEST_F(ControllerLost, ContinueLetsTheRunGoOnAndSaysSo) {
  boot("on_controller_lost = continue\n");
  start_from_tcp();
  size_t from = rig.con.lines().size();
  rig.board.tcp[0].up = false;
  EXPECT_EQ("* run continues: tcp1, which started it, lost control (disconnected); on_controller_lost=continue",
            rig.wait_event("run continues", 50));
  rig.run(300);
  EXPECT_TRUE(rig.lines_since(from, "* run stopped").empty());
  EXPECT_TRUE(rig.lines_since(from, "* run failed").empty());
}

TEST_F(ControllerLost, ReleaseIsNotALossAndAConsoleRunIsNobodysToLose) {
  boot("");
  start_from_tcp();
  size_t from = rig.con.lines().size();
  EXPECT_TRUE(tcp(0, "release").ok());
  rig.run(100);
  EXPECT_TRUE(rig.lines_since(from, "* run holding").empty());
  EXPECT_TRUE(rig.lines_since(from, "* run stopped").empty());
  ASSERT_TRUE(rig.command("stop").ok());
  rig.run(50);
  // a run from the console; a TCP client with control that then drops changes nothing
  ASSERT_TRUE(rig.command("run LONG").ok());
  ASSERT_FALSE(rig.wait_event("run approached", 3000).empty());
  size_t mark = rig.con.lines().size();
  rig.board.tcp[0].up = false;
  rig.run(100);
  EXPECT_TRUE(rig.lines_since(mark, "* run holding").empty());
  EXPECT_TRUE(rig.lines_since(mark, "* run stopped").empty());
}

TEST_F(ControllerLost, BadValueIsRefusedNamingIt) {
  rig.config("on_controller_lost = maybe\n");
  ASSERT_TRUE(rig.boot());
  Reply st = rig.command("status");
  std::vector<std::string> all = rig.lines_since(0, "");
  bool told = false;
  for (const std::string& l : all) told = told || l.find("'maybe' is not hold or continue") != std::string::npos;
  EXPECT_TRUE(told) << ::testing::PrintToString(all);
}

}  // namespace
}  // namespace apptest
