// The app side of the command table: what DURING_RUN says is what a running
// arm answers.
#include "app_rig.h"

namespace apptest {
namespace {

using hostlink::ArgPattern;
using hostlink::COMMAND_COUNT;
using hostlink::COMMAND_SPECS;
using hostlink::CommandSpec;

const char kBusy[] = "error busy: a run is in progress (WAVE); stop it first";

TEST_F(AppTest, CommandsTheTableRefusesDuringARunAreRefusedTheOthersAreNot) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run started", 100).empty());
  // a well-formed line per argument pattern (by ArgPattern)
  const char* sample[] = {"", "", " WAVE", "", " WAVE", " off", " 57600", "", ""};
  size_t refused = 0;
  for (size_t i = 0; i < COMMAND_COUNT; ++i) {
    const CommandSpec& c = COMMAND_SPECS[i];
    // stop ends the run and put waits for data: neither leaves a run to ask
    if (c.args == ArgPattern::ANY_WORDS || c.args == ArgPattern::UPLOAD) continue;
    Reply r = rig.command(std::string(c.word) + sample[(size_t)c.args]);
    if (c.during_run) {
      EXPECT_NE(kBusy, r.final_line) << c.word;
    } else {
      EXPECT_EQ(kBusy, r.final_line) << c.word;
      ++refused;
    }
  }
  EXPECT_GE(refused, 5u) << "run torque scan baud reboot";
  EXPECT_TRUE(rig.board.servo_bus.servo(1).torque()) << "nothing refused moved the chain";
}

}  // namespace
}  // namespace apptest
