// The periodic exchange: goals out in bus counts, positions back in file
// counts, per-channel health after lost, corrupt, alert and refused replies,
// and a bus that is never talked over.
#include <gtest/gtest.h>

#include "chain_rig.h"

using namespace chaintest;

namespace {

// Every exchange test runs twice: with Fast Sync Read (every actuator's
// firmware has it) and with Sync Read (one actuator's firmware is older).
class Exchange : public ChainTest, public ::testing::WithParamInterface<bool> {
 protected:
  void SetUp() override {
    if (!GetParam()) rig.bus.servo(3).table[A_FIRMWARE] = FAST_SYNC_FIRMWARE - 1;
    rig.bring_up();
    rig.torque_on();
    ASSERT_EQ(GetParam(), rig.chain.fast_read());
  }
  uint8_t read_inst() const { return GetParam() ? I_FAST_SYNC_READ : I_SYNC_READ; }
};

}  // namespace

TEST_P(Exchange, GoalsInBusCountsPresentInFileCounts) {
  rig.goals(1500, 2500, 2048, 700);
  ASSERT_TRUE(rig.next_fresh());
  ASSERT_TRUE(rig.next_fresh());  // the read after the goals were taken
  EXPECT_EQ(1500, rig.bus.servo(1).goal());
  EXPECT_EQ(2500, rig.bus.servo(2).goal());
  EXPECT_EQ(2048, rig.bus.servo(3).goal());
  EXPECT_EQ(700 + PERSEUS_GRIPPER_ZERO_OFFSET, rig.bus.servo(4).goal()) << "gripper goal + offset";
  // the gripper's bus position is raw + Homing Offset; the chain takes the offset off again
  EXPECT_EQ(700 + PERSEUS_GRIPPER_ZERO_OFFSET, rig.bus.servo(4).present_position());
  EXPECT_TRUE(rig.fb.valid);
  const int32_t want[4] = {1500, 2500, 2048, 700};
  for (int ch = 0; ch < 4; ++ch) {
    EXPECT_TRUE(rig.fb.read_ok[ch]);
    EXPECT_EQ(want[ch], rig.fb.present[ch]) << "channel " << ch;
    EXPECT_EQ(0, rig.fb.misses[ch]);
    EXPECT_EQ(0, rig.fb.corrupt[ch]);
    EXPECT_EQ(0, rig.fb.error[ch]);
  }
}

// Present Current is signed and sits at the start of the block, Present
// Position six bytes on: both come back as the actuators report them.
TEST_P(Exchange, PresentCurrentAndPositionComeOutOfTheBlock) {
  const int16_t amps[4] = {-300, 150, -1, 1193};
  for (int ch = 0; ch < 4; ++ch) rig.bus.servo(ch + 1).current = amps[ch];
  rig.goals(1500, 2500, 2048, 700);
  ASSERT_TRUE(rig.next_fresh());
  ASSERT_TRUE(rig.next_fresh());
  const int32_t want[4] = {1500, 2500, 2048, 700};
  for (int ch = 0; ch < 4; ++ch) {
    EXPECT_EQ(amps[ch], rig.fb.current[ch]) << "channel " << ch;
    EXPECT_EQ(want[ch], rig.fb.present[ch]) << "channel " << ch;
  }
}

