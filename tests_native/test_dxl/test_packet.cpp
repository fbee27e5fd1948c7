// CRC and instruction encoder: e-manual vectors, hand-built packets,
// stuffing at every position, argument and capacity errors.
#include <gtest/gtest.h>

#include <random>

#include "dxl_crc.h"
#include "dxl_packet.h"
#include "dxl_test_util.h"

using namespace dxltest;

namespace {

Bytes enc(size_t n, const uint8_t* buf) { return Bytes(buf, buf + n); }

}  // namespace

TEST(DxlCrc, PingCheckValue) {
  Bytes p = hex("FF FF FD 00 01 03 00 01");
  EXPECT_EQ(0x4E19, dxl::crc16(0, p.data(), p.size()));
}

TEST(DxlCrc, MatchesBitwiseReferenceOnRandomData) {
  std::mt19937 rng(1234);
  for (int t = 0; t < 500; ++t) {
    Bytes d(rng() % 300);
    for (auto& b : d) b = (uint8_t)rng();
    EXPECT_EQ(ref_crc(d, d.size()), dxl::crc16(0, d.data(), d.size())) << "trial " << t;
  }
}

// Every byte value at every place of a four-byte group (the block loop takes four at a time).
TEST(DxlCrc, EveryByteValueAtEveryPlaceOfAGroupIsTheBitwiseCrc) {
  for (int pos = 0; pos < 4; ++pos)
    for (int v = 0; v < 256; ++v) {
      Bytes d(4, 0);
      d[pos] = (uint8_t)v;
      EXPECT_EQ(ref_crc(d, 4), dxl::crc16(0, d.data(), 4)) << "byte " << pos << " = " << v;
    }
}

// Any start (the word-wise loop must not care how the block is aligned),
// any length and any register to continue from.
TEST(DxlCrc, ContinuesFromAnyRegisterAtAnyAlignment) {
  std::mt19937 rng(99);
  Bytes d(64);
  for (auto& b : d) b = (uint8_t)rng();
  for (size_t off = 0; off < 8; ++off)
    for (size_t len = 0; len + off <= d.size(); len += 3) {
      uint16_t start = (uint16_t)rng();
      uint16_t want = start;
      for (size_t i = 0; i < len; ++i) want = dxl::crc16_byte(want, d[off + i]);
      EXPECT_EQ(want, dxl::crc16(start, d.data() + off, len)) << "offset " << off << " length " << len;
    }
}

TEST(DxlCrc, IncrementalEqualsWhole) {
  Bytes d = hex("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00");
  for (size_t cut = 0; cut <= d.size(); ++cut) {
    uint16_t c = dxl::crc16(0, d.data(), cut);
    c = dxl::crc16(c, d.data() + cut, d.size() - cut);
    EXPECT_EQ(0x8782, c);
  }
  uint16_t c = 0;
  for (uint8_t b : d) c = dxl::crc16_byte(c, b);
  EXPECT_EQ(0x8782, c);
}

// Examples of the ROBOTIS Protocol 2.0 e-manual.
TEST(DxlEncode, PingId1KnownVector) {
  uint8_t buf[32];
  size_t n = dxl::encode_ping(buf, sizeof buf, 1);
  EXPECT_EQ(hex("FF FF FD 00 01 03 00 01 19 4E"), enc(n, buf));
}

TEST(DxlEncode, PingBroadcast) {
  uint8_t buf[32];
  size_t n = dxl::encode_ping(buf, sizeof buf, dxl::BROADCAST_ID);
  EXPECT_EQ(build(0xFE, 0x01, {}), enc(n, buf));
}

TEST(DxlEncode, ReadPresentPositionEmanual) {
  uint8_t buf[32];
  size_t n = dxl::encode_read(buf, sizeof buf, 1, 132, 4);
  EXPECT_EQ(hex("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"), enc(n, buf));
}

TEST(DxlEncode, WriteGoalPositionEmanual) {
  uint8_t buf[32];
  const uint8_t data[4] = {0x00, 0x02, 0x00, 0x00};  // 512
  size_t n = dxl::encode_write(buf, sizeof buf, 1, 116, data, 4);
  EXPECT_EQ(hex("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"), enc(n, buf));
}

TEST(DxlEncode, RegWriteGoalVelocityEmanual) {
  uint8_t buf[32];
  const uint8_t data[4] = {0xC8, 0x00, 0x00, 0x00};  // 200
  size_t n = dxl::encode_reg_write(buf, sizeof buf, 1, 104, data, 4);
  EXPECT_EQ(hex("FF FF FD 00 01 09 00 04 68 00 C8 00 00 00 AE 8E"), enc(n, buf));
}

