// Set-up: the configuration file, the control rate, the chain's bring-up and
// what `status` shows of them.
#include "app_rig.h"
#include "perseus_version.h"

namespace apptest {
namespace {

TEST_F(AppTest, BootBringsTheChainOnlineAndStatusShowsIt) {
  ASSERT_TRUE(rig.boot());
  EXPECT_TRUE(rig.app->chain_online());
  EXPECT_EQ(1, rig.board.control_starts);
  EXPECT_EQ(10000u, rig.board.control_period);

  Reply st = rig.command("status");
  ASSERT_TRUE(st.ok()) << st.all();
  EXPECT_TRUE(st.has("chain=online")) << st.all();
  EXPECT_TRUE(st.has("baud=1000000")) << st.all();
  EXPECT_TRUE(st.has("torque=off")) << st.all();
  EXPECT_TRUE(st.has("rate_hz=100")) << st.all();
  EXPECT_TRUE(st.has("config_errors=0")) << st.all();
  EXPECT_TRUE(st.has(std::string(" version=") + perseus_fw_version())) << st.all();
  // one line per actuator, with the fake's rest pose in file counts
  EXPECT_TRUE(st.has("R0 id=1 present=2048")) << st.all();
  EXPECT_TRUE(st.has("R2 id=3 present=2048")) << st.all();
  EXPECT_TRUE(st.has("GRIP id=4 present=500")) << st.all();
  EXPECT_TRUE(st.has("reply=ok")) << st.all();
  // the bring-up configured the servos: gripper zero moved by its Homing Offset
  EXPECT_EQ(1024, rig.board.servo_bus.servo(4).i32(chaintest::A_HOMING));
  EXPECT_FALSE(rig.board.servo_bus.servo(1).torque());
}

// docs/host-link.md: `* perseus ready board=... baud= rate_hz= config_errors=`
// and, after a set-up problem, `* setup warning: ...` reach the console.
// (Fails today: setup() sends both events before the hub's first service(),
// when no session is active yet, so LinkHub::event() gives them to nobody.)
TEST_F(AppTest, ReadyBannerAndSetupWarningReachTheConsole) {
  rig.config("bus_baud = 57600\ncontrol_hz = 100\n");
  rig.board.servo_bus.factory(57600, 250);
  rig.board.servo_bus.set_baud(57600);
  rig.boot();
  uint32_t fits = Chain::max_rate_hz(57600, 0);
  std::string ready, warn;
  const std::vector<std::string>& v = rig.con.lines();
  for (size_t i = 0; i < v.size(); ++i) {
    if (starts(v[i], "* perseus ready")) ready = v[i];
    if (starts(v[i], "* setup warning")) warn = v[i];
  }
  EXPECT_EQ("* perseus ready board=testboard baud=57600 rate_hz=" + std::to_string(fits) + " config_errors=0 version=" +
                std::string(perseus_fw_version()),
            ready);
  EXPECT_TRUE(has(warn, "control_hz 100 does not fit 57600 baud")) << "'" << warn << "'";
}

TEST_F(AppTest, ConfigurationErrorsAreReportedAndDefaultsUsed) {
  rig.config("control_hz = 5000\ncontrl_hz = 50\nlog_keep = 5\n");
  ASSERT_TRUE(rig.boot());
  Reply st = rig.command("status");
  ASSERT_TRUE(st.ok()) << st.all();
  EXPECT_TRUE(st.has("config_errors=2")) << st.all();
  EXPECT_TRUE(st.has("rate_hz=100")) << "the bad control_hz keeps the default\n" << st.all();
  std::string bad = st.line_with("config: PERSEUS.CFG line 1: control_hz");
  EXPECT_TRUE(has(bad, "5000")) << st.all();
  std::string unknown = st.line_with("config: PERSEUS.CFG line 2: contrl_hz");
  EXPECT_TRUE(has(unknown, "unknown key")) << st.all();
  EXPECT_EQ(10000u, rig.app->control_period_us());
  EXPECT_EQ(5, rig.app->settings().log_keep) << "a good entry is still taken";
}

TEST_F(AppTest, MissingConfigurationMeansDefaultsAndANote) {
  ASSERT_TRUE(rig.boot());
  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("config_errors=0")) << st.all();
  EXPECT_TRUE(st.has("not found")) << st.all();
  EXPECT_TRUE(st.has("tcp_control=disabled")) << st.all();
}

TEST_F(AppTest, ControlRateTooHighForTheBaudIsLoweredAndReported) {
  rig.board.servo_bus.factory(57600, 250);
  rig.board.servo_bus.set_baud(57600);
  rig.config("bus_baud = 57600\ncontrol_hz = 100\n");
  uint32_t fits = Chain::max_rate_hz(57600, 0);
  uint32_t fits_fast = Chain::max_rate_hz(57600, 0, true);   // the fake servos have firmware 46
  ASSERT_LT(fits, fits_fast);
  ASSERT_LT(fits_fast, 100u);
  ASSERT_TRUE(rig.boot());
  EXPECT_EQ(1000000u / fits_fast, rig.app->control_period_us());
  EXPECT_EQ(1000000u / fits_fast, rig.board.control_period) << "the board runs at the lowered rate";
  Reply st = rig.command("status");
  ASSERT_TRUE(st.ok()) << st.all();
  EXPECT_TRUE(st.has("rate_hz=" + std::to_string(fits_fast))) << st.all();
  EXPECT_TRUE(st.has("baud=57600")) << st.all();
  std::string note = st.line_with("setup: ");
  EXPECT_TRUE(has(note, "control_hz 100 does not fit 57600 baud")) << st.all();
  EXPECT_TRUE(has(note, "using " + std::to_string(fits) + " Hz with Sync Read, " + std::to_string(fits_fast) +
                            " Hz with Fast Sync Read"))
      << st.all();
}

// The control period is fitted to the read bring-up chose: started at the
// Sync Read figure (the firmware versions are not known yet), shortened to
// the Fast Sync Read one once every servo reports firmware 45 or later, and
// lengthened again, before the longer read goes out, when a reboot finds an
// older firmware (a servo swapped). 1 Mbps: 680 Hz and 789 Hz (Chain::max_rate_hz).
TEST_F(AppTest, ControlPeriodFollowsTheReadBringUpChose) {
  rig.config("control_hz = 1000\n");
  uint32_t sync_period = 1000000u / Chain::max_rate_hz(1000000, 0);
  uint32_t fast_period = 1000000u / Chain::max_rate_hz(1000000, 0, true);
  ASSERT_LT(fast_period, sync_period);
  ASSERT_TRUE(rig.boot());
  EXPECT_EQ(fast_period, rig.app->control_period_us());
  EXPECT_EQ(fast_period, rig.board.control_period) << "the board's timer was given the Fast Sync Read period";
  EXPECT_EQ(2, rig.board.control_starts) << "started at the Sync Read period, then shortened once";
  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("bus_read=fast_sync")) << st.all();
  EXPECT_TRUE(st.has("rate_hz=" + std::to_string(1000000u / fast_period))) << st.all();