TEST_P(Exchange, OneSyncWriteAndOneReadPerCycle) {
  rig.goals(2000, 2000, 2000, 500);
  rig.cycle();  // the cycle that ended the job did not send; this one does
  size_t w0 = rig.bus.count(I_SYNC_WRITE), r0 = rig.bus.count(read_inst());
  uint32_t e0 = rig.chain.exchanges();
  rig.run_cycles(50);
  EXPECT_EQ(50u, rig.bus.count(I_SYNC_WRITE) - w0);
  EXPECT_EQ(50u, rig.bus.count(read_inst()) - r0);
  EXPECT_EQ(50u, rig.chain.exchanges() - e0);
  EXPECT_EQ(0u, rig.chain.busy_cycles());
  // the goals were written to Goal Position (116), 4 bytes, every ID listed
  const PacketRec& p = rig.bus.packets.back();
  ASSERT_EQ(read_inst(), p.inst);
  ASSERT_EQ(8u, p.params.size());
  // one block: Present Current (126) through Present Position (132..135)
  EXPECT_EQ(A_CURRENT, p.params[0] | (p.params[1] << 8));
  EXPECT_EQ(10, p.params[2] | (p.params[3] << 8));
  const PacketRec& w = rig.bus.packets[rig.bus.packets.size() - 2];
  ASSERT_EQ(I_SYNC_WRITE, w.inst);
  EXPECT_EQ(A_GOAL, w.params[0] | (w.params[1] << 8));
  EXPECT_EQ(4u + 4u * 5u, w.params.size());
}

TEST_P(Exchange, ReadOnlyCyclesSendNoGoals) {
  rig.out.write_goals = false;
  size_t w0 = rig.bus.count(I_SYNC_WRITE);
  rig.run_cycles(20);
  EXPECT_EQ(w0, rig.bus.count(I_SYNC_WRITE));
  EXPECT_TRUE(rig.fb.fresh);
  EXPECT_TRUE(rig.fb.valid);
}

TEST_P(Exchange, LostRepliesCountMissesOnTheirChannelOnly) {
  rig.goals(2100, 2000, 2000, 500);
  ASSERT_TRUE(rig.next_fresh());
  int32_t last = rig.fb.present[2];
  rig.bus.servo(3).drop = 2;
  rig.drain_in_flight();
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_FALSE(rig.fb.read_ok[2]);
  EXPECT_EQ(1, rig.fb.misses[2]);
  EXPECT_EQ(last, rig.fb.present[2]) << "the last good value is kept";
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_EQ(2, rig.fb.misses[2]);
  for (int ch : {0, 1, 3}) {
    EXPECT_TRUE(rig.fb.read_ok[ch]) << ch;
    EXPECT_EQ(0, rig.fb.misses[ch]) << ch;
  }
  EXPECT_TRUE(rig.fb.valid);
  // a good reply takes back half a miss: the count decays, it is not wiped,
  // so an actuator failing every other exchange still adds up to a fault
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.fb.read_ok[2]);
  EXPECT_EQ(1, rig.fb.misses[2]);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(rig.next_fresh());
  EXPECT_EQ(0, rig.fb.misses[2]);
}

TEST_P(Exchange, EveryOtherReplyLostStillAddsUp) {
  rig.goals(2100, 2000, 2000, 500);
  ASSERT_TRUE(rig.next_fresh());
  rig.drain_in_flight();
  int most = 0;
  int lost = 0;
  for (int i = 0; i < 24; ++i) {
    if (i % 2 == 0) rig.bus.servo(2).drop = 1;
    ASSERT_TRUE(rig.next_fresh());
    if (!rig.fb.read_ok[1]) ++lost;
    if (rig.fb.misses[1] > most) most = rig.fb.misses[1];
  }
  ASSERT_GE(lost, 8) << "the drops did not land on every other exchange";
  EXPECT_GE(most, 4) << "beyond the default max_missed_replies (3)";
}

TEST_P(Exchange, CorruptReplyCountsCorruptNotMisses) {
  ASSERT_TRUE(rig.next_fresh());
  int32_t last = rig.fb.present[1];
  rig.bus.servo(2).corrupt = 1;
  rig.drain_in_flight();
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_FALSE(rig.fb.read_ok[1]);
  EXPECT_EQ(1, rig.fb.corrupt[1]);
  EXPECT_EQ(0, rig.fb.misses[1]);
  EXPECT_EQ(last, rig.fb.present[1]);
  EXPECT_TRUE(rig.fb.read_ok[2]) << "the next actuator's reply is still taken";
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.fb.read_ok[1]);
  EXPECT_EQ(0, rig.fb.corrupt[1]);
}