TEST(DxlEncode, ActionEmanual) {
  uint8_t buf[32];
  size_t n = dxl::encode_action(buf, sizeof buf, 1);
  EXPECT_EQ(hex("FF FF FD 00 01 03 00 05 02 CE"), enc(n, buf));
  n = dxl::encode_action(buf, sizeof buf, dxl::BROADCAST_ID);
  EXPECT_EQ(build(0xFE, 0x05, {}), enc(n, buf));
}

TEST(DxlEncode, RebootEmanual) {
  uint8_t buf[32];
  size_t n = dxl::encode_reboot(buf, sizeof buf, 1);
  EXPECT_EQ(hex("FF FF FD 00 01 03 00 08 2F 4E"), enc(n, buf));
}

TEST(DxlEncode, FactoryResetEmanualAndRefusals) {
  uint8_t buf[32];
  size_t n = dxl::encode_factory_reset(buf, sizeof buf, 1, dxl::RESET_EXCEPT_ID);
  EXPECT_EQ(hex("FF FF FD 00 01 04 00 06 01 A1 E6"), enc(n, buf));
  n = dxl::encode_factory_reset(buf, sizeof buf, 3, dxl::RESET_ALL);
  EXPECT_EQ(build(3, 0x06, {0xFF}), enc(n, buf));
  EXPECT_EQ(0u, dxl::encode_factory_reset(buf, sizeof buf, 1, 0x03));  // undefined option
  EXPECT_EQ(0u, dxl::encode_factory_reset(buf, sizeof buf, dxl::BROADCAST_ID, 0xFF));
}

TEST(DxlEncode, ClearMultiTurn) {
  uint8_t buf[32];
  size_t n = dxl::encode_clear_multi_turn(buf, sizeof buf, 2);
  EXPECT_EQ(build(2, 0x10, {0x01, 0x44, 0x58, 0x4C, 0x22}), enc(n, buf));
}

TEST(DxlEncode, SyncReadEmanual) {
  uint8_t buf[32];
  const uint8_t ids[2] = {1, 2};
  size_t n = dxl::encode_sync_read(buf, sizeof buf, 132, 4, ids, 2);
  EXPECT_EQ(hex("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"), enc(n, buf));
}

TEST(DxlEncode, SyncWriteEmanual) {
  uint8_t buf[64];
  const uint8_t ids[2] = {1, 2};
  const uint8_t data[8] = {0x96, 0, 0, 0, 0xAA, 0, 0, 0};  // 150, 170
  size_t n = dxl::encode_sync_write(buf, sizeof buf, 116, 4, ids, data, 2);
  EXPECT_EQ(hex("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"),
            enc(n, buf));
}

TEST(DxlEncode, BulkReadHandBuilt) {
  uint8_t buf[64];
  const dxl::BulkReadItem items[3] = {{1, 132, 4}, {2, 146, 1}, {4, 0, 2}};
  size_t n = dxl::encode_bulk_read(buf, sizeof buf, items, 3);
  EXPECT_EQ(build(0xFE, 0x92, {1, 0x84, 0, 4, 0, 2, 0x92, 0, 1, 0, 4, 0, 0, 2, 0}), enc(n, buf));
}

TEST(DxlEncode, BulkWriteHandBuilt) {
  uint8_t buf[64];
  const uint8_t g[4] = {0x00, 0x08, 0, 0};
  const uint8_t led[1] = {1};
  const dxl::BulkWriteItem items[2] = {{1, 116, 4, g}, {2, 65, 1, led}};
  size_t n = dxl::encode_bulk_write(buf, sizeof buf, items, 2);
  EXPECT_EQ(build(0xFE, 0x93, {1, 0x74, 0, 4, 0, 0x00, 0x08, 0, 0, 2, 0x41, 0, 1, 0, 1}),
            enc(n, buf));
}

