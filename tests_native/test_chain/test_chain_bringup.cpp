// Bring-up: ping and model check of every ID, the configuration written in
// bus counts, the Bus Watchdog armed last, torque left off, and failures
// that name the actuator (and the baud) concerned.
#include <gtest/gtest.h>

#include "chain_plan.h"
#include "chain_rig.h"

using namespace chaintest;

namespace {

class Bringup : public ChainTest {
 protected:
  // Servos left in a state unlike the one the chain wants, so every
  // configured value has to be written to be seen.
  void scramble() {
    for (uint8_t id = 1; id <= 4; ++id) {
      Servo& s = rig.bus.servo(id);
      s.table[A_DRIVE_MODE] = 5;
      s.table[A_OPERATING_MODE] = 4;
      s.put32(A_HOMING, 77);
      s.put32(A_MIN_POS, 10);
      s.put32(A_MAX_POS, 4000);
      s.put32(A_PROFILE_ACC, 50);
      s.put32(A_PROFILE_VEL, 120);
    }
  }
};

}  // namespace

TEST_F(Bringup, PingsEveryIdAndWritesTheConfiguration) {
  scramble();
  rig.cfg.return_delay_us = 20;
  rig.configure();
  rig.bring_up();
  EXPECT_FALSE(rig.chain.torque_on());
  for (uint8_t id = 1; id <= 4; ++id) {
    SCOPED_TRACE(int(id));
    const Servo& s = rig.bus.servo(id);
    EXPECT_GE(rig.bus.count(I_PING, id), 1u);
    EXPECT_EQ(10, s.u8(A_RDT)) << "Return Delay Time is in 2 us units";
    EXPECT_EQ(3, s.u8(A_OPERATING_MODE));
    EXPECT_EQ(0, s.u8(A_DRIVE_MODE));
    EXPECT_EQ(0, s.i32(A_PROFILE_ACC));
    EXPECT_EQ(0, s.i32(A_PROFILE_VEL));
    EXPECT_EQ(PERSEUS_BUS_WATCHDOG_20MS, s.watchdog());
    EXPECT_EQ(0, s.u8(A_TORQUE));
    EXPECT_EQ(2, s.u8(A_SRL));
  }
  for (uint8_t id = 1; id <= 3; ++id) {
    const Servo& s = rig.bus.servo(id);
    EXPECT_EQ(0, s.i32(A_HOMING)) << "joint " << int(id);
    EXPECT_EQ(PERSEUS_JOINT_MIN_COUNT, s.i32(A_MIN_POS));
    EXPECT_EQ(PERSEUS_JOINT_MAX_COUNT, s.i32(A_MAX_POS));
  }
  const Servo& g = rig.bus.servo(4);
  EXPECT_EQ(PERSEUS_GRIPPER_ZERO_OFFSET, g.i32(A_HOMING));
  EXPECT_EQ(PERSEUS_GRIPPER_MIN_COUNT + PERSEUS_GRIPPER_ZERO_OFFSET, g.i32(A_MIN_POS));
  EXPECT_EQ(PERSEUS_GRIPPER_MAX_COUNT + PERSEUS_GRIPPER_ZERO_OFFSET, g.i32(A_MAX_POS));
  // nothing the chain wrote was refused
  for (size_t i = 0; i < rig.bus.writes.size(); ++i)
    EXPECT_EQ(0, rig.bus.writes[i].result) << "write of " << rig.bus.writes[i].addr << " to ID "
                                           << int(rig.bus.writes[i].id);
}

