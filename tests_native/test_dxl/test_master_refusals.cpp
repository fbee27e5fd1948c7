// Master and the decoders at their edges: what a refused request leaves
// behind, every value range-checked, packets too long for the transmit
// buffer, and decoders whose memory held something before construction.
// Native host tests (GoogleTest), no hardware.
#include <gtest/gtest.h>

#include <new>
#include <string.h>

#include "dxl_fast.h"
#include "dxl_master.h"
#include "dxl_status.h"
#include "dxl_test_util.h"

using namespace dxltest;
namespace x = dxl::xh430;

namespace {
class RefusalTest : public MasterFixture {};

// IDs 1..n (all distinct unicast IDs)
void id_list(uint8_t* ids, uint8_t n) {
  for (uint8_t i = 0; i < n; ++i) ids[i] = (uint8_t)(i + 1);
}
}  // namespace

// Every value of a typed Sync Write is checked, the first as much as the last.
TEST_F(RefusalTest, TypedSyncWriteChecksTheFirstValueToo) {
  const int32_t leds[4] = {256, 1, 1, 1};  // LED is one unsigned byte
  EXPECT_FALSE(m.start_sync_write(x::LED, IDS4, leds, 4));
  EXPECT_EQ(dxl::ERR_VALUE_RANGE, m.last_error());
  EXPECT_TRUE(port.sent.empty());
}

// 60 IDs of a 4-byte value: 10 + 4 + 60 x 5 = 314 bytes, more than the
// 256-byte transmit buffer: refused, nothing sent, rather than written past it.
TEST_F(RefusalTest, TypedSyncWriteLongerThanTheBufferIsRefused) {
  ASSERT_LT((size_t)DXL_MAX_TX_PACKET, 314u);
  uint8_t ids[60];
  int32_t goals[60];
  id_list(ids, 60);
  for (int i = 0; i < 60; ++i) goals[i] = 1000 + i;
  EXPECT_FALSE(m.start_sync_write(x::GOAL_POSITION, ids, goals, 60));
  EXPECT_EQ(dxl::ERR_DOES_NOT_FIT, m.last_error());
  EXPECT_TRUE(port.sent.empty());
}

// A packet that does not fit leaves no replies expected from the request before.
TEST_F(RefusalTest, RawSyncWriteThatDoesNotFitExpectsNoReplies) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_EQ(4, m.reply_count());
  port.arrive(100, status(1, 0, le32(1)));
  port.arrive(120, status(2, 0, le32(1)));
  port.arrive(140, status(3, 0, le32(1)));
  port.arrive(160, status(4, 0, le32(1)));
  for (uint32_t t = 100; t < 5000 && !poll_at(t); t += 20) {
  }
  uint8_t ids[60];
  uint8_t data[60 * 4];
  id_list(ids, 60);
  memset(data, 0x10, sizeof data);
  EXPECT_FALSE(m.start_sync_write(x::GOAL_POSITION.address, 4, ids, data, 60));
  EXPECT_EQ(dxl::ERR_DOES_NOT_FIT, m.last_error());
  EXPECT_EQ(0, m.reply_count());
}

namespace {
// The packet with byte i replaced by v and its CRC made right again.
Bytes with_byte(Bytes p, size_t i, uint8_t v) {
  p[i] = v;
  const uint16_t c = ref_crc(p, p.size() - 2);
  p[p.size() - 2] = (uint8_t)(c & 0xFF);
  p[p.size() - 1] = (uint8_t)(c >> 8);
  return p;
}
}  // namespace

// take_whole() takes only what starts with the header FF FF FD 00, even
// when the CRC over the bytes given is right.
TEST(StatusTakeWhole, NoHeaderNoPacket) {
  Bytes good = status(3, 0, le32(77));
  dxl::StatusDecoder d;
  EXPECT_EQ(0u, d.take_whole(with_byte(good, 0, 0x00).data(), good.size()));
  EXPECT_EQ(0u, d.take_whole(with_byte(good, 1, 0x00).data(), good.size()));
  EXPECT_EQ(0u, d.take_whole(with_byte(good, 2, 0xFE).data(), good.size()));
  // shorter than any status packet: nothing taken
  EXPECT_EQ(0u, d.take_whole(good.data(), 10));
  EXPECT_EQ(good.size(), d.take_whole(good.data(), good.size()));
  EXPECT_EQ(3, d.packet().id);
}

// A decoder constructed over memory that held FF bytes starts from nothing:
// a reply's last header bytes alone are not taken for a header.
TEST(FastDecoderFresh, ConstructionForgetsWhatTheMemoryHeld) {
  alignas(dxl::FastReplyDecoder) static unsigned char mem[sizeof(dxl::FastReplyDecoder)];
  memset(mem, 0xFF, sizeof mem);
  dxl::FastReplyDecoder* d = new (mem) dxl::FastReplyDecoder();
  EXPECT_EQ(0, d->id());
  EXPECT_EQ(0, d->error());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(0, d->data()[i]) << i;
  d->feed(0xFD);
  d->feed(0x00);
  EXPECT_EQ(2u, d->garbage_bytes()) << "FD 00 with no FF FF before it is not a header";
  d->~FastReplyDecoder();
}
