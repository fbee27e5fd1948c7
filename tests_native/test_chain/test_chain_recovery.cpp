// Online means configured and read back: a servo missing at start, then
// added factory-new, comes online only through a bring-up (`reboot`) that
// writes and verifies all of it; torque on refuses an unchecked chain; a
// servo that goes silent, a failed job or a scan that misses one takes the
// chain offline; a write the servo acknowledges but does not keep is caught.
#include <gtest/gtest.h>

#include "chain_rig.h"

using namespace chaintest;

namespace {

class Recovery : public ChainTest {
 protected:
  // ID 4 as it comes from the box (ID and baud set on the bench, as
  // docs/hardware.md says): Homing Offset 0, limits 0..4095, Return Delay
  // Time 250, Bus Watchdog off.
  void factory_new_gripper() {
    Servo& g = rig.bus.servo(4);
    g.put32(A_HOMING, 0);
    g.put32(A_MIN_POS, 0);
    g.put32(A_MAX_POS, 4095);
    g.table[A_RDT] = 250;
    g.table[A_WATCHDOG] = 0;
    g.table[A_TORQUE] = 0;
    g.raw = 1;  // the horn open
  }
  void expect_gripper_configured() {
    const Servo& g = rig.bus.servo(4);
    EXPECT_EQ(PERSEUS_GRIPPER_ZERO_OFFSET, g.i32(A_HOMING));
    EXPECT_EQ(PERSEUS_GRIPPER_MIN_COUNT + PERSEUS_GRIPPER_ZERO_OFFSET, g.i32(A_MIN_POS));
    EXPECT_EQ(PERSEUS_GRIPPER_MAX_COUNT + PERSEUS_GRIPPER_ZERO_OFFSET, g.i32(A_MAX_POS));
    EXPECT_EQ(0, g.u8(A_RDT));
    EXPECT_EQ(PERSEUS_BUS_WATCHDOG_20MS, g.watchdog());
  }
  // Read-backs of the configuration (their first block, 9..31) sent to id.
  size_t verify_reads(uint8_t id) const {
    size_t n = 0;
    for (const PacketRec& p : rig.bus.packets)
      if (p.inst == I_READ && p.id == id && p.params.size() == 4 && p.params[0] == 9 && p.params[2] == 23) ++n;  // the first of its four blocks
    return n;
  }
};

}  // namespace

// The scenario: missing at start, added later (factory-new), scan and
// torque on succeed but the chain is not online; reboot marked it online
// without configuring it (Homing Offset 0, limits 0..4095).
TEST_F(Recovery, ServoMissingAtStartThenAddedFactoryNewComesOnlineOnlyConfigured) {
  rig.bus.unplug(4);
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  ASSERT_FALSE(r.ok);
  EXPECT_TRUE(r.offline);
  EXPECT_FALSE(rig.chain.online());

  rig.bus.plug(4, 1000000);
  factory_new_gripper();
  ChainJobResult scan = rig.run_job(JOB_SCAN);
  EXPECT_TRUE(scan.ok) << scan.message;
  EXPECT_FALSE(rig.chain.online()) << "a scan configures nothing";
  EXPECT_FALSE(rig.chain.start_job(JOB_TORQUE_ON, 0, 0)) << "torque on for an unchecked chain";
  rig.run_cycles(5);
  EXPECT_EQ(-1, rig.bus.first_write(4, A_TORQUE, 1));

  ChainJobResult rb = rig.run_job(JOB_REBOOT);
  ASSERT_TRUE(rb.ok) << rb.message;
  EXPECT_FALSE(rb.offline);
  EXPECT_TRUE(rig.chain.online());
  EXPECT_GE(rig.bus.count(I_REBOOT, 4), 1u);
  expect_gripper_configured();
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_GE(verify_reads(id), 1u) << "ID " << int(id) << " not read back";
  // the gripper's file count is right: horn open at raw 1 reads file count 1
  ChainFeedback fb;
  rig.chain.last_feedback(&fb);
  EXPECT_EQ(1, fb.present[3]);
  rig.torque_on();
  EXPECT_EQ(0, rig.bus.servo(4).torque_jump);
}