TEST_F(Bringup, BusWatchdogIsArmedLast) {
  scramble();
  rig.bring_up();
  const uint16_t config[] = {A_RDT, A_OPERATING_MODE, A_DRIVE_MODE, A_HOMING, A_MIN_POS,
                             A_MAX_POS, A_PROFILE_ACC, A_PROFILE_VEL, A_TORQUE, A_SRL};
  for (uint8_t id = 1; id <= 4; ++id) {
    SCOPED_TRACE(int(id));
    int armed = rig.bus.last_write(id, A_WATCHDOG);
    ASSERT_GE(armed, 0);
    EXPECT_EQ(PERSEUS_BUS_WATCHDOG_20MS, rig.bus.writes[armed].value);
    // disarmed before the EEPROM is touched: a slow bring-up must not trip it
    int disarmed = rig.bus.first_write(id, A_WATCHDOG, 0);
    ASSERT_GE(disarmed, 0);
    for (size_t k = 0; k < sizeof config / sizeof config[0]; ++k) {
      int w = rig.bus.last_write(id, config[k]);
      ASSERT_GE(w, 0) << "address " << config[k] << " never written";
      EXPECT_LT(w, armed) << "address " << config[k] << " written after the watchdog was armed";
      if (config[k] != A_SRL && config[k] != A_TORQUE) {
        EXPECT_GT(w, disarmed) << "address " << config[k] << " written while the watchdog ran";
      }
    }
  }
}

TEST_F(Bringup, TurnsTorqueOffBeforeTheLockedEeprom) {
  for (uint8_t id = 1; id <= 4; ++id) rig.bus.servo(id).table[A_TORQUE] = 1;
  scramble();
  rig.bring_up();
  EXPECT_FALSE(rig.chain.torque_on());
  for (uint8_t id = 1; id <= 4; ++id) {
    EXPECT_EQ(0, rig.bus.servo(id).u8(A_TORQUE));
    EXPECT_EQ(3, rig.bus.servo(id).u8(A_OPERATING_MODE)) << "EEPROM write refused for ID " << int(id);
  }
}