TEST(DxlEncode, StatusPacketsEmanual) {
  uint8_t buf[32];
  const uint8_t ping[3] = {0x06, 0x04, 0x26};
  size_t n = dxl::encode_status(buf, sizeof buf, 1, 0, ping, 3);
  EXPECT_EQ(hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"), enc(n, buf));
  const uint8_t pos[4] = {0xA6, 0, 0, 0};
  n = dxl::encode_status(buf, sizeof buf, 1, 0, pos, 4);
  EXPECT_EQ(hex("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"), enc(n, buf));
  n = dxl::encode_status(buf, sizeof buf, 1, 0, 0, 0);
  EXPECT_EQ(hex("FF FF FD 00 01 04 00 55 00 A1 0C"), enc(n, buf));
}

TEST(DxlEncode, BroadcastRules) {
  uint8_t buf[64];
  const uint8_t d[1] = {1};
  EXPECT_EQ(0u, dxl::encode_read(buf, sizeof buf, dxl::BROADCAST_ID, 132, 4));  // nobody could answer alone
  EXPECT_EQ(build(0xFE, 0x03, {0x41, 0, 1}), enc(dxl::encode_write(buf, sizeof buf, 0xFE, 65, d, 1), buf));
  EXPECT_EQ(build(0xFE, 0x04, {0x41, 0, 1}),
            enc(dxl::encode_reg_write(buf, sizeof buf, 0xFE, 65, d, 1), buf));
  EXPECT_NE(0u, dxl::encode_reboot(buf, sizeof buf, 0xFE));
  // IDs 253, 255 are neither an actuator nor broadcast
  for (int id : {253, 255}) {
    uint8_t i = (uint8_t)id;
    EXPECT_EQ(0u, dxl::encode_ping(buf, sizeof buf, i));
    EXPECT_EQ(0u, dxl::encode_read(buf, sizeof buf, i, 0, 1));
    EXPECT_EQ(0u, dxl::encode_write(buf, sizeof buf, i, 0, d, 1));
    EXPECT_EQ(0u, dxl::encode_reg_write(buf, sizeof buf, i, 0, d, 1));
    EXPECT_EQ(0u, dxl::encode_action(buf, sizeof buf, i));
    EXPECT_EQ(0u, dxl::encode_reboot(buf, sizeof buf, i));
    EXPECT_EQ(0u, dxl::encode_status(buf, sizeof buf, i, 0, 0, 0));
  }
  EXPECT_NE(0u, dxl::encode_ping(buf, sizeof buf, 0));
  EXPECT_NE(0u, dxl::encode_ping(buf, sizeof buf, 252));
  const uint8_t bad_ids[2] = {1, 0xFE};  // broadcast inside a list
  EXPECT_EQ(0u, dxl::encode_sync_read(buf, sizeof buf, 132, 4, bad_ids, 2));
}

TEST(DxlEncode, ZeroCountsAndMissingDataRefused) {
  uint8_t buf[64];
  const uint8_t d[4] = {1, 2, 3, 4};
  const uint8_t ids[2] = {1, 2};
  EXPECT_EQ(0u, dxl::encode_read(buf, sizeof buf, 1, 132, 0));
  EXPECT_EQ(0u, dxl::encode_write(buf, sizeof buf, 1, 116, d, 0));
  EXPECT_EQ(0u, dxl::encode_write(buf, sizeof buf, 1, 116, 0, 4));
  EXPECT_EQ(0u, dxl::encode_sync_read(buf, sizeof buf, 132, 4, ids, 0));
  EXPECT_EQ(0u, dxl::encode_sync_read(buf, sizeof buf, 132, 0, ids, 2));
  EXPECT_EQ(0u, dxl::encode_sync_read(buf, sizeof buf, 132, 4, 0, 2));
  EXPECT_EQ(0u, dxl::encode_sync_write(buf, sizeof buf, 116, 4, ids, d, 0));
  EXPECT_EQ(0u, dxl::encode_sync_write(buf, sizeof buf, 116, 4, ids, 0, 2));
  EXPECT_EQ(0u, dxl::encode_bulk_read(buf, sizeof buf, 0, 1));
  const dxl::BulkReadItem zero_len[1] = {{1, 132, 0}};
  EXPECT_EQ(0u, dxl::encode_bulk_read(buf, sizeof buf, zero_len, 1));
  const dxl::BulkWriteItem no_data[1] = {{1, 116, 4, 0}};
  EXPECT_EQ(0u, dxl::encode_bulk_write(buf, sizeof buf, no_data, 1));
  const dxl::BulkWriteItem ok[1] = {{1, 116, 4, d}};
  EXPECT_EQ(0u, dxl::encode_bulk_write(buf, sizeof buf, ok, 0));
}

TEST(DxlEncode, DuplicateIdsRefused) {
  uint8_t buf[64];
  const uint8_t d[8] = {0};
  const uint8_t dup[3] = {1, 2, 1};
  EXPECT_EQ(0u, dxl::encode_sync_read(buf, sizeof buf, 132, 4, dup, 3));
  EXPECT_EQ(0u, dxl::encode_sync_write(buf, sizeof buf, 116, 1, dup, d, 3));
  const dxl::BulkReadItem br[2] = {{3, 132, 4}, {3, 126, 2}};
  EXPECT_EQ(0u, dxl::encode_bulk_read(buf, sizeof buf, br, 2));
  const dxl::BulkWriteItem bw[2] = {{3, 116, 4, d}, {3, 65, 1, d}};
  EXPECT_EQ(0u, dxl::encode_bulk_write(buf, sizeof buf, bw, 2));
  EXPECT_FALSE(dxl::ids_distinct_unicast(dup, 3));
  EXPECT_TRUE(dxl::ids_distinct_unicast(dup, 2));
}

// Each encoder: exactly its size fits, one byte less gives 0 and nothing is
// written past the capacity.
TEST(DxlEncode, CapacityExactAndNoOverrun) {
  const uint8_t d[4] = {0xFF, 0xFF, 0xFD, 0x00};  // stuffed: the packet grows by one
  const uint8_t ids[4] = {1, 2, 3, 4};
  const uint8_t sd[16] = {0xFF, 0xFF, 0xFD, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  const dxl::BulkReadItem br[2] = {{1, 132, 4}, {2, 126, 2}};
  const dxl::BulkWriteItem bw[2] = {{1, 116, 4, d}, {2, 65, 1, d}};
  for (int which = 0; which < 12; ++which) {
    uint8_t big[128];
    size_t full = 0;
    for (size_t cap = 0; cap <= 100; ++cap) {
      uint8_t buf[128];
      for (auto& b : buf) b = 0xA5;
      size_t n = 0;
      switch (which) {
        case 0: n = dxl::encode_ping(buf, cap, 1); break;
        case 1: n = dxl::encode_read(buf, cap, 1, 132, 4); break;
        case 2: n = dxl::encode_write(buf, cap, 1, 116, d, 4); break;
        case 3: n = dxl::encode_reg_write(buf, cap, 1, 116, d, 4); break;
        case 4: n = dxl::encode_action(buf, cap, 1); break;
        case 5: n = dxl::encode_reboot(buf, cap, 1); break;
        case 6: n = dxl::encode_factory_reset(buf, cap, 1, 0xFF); break;
        case 7: n = dxl::encode_sync_read(buf, cap, 132, 4, ids, 4); break;
        case 8: n = dxl::encode_sync_write(buf, cap, 116, 4, ids, sd, 4); break;
        case 9: n = dxl::encode_bulk_read(buf, cap, br, 2); break;
        case 10: n = dxl::encode_bulk_write(buf, cap, bw, 2); break;
        case 11: n = dxl::encode_status(buf, cap, 1, 0, d, 4); break;
      }
      for (size_t i = cap; i < sizeof buf; ++i) ASSERT_EQ(0xA5, buf[i]) << which << " cap " << cap;
      if (n) {
        if (!full) {
          full = n;
          for (size_t i = 0; i < n; ++i) big[i] = buf[i];
        }
        EXPECT_EQ(full, n);
        EXPECT_GE(cap, n);
      } else {
        EXPECT_EQ(0u, full) << "encoder " << which << " failed at cap " << cap << " after fitting";
      }
    }
    ASSERT_NE(0u, full) << which;
    uint8_t buf[128];
    EXPECT_EQ(0u, [&]() -> size_t {
      size_t cap = full - 1;
      switch (which) {
        case 0: return dxl::encode_ping(buf, cap, 1);
        case 1: return dxl::encode_read(buf, cap, 1, 132, 4);
        case 2: return dxl::encode_write(buf, cap, 1, 116, d, 4);
        case 3: return dxl::encode_reg_write(buf, cap, 1, 116, d, 4);
        case 4: return dxl::encode_action(buf, cap, 1);
        case 5: return dxl::encode_reboot(buf, cap, 1);
        case 6: return dxl::encode_factory_reset(buf, cap, 1, 0xFF);
        case 7: return dxl::encode_sync_read(buf, cap, 132, 4, ids, 4);
        case 8: return dxl::encode_sync_write(buf, cap, 116, 4, ids, sd, 4);
        case 9: return dxl::encode_bulk_read(buf, cap, br, 2);
        case 10: return dxl::encode_bulk_write(buf, cap, bw, 2);
        default: return dxl::encode_status(buf, cap, 1, 0, d, 4);
      }
    }());
    EXPECT_EQ(full, (size_t)(big[5] | (big[6] << 8)) + 7) << "LEN field of encoder " << which;
  }
  uint8_t b[16];
  EXPECT_EQ(0u, dxl::encode_ping(0, 100, 1));  // no buffer at all
  EXPECT_EQ(10u, dxl::encode_ping(b, sizeof b, 1));
}

// FF FF FD at every position of a write's data: the expected packet is
// built by the test's own stuffing.
TEST(DxlStuffing, PatternAtEveryPosition) {
  for (size_t at = 0; at + 3 <= 10; ++at) {
    Bytes data(10, 0x11);
    data[at] = 0xFF;
    data[at + 1] = 0xFF;
    data[at + 2] = 0xFD;
    uint8_t buf[64];
    size_t n = dxl::encode_write(buf, sizeof buf, 7, 0x1234, data.data(), (uint16_t)data.size());
    Bytes body = {0x34, 0x12};
    body.insert(body.end(), data.begin(), data.end());
    Bytes expect = build(7, 0x03, body);
    EXPECT_EQ(expect, enc(n, buf)) << "pattern at " << at;
    EXPECT_EQ(10u + 2 + 10 + 1, n);  // one FD inserted
    // the stuffed FD sits right after the pattern, before the CRC
    EXPECT_EQ(0xFD, buf[8 + 2 + at + 3]);
    EXPECT_EQ(3u + 2 + 10 + 1, (size_t)(buf[5] | buf[6] << 8));
  }
}

TEST(DxlStuffing, AddressBytesAndItemBoundaries) {
  uint8_t buf[64];
  const uint8_t d[1] = {0xFD};
  // address 0xFFFF then data FD: the pattern spans address and data
  size_t n = dxl::encode_write(buf, sizeof buf, 1, 0xFFFF, d, 1);
  EXPECT_EQ(hex("FF FF FD 00 01 07 00 03 FF FF FD FD") , Bytes(buf, buf + 12));
  EXPECT_EQ(build(1, 0x03, {0xFF, 0xFF, 0xFD}), enc(n, buf));
  // sync write: the pattern inside each actuator's data (IDs <= 252 are
  // never FF or FD, so they cannot be part of one)
  const uint8_t ids[2] = {1, 2};
  const uint8_t sd[8] = {0x00, 0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD, 0x00};
  n = dxl::encode_sync_write(buf, sizeof buf, 116, 4, ids, sd, 2);
  EXPECT_EQ(build(0xFE, 0x83, {0x74, 0, 4, 0, 1, 0x00, 0xFF, 0xFF, 0xFD, 2, 0xFF, 0xFF, 0xFD, 0x00}),
            enc(n, buf));
}

TEST(DxlStuffing, RepeatedAndOverlappingPatterns) {
  const char* cases[] = {"FF FF FD FF FF FD", "FF FF FF FD", "FF FF FD FD", "FF FF FD FD FD",
                         "FF FF FF FF FD FF FD", "FD FF FF FD FF FF FD FF FF FD"};
  for (const char* c : cases) {
    Bytes data = hex(c);
    uint8_t buf[64];
    size_t n = dxl::encode_write(buf, sizeof buf, 1, 0, data.data(), (uint16_t)data.size());
    Bytes body = {0, 0};
    body.insert(body.end(), data.begin(), data.end());
    EXPECT_EQ(build(1, 0x03, body), enc(n, buf)) << c;
  }
  // The header's FF FF FD is never stuffed, the CRC is never stuffed.
  uint8_t buf[32];
  size_t n = dxl::encode_ping(buf, sizeof buf, 1);
  EXPECT_EQ(10u, n);
}

// mutant dxl_packet.cpp#u129 (begin() keeping the last packet's bytes): a
// writer used again starts its pattern search afresh, so a first parameter
// FD after a packet that ended in FF FF is not stuffed.
TEST(DxlStuffing, AWriterUsedAgainForgetsTheLastPacketsBytes) {
  uint8_t buf[32];
  dxl::PacketWriter w(buf, sizeof buf);
  w.begin(1, 0x03);
  w.put(0x00);
  w.put(0xFF);
  w.put(0xFF);
  ASSERT_EQ(13u, w.finish());
  EXPECT_EQ(build(1, 0x03, {0x00, 0xFF, 0xFF}), enc(13, buf));
  w.begin(2, 0x03);
  w.put(0xFD);
  w.put(0x01);
  ASSERT_EQ(12u, w.finish());
  EXPECT_EQ(build(2, 0x03, {0xFD, 0x01}), enc(12, buf));
  // the same through put16 and put_block, the paths the encoders take
  w.begin(1, 0x03);
  w.put16(0xFFFF);
  ASSERT_EQ(12u, w.finish());
  w.begin(3, 0x03);
  const uint8_t d[2] = {0xFD, 0x02};
  w.put_block(d, 1);
  w.put(d[1]);
  ASSERT_EQ(12u, w.finish());
  EXPECT_EQ(build(3, 0x03, {0xFD, 0x02}), enc(12, buf));
}