  rig.board.servo_bus.servo(2).table[chaintest::A_FIRMWARE] = 44;   // no Fast Sync Read
  Reply r = rig.command("reboot", 3000);
  ASSERT_EQ("ok reboot: done", r.final_line);
  rig.run(10);
  EXPECT_EQ(sync_period, rig.app->control_period_us());
  EXPECT_EQ(sync_period, rig.board.control_period) << "the board's timer was given the Sync Read period again";
  st = rig.command("status");
  EXPECT_TRUE(st.has("bus_read=sync")) << st.all();
  EXPECT_TRUE(st.has("rate_hz=" + std::to_string(1000000u / sync_period))) << st.all();
}

// mutant app_reply.cpp#u1849: a known older firmware is named by its number only
TEST_F(AppTest, StatusNamesTheActuatorAndFirmwareThatKeepTheSlowerRead) {
  rig.board.servo_bus.servo(2).table[chaintest::A_FIRMWARE] = 44;   // no Fast Sync Read
  ASSERT_TRUE(rig.boot());
  Reply st = rig.command("status");
  ASSERT_TRUE(st.ok()) << st.all();
  std::string first = st.line_with("board=");
  EXPECT_TRUE(has(first, " bus_read=sync (R1 firmware 44 < 45)")) << first;
  EXPECT_FALSE(has(first, "unknown")) << first;
}