// A channel that alternates lost and garbled replies never reads: neither
// kind of failure may wipe the count of the other, or the executor's
// max_missed would never trip on it.
TEST_P(Exchange, AlternatingLostAndCorruptRepliesKeepCounting) {
  ASSERT_TRUE(rig.next_fresh());
  rig.bus.servo(2).drop = 1;  // for the read after the one in flight
  rig.drain_in_flight();
  // each fault is seen as a bad reply of channel 1 and counted under its kind
  // (a time-out delays the next read by the master's guard, so the faults
  // are checked one by one rather than back to back)
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_FALSE(rig.fb.read_ok[1]);
  EXPECT_GE(rig.fb.misses[1], 1);
  for (int i = 0; i < 4; ++i) {
    bool corrupt = i % 2 == 0;
    rig.drain_in_flight();
    if (corrupt) rig.bus.servo(2).corrupt = 1;
    else rig.bus.servo(2).drop = 1;
    bool seen = false;
    for (int k = 0; k < 6 && !seen; ++k) {
      ASSERT_TRUE(rig.next_fresh());
      seen = !rig.fb.read_ok[1];
    }
    ASSERT_TRUE(seen) << i;
    if (corrupt) EXPECT_GE(rig.fb.corrupt[1], 1) << i;
    else EXPECT_GE(rig.fb.misses[1], 1) << i;
  }
}

TEST_P(Exchange, AlertBitIsReportedAndThePositionStillRead) {
  rig.goals(2000, 2000, 2000, 321);
  ASSERT_TRUE(rig.next_fresh());
  rig.bus.set_alert(4, 0x20);  // overload latched
  rig.drain_in_flight();
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.fb.read_ok[3]);
  EXPECT_EQ(0x80, rig.fb.error[3] & 0x80);
  EXPECT_EQ(321, rig.fb.present[3]);
  EXPECT_EQ(0, rig.fb.error[0]);
}

TEST_P(Exchange, ServoErrorIsKeptWithoutAPosition) {
  ASSERT_TRUE(rig.next_fresh());
  rig.bus.servo(1).refuse = 1;
  rig.bus.servo(1).refuse_result = 1;  // result fail
  rig.drain_in_flight();
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_FALSE(rig.fb.read_ok[0]);
  EXPECT_EQ(1, rig.fb.error[0] & 0x7F);
  EXPECT_EQ(0, rig.fb.misses[0]);
  EXPECT_TRUE(rig.fb.read_ok[1]);
}

// Without a bring-up nothing has been read: valid waits for every channel.
TEST_F(ChainTest, FeedbackValidOnlyOnceEveryChannelWasRead) {
  rig.bus.unplug(3);
  rig.cycle();  // the first read
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(rig.next_fresh());
    EXPECT_FALSE(rig.fb.valid);
    EXPECT_FALSE(rig.fb.read_ok[2]);
    EXPECT_TRUE(rig.fb.read_ok[3]) << "the actuator after the missing one";
    EXPECT_EQ(i + 1, rig.fb.misses[2]);
  }
  rig.bus.servo(3).present = true;
  rig.drain_in_flight();
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.fb.valid);
  EXPECT_GT(rig.fb.misses[2], 0) << "misses, then one good reply: decays by half, not wiped";
  EXPECT_LT(rig.fb.misses[2], 4);
  // fresh once per exchange
  rig.period_us = 100;
  rig.cycle();
  EXPECT_FALSE(rig.fb.fresh);
}

// mutant chain_cycle.cpp#u393: the counts start at zero, not at "every reply bad"
TEST_F(ChainTest, ReadsBeforeAnyBringUpStartWithCleanCounts) {
  rig.cycle();  // the first read
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_TRUE(rig.fb.valid);
  for (int ch = 0; ch < 4; ++ch) {
    EXPECT_TRUE(rig.fb.read_ok[ch]) << "channel " << ch;
    EXPECT_EQ(0, rig.fb.misses[ch]) << "channel " << ch;
    EXPECT_EQ(0, rig.fb.corrupt[ch]) << "channel " << ch;
  }
}