TEST_F(Bringup, RefusesAWrongModelNamingTheId) {
  Servo& s = rig.bus.servo(3);
  s.table[A_MODEL] = 1000 & 0xFF;  // an XH430-W350
  s.table[A_MODEL + 1] = 1000 >> 8;
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(JOB_BRINGUP, r.kind);
  EXPECT_EQ(3, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 3")) << r.message;
  EXPECT_TRUE(contains(r.message, "1000")) << r.message;
  EXPECT_FALSE(rig.chain.online());
  EXPECT_TRUE(rig.bus.writes.empty()) << "configured a chain with a foreign actuator";
}

TEST_F(Bringup, MissingIdIsNamedWithTheBaud) {
  rig.bus.unplug(2);
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(2, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 2")) << r.message;
  EXPECT_TRUE(contains(r.message, "1000000")) << r.message;
  // one ping and two retries, then the boot wait: up to 12 more, 100 ms
  // apart (the retry count is shared, so at least the boot tries)
  EXPECT_GE(rig.bus.count(I_PING, 2), 1u + PERSEUS_BOOT_PING_TRIES);
  EXPECT_LE(rig.bus.count(I_PING, 2), 3u + PERSEUS_BOOT_PING_TRIES);
  EXPECT_FALSE(rig.chain.online());
}

// Actuators powered with the board boot later than it: bring-up waits for them.
TEST_F(Bringup, WaitsForActuatorsStillBooting) {
  for (uint8_t id = 1; id <= 4; ++id) rig.bus.unplug(id);
  ASSERT_TRUE(rig.chain.start_job(JOB_BRINGUP, 0, 0));
  for (int i = 0; i < 50; ++i) rig.cycle();  // 0.5 s of silence
  for (uint8_t id = 1; id <= 4; ++id) rig.bus.plug(id, 1000000);
  size_t before = rig.results.size();
  for (int i = 0; i < 5000 && rig.results.size() == before; ++i) rig.cycle();
  ASSERT_EQ(before + 1, rig.results.size());
  EXPECT_TRUE(rig.results.back().ok) << rig.results.back().message;
  EXPECT_TRUE(rig.chain.online());
}

class BringupSlow : public ChainTest {
 protected:
  BringupSlow() : ChainTest(57600) {}
};

TEST_F(BringupSlow, MissingIdAtAnotherBaudIsNamedWithThatBaud) {
  rig.bus.servo(4).listen_baud = 1000000;  // left at another rate
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(4, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 4")) << r.message;
  EXPECT_TRUE(contains(r.message, "57600")) << r.message;
}

TEST_F(Bringup, GripperOffsetAndLimitsFollowTheConfiguration) {
  rig.cfg.gripper_offset = 1500;
  rig.cfg.min_count[0] = 1100;
  rig.cfg.max_count[0] = 3000;
  rig.cfg.min_count[3] = 1;
  rig.cfg.max_count[3] = 1025;
  rig.configure();
  rig.bus.servo(1).raw = 1234;
  rig.bus.servo(4).raw = 600;  // horn near the encoder's zero
  rig.bring_up();
  const Servo& g = rig.bus.servo(4);
  EXPECT_EQ(1500, g.i32(A_HOMING));
  EXPECT_EQ(1501, g.i32(A_MIN_POS));
  EXPECT_EQ(2525, g.i32(A_MAX_POS));
  EXPECT_EQ(0, rig.bus.servo(1).i32(A_HOMING));
  EXPECT_EQ(1100, rig.bus.servo(1).i32(A_MIN_POS));
  EXPECT_EQ(3000, rig.bus.servo(1).i32(A_MAX_POS));
  // bring-up reads the pose: file counts = bus counts - offset
  ChainFeedback fb;
  rig.chain.last_feedback(&fb);
  EXPECT_TRUE(fb.valid);
  EXPECT_EQ(1234, fb.present[0]);
  EXPECT_EQ(600, fb.present[3]);
}

TEST_F(Bringup, ServoRefusalIsNamedAndNotRetried) {
  rig.bus.servo(2).refuse_addr = A_HOMING;
  rig.bus.servo(2).refuse_addr_result = 7;  // access error
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(2, r.failed_id);
  EXPECT_TRUE(contains(r.message, "ID 2")) << r.message;
  EXPECT_TRUE(contains(r.message, "Homing Offset")) << r.message;
  EXPECT_EQ(1u, rig.bus.writes_to(A_HOMING, 2).size()) << "a refusal is an answer: no retry";
  EXPECT_TRUE(rig.bus.writes_to(A_HOMING, 3).empty()) << "went on after a failure";
  EXPECT_FALSE(rig.chain.online());
}

TEST_F(Bringup, LowStatusReturnLevelsAreRaisedFirst) {
  rig.bus.servo(2).table[A_SRL] = 1;  // answers reads only
  rig.bus.servo(3).table[A_SRL] = 0;  // answers pings only
  rig.bring_up();
  EXPECT_EQ(2, rig.bus.servo(2).u8(A_SRL));
  EXPECT_EQ(2, rig.bus.servo(3).u8(A_SRL));
  EXPECT_EQ(3, rig.bus.servo(3).u8(A_OPERATING_MODE));
}

TEST_F(Bringup, OneCorruptAndOneLostReplyAreRetried) {
  rig.bus.servo(1).corrupt = 1;
  rig.bus.servo(4).drop = 2;
  rig.bring_up();
  EXPECT_EQ(3u, rig.bus.count(I_PING, 4)) << "two lost replies, three pings";
  EXPECT_EQ(2u, rig.bus.count(I_PING, 1));
}

// --- issue 21 §5: every control-table entry the firmware relies on is
// written and read back. The list is the test's own, from the XH430-W210
// e-manual (addresses, sizes, factory values), not chain.cpp's.
namespace {

struct Relied {
  uint16_t addr;
  uint8_t size;
  const char* name;
  int32_t joint;      // what it must hold on a joint (R0..R2) ...
  int32_t gripper;    // ... and on the gripper (default configuration)
  int32_t foreign;    // what another program might have left in it
};

const Relied kRelied[] = {
    {9, 1, "Return Delay Time", 0, 0, 250},
    {10, 1, "Drive Mode", 0, 0, 1},
    {11, 1, "Operating Mode", 3, 3, 4},
    {12, 1, "Secondary ID", 255, 255, 1},
    {20, 4, "Homing Offset", 0, PERSEUS_GRIPPER_ZERO_OFFSET, 77},
    {31, 1, "Temperature Limit", 80, 80, 99},
    {36, 2, "PWM Limit", 885, 885, 450},
    {38, 2, "Current Limit", 648, 648, 100},
    {44, 4, "Velocity Limit", 360, 360, 40},
    {48, 4, "Max Position Limit", PERSEUS_JOINT_MAX_COUNT, PERSEUS_GRIPPER_MAX_COUNT + PERSEUS_GRIPPER_ZERO_OFFSET, 4095},
    {52, 4, "Min Position Limit", PERSEUS_JOINT_MIN_COUNT, PERSEUS_GRIPPER_MIN_COUNT + PERSEUS_GRIPPER_ZERO_OFFSET, 0},
    {63, 1, "Shutdown", 52, 52, 0},
    {80, 2, "Position D Gain", 0, 0, 40},
    {82, 2, "Position I Gain", 0, 0, 30},
    {84, 2, "Position P Gain", 900, 900, 150},
    {88, 2, "Feedforward 2nd Gain", 0, 0, 20},
    {90, 2, "Feedforward 1st Gain", 0, 0, 10},
    {100, 2, "Goal PWM", 885, 885, 300},
    {108, 4, "Profile Acceleration", 0, 0, 50},
    {112, 4, "Profile Velocity", 0, 0, 120},
};

void put(Servo& s, const Relied& e, int32_t v) {
  for (uint8_t k = 0; k < e.size; ++k) s.table[e.addr + k] = static_cast<uint8_t>(static_cast<uint32_t>(v) >> (8 * k));
}
int32_t get(const Servo& s, const Relied& e) {
  uint32_t v = 0;
  for (uint8_t k = 0; k < e.size; ++k) v |= static_cast<uint32_t>(s.table[e.addr + k]) << (8 * k);
  return static_cast<int32_t>(v);
}

}  // namespace

// Servos left by another program with PWM Limit 450, P gain 150, a Secondary
// ID, and every other relied-on entry changed: bring-up rewrites all of them
// (the EEPROM ones with torque off), nothing is refused, and the read-back
// passes. Before, PWM Limit, the gains, the limits and Secondary ID were
// neither written nor checked.
TEST_F(Bringup, EveryEntryTheFirmwareReliesOnIsRewritten) {
  for (uint8_t id = 1; id <= 4; ++id)
    for (const Relied& e : kRelied) put(rig.bus.servo(id), e, e.foreign);
  rig.bring_up();
  for (uint8_t id = 1; id <= 4; ++id) {
    const Servo& s = rig.bus.servo(id);
    for (const Relied& e : kRelied)
      EXPECT_EQ(id == 4 ? e.gripper : e.joint, get(s, e)) << "ID " << int(id) << " " << e.name;
    EXPECT_EQ(2, s.u8(A_PROTOCOL));
  }
  for (const WriteRec& w : rig.bus.writes)
    EXPECT_EQ(0, w.result) << "write of " << w.addr << " to ID " << int(w.id);
}

// Each relied-on entry in turn, on one servo, keeps another program's value
// although its write was acknowledged: bring-up fails naming the actuator,
// the entry, its address and both values, and the chain stays offline.
TEST(BringupReadBack, AnyReliedOnEntryThatDoesNotHoldItsValueIsNamed) {
  for (const Relied& e : kRelied) {
    for (uint8_t id : {2, 4}) {
      ChainRig rig;
      Servo& s = rig.bus.servo(id);
      put(s, e, e.foreign);
      s.forget_addr = e.addr;
      ChainJobResult r = rig.run_job(JOB_BRINGUP);
      const int32_t want = id == 4 ? e.gripper : e.joint;
      char text[160];
      snprintf(text, sizeof text, "ID %d (%s): %s (address %d) reads %d, expected %d", id, id == 4 ? "gripper" : "R1",
               e.name, e.addr, static_cast<int>(e.foreign), static_cast<int>(want));
      // a PWM Limit kept at 450 shows first as the Goal PWM of 885 written
      // after it refused (data range): that names it too
      if (e.addr == A_PWM_LIMIT)
        snprintf(text, sizeof text, "ID %d (%s): refused Goal PWM := 885 (result 4)", id, id == 4 ? "gripper" : "R1");
      EXPECT_FALSE(r.ok) << e.name;
      EXPECT_EQ(id, r.failed_id) << e.name;
      EXPECT_TRUE(contains(r.message, text)) << r.message << "\nwanted: " << text;
      EXPECT_TRUE(r.offline) << e.name;
      EXPECT_FALSE(rig.chain.online()) << e.name;
    }
  }
}

// Between runs another program lowers a RAM entry (P gain 150, Goal PWM 300):
// the torque on of the next run reads it back and refuses, naming it.
TEST_F(Bringup, TorqueOnRefusesADriveChangedSinceBringUp) {
  rig.bring_up();
  rig.bus.servo(3).put16(A_POS_P_GAIN, 150);
  ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.message, "ID 3 (R2): Position P Gain (address 84) reads 150, expected 900")) << r.message;
  EXPECT_FALSE(rig.chain.online());
  ChainJobResult rb = rig.run_job(JOB_BRINGUP);
  ASSERT_TRUE(rb.ok) << rb.message;
  EXPECT_EQ(900, rig.bus.servo(3).u16(A_POS_P_GAIN));
  rig.bus.servo(1).put16(A_GOAL_PWM, 300);
  r = rig.run_job(JOB_TORQUE_ON);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.message, "ID 1 (R0): Goal PWM (address 100) reads 300, expected 885")) << r.message;
}