TEST_F(AppTest, ConfiguredIdsAreTheChainsAndTheFilesIds) {
  // the actuators answer as 5..8 and the configuration says so
  FakeBus& b = rig.board.servo_bus;
  for (uint8_t id = 1; id <= 4; ++id) b.unplug(id);
  for (uint8_t id = 5; id <= 8; ++id) b.plug(id, 1000000);
  b.servo(8).raw = 500;
  rig.config("ids = 5, 6, 7, 8\n");
  ASSERT_TRUE(rig.boot());
  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("R0 id=5 present=2048")) << st.all();
  // a file for IDs 1..4 is refused by this device
  std::string r = rig.put("WAVE", wave_file());
  EXPECT_TRUE(starts(r, "error upload")) << r;
  r = rig.put("WAVE", ptrj({{0, 2148, 2048, 2048, 500}, {1000, 2348, 2048, 2048, 500}}, "5 6 7 8"));
  EXPECT_TRUE(starts(r, "ok stored")) << r;
}

TEST_F(AppTest, ServoMissingAtBootFailsTheBringUpNamingIt) {
  rig.board.servo_bus.unplug(3);
  EXPECT_FALSE(rig.boot());
  std::string last;
  const std::vector<std::string>& v = rig.con.lines();
  for (size_t i = 0; i < v.size(); ++i)
    if (starts(v[i], "* chain failed bring-up")) last = v[i];
  EXPECT_TRUE(has(last, "ID 3")) << last;
  EXPECT_FALSE(rig.app->chain_online());
  Reply st = rig.command("status");
  EXPECT_TRUE(st.has("chain=offline")) << st.all();
}

// The recovery: a servo missing at start comes back factory-new;
// scan and torque on must not make it movable, reboot must configure and
// read back all before the chain is online, then a run lands where it should.
TEST_F(AppTest, ServoMissingAtBootIsRecoveredByRebootWithItsFullConfiguration) {
  FakeBus& b = rig.board.servo_bus;
  b.unplug(4);
  ASSERT_FALSE(rig.boot());
  std::string failed = rig.lines_since(0, "* chain failed bring-up").back();
  EXPECT_TRUE(has(failed, "reboot")) << "the event names the way back: " << failed;
  ASSERT_TRUE(starts(rig.put("WAVE", wave_file()), "ok stored"));
  b.plug(4, 1000000);   // factory-new: Homing Offset 0, limits 0..4095
  b.servo(4).raw = 1;   // horn open
  EXPECT_EQ("ok scan found 4 actuators", rig.command("scan", 20000).final_line);
  EXPECT_TRUE(rig.command("status").has("chain=offline"));
  Reply on = rig.command("torque on");
  EXPECT_TRUE(starts(on.final_line, "error chain: the chain is not online")) << on.final_line;
  Reply run = rig.command("run WAVE");
  EXPECT_TRUE(starts(run.final_line, "error chain: the chain is not online")) << run.final_line;
  EXPECT_TRUE(has(run.final_line, "reboot")) << run.final_line;
  rig.run(20);
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_FALSE(b.servo(id).torque()) << "ID " << int(id);
  EXPECT_EQ(0, b.servo(4).i32(chaintest::A_HOMING));

  EXPECT_EQ("ok reboot: done", rig.command("reboot", 3000).final_line);
  EXPECT_TRUE(rig.command("status").has("chain=online"));
  EXPECT_EQ(1024, b.servo(4).i32(chaintest::A_HOMING));
  EXPECT_EQ(1025, b.servo(4).i32(chaintest::A_MIN_POS));
  EXPECT_EQ(2049, b.servo(4).i32(chaintest::A_MAX_POS));
  ASSERT_TRUE(rig.command("run WAVE").ok());
  std::string end = rig.wait_event("run ", 1000);
  while (starts(end, "* run started") || starts(end, "* run approached") || starts(end, "* run waypoint"))
    end = rig.wait_event("run ", 1000);
  EXPECT_TRUE(starts(end, "* run finished")) << end;
  // the gripper's file count 500 is bus count 1524: where the file says, not 90 degrees off
  EXPECT_EQ(500 + 1024, b.servo(4).goal());
  EXPECT_EQ(500 + 1024, b.servo(4).present_position());
}

TEST_F(AppTest, StatusSaysOfflineOnceTheServosVanish) {
  ASSERT_TRUE(rig.boot());
  for (uint8_t id = 1; id <= 4; ++id) rig.board.servo_bus.unplug(id);
  EXPECT_EQ("ok scan found 0 actuators", rig.command("scan", 20000).final_line);
  EXPECT_TRUE(rig.command("status").has("chain=offline")) << rig.command("status").all();
}

}  // namespace
}  // namespace apptest