TEST_P(Exchange, SecondSendWhileReadingIsIgnored) {
  rig.out.write_goals = false;
  rig.run_cycles(2);
  size_t r0 = rig.bus.count(I_SYNC_READ);
  rig.chain.cycle_send(rig.bus.now, rig.out);  // a read is pending from the last cycle
  rig.chain.cycle_send(rig.bus.now, rig.out);
  EXPECT_EQ(r0, rig.bus.count(I_SYNC_READ));
  // replies all in, but not collected yet: still no new read, or they would be lost
  rig.bus.now += 5000;
  ASSERT_TRUE(rig.master.poll());
  rig.chain.cycle_send(rig.bus.now, rig.out);
  EXPECT_EQ(r0, rig.bus.count(I_SYNC_READ));
  uint32_t e0 = rig.chain.exchanges();
  rig.cycle();
  EXPECT_EQ(e0 + 1, rig.chain.exchanges());
  EXPECT_TRUE(rig.fb.fresh);
  EXPECT_TRUE(rig.fb.read_ok[0]);
}

// 57 600 baud: an exchange takes ~19.4 ms, longer than a 5 ms period. The
// chain must skip sending until the read is done or timed out.
class SlowBus : public ChainTest {
 protected:
  SlowBus() : ChainTest(57600) {}
};

TEST_F(SlowBus, ExchangeLongerThanThePeriodNeverCollides) {
  rig.bring_up();
  rig.torque_on();
  rig.period_us = 5000;
  rig.goals(2000, 2100, 2200, 400);
  size_t r0 = rig.bus.count(I_SYNC_READ);
  uint32_t e0 = rig.chain.exchanges();
  rig.run_cycles(200);  // one second
  uint32_t done = rig.chain.exchanges() - e0;
  EXPECT_GT(rig.chain.busy_cycles(), 100u);
  // one exchange every ceil(wire time / period) periods (~23.6 ms: 5 periods)
  uint32_t wire = Chain::exchange_time_us(57600, 0);
  uint32_t every = (wire + rig.period_us - 1) / rig.period_us * rig.period_us;
  EXPECT_GE(done, 1000000u / every - 1);
  EXPECT_LE(done, 1000000u / wire + 1) << "faster than the wire allows";
  EXPECT_LE(rig.bus.count(I_SYNC_READ) - r0, done + 1u) << "a read started while one was pending";
  EXPECT_TRUE(rig.fb.valid);
}

TEST_F(SlowBus, JobStartedDuringAReadWaitsForItsReplies) {
  rig.bring_up();
  rig.torque_on();
  rig.out.write_goals = false;
  rig.period_us = 2000;
  rig.run_cycles(30);
  // run to a cycle whose cycle_send has just started a read (13 ms at this rate)
  for (int i = 0; i < 20; ++i) {
    rig.cycle();
    const PacketRec& p = rig.bus.packets.back();
    if (p.inst == I_FAST_SYNC_READ && static_cast<int32_t>(p.t_end - rig.bus.now) > 0) break;
  }
  // and queue a job at once
  uint32_t e0 = rig.chain.exchanges();
  size_t n0 = rig.bus.packets.size();
  ASSERT_EQ(I_FAST_SYNC_READ, rig.bus.packets.back().inst);
  uint32_t read_end = rig.bus.packets.back().t_end;
  ASSERT_TRUE(rig.chain.start_job(JOB_TORQUE_OFF, 0, 0));
  size_t before = rig.results.size();
  for (int i = 0; i < 200 && rig.results.size() == before; ++i) rig.cycle();
  ASSERT_EQ(before + 1, rig.results.size());
  EXPECT_TRUE(rig.results.back().ok) << rig.results.back().message;
  EXPECT_EQ(e0 + 1, rig.chain.exchanges()) << "the pending read was collected";
  ASSERT_GT(rig.bus.packets.size(), n0);
  const PacketRec& first_job_packet = rig.bus.packets[n0];
  EXPECT_EQ(I_WRITE, first_job_packet.inst);
  // 4 replies of 15 bytes follow the read: the job's packet only after them
  EXPECT_GE(first_job_packet.t_end - read_end, wire_us(60, 57600));
  EXPECT_FALSE(rig.chain.torque_on());
}