// The drive follows the configuration (the stall check's threshold uses the same numbers).
TEST_F(Bringup, DriveLimitsAndGainsFollowTheConfiguration) {
  rig.cfg.pwm_limit = 600;
  rig.cfg.current_limit = 500;
  rig.cfg.velocity_limit = 200;
  rig.cfg.position_p_gain = 640;
  rig.cfg.position_i_gain = 5;
  rig.cfg.position_d_gain = 7;
  rig.configure();
  rig.bring_up();
  for (uint8_t id = 1; id <= 4; ++id) {
    const Servo& s = rig.bus.servo(id);
    EXPECT_EQ(600, s.u16(A_PWM_LIMIT));
    EXPECT_EQ(600, s.u16(A_GOAL_PWM));
    EXPECT_EQ(500, s.u16(A_CURRENT_LIMIT));
    EXPECT_EQ(200, s.i32(A_VELOCITY_LIMIT));
    EXPECT_EQ(640, s.u16(A_POS_P_GAIN));
    EXPECT_EQ(5, s.u16(A_POS_I_GAIN));
    EXPECT_EQ(7, s.u16(A_POS_D_GAIN));
  }
}

// The read-back is four block Reads, one a cycle (one 107-byte Read was
// 12 k cycles of one control interrupt): every entry bring-up writes or a
// read-back checks lies wholly in exactly one block, the blocks do not
// overlap, and each reply fits the master's whole-packet chunk.
TEST(ReadBack, EveryCheckedEntryInOneBlock) {
  using namespace chain_plan;
  auto in_one = [](const dxl::Entry& e) {
    int n = 0;
    for (uint8_t b = 0; b < kVerifyBlockCount; ++b)
      if (e.address >= kVerifyBlocks[b].first && e.address + e.size <= kVerifyBlocks[b].first + kVerifyBlocks[b].len)
        ++n;
    return n;
  };
  for (uint8_t k = 0; k < kSettingCount; ++k) {
    EXPECT_EQ(1, in_one(*kSettings[k].entry)) << kSettings[k].entry->name;
    EXPECT_LT(verify_block_of(*kSettings[k].entry), kVerifyBlockCount) << kSettings[k].entry->name;
  }
  for (const Check& c : kBringupChecks) EXPECT_EQ(1, in_one(*c.entry)) << c.entry->name;
  for (const Check& c : kTorqueOnChecks) EXPECT_EQ(1, in_one(*c.entry)) << c.entry->name;
  for (uint8_t b = 0; b < kVerifyBlockCount; ++b) {
    EXPECT_LE(dxl::STATUS_OVERHEAD + kVerifyBlocks[b].len, DXL_RX_CHUNK);
    if (b > 0) {
      EXPECT_GE(kVerifyBlocks[b].first, kVerifyBlocks[b - 1].first + kVerifyBlocks[b - 1].len);
    }
  }
}

