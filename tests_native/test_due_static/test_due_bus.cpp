// The Due's servo bus port (firmware/src/due/due_bus.cpp) against a software
// model of USART0 and its PDC (fake_sam3x_usart.h): transmit slots, the
// receive buffer and its rewind, overruns, discard, baud changes, RS-485 set-up.
#include <gtest/gtest.h>

#include <vector>

#define DUE_BUS_FAKE_SAM 1
#include "fake_sam3x_usart.h"
#include "../../firmware/src/due/due_bus.cpp"

Pio g_fake_pioa = {0}, g_fake_piob = {1};
static FakeSam g_sam;
FakeSam& fake_sam() { return g_sam; }
static uint32_t g_now_us = 0;
uint32_t due_now_us() { return g_now_us; }

namespace {

std::vector<uint8_t> bytes(size_t n, uint8_t seed) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>(seed + i * 7);
  return v;
}

std::vector<uint8_t> drain(DueBus& bus, size_t chunk = 64) {
  std::vector<uint8_t> out;
  uint8_t buf[256];
  for (;;) {
    size_t k = bus.read(buf, chunk);
    if (k == 0) break;
    out.insert(out.end(), buf, buf + k);
  }
  return out;
}

class DueBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    g_sam.reset(&bus_);
    ASSERT_TRUE(bus_.begin(1000000));
  }
  DueBus bus_;
};

}  // namespace

TEST_F(DueBusTest, BeginSetsRs485ModeFractionalBaudAndTheRtsPin) {
  EXPECT_EQ(g_sam.usart.US_MR & US_MR_USART_MODE_Msk, US_MR_USART_MODE_RS485);
  EXPECT_EQ(g_sam.usart.US_BRGR, US_BRGR_CD(5) | US_BRGR_FP(2));  // exactly 1 Mbps
  EXPECT_EQ(g_sam.usart.US_TTGR, 0u);
  EXPECT_FALSE(g_sam.irq_enabled);  // Serial1's handler must never run
  bool rts = false;
  for (const PioCall& c : g_sam.pio_calls)
    if (c.pio == PIOB && c.type == PIO_PERIPH_A && (c.mask & PIO_PB25A_RTS0)) rts = true;
  EXPECT_TRUE(rts) << "PB25 must be RTS0 (peripheral A)";
  EXPECT_TRUE(g_sam.rx_on && g_sam.tx_on && g_sam.rx_enabled && g_sam.tx_enabled);
  EXPECT_EQ(bus_.baud(), 1000000u);
}

TEST_F(DueBusTest, BeginRefusesARateTheDividerCannotMake) {
  DueBus other;
  EXPECT_FALSE(other.begin(4500000));
  EXPECT_FALSE(other.started());
  uint8_t b = 1;
  EXPECT_EQ(other.write(&b, 1), 0u);
  EXPECT_EQ(other.read(&b, 1), 0u);
}

TEST_F(DueBusTest, TwoPacketsQueueBackToBackAndGoOutInOrder) {
  std::vector<uint8_t> a = bytes(30, 1), b = bytes(20, 100), c = bytes(5, 200);
  EXPECT_EQ(bus_.write(a.data(), a.size()), a.size());
  g_sam.transmit(3);  // the first packet is on the wire
  EXPECT_EQ(bus_.write(b.data(), b.size()), b.size());  // queued as the next buffer
  EXPECT_EQ(bus_.write(c.data(), c.size()), 0u);        // both slots busy: refused, not waited for
  EXPECT_EQ(g_sam.primask, 0u);                         // interrupts back on after every call
  g_sam.transmit(1000);
  std::vector<uint8_t> expect(a);
  expect.insert(expect.end(), b.begin(), b.end());
  EXPECT_EQ(g_sam.wire, expect);
  EXPECT_TRUE(g_sam.tx_idle());
  EXPECT_EQ(bus_.write(c.data(), c.size()), c.size());  // free again
  g_sam.transmit(1000);
  EXPECT_EQ(g_sam.wire.size(), expect.size() + c.size());
}

