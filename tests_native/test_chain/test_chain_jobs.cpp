// Set-up jobs: torque on without a jump, torque off, retries, reboot, baud
// moves and scans, each ending in a result that names what went wrong.
#include <gtest/gtest.h>

#include "chain_rig.h"

using namespace chaintest;

namespace {

class Jobs : public ChainTest {
 protected:
  void SetUp() override { rig.bring_up(); }
};

// Baud moves start from a settled chain with torque on.
class Baud : public ChainTest {
 protected:
  void SetUp() override {
    rig.bring_up();
    rig.torque_on();
    rig.out.write_goals = false;
    rig.run_cycles(5);
  }
  // Every actuator that answers a ping at baud now.
  bool all_listen_at(uint32_t baud) {
    for (uint8_t id = 1; id <= 4; ++id)
      if (rig.bus.servo(id).listen_baud != baud) return false;
    return true;
  }
};

}  // namespace

TEST_F(ChainTest, TorqueOnHoldsThePresentPoseNoJump) {
  const int32_t raw[4] = {1500, 2600, 2048, 300};
  for (uint8_t id = 1; id <= 4; ++id) rig.bus.servo(id).raw = raw[id - 1];
  rig.bring_up();
  rig.torque_on();
  for (uint8_t id = 1; id <= 4; ++id) {
    SCOPED_TRACE(int(id));
    const Servo& s = rig.bus.servo(id);
    int32_t bus_present = raw[id - 1] + (id == 4 ? PERSEUS_GRIPPER_ZERO_OFFSET : 0);
    int goal = rig.bus.first_write(id, A_GOAL, bus_present);
    int torque = rig.bus.first_write(id, A_TORQUE, 1);
    ASSERT_GE(goal, 0) << "Goal Position := present never written";
    ASSERT_GE(torque, 0);
    EXPECT_LT(goal, torque) << "torque enabled before the goal was set";
    EXPECT_EQ(0, s.torque_jump);
    EXPECT_EQ(raw[id - 1], s.raw);
    EXPECT_EQ(1, s.u8(A_TORQUE));
    EXPECT_EQ(PERSEUS_BUS_WATCHDOG_20MS, s.watchdog()) << "watchdog re-armed after torque on";
  }
}

