// The simulated wire of perseus-native --sim-bus: bytes readable only once
// their stop bit has passed on the simulated clock, the cycle's CPU time and
// the driver turnaround before each transmission, the line's occupancy.
#include <gtest/gtest.h>

#include <string.h>

// the native board's simulated wire is not in perseus_fw: compile it here
#include "../../firmware/src/native/native_sim.cpp"

namespace {

// Answers every transmission with one packet, after a fixed gap.
class EchoResponder : public SimResponder {
 public:
  EchoResponder() : gap_ns(20000), reply_baud(0), calls(0), last_start(0), last_len(0) {}
  bool transmit(uint64_t start_ns, uint32_t baud, const uint8_t* data, size_t len, SimBus* bus) override {
    ++calls;
    last_start = start_ns;
    last_len = len;
    uint64_t end = sim_byte_end_ns(start_ns, baud, len - 1);
    bus->deliver(end + gap_ns, reply_baud ? reply_baud : baud, data, len);
    return true;
  }
  uint64_t gap_ns;
  uint32_t reply_baud;
  int calls;
  uint64_t last_start;
  size_t last_len;
};

TEST(SimWire, ByteEndsAreTenBitTimesRoundedUp) {
  EXPECT_EQ(sim_byte_end_ns(0, 1000000, 0), 10000u);
  EXPECT_EQ(sim_byte_end_ns(0, 1000000, 9), 100000u);
  EXPECT_EQ(sim_byte_end_ns(0, 3000000, 0), 3334u);     // 3 333.3 ns, never early
  EXPECT_EQ(sim_byte_end_ns(0, 3000000, 2), 10000u);    // exact after three bytes
  EXPECT_EQ(sim_byte_end_ns(5, 57600, 0), 5u + 173612u);
}

TEST(SimWire, ReplyReadableOnlyAfterItsStopBits) {
  SimClock clock(1000000000ull);
  SimBus bus(clock);
  EchoResponder echo;
  bus.attach(&echo);
  bus.set_baud(1000000);
  const uint8_t req[4] = {1, 2, 3, 4};
  ASSERT_EQ(bus.write(req, 4), 4u);
  EXPECT_EQ(echo.last_start, 1000000000ull);
  // request ends at +40 us, the reply starts 20 us later, byte k ends at +70+10k us
  uint8_t got[8];
  clock.advance_to(1000000000ull + 69999);
  EXPECT_EQ(bus.read(got, sizeof got), 0u);
  clock.advance_to(1000000000ull + 70000);
  ASSERT_EQ(bus.read(got, sizeof got), 1u);
  EXPECT_EQ(got[0], 1);
  clock.advance_to(1000000000ull + 100000);
  ASSERT_EQ(bus.read(got, sizeof got), 3u);
  EXPECT_EQ(memcmp(got, req + 1, 3), 0);
  EXPECT_EQ(bus.pending(), 0u);
}

// In place, as the master reads the Due's DueBus: only what has arrived is shown.
TEST(SimWire, PeekShowsWhatHasArrivedAndConsumeTakesIt) {
  SimClock clock(1000000000ull);
  SimBus bus(clock);
  EchoResponder echo;
  bus.attach(&echo);
  bus.set_baud(1000000);
  const uint8_t req[4] = {1, 2, 3, 4};
  ASSERT_EQ(bus.write(req, 4), 4u);
  size_t n = 99;
  const uint8_t* p = bus.peek(&n);
  EXPECT_EQ(n, 0u);  // the reply's first byte ends at +70 us
  clock.advance_to(1000000000ull + 80000);
  p = bus.peek(&n);
  ASSERT_EQ(n, 2u);
  EXPECT_EQ(memcmp(p, req, 2), 0);
  bus.consume(1);
  clock.advance_to(1000000000ull + 100000);
  p = bus.peek(&n);
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(memcmp(p, req + 1, 3), 0);
  uint8_t got[8];
  ASSERT_EQ(bus.read(got, 2), 2u);  // read() hands out the same bytes
  EXPECT_EQ(memcmp(got, req + 1, 2), 0);
  bus.consume(9);  // never past what was shown
  EXPECT_EQ(bus.pending(), 0u);
  ASSERT_EQ(bus.write(req, 4), 4u);
  clock.advance_to(clock.now_ns() + 200000);
  bus.peek(&n);
  EXPECT_EQ(n, 4u);
  bus.discard_input();
  bus.peek(&n);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(bus.pending(), 0u);
}

TEST(SimWire, CpuHoldTurnaroundAndLineOccupancyDelayTheFirstBit) {
  SimClock clock(0);
  SimBus bus(clock);
  EchoResponder echo;
  bus.attach(&echo);
  bus.set_baud(1000000);
  bus.set_turnaround_ns(1000);
  bus.hold_until(100000);  // 100 us of the cycle's CPU first
  const uint8_t a[10] = {0};
  bus.write(a, 10);
  EXPECT_EQ(echo.last_start, 101000u);           // CPU, then the driver enable
  EXPECT_EQ(clock.now_ns(), 100000u);            // the CPU time has passed, not the line's
  EXPECT_EQ(bus.line_free_ns(), 201000u);
  bus.write(a, 2);                               // queued behind the first packet
  EXPECT_EQ(echo.last_start, 201000u);
  EXPECT_EQ(bus.micros(), 100u);
}

TEST(SimWire, DiscardDropsOnlyWhatHasArrived) {
  SimClock clock(0);
  SimBus bus(clock);
  EchoResponder echo;
  bus.attach(&echo);
  bus.set_baud(1000000);
  const uint8_t a[3] = {7, 8, 9};
  bus.write(a, 3);                         // reply bytes end at 60, 70, 80 us
  clock.advance_to(65000);
  bus.discard_input();
  uint8_t got[4];
  clock.advance_to(80000);
  ASSERT_EQ(bus.read(got, sizeof got), 2u);
  EXPECT_EQ(got[0], 8);
  EXPECT_EQ(got[1], 9);
}

TEST(SimWire, ReplyAtAnotherBaudIsGarbage) {
  SimClock clock(0);
  SimBus bus(clock);
  EchoResponder echo;
  echo.reply_baud = 57600;
  bus.attach(&echo);
  bus.set_baud(1000000);
  const uint8_t a[3] = {7, 8, 9};
  bus.write(a, 3);
  clock.advance_to(10000000000ull);
  uint8_t got[4];
  EXPECT_EQ(bus.read(got, sizeof got), 0u);
  EXPECT_EQ(bus.garbled(), 3u);
}

TEST(SimWire, NoResponderOrDeadLinkTakesNothing) {
  SimClock clock(0);
  SimBus bus(clock);
  bus.set_baud(1000000);
  const uint8_t a[1] = {1};
  EXPECT_EQ(bus.write(a, 1), 0u);
  SimLink dead(-1);
  bus.attach(&dead);
  EXPECT_EQ(bus.write(a, 1), 0u);
  EXPECT_TRUE(bus.failed());
  EXPECT_NE(strstr(dead.error(), "closed"), nullptr);
}

}  // namespace