TEST_F(DueBusTest, CallerMayReuseItsBufferRightAfterWrite) {
  std::vector<uint8_t> p = bytes(40, 9);
  std::vector<uint8_t> sent = p;
  ASSERT_EQ(bus_.write(p.data(), p.size()), p.size());
  for (uint8_t& x : p) x = 0xEE;  // the master encodes its next packet here
  std::vector<uint8_t> q = bytes(12, 50);
  ASSERT_EQ(bus_.write(q.data(), q.size()), q.size());
  for (uint8_t& x : q) x = 0xDD;
  g_sam.transmit(1000);
  std::vector<uint8_t> expect = sent;
  std::vector<uint8_t> q2 = bytes(12, 50);
  expect.insert(expect.end(), q2.begin(), q2.end());
  EXPECT_EQ(g_sam.wire, expect);
}

TEST_F(DueBusTest, QueuedPacketStillGoesOutWhenTheFirstEndsInBetween) {
  // Many alternations: the slot in use is found from the PDC's pointer.
  std::vector<uint8_t> expect;
  for (int round = 0; round < 20; ++round) {
    std::vector<uint8_t> p = bytes(10 + round, static_cast<uint8_t>(round));
    size_t k = 0;
    for (int tries = 0; tries < 100 && k == 0; ++tries) {
      k = bus_.write(p.data(), p.size());
      if (k == 0) g_sam.transmit(4);  // both slots busy: the master retries later
    }
    ASSERT_EQ(k, p.size()) << round;
    expect.insert(expect.end(), p.begin(), p.end());
    g_sam.transmit(static_cast<size_t>(round % 3 == 0 ? 1000 : 4));
  }
  g_sam.transmit(100000);
  EXPECT_EQ(g_sam.wire, expect);
}

TEST_F(DueBusTest, LongWriteTakesOneSlot) {
  std::vector<uint8_t> big = bytes(600, 3);
  EXPECT_EQ(bus_.write(big.data(), big.size()), static_cast<size_t>(DUE_BUS_TX_SLOT));
}

TEST_F(DueBusTest, RepliesAreReadInOrderAndTheBufferRewinds) {
  // 50 exchanges of 4 x 15-byte replies: far more than the buffer, read each time.
  std::vector<uint8_t> all_in, all_out;
  for (int round = 0; round < 50; ++round) {
    std::vector<uint8_t> r = bytes(60, static_cast<uint8_t>(round * 3));
    g_sam.receive(r);
    all_in.insert(all_in.end(), r.begin(), r.end());
    std::vector<uint8_t> got = drain(bus_, 64);
    all_out.insert(all_out.end(), got.begin(), got.end());
  }
  EXPECT_EQ(all_out, all_in);
  EXPECT_EQ(bus_.rx_full_count(), 0u);
  EXPECT_EQ(g_sam.usart.US_CSR & US_CSR_OVRE, 0u);
}

TEST_F(DueBusTest, PartialReadsKeepTheRest) {
  std::vector<uint8_t> r = bytes(15, 77);
  g_sam.receive(r);
  uint8_t buf[16];
  ASSERT_EQ(bus_.read(buf, 10), 10u);
  g_sam.receive(bytes(5, 1));
  std::vector<uint8_t> rest = drain(bus_, 3);
  ASSERT_EQ(rest.size(), 10u);
  EXPECT_EQ(std::vector<uint8_t>(rest.begin(), rest.begin() + 5), std::vector<uint8_t>(r.begin() + 10, r.end()));
  EXPECT_EQ(std::vector<uint8_t>(rest.begin() + 5, rest.end()), bytes(5, 1));
}

TEST_F(DueBusTest, FullBufferLosesTheExcessAndRecovers) {
  std::vector<uint8_t> flood = bytes(DUE_BUS_RX_BYTES + 100, 5);
  g_sam.receive(flood);
  std::vector<uint8_t> got = drain(bus_, 64);
  ASSERT_EQ(got.size(), static_cast<size_t>(DUE_BUS_RX_BYTES));
  EXPECT_EQ(got, std::vector<uint8_t>(flood.begin(), flood.begin() + DUE_BUS_RX_BYTES));
  EXPECT_EQ(bus_.rx_full_count(), 1u);
  EXPECT_GE(bus_.line_errors(), 1u);  // the overrun flag was seen and cleared
  EXPECT_EQ(g_sam.usart.US_CSR & US_CSR_OVRE, 0u);
  std::vector<uint8_t> after = bytes(20, 42);
  g_sam.receive(after);
  EXPECT_EQ(drain(bus_), after);
}