// Each block is its own Read, and a bring-up sends every one of them to
// every actuator, in block order.
TEST(ReadBack, BringUpReadsEveryBlockFromEveryActuator) {
  using namespace chain_plan;
  ChainRig rig;
  ChainJobResult r = rig.run_job(JOB_BRINGUP);
  ASSERT_TRUE(r.ok) << r.message;
  for (uint8_t id = 1; id <= 4; ++id) {
    std::vector<uint16_t> firsts;
    for (const PacketRec& p : rig.bus.packets)
      if (p.inst == I_READ && p.id == id && p.params.size() == 4) {
        firsts.push_back(static_cast<uint16_t>(p.params[0] | p.params[1] << 8));
        const uint16_t len = static_cast<uint16_t>(p.params[2] | p.params[3] << 8);
        ASSERT_EQ(kVerifyBlocks[firsts.size() - 1].len, len) << "ID " << int(id);
      }
    ASSERT_EQ(size_t(kVerifyBlockCount), firsts.size()) << "ID " << int(id);
    for (uint8_t b = 0; b < kVerifyBlockCount; ++b) EXPECT_EQ(kVerifyBlocks[b].first, firsts[b]);
  }
}

// Beside the settings, the read-back checks the Bus Watchdog (armed after
// bring-up, disarmed before every torque on): a servo that acknowledges the
// write but keeps its old value is named, at bring-up and at torque on.
TEST(BringupReadBack, ABusWatchdogThatDoesNotHoldIsNamed) {
  {
    ChainRig rig;
    rig.bus.servo(2).forget_addr = A_WATCHDOG;
    ChainJobResult r = rig.run_job(JOB_BRINGUP);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(2, r.failed_id);
    char text[96];
    snprintf(text, sizeof text, "ID 2 (R1): Bus Watchdog (address 98) reads 0, expected %d", PERSEUS_BUS_WATCHDOG_20MS);
    EXPECT_TRUE(contains(r.message, text)) << r.message;
    EXPECT_FALSE(rig.chain.online());
  }
  {
    ChainRig rig;
    ChainJobResult up = rig.run_job(JOB_BRINGUP);
    ASSERT_TRUE(up.ok) << up.message;
    rig.bus.servo(3).forget_addr = A_WATCHDOG;  // keeps the armed value through torque on's disarm
    ChainJobResult r = rig.run_job(JOB_TORQUE_ON);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(3, r.failed_id);
    char text[96];
    snprintf(text, sizeof text, "ID 3 (R2): Bus Watchdog (address 98) reads %d, expected 0", PERSEUS_BUS_WATCHDOG_20MS);
    EXPECT_TRUE(contains(r.message, text)) << r.message;
    EXPECT_FALSE(rig.chain.torque_on());
  }
}