// The Port contract lets write() take part of a packet (a full transmit
// buffer). A sync write of goals (34 bytes) that does not fit at once must
// still go out, and the exchange must carry on.
TEST_P(Exchange, SyncWriteTakenInPiecesStillCompletes) {
  rig.bus.tx_capacity = 16;
  rig.goals(1800, 2200, 2048, 900);
  uint32_t e0 = rig.chain.exchanges();
  rig.run_cycles(20);
  // a 16-byte port spreads each 52-byte exchange over a few cycles (the
  // master pushes more once a cycle), but the exchange never stops
  EXPECT_GE(rig.chain.exchanges() - e0, 3u) << "the chain stopped exchanging";

  EXPECT_EQ(1800, rig.bus.servo(1).goal());
  EXPECT_EQ(900 + PERSEUS_GRIPPER_ZERO_OFFSET, rig.bus.servo(4).goal());
}

// Read-only cycles must keep feeding the servos' bus watchdog.
TEST_P(Exchange, ReadOnlyExchangesFeedTheBusWatchdog) {
  rig.out.write_goals = false;
  rig.run_cycles(300);  // 3 s, watchdog 200 ms
  for (uint8_t id = 1; id <= 4; ++id) EXPECT_EQ(PERSEUS_BUS_WATCHDOG_20MS, rig.bus.servo(id).watchdog());
  rig.goals(1900, 2000, 2000, 500);
  rig.run_cycles(3);
  EXPECT_EQ(1900, rig.bus.servo(1).goal()) << "goals refused: the watchdog fired";
}

INSTANTIATE_TEST_SUITE_P(ReadKinds, Exchange, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& i) {
                           return std::string(i.param ? "FastSyncRead" : "SyncRead");
                         });

// The firmware read at bring-up decides the read, and says which actuator
// keeps the chain on Sync Read.
TEST_F(ChainTest, FastSyncReadOnlyWhenEveryFirmwareHasIt) {
  EXPECT_FALSE(rig.chain.fast_read()) << "nothing is known before the bring-up ping";
  rig.bus.servo(2).table[A_FIRMWARE] = 44;
  rig.bus.servo(4).table[A_FIRMWARE] = 41;
  rig.bring_up();
  EXPECT_FALSE(rig.chain.fast_read());
  EXPECT_EQ(3, rig.chain.slow_channel()) << "the oldest firmware is named";
  EXPECT_EQ(41, rig.chain.firmware(3));
  EXPECT_EQ(46, rig.chain.firmware(0));
  size_t f0 = rig.bus.count(I_FAST_SYNC_READ);
  rig.run_cycles(5);
  EXPECT_EQ(f0, rig.bus.count(I_FAST_SYNC_READ));
  // updated actuators: the next bring-up switches to Fast Sync Read
  rig.bus.servo(2).table[A_FIRMWARE] = 45;
  rig.bus.servo(4).table[A_FIRMWARE] = 52;
  rig.configure();
  EXPECT_FALSE(rig.chain.fast_read()) << "a new configuration forgets the firmware";
  rig.bring_up();
  EXPECT_TRUE(rig.chain.fast_read());
  EXPECT_EQ(PERSEUS_CHANNELS, rig.chain.slow_channel());
  size_t s0 = rig.bus.count(I_SYNC_READ);
  f0 = rig.bus.count(I_FAST_SYNC_READ);
  rig.run_cycles(5);
  EXPECT_EQ(s0, rig.bus.count(I_SYNC_READ));
  EXPECT_EQ(f0 + 5, rig.bus.count(I_FAST_SYNC_READ));
}