TEST_F(DueBusTest, DiscardDropsWhatWasNotRead) {
  g_sam.receive(bytes(33, 1));
  uint8_t buf[8];
  ASSERT_EQ(bus_.read(buf, 8), 8u);
  bus_.discard_input();
  EXPECT_EQ(bus_.read(buf, 8), 0u);
  std::vector<uint8_t> fresh = bytes(9, 90);
  g_sam.receive(fresh);
  EXPECT_EQ(drain(bus_), fresh);
}

TEST_F(DueBusTest, SetBaudProgramsTheFractionalDivisor) {
  EXPECT_TRUE(bus_.set_baud(57600));
  EXPECT_EQ(g_sam.usart.US_BRGR, US_BRGR_CD(91) | US_BRGR_FP(1));
  EXPECT_EQ(bus_.baud(), 57600u);
  EXPECT_TRUE(bus_.set_baud(3000000));
  EXPECT_EQ(g_sam.usart.US_BRGR, US_BRGR_CD(1) | US_BRGR_FP(6));
  // refused: nothing changes
  EXPECT_FALSE(bus_.set_baud(4000000));
  EXPECT_EQ(g_sam.usart.US_BRGR, US_BRGR_CD(1) | US_BRGR_FP(6));
  EXPECT_EQ(bus_.baud(), 3000000u);
  // the port works at the new rate
  EXPECT_TRUE(g_sam.rx_on && g_sam.tx_on && g_sam.rx_enabled && g_sam.tx_enabled);
  std::vector<uint8_t> r = bytes(7, 3);
  g_sam.receive(r);
  EXPECT_EQ(drain(bus_), r);
  uint8_t p[4] = {1, 2, 3, 4};
  EXPECT_EQ(bus_.write(p, 4), 4u);
}

TEST_F(DueBusTest, ClockIsTheBoardClock) {
  g_now_us = 123456789u;
  EXPECT_EQ(bus_.micros(), 123456789u);
}

// In place (what Master::poll() uses): peek() shows what read() would hand
// out, consume() takes it, and the buffer rewinds once all of it is taken.
TEST_F(DueBusTest, PeekShowsTheBytesInPlaceAndConsumeTakesThem) {
  std::vector<uint8_t> all_in, all_out;
  for (int round = 0; round < 50; ++round) {
    std::vector<uint8_t> r = bytes(60, static_cast<uint8_t>(round * 5));
    g_sam.receive(r);
    all_in.insert(all_in.end(), r.begin(), r.end());
    for (;;) {
      size_t n = 0;
      const uint8_t* p = bus_.peek(&n);
      ASSERT_NE(p, nullptr);
      if (n == 0) break;
      size_t take = n > 25 ? 25 : n;  // as the master, which takes at most a chunk a round
      all_out.insert(all_out.end(), p, p + take);
      bus_.consume(take);
    }
  }
  EXPECT_EQ(all_out, all_in);
  EXPECT_EQ(bus_.rx_full_count(), 0u);
}

TEST_F(DueBusTest, BytesArrivingAfterAPeekStayForTheNext) {
  g_sam.receive(bytes(10, 3));
  size_t n = 0;
  const uint8_t* p = bus_.peek(&n);
  ASSERT_EQ(n, 10u);
  EXPECT_EQ(std::vector<uint8_t>(p, p + n), bytes(10, 3));
  g_sam.receive(bytes(7, 200));  // while the master decodes
  bus_.consume(n);                // no rewind: 7 bytes lie behind the tail
  EXPECT_EQ(drain(bus_), bytes(7, 200));
  bus_.consume(100);  // never past what was shown
  EXPECT_EQ(drain(bus_), std::vector<uint8_t>());
  g_sam.receive(bytes(4, 9));
  EXPECT_EQ(drain(bus_), bytes(4, 9));
}

TEST_F(DueBusTest, DiscardAfterAPeekDropsWhatWasShown) {
  g_sam.receive(bytes(12, 1));
  size_t n = 0;
  bus_.peek(&n);
  ASSERT_EQ(n, 12u);
  bus_.discard_input();
  bus_.consume(12);  // stale: nothing is shown any more
  bus_.peek(&n);
  EXPECT_EQ(n, 0u);
  g_sam.receive(bytes(5, 50));
  EXPECT_EQ(drain(bus_), bytes(5, 50));
}