// A bring-up of a whole chain of factory-new servos writes and reads back all.
TEST_F(Recovery, FactoryNewChainIsConfiguredAndReadBack) {
  for (uint8_t id = 1; id <= 4; ++id) {
    Servo& s = rig.bus.servo(id);
    s.put32(A_HOMING, 0);
    s.put32(A_MIN_POS, 0);
    s.put32(A_MAX_POS, 4095);
  }
  rig.bring_up();
  expect_gripper_configured();
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_EQ(1u, verify_reads(id)) << "ID " << int(id);
}

// A servo that answers "ok" to a write but keeps its old value (it happens
// with an EEPROM write the firmware version ignores, or a swapped servo in
// the middle of the bring-up): the read-back names it and the register.
TEST_F(Recovery, WriteAcknowledgedButNotKeptFailsTheBringUpNamingIt) {
  rig.bus.servo(4).forget_addr = A_HOMING;
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(4, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 4 (gripper): Homing Offset (address 20) reads 0, expected 1024")) << r.message;
  EXPECT_FALSE(rig.chain.online());
  EXPECT_FALSE(rig.chain.start_job(JOB_TORQUE_ON, 0, 0));
}

// Every run's torque on reads the configuration back before anything moves:
// a servo changed behind the chain's back (here: by hand) is refused.
TEST_F(Recovery, TorqueOnRefusesAConfigurationThatChangedSinceBringUp) {
  rig.bring_up();
  rig.bus.servo(2).put32(A_MAX_POS, 4095);
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.message, "ID 2 (R1): Max Position Limit (address 48) reads 4095, expected 3072")) << r.message;
  EXPECT_FALSE(rig.chain.torque_on());
  EXPECT_FALSE(rig.chain.online());
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_EQ(-1, rig.bus.first_write(id, A_TORQUE, 1)) << "ID " << int(id);
  // the recovery: reboot configures it again
  ChainJobResult rb = rig.run_job(JOB_REBOOT);
  ASSERT_TRUE(rb.ok) << rb.message;
  EXPECT_EQ(PERSEUS_JOINT_MAX_COUNT, rig.bus.servo(2).i32(A_MAX_POS));
  rig.torque_on();
}

// status must say offline once the servos vanish.
TEST_F(Recovery, ScanThatMissesAConfiguredServoTakesTheChainOffline) {
  rig.bring_up();
  for (uint8_t id = 1; id <= 4; ++id) rig.bus.unplug(id);
  ChainJobResult scan = rig.run_job(JOB_SCAN);
  EXPECT_TRUE(scan.ok) << scan.message;
  const ChainScanHit* hits = nullptr;
  EXPECT_EQ(0, rig.chain.scan_hits(&hits));
  EXPECT_FALSE(rig.chain.online());
  EXPECT_TRUE(scan.offline);
}

TEST_F(Recovery, ScanThatFindsTheWholeChainKeepsItOnline) {
  rig.bring_up();
  ChainJobResult scan = rig.run_job(JOB_SCAN);
  EXPECT_TRUE(scan.ok) << scan.message;
  EXPECT_TRUE(rig.chain.online());
}

TEST_F(Recovery, ServoSilentInThePeriodicExchangeTakesTheChainOffline) {
  rig.bring_up();
  rig.drain_in_flight();
  rig.bus.unplug(3);
  uint32_t t0 = rig.bus.now;
  while (rig.bus.now - t0 < (PERSEUS_OFFLINE_SILENCE_MS - 50) * 1000u) ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.chain.online()) << "lost replies for a while are the run's business";
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rig.next_fresh());
  EXPECT_FALSE(rig.chain.online());
  // back on the bus (power-cycled, or another servo): still offline until a bring-up
  rig.bus.plug(3, 1000000);
  rig.run_cycles(50);
  EXPECT_FALSE(rig.chain.online());
  ChainJobResult rb = rig.run_job(JOB_REBOOT);
  ASSERT_TRUE(rb.ok) << rb.message;
  EXPECT_TRUE(rig.chain.online());
}

