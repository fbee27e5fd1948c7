// The bus budget of dynamixel-xh430.md (112 bytes a cycle for the positions
// alone) plus Present Current and Velocity in the same block read (6 bytes
// more per reply, for the stall check): 136 bytes, ~1.36 ms at 1 Mbps,
// ~23.6 ms at 57 600; and the rate max_rate_hz() promises is one the
// simulated wire really carries.
#include <gtest/gtest.h>

#include "chain_rig.h"

using namespace chaintest;

TEST(ChainBudget, BytesOfOneExchange) {
  EXPECT_EQ(34u + 18u, Chain::exchange_bytes_out(true)) << "sync write 34, sync read 18";
  EXPECT_EQ(18u, Chain::exchange_bytes_out(false));
  EXPECT_EQ(4u * 21u, Chain::exchange_bytes_in()) << "4 replies of 11 + 10 bytes";
  EXPECT_EQ(136u, Chain::exchange_bytes_out(true) + Chain::exchange_bytes_in());
}

TEST(ChainBudget, WireTimeAtTheSpecRates) {
  EXPECT_NEAR(1360, Chain::exchange_time_us(1000000, 0), 2);
  EXPECT_NEAR(23611, Chain::exchange_time_us(57600, 0), 2);
  // every actuator adds its Return Delay Time to the read
  EXPECT_NEAR(1360 + 4 * 100, Chain::exchange_time_us(1000000, 100), 2);
  EXPECT_GT(Chain::exchange_time_us(9600, 0), Chain::exchange_time_us(57600, 0));
}

TEST(ChainBudget, MaxRateLeavesMarginAndIsCapped) {
  uint32_t at_1m = Chain::max_rate_hz(1000000, 0);
  EXPECT_LE(at_1m, 1000000u / 1360u) << "more than the wire carries (~735 Hz)";
  EXPECT_GE(at_1m, 600u);
  uint32_t at_57k = Chain::max_rate_hz(57600, 0);
  EXPECT_LE(at_57k, 51u) << "the spec's ~50 Hz is the bare wire";
  EXPECT_GE(at_57k, 35u);
  EXPECT_LT(Chain::max_rate_hz(1000000, 250), at_1m) << "return delay costs rate";
  EXPECT_LE(Chain::max_rate_hz(4500000, 0), static_cast<uint32_t>(PERSEUS_MAX_CONTROL_HZ));
  EXPECT_EQ(0u, Chain::max_rate_hz(0, 0)) << "a port at 0 bit/s carries nothing";
}

// One exchange on the simulated wire: the bytes and time the figures claim,
// with Fast Sync Read and with Sync Read (one actuator's firmware older).
TEST(ChainBudget, MeasuredExchangeMatchesTheFigures) {
  for (int fast = 1; fast >= 0; --fast) {
    SCOPED_TRACE(fast ? "fast sync read" : "sync read");
    ChainRig rig(1000000);
    if (!fast) rig.bus.servo(2).table[A_FIRMWARE] = FAST_SYNC_FIRMWARE - 1;
    rig.bring_up();
    ASSERT_EQ(fast != 0, rig.chain.fast_read());
    rig.torque_on();
    rig.goals(2000, 2000, 2000, 500);
    rig.run_cycles(3);
    uint32_t sent0 = rig.master.stats().bytes_sent;
    uint32_t recv0 = rig.master.stats().bytes_received;
    size_t p0 = rig.bus.packets.size();
    rig.cycle();  // collects the last exchange, sends the next (answered at once by the fake)
    ASSERT_EQ(p0 + 2, rig.bus.packets.size());
    const PacketRec& sw = rig.bus.packets[p0];
    ASSERT_EQ(I_SYNC_WRITE, sw.inst);
    EXPECT_EQ(fast ? I_FAST_SYNC_READ : I_SYNC_READ, rig.bus.packets[p0 + 1].inst);
    uint32_t start = sw.t_end - wire_us(34, 1000000);
    uint32_t took = rig.bus.last_reply_end - start;
    EXPECT_NEAR(Chain::exchange_time_us(1000000, 0, fast != 0), took, 4);
    rig.run_cycles(9);  // ten cycles: ten exchanges sent, ten collected
    EXPECT_EQ(10 * Chain::exchange_bytes_out(true), rig.master.stats().bytes_sent - sent0);
    EXPECT_EQ(10 * Chain::exchange_bytes_in(fast != 0), rig.master.stats().bytes_received - recv0);
    EXPECT_TRUE(rig.bus.collisions.empty());
  }
}

