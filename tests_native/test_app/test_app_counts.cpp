// What setup() hands on and what status counts: the configured joint limit
// reaches the actuators' position limits; `status` cycles= is the number of
// control cycles run; a longest name is shown. Native host tests with the app rig (fake board, bus, card).
#include "app_rig.h"

#include <stdlib.h>

namespace apptest {
namespace {

// joint_limit_deg = 45: R0..R2 are limited to 2048 -+ 512 counts, on the
// actuators too (Min/Max Position Limit written by the bring-up).
TEST_F(AppTest, ConfiguredJointLimitReachesTheActuators) {
  rig.config("joint_limit_deg = 45\n");
  ASSERT_TRUE(rig.boot());
  FakeBus& b = rig.board.servo_bus;
  for (uint8_t id = 1; id <= 3; ++id) {
    EXPECT_EQ(1536, b.servo(id).i32(chaintest::A_MIN_POS)) << "ID " << int(id);
    EXPECT_EQ(2560, b.servo(id).i32(chaintest::A_MAX_POS)) << "ID " << int(id);
  }
}

// status, answered by the slow loop alone (no control cycle in between).
uint32_t status_cycles(AppRig& rig) {
  rig.con.skip_all();
  rig.board.console_stream.input += "status\n";
  for (int i = 0; i < 50; ++i) {
    rig.app->loop();
    const std::vector<std::string>& v = rig.con.lines();
    for (size_t k = rig.con.cursor(); k < v.size(); ++k) {
      const size_t at = v[k].find(" cycles=");
      if (at != std::string::npos) return (uint32_t)strtoul(v[k].c_str() + at + 8, nullptr, 10);
    }
  }
  ADD_FAILURE() << "no status line with cycles=";
  return 0;
}

TEST_F(AppTest, StatusCyclesCountsTheControlCyclesRun) {
  rig.boot_only();
  for (int i = 0; i < 7; ++i) rig.control();
  EXPECT_EQ(7u, status_cycles(rig));
  for (int i = 0; i < 5; ++i) rig.control();
  EXPECT_EQ(12u, status_cycles(rig));
}

// A name of the longest length (8) is shown as it was stored.
TEST_F(AppTest, ShowOfALongestNameShowsItsFile) {
  ASSERT_TRUE(rig.boot());
  const std::string data = wave_file();
  ASSERT_TRUE(starts(rig.put("ABCDEFGH", data), "ok stored"));
  Reply s = rig.command("show ABCDEFGH");
  ASSERT_TRUE(s.ok()) << s.all();
  std::string shown;
  for (size_t i = 0; i < s.data.size(); ++i) shown += s.data[i] + "\n";
  EXPECT_EQ(data, shown);
}

}  // namespace
}  // namespace apptest