// The silence before a recovery is not counted after it: a servo that was
// unplugged, plugged back and brought up again (every value read back) and
// then misses one periodic reply is one lost reply, not a second of silence.
// (It was: its silence clock still ran from before, and the chain went
// offline at the first miss; a loaded CI machine's late reply did it.)
TEST_F(Recovery, OneMissAfterARecoveryDoesNotTakeTheChainOfflineAgain) {
  rig.bring_up();
  rig.drain_in_flight();
  rig.bus.unplug(3);
  uint32_t t0 = rig.bus.now;
  while (rig.bus.now - t0 < (PERSEUS_OFFLINE_SILENCE_MS + 50) * 1000u) ASSERT_TRUE(rig.next_fresh());
  ASSERT_FALSE(rig.chain.online());
  rig.bus.plug(3, 1000000);
  ChainJobResult rb = rig.run_job(JOB_REBOOT);
  ASSERT_TRUE(rb.ok) << rb.message;
  ASSERT_TRUE(rig.chain.online());
  rig.bus.servo(3).drop = 1;  // the first periodic reply after it is lost on the wire
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(rig.next_fresh());
    EXPECT_TRUE(rig.chain.online()) << "exchange " << i;
  }
  EXPECT_EQ(0, rig.bus.servo(3).drop);  // the reply was dropped
}

// The same for a scan that finds every configured actuator where it should
// be: it answered, so the silence before the scan is over. A servo silent
// for most of the offline limit, then found by the scan, that misses the
// first periodic reply after it is one lost reply, not a second of silence.
TEST_F(Recovery, OneMissAfterAScanThatFoundEveryoneDoesNotTakeTheChainOffline) {
  rig.bring_up();
  rig.drain_in_flight();
  rig.bus.unplug(3);
  uint32_t t0 = rig.bus.now;
  while (rig.bus.now - t0 < (PERSEUS_OFFLINE_SILENCE_MS - 50) * 1000u) ASSERT_TRUE(rig.next_fresh());
  ASSERT_TRUE(rig.chain.online());
  rig.bus.plug(3, 1000000);
  ChainJobResult scan = rig.run_job(JOB_SCAN);
  ASSERT_TRUE(scan.ok) << scan.message;
  ASSERT_TRUE(rig.chain.online());
  ASSERT_GE(rig.bus.now - t0, PERSEUS_OFFLINE_SILENCE_MS * 1000u) << "the scan is too short for this test";
  rig.bus.servo(3).drop = 1;  // the first periodic reply after it is lost on the wire
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(rig.next_fresh());
    EXPECT_TRUE(rig.chain.online()) << "exchange " << i;
  }
  EXPECT_EQ(0, rig.bus.servo(3).drop);  // the reply was dropped
}

// A torque on that lost a reply changed no configuration; the next one reads
// it all back before anything moves.
TEST_F(Recovery, TorqueOnFailingOnALostReplyKeepsTheChainOnlineAndTheNextReadsBack) {
  rig.bring_up();
  rig.bus.unplug(2);
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.offline);
  EXPECT_TRUE(rig.chain.online());
  rig.bus.plug(2, 1000000);
  size_t reads = verify_reads(2);
  rig.torque_on();
  EXPECT_EQ(reads + 1, verify_reads(2));
}

// A bring-up that fails half-way (after the first writes) leaves it offline,
// even if the chain was online before.
TEST_F(Recovery, BringUpFailingHalfWayLeavesTheChainOffline) {
  rig.bring_up();
  rig.bus.servo(3).refuse_addr = A_MAX_POS;
  rig.bus.servo(3).refuse_addr_result = 7;
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(rig.chain.online());
}