TEST_F(Jobs, TorqueOnOutsideTheLimitsIsRefusedNamingTheId) {
  rig.bus.servo(2).raw = 3500;  // beyond +90 deg: its goal would be refused
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(2, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 2")) << r.message;
  EXPECT_FALSE(rig.chain.torque_on());
  EXPECT_EQ(0, rig.bus.servo(2).u8(A_TORQUE));
}

TEST_F(Jobs, TorqueOffClearsTorqueEverywhere) {
  rig.torque_on();
  ChainJobResult r = rig.run_job(JOB_TORQUE_OFF);
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(JOB_TORQUE_OFF, r.kind);
  EXPECT_FALSE(rig.chain.torque_on());
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_EQ(0, rig.bus.servo(id).u8(A_TORQUE));
}

TEST_F(Jobs, RetriesLostRepliesAndSucceeds) {
  rig.bus.servo(3).drop = 2;
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_TRUE(r.ok) << r.message;
  // the first transaction to ID 3 (Bus Watchdog := 0) went out three times
  size_t disarm = 0;
  std::vector<WriteRec> w = rig.bus.writes_to(A_WATCHDOG, 3);
  for (size_t i = 0; i < w.size(); ++i) disarm += w[i].value == 0 ? 1 : 0;
  EXPECT_EQ(1u + 3u, disarm) << "bring-up once, then one write and two retries";
}

TEST_F(Jobs, FailsAfterTheRetriesNamingTheId) {
  rig.bus.servo(3).drop = 3;
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(JOB_TORQUE_ON, r.kind);
  EXPECT_EQ(3, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 3")) << r.message;
  EXPECT_TRUE(contains(r.message, "no reply")) << r.message;
  EXPECT_TRUE(contains(r.message, "Bus Watchdog")) << r.message;
  EXPECT_FALSE(rig.chain.torque_on());
  EXPECT_EQ(0, rig.bus.servo(4).u8(A_TORQUE)) << "went on after the failure";
}

TEST_F(Jobs, ReadOfThePoseIsRetriedToo) {
  ASSERT_TRUE(rig.chain.start_job(JOB_TORQUE_ON, 0, 0));
  size_t reads0 = 0;
  bool armed = false;
  size_t before = rig.results.size();
  for (int i = 0; i < 200 && rig.results.size() == before; ++i) {
    // once ID 4's Bus Watchdog := 0 is out and its configuration read back
    // (its second read-back, four block Reads each: bring-up's was the first), the next is the read
    if (!armed && rig.bus.writes_to(A_WATCHDOG, 4).size() == 3 && rig.bus.count(I_READ, 4) == 2 * 4) {
      rig.bus.servo(1).corrupt = 2;
      reads0 = rig.bus.count(I_SYNC_READ);
      armed = true;
    }
    rig.cycle();
  }
  ASSERT_TRUE(armed);
  ASSERT_EQ(before + 1, rig.results.size());
  EXPECT_TRUE(rig.results.back().ok) << rig.results.back().message;
  EXPECT_EQ(3u, rig.bus.count(I_SYNC_READ) - reads0) << "two corrupt reads, retried";
  EXPECT_EQ(0, rig.bus.servo(1).torque_jump);
}

TEST_F(Jobs, RebootClearsALatchedError) {
  rig.bus.set_alert(2, 0x20);
  rig.out.write_goals = false;
  rig.run_cycles(3);
  EXPECT_EQ(0x80, rig.fb.error[1] & 0x80);
  ChainJobResult r = rig.run_job(JOB_REBOOT, 0, 2);
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_EQ(1u, rig.bus.count(I_REBOOT));
  EXPECT_EQ(1u, rig.bus.count(I_REBOOT, 2)) << "only the named actuator";
  EXPECT_EQ(0, rig.bus.servo(2).u8(A_HW_ERROR));
  EXPECT_TRUE(rig.chain.online());
  EXPECT_FALSE(rig.chain.torque_on());
  rig.drain_in_flight();
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_EQ(0, rig.fb.error[1]);
  EXPECT_TRUE(rig.fb.read_ok[1]);
}

// mutant chain_job.cpp#u681: the plan's wait is in milliseconds (kReboot waits
// 500 ms after the Reboot before the bring-up talks to the actuators again)
TEST_F(Jobs, RebootWaitsHalfASecondBeforeTheBringUp) {
  rig.out.write_goals = false;
  rig.run_cycles(3);
  size_t first = rig.bus.packets.size();
  ChainJobResult r = rig.run_job(JOB_REBOOT);
  ASSERT_TRUE(r.ok) << r.message;
  ASSERT_EQ(4u, rig.bus.count(I_REBOOT));
  size_t last_reboot = first;
  for (size_t k = first; k < rig.bus.packets.size(); ++k)
    if (rig.bus.packets[k].inst == I_REBOOT) last_reboot = k;
  ASSERT_EQ(I_REBOOT, rig.bus.packets[last_reboot].inst);
  ASSERT_LT(last_reboot + 1, rig.bus.packets.size());
  const PacketRec& next = rig.bus.packets[last_reboot + 1];
  EXPECT_EQ(I_PING, next.inst) << "the bring-up comes next";
  uint32_t gap = next.t_end - rig.bus.packets[last_reboot].t_end;
  EXPECT_GE(gap, 500000u);
  EXPECT_LT(gap, 500000u + 3 * rig.period_us);
}

TEST_F(Jobs, JobsCarryOnWhenThePortTakesPacketsInPieces) {
  rig.bus.tx_capacity = 8;
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_TRUE(r.ok) << r.message;
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_EQ(0, rig.bus.servo(id).torque_jump);
}

TEST_F(Jobs, SecondJobRefusedWhileOneRuns) {
  rig.results.clear();
  ASSERT_TRUE(rig.chain.start_job(JOB_TORQUE_ON, 0, 0));
  EXPECT_TRUE(rig.chain.job_running());
  EXPECT_FALSE(rig.chain.start_job(JOB_TORQUE_OFF, 0, 0));
  ChainJobResult r;
  EXPECT_FALSE(rig.chain.take_result(&r));
  for (int i = 0; i < 200 && rig.results.empty(); ++i) rig.cycle();
  ASSERT_EQ(1u, rig.results.size());
  EXPECT_EQ(JOB_TORQUE_ON, rig.results[0].kind);
  EXPECT_FALSE(rig.chain.take_result(&r)) << "a result is taken once";
}

TEST_F(Baud, EveryActuatorMovedThenThePortThenVerified) {
  size_t p0 = rig.bus.packets.size();
  ChainJobResult r = rig.run_job(JOB_BAUD, 57600);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(57600u, rig.chain.baud());
  EXPECT_EQ(57600u, rig.bus.baud());
  EXPECT_TRUE(all_listen_at(57600));
  // when the port switched
  ASSERT_FALSE(rig.bus.port_bauds.empty());
  EXPECT_EQ(57600u, rig.bus.port_bauds.back().second);
  uint32_t t_switch = rig.bus.port_bauds.back().first;
  for (uint8_t id = 1; id <= 4; ++id) {
    SCOPED_TRACE(int(id));
    bool reg_written = false, pinged = false;
    for (size_t i = p0; i < rig.bus.packets.size(); ++i) {
      const PacketRec& p = rig.bus.packets[i];
      if (p.id != id) continue;
      if (p.inst == I_WRITE && (p.params[0] | (p.params[1] << 8)) == A_BAUD) {
        reg_written = true;
        EXPECT_EQ(1000000u, p.baud) << "Baud Rate written at the old rate";
        EXPECT_EQ(1, p.params[2]);
        EXPECT_LT(static_cast<int32_t>(p.t_end - t_switch), 0) << "written after the port moved";
      }
      if (p.inst == I_PING && p.baud == 57600) {
        pinged = true;
        EXPECT_GT(static_cast<int32_t>(p.t_end - t_switch), 0);
      }
    }
    EXPECT_TRUE(reg_written);
    EXPECT_TRUE(pinged) << "not verified at the new rate";
    EXPECT_EQ(1, rig.bus.servo(id).u8(A_BAUD));
  }
  // the baud move turns torque off; the exchange runs at the new rate
  EXPECT_FALSE(rig.chain.torque_on());
  rig.period_us = 25000;
  ASSERT_TRUE(rig.next_fresh());
  ASSERT_TRUE(rig.next_fresh());
  for (int ch = 0; ch < 4; ++ch) EXPECT_TRUE(rig.fb.read_ok[ch]) << ch;
}

// The chain is left half at one rate, half at another: offline (it was
// online before the move) until a bring-up has reached and read back everyone.
TEST_F(Baud, AnActuatorThatDidNotSwitchIsNamed) {
  rig.bring_up();
  rig.bus.servo(3).stuck_baud = true;
  ChainJobResult r = rig.run_job(JOB_BAUD, 57600);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(JOB_BAUD, r.kind);
  EXPECT_EQ(3, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 3")) << r.message;
  EXPECT_TRUE(contains(r.message, "57600")) << r.message;
  EXPECT_TRUE(r.offline);
  EXPECT_FALSE(rig.chain.online());
  EXPECT_FALSE(rig.chain.start_job(JOB_TORQUE_ON, 0, 0));
}

// The actuator switches after its reply; if that reply is lost, a retry at
// the old rate can never be answered. One lost packet must not fail the
// move: the ping at the new rate is what proves it.
TEST_F(Baud, LostReplyToTheBaudWriteDoesNotFailTheMove) {
  rig.bus.servo(2).drop_reply_to = A_BAUD;
  ChainJobResult r = rig.run_job(JOB_BAUD, 57600);
  EXPECT_TRUE(r.ok) << r.message;
  EXPECT_TRUE(all_listen_at(57600));
  EXPECT_TRUE(rig.bus.servo(3).listen_baud == 57600) << "ID 3 stranded at the old rate";
}

// A rate the board cannot make must be refused before any actuator moves,
// or they are left at a rate nothing here can reach.
TEST_F(Baud, RateThePortCannotMakeIsRefusedBeforeMovingAnyone) {
  rig.bus.forbid_baud(4500000);
  ChainJobResult r = rig.run_job(JOB_BAUD, 4500000);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.message, "4500000")) << r.message;
  EXPECT_EQ(1000000u, rig.bus.baud());
  EXPECT_TRUE(all_listen_at(1000000)) << "actuators moved to a rate the port cannot make";
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_EQ(3, rig.bus.servo(id).u8(A_BAUD)) << int(id);
}

TEST_F(Baud, NotADynamixelRateIsNamed) {
  ChainJobResult r = rig.run_job(JOB_BAUD, 250000);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(0, r.failed_id) << "no actuator is at fault: " << r.message;
  EXPECT_TRUE(contains(r.message, "250000")) << r.message;
  EXPECT_TRUE(rig.bus.writes_to(A_BAUD).empty());
  EXPECT_TRUE(all_listen_at(1000000));
}

TEST_F(ChainTest, ScanFindsEveryIdAtItsBaudAndRestoresThePort) {
  rig.bus.servo(1).listen_baud = 57600;
  rig.bus.servo(2).listen_baud = 57600;
  rig.bus.unplug(4);
  rig.bus.plug(6, 115200);
  rig.bus.servo(6).table[A_FIRMWARE] = 45;
  ChainJobResult r = rig.run_job(JOB_SCAN);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(JOB_SCAN, r.kind);
  const ChainScanHit* hits = nullptr;
  uint8_t n = rig.chain.scan_hits(&hits);
  ASSERT_EQ(4, n);
  struct Want {
    uint8_t id;
    uint32_t baud;
    uint8_t firmware;
  } want[] = {{1, 57600, 46}, {2, 57600, 46}, {6, 115200, 45}, {3, 1000000, 46}};  // rate by rate
  for (int i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(want[i].id, hits[i].id);
    EXPECT_EQ(want[i].baud, hits[i].baud);
    EXPECT_EQ(1010, hits[i].model);
    EXPECT_EQ(want[i].firmware, hits[i].firmware);
  }
  // every Dynamixel rate tried, then back to the configured one
  EXPECT_EQ(1000000u, rig.bus.baud());
  EXPECT_EQ(1000000u, rig.chain.baud());
  std::vector<uint32_t> tried;
  for (size_t i = 0; i < rig.bus.packets.size(); ++i) {
    uint32_t b = rig.bus.packets[i].baud;
    if (tried.empty() || tried.back() != b) tried.push_back(b);
  }
  // torque off at the configured rate first (the watchdog would trip away
  // from it), then the eight Dynamixel rates
  ASSERT_EQ(9u, tried.size());
  EXPECT_EQ(1000000u, tried[0]);
  // and the chain talks at the configured rate again
  rig.out.write_goals = false;
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.fb.read_ok[2]);
}