// Fast Sync Read's four replies are one packet of 64 bytes instead of 84.
TEST(ChainBudget, FastSyncReadFigures) {
  // one packet: header 8, then per actuator ERR ID CRC(2) and the 10-byte
  // feedback block (Present Current, Velocity, Position)
  EXPECT_EQ(8u + 4u * (4u + 10u), Chain::exchange_bytes_in(true));
  EXPECT_EQ(52u + 64u, Chain::exchange_bytes_out(true) + Chain::exchange_bytes_in(true));
  EXPECT_NEAR(1160, Chain::exchange_time_us(1000000, 0, true), 2);
  EXPECT_GE(Chain::max_rate_hz(57600, 0, true), Chain::max_rate_hz(57600, 0));
  EXPECT_GT(Chain::max_rate_hz(57600, 0, true), Chain::max_rate_hz(57600, 0)) << "at 57 600 it shows";
}

// A control period of 1 / max_rate_hz() never finds the bus still busy.
TEST(ChainBudget, PeriodOfMaxRateNeverFindsTheBusBusy) {
  const uint32_t bauds[] = {57600, 115200, 1000000, 2000000};
  const uint16_t delays[] = {0, 100};
  for (uint32_t baud : bauds) {
    for (uint16_t rdt : delays) {
      SCOPED_TRACE(testing::Message() << baud << " baud, return delay " << rdt << " us");
      ChainRig rig(baud);
      rig.cfg.return_delay_us = rdt;
      rig.configure();
      rig.bring_up();
      rig.torque_on();
      uint32_t hz = Chain::max_rate_hz(baud, rdt);
      ASSERT_GT(hz, 0u);
      rig.period_us = (1000000u + hz - 1) / hz;
      rig.goals(2000, 2000, 2000, 500);
      rig.cycle();
      uint32_t busy0 = rig.chain.busy_cycles(), e0 = rig.chain.exchanges();
      rig.run_cycles(100);
      EXPECT_EQ(busy0, rig.chain.busy_cycles());
      EXPECT_EQ(100u, rig.chain.exchanges() - e0);
      EXPECT_TRUE(rig.bus.collisions.empty());
      for (int ch = 0; ch < 4; ++ch) EXPECT_EQ(0, rig.fb.misses[ch]);
    }
  }
}

// The period the App makes of max_rate_hz() (1 000 000 / hz) holds the whole
// exchange on the Due: the part of the cycle's CPU time before its first
// byte (control_cycle sends first, computes after), the driver turnaround,
// the wire, and each reply's own latency; it holds the cycle's whole CPU
// time, which overlaps the exchange; and it wastes no more than a few
// percent beyond that. The old tenth-of-the-period margin gave 1 512 us at
// 1 Mbps for 1 541 us of work (the simulated-clock rig saw every other cycle
// busy: tests_hil_sim/test_simclock.py); charging the whole CPU time before
// the first byte gave 643 Hz, 0.875 of the 735 Hz bus limit.
TEST(ChainBudget, MaxRatePeriodHoldsTheCycleAndTheReplyLatencies) {
  const uint32_t bauds[] = {57600, 1000000, 2000000, 3000000};
  for (uint32_t baud : bauds) {
    for (int fast = 0; fast <= 1; ++fast) {
      SCOPED_TRACE(testing::Message() << baud << " baud, " << (fast ? "fast sync read" : "sync read"));
      uint32_t hz = Chain::max_rate_hz(baud, 0, fast != 0);
      ASSERT_GT(hz, 0u);
      uint32_t period = 1000000u / hz;
      uint32_t work = Chain::exchange_time_us(baud, 0, fast != 0) +
                      (fast ? PERSEUS_CYCLE_PRE_US : PERSEUS_CYCLE_PRE_SYNC_US) + PERSEUS_BUS_TURNAROUND_US +
                      4 * PERSEUS_SERVO_LATENCY_US;
      EXPECT_GE(period, work);
      EXPECT_GE(period, static_cast<uint32_t>(PERSEUS_CYCLE_CPU_US));
      if (hz < PERSEUS_MAX_CONTROL_HZ) {
        EXPECT_LE(period, work + work * 3 / 100);
      }
    }
  }
  // at 1 Mbps, with the first byte as measured on the Due image (perseus_config.h): 0.903 and
  // 0.891 of the bus limit (make bench's rate rows judge the 0.90 target)
  EXPECT_EQ(664u, Chain::max_rate_hz(1000000, 0)) << "1 360 us of wire + 1 % + 50 + 1 + 80 us: 1 504 us";
  EXPECT_EQ(768u, Chain::max_rate_hz(1000000, 0, true)) << "1 160 us of wire + 1 % + 50 + 1 + 80 us: 1 302 us";
  // and the 1 kHz design rate at 3 Mbps
  EXPECT_EQ(1000u, Chain::max_rate_hz(3000000, 0, true));
}