TEST_F(ChainTest, ScanOfAnEmptyBusFindsNothing) {
  for (uint8_t id = 1; id <= 4; ++id) rig.bus.unplug(id);
  ChainJobResult r = rig.run_job(JOB_SCAN);
  EXPECT_TRUE(r.ok) << r.message;
  const ChainScanHit* hits = nullptr;
  EXPECT_EQ(0, rig.chain.scan_hits(&hits));
  EXPECT_EQ(64u, rig.bus.count(I_PING)) << "IDs 1..8 at 8 rates";
  EXPECT_EQ(1000000u, rig.bus.baud());
}

// A scan leaves the configured rate for long (64 pings over 8 rates): with
// torque on, the actuators' bus watchdog fires and they refuse goals until
// it is written 0. Afterwards the chain must not claim torque on with an
// arm that ignores its goals.
TEST_F(ChainTest, ScanWithTorqueOnLeavesNoArmThatIgnoresItsGoals) {
  rig.bring_up();
  rig.torque_on();
  ChainJobResult r = rig.run_job(JOB_SCAN);
  EXPECT_TRUE(r.ok) << r.message;
  rig.goals(1900, 2100, 2000, 600);
  rig.run_cycles(5);
  if (rig.chain.torque_on()) {
    for (uint8_t id = 1; id <= 4; ++id) {
      SCOPED_TRACE(int(id));
      EXPECT_NE(-1, rig.bus.servo(id).watchdog()) << "bus watchdog fired during the scan";
      int w = rig.bus.last_write(id, A_GOAL);
      ASSERT_GE(w, 0);
      EXPECT_EQ(0, rig.bus.writes[w].result) << "goal refused after the scan";
    }
  }
}
