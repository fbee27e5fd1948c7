// Incremental status decoder: e-manual packets, round trips, every class of
// malformed input, recovery, capacity bounds, and a seeded noise fuzz.
#include <gtest/gtest.h>

#include <random>

#include "dxl_packet.h"
#include "dxl_status.h"
#include "dxl_test_util.h"

using namespace dxltest;
using dxl::StatusDecoder;

namespace {

struct Seen {
  std::vector<StatusDecoder::Event> events;
  std::vector<Bytes> params;
  std::vector<uint8_t> ids, errors;
};

// Feed everything, collecting every non-NONE event (and a copy of each packet).
Seen feed_all(StatusDecoder& d, const Bytes& in) {
  Seen s;
  for (uint8_t b : in) {
    StatusDecoder::Event e = d.feed(b);
    if (e == StatusDecoder::NONE) continue;
    s.events.push_back(e);
    if (e == StatusDecoder::PACKET) {
      const dxl::StatusPacket& p = d.packet();
      s.params.push_back(Bytes(p.params, p.params + p.param_len));
      s.ids.push_back(p.id);
      s.errors.push_back(p.error);
    }
  }
  return s;
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

const StatusDecoder::Event P = StatusDecoder::PACKET;
const StatusDecoder::Event C = StatusDecoder::CRC_MISMATCH;
const StatusDecoder::Event M = StatusDecoder::MALFORMED;

}  // namespace

TEST(DxlDecoder, EmanualStatusPackets) {
  StatusDecoder d;
  Seen s = feed_all(d, hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D "
                           "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0 "
                           "FF FF FD 00 01 04 00 55 00 A1 0C"));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{P, P, P}), s.events);
  EXPECT_EQ(hex("06 04 26"), s.params[0]);
  EXPECT_EQ(hex("A6 00 00 00"), s.params[1]);
  EXPECT_EQ(Bytes(), s.params[2]);
  EXPECT_EQ(1, s.ids[0]);
  EXPECT_EQ(3u, d.packets());
  EXPECT_EQ(0u, d.garbage_bytes());
}

TEST(DxlDecoder, ResultAndAlertBits) {
  StatusDecoder d;
  Seen s = feed_all(d, status(3, 0x87, {}));
  ASSERT_EQ(1u, s.events.size());
  EXPECT_EQ(dxl::ACCESS_ERROR, d.packet().result());
  EXPECT_TRUE(d.packet().alert());
  s = feed_all(d, status(3, 0x80, {1}));
  EXPECT_EQ(dxl::RESULT_OK, d.packet().result());
  EXPECT_TRUE(d.packet().alert());
}

TEST(DxlDecoder, RoundTripRandomStuffingHeavy) {
  std::mt19937 rng(42);
  const uint8_t alphabet[5] = {0xFF, 0xFD, 0x00, 0x55, 0x12};
  StatusDecoder d;
  for (int t = 0; t < 2000; ++t) {
    uint16_t n = (uint16_t)(rng() % (dxl::MAX_REPLY_DATA + 1));
    Bytes params(n);
    for (auto& b : params) b = (rng() % 4) ? alphabet[rng() % 5] : (uint8_t)rng();
    uint8_t id = (uint8_t)(rng() % 253);
    uint8_t err = (rng() % 8) ? 0 : (uint8_t)(rng() % 8 | (rng() % 2 ? 0x80 : 0));
    uint8_t buf[512];
    size_t len = dxl::encode_status(buf, sizeof buf, id, err, params.data(), n);
    ASSERT_NE(0u, len);
    ASSERT_EQ(status(id, err, params), Bytes(buf, buf + len)) << "encoder vs reference, trial " << t;
    Seen s = feed_all(d, Bytes(buf, buf + len));
    ASSERT_EQ(1u, s.events.size()) << "trial " << t;
    ASSERT_EQ(P, s.events[0]);
    EXPECT_EQ(id, s.ids[0]);
    EXPECT_EQ(err, s.errors[0]);
    EXPECT_EQ(params, s.params[0]) << "trial " << t;
  }
  EXPECT_EQ(0u, d.malformed());
  EXPECT_EQ(0u, d.crc_mismatches());
}

TEST(DxlDecoder, GarbageBeforeBetweenAndAfter) {
  StatusDecoder d;
  Bytes a = status(1, 0, le32(1000)), b = status(2, 0, le32(-5));
  Seen s = feed_all(d, cat({hex("00 12 FF 34 FD 55"), a, hex("FF 00 FD FD 01"), b, hex("FF FF")}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{P, P}), s.events);
  EXPECT_EQ(le32(1000), s.params[0]);
  EXPECT_EQ(le32(-5), s.params[1]);
  EXPECT_EQ(11u, d.garbage_bytes());
}

TEST(DxlDecoder, HeaderSplitByGarbageAndOverlaps) {
  Bytes pk = status(5, 0, {7});
  Bytes tail(pk.begin() + 4, pk.end());  // everything after FF FF FD 00
  const char* prefixes[] = {"FF FF 00",       // broken header, then the real one
                            "FF",             // FF FF FF FD 00
                            "FF FF",          // FF FF FF FF FD 00
                            "FF FF FD",       // FF FF FD FF FF FD 00
                            "FF FF FD FD",    // stuffed data of another packet
                            "FF FF FD 01"};   // reserved byte not 00
  for (const char* pre : prefixes) {
    StatusDecoder d;
    Seen s = feed_all(d, cat({hex(pre), pk}));
    ASSERT_EQ(1u, s.events.size()) << pre;
    EXPECT_EQ(P, s.events[0]) << pre;
    EXPECT_EQ(Bytes{7}, s.params[0]) << pre;
  }
  // A header interrupted by garbage is not a header.
  StatusDecoder d;
  Seen s = feed_all(d, cat({hex("FF FF 33 FD 00"), tail}));
  EXPECT_TRUE(s.events.empty());
}

TEST(DxlDecoder, FalseHeaderInsideDataIsData) {
  // parameters that contain a whole status packet, header and all
  Bytes inner = status(9, 0, {1, 2, 3});
  Bytes outer = status(1, 0, inner);
  StatusDecoder d;
  Seen s = feed_all(d, outer);
  ASSERT_EQ(1u, s.events.size());
  EXPECT_EQ(P, s.events[0]);
  EXPECT_EQ(1, s.ids[0]);
  EXPECT_EQ(inner, s.params[0]);
}

TEST(DxlDecoder, FalseHeaderInNoiseDoesNotSwallowRealPacket) {
  // noise that looks like a header with a long length, then a real packet
  Bytes pk = status(2, 0, le32(2048));
  const char* noises[] = {"FF FF FD 00 07 40 00 55 00 11",  // fake body runs into pk
                          "FF FF FD 00 07 40 00",           // pk's FF taken as instruction
                          "FF FF FD 00 07 40",              // pk's FF taken as LEN_H
                          "FF FF FD 00 07",                 // pk's FF FF taken as LEN
                          "FF FF FD 00",                    // pk's FF taken as ID
                          "FF FF FD 00 07 05 00 55 00"};    // pk's header lands in the CRC
  for (const char* n : noises) {
    StatusDecoder d;
    Seen s = feed_all(d, cat({hex(n), pk}));
    ASSERT_FALSE(s.events.empty()) << n;
    EXPECT_EQ(P, s.events.back()) << n;
    EXPECT_EQ(2, s.ids.back()) << n;
    EXPECT_EQ(le32(2048), s.params.back()) << n;
    EXPECT_EQ(1u, d.packets()) << n;
  }
}

TEST(DxlDecoder, TruncatedPacketThenFullOne) {
  Bytes a = status(1, 0, le32(0x01020304)), b = status(2, 0, le32(77));
  for (size_t cut = 5; cut < a.size(); ++cut) {
    StatusDecoder d;
    Seen s = feed_all(d, cat({Bytes(a.begin(), a.begin() + cut), b}));
    ASSERT_FALSE(s.events.empty()) << "cut " << cut;
    EXPECT_EQ(P, s.events.back()) << "cut " << cut;
    EXPECT_EQ(2, s.ids.back()) << "cut " << cut;
    EXPECT_EQ(le32(77), s.params.back()) << "cut " << cut;
    EXPECT_EQ(1u, d.packets());
    EXPECT_EQ(1u, d.malformed() + d.crc_mismatches()) << "cut " << cut;
  }
}

TEST(DxlDecoder, TruncatedByNewHeaderIsNamed) {
  Bytes a = status(1, 0, le32(1)), b = status(2, 0, {});
  StatusDecoder d;
  Seen s = feed_all(d, cat({Bytes(a.begin(), a.begin() + 10), b}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{M, P}), s.events);
  EXPECT_EQ(StatusDecoder::FAULT_TRUNCATED, d.last_fault());
}

TEST(DxlDecoder, OversizedLengthResynchronises) {
  StatusDecoder d;
  uint16_t too_long = StatusDecoder::MAX_LEN_FIELD + 1;
  Bytes bad = {0xFF, 0xFF, 0xFD, 0x00, 0x01, (uint8_t)too_long, (uint8_t)(too_long >> 8), 0x55};
  Seen s = feed_all(d, cat({bad, hex("FF FF FD 00 01 FF FF 55 00"), status(4, 0, {9})}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{M, M, P}), s.events);
  EXPECT_EQ(StatusDecoder::FAULT_LENGTH_LONG, d.last_fault());
  EXPECT_EQ(4, s.ids.back());
}

TEST(DxlDecoder, ShortLengthRefused) {
  for (int len = 0; len < 4; ++len) {
    StatusDecoder d;
    Bytes bad = {0xFF, 0xFF, 0xFD, 0x00, 0x01, (uint8_t)len, 0x00, 0x55, 0x00, 0x00};
    Seen s = feed_all(d, cat({bad, status(1, 0, {})}));
    ASSERT_EQ((std::vector<StatusDecoder::Event>{M, P}), s.events) << len;
    EXPECT_EQ(1u, d.malformed());
  }
  StatusDecoder d;
  feed_all(d, hex("FF FF FD 00 01 03 00"));
  EXPECT_EQ(StatusDecoder::FAULT_LENGTH_SHORT, d.last_fault());
}

TEST(DxlDecoder, BadCrcReportedThenRecovers) {
  Bytes a = status(1, 0, le32(500));
  for (size_t bit = 0; bit < 16; ++bit) {
    Bytes bad = a;
    bad[bad.size() - 2 + bit / 8] ^= (uint8_t)(1u << (bit % 8));
    StatusDecoder d;
    Seen s = feed_all(d, cat({bad, a}));
    ASSERT_EQ((std::vector<StatusDecoder::Event>{C, P}), s.events) << bit;
    EXPECT_EQ(1u, d.crc_mismatches());
    EXPECT_EQ(StatusDecoder::FAULT_CRC, d.last_fault());
  }
  // a flipped data byte is caught the same way
  Bytes bad = a;
  bad[10] ^= 0x40;
  StatusDecoder d;
  EXPECT_EQ((std::vector<StatusDecoder::Event>{C}), feed_all(d, bad).events);
}

TEST(DxlDecoder, WrongInstructionByte) {
  // our own instruction packet echoed back (RS-485 echo) must not pass as a status
  uint8_t buf[32];
  size_t n = dxl::encode_read(buf, sizeof buf, 1, 132, 4);
  StatusDecoder d;
  Seen s = feed_all(d, cat({Bytes(buf, buf + n), status(1, 0, le32(3))}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{M, P}), s.events);
  EXPECT_EQ(le32(3), s.params.back());
  StatusDecoder d2;
  feed_all(d2, build(1, 0x03, {0, 0}));
  EXPECT_EQ(StatusDecoder::FAULT_NOT_STATUS, d2.last_fault());
}

TEST(DxlDecoder, StatusFromBroadcastOrBadIdRefused) {
  for (int id : {0xFD, 0xFE, 0xFF}) {
    StatusDecoder d;
    Bytes bad = status(1, 0, {});
    bad[4] = (uint8_t)id;  // CRC is now wrong too, but the ID is refused first
    Seen s = feed_all(d, cat({bad, status(1, 0, {})}));
    ASSERT_FALSE(s.events.empty());
    EXPECT_EQ(M, s.events[0]) << id;
    EXPECT_EQ(P, s.events.back()) << id;
  }
}

TEST(DxlDecoder, MissingStuffingByteIsMalformed) {
  // FF FF FD 12 inside the parameters: the sender did not stuff
  Bytes bad = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x55, 0x00, 0xFF, 0xFF, 0xFD, 0x12, 0, 0};
  StatusDecoder d;
  Seen s = feed_all(d, cat({bad, status(1, 0, {})}));
  ASSERT_FALSE(s.events.empty());
  EXPECT_EQ(M, s.events[0]);
  EXPECT_EQ(P, s.events.back());
  StatusDecoder d2;
  feed_all(d2, Bytes(bad.begin(), bad.begin() + 13));
  EXPECT_EQ(StatusDecoder::FAULT_BAD_STUFFING, d2.last_fault());
  // region ending on FF FF FD without its stuffing byte
  Bytes end_bad = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0xFF, 0xFF, 0xFD, 0x33, 0x44};
  StatusDecoder d3;
  EXPECT_EQ((std::vector<StatusDecoder::Event>{M}), feed_all(d3, end_bad).events);
}

TEST(DxlDecoder, CapacityBoundaries) {
  // exactly MAX_REPLY_DATA parameters, with the worst-case stuffing
  Bytes full;
  while (full.size() + 3 <= dxl::MAX_REPLY_DATA) {
    full.push_back(0xFF);
    full.push_back(0xFF);
    full.push_back(0xFD);
  }
  while (full.size() < dxl::MAX_REPLY_DATA) full.push_back(0xFF);
  Bytes pk = status(1, 0, full);
  StatusDecoder d;
  Seen s = feed_all(d, pk);
  ASSERT_EQ((std::vector<StatusDecoder::Event>{P}), s.events);
  EXPECT_EQ(full, s.params[0]);
  EXPECT_LE((size_t)(pk[5] | pk[6] << 8), (size_t)StatusDecoder::MAX_LEN_FIELD);
  // one parameter more than the buffer: refused without writing past it
  Bytes over(dxl::MAX_REPLY_DATA + 1, 0x01);
  s = feed_all(d, cat({status(1, 0, over), status(2, 0, {5})}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{M, P}), s.events);
  EXPECT_EQ(StatusDecoder::FAULT_PARAMS_OVERFLOW, d.last_fault());
  EXPECT_EQ(Bytes{5}, s.params.back());
}

TEST(DxlDecoder, ResetDropsPartialPacket) {
  Bytes a = status(1, 0, le32(9));
  StatusDecoder d;
  feed_all(d, Bytes(a.begin(), a.begin() + 9));
  EXPECT_TRUE(d.in_packet());
  d.reset();
  EXPECT_FALSE(d.in_packet());
  // the rest of the late packet is garbage now, the next one decodes
  Seen s = feed_all(d, cat({Bytes(a.begin() + 9, a.end()), status(2, 0, {})}));
  ASSERT_FALSE(s.events.empty());
  EXPECT_EQ(P, s.events.back());
  EXPECT_EQ(2, s.ids.back());
  EXPECT_EQ(1u, d.packets());
}

// Any noise prefix followed by a valid packet: the packet is decoded.
TEST(DxlDecoder, FuzzNoisePrefixNeverLosesFollowingPacket) {
  std::mt19937 rng(2024);
  const uint8_t alphabet[6] = {0xFF, 0xFD, 0x00, 0x55, 0x07, 0x01};
  int lost = 0;
  for (int t = 0; t < 5000; ++t) {
    Bytes noise(rng() % 40);
    for (auto& b : noise) b = (rng() % 3) ? alphabet[rng() % 6] : (uint8_t)rng();
    Bytes params(rng() % 8);
    for (auto& b : params) b = alphabet[rng() % 6];
    uint8_t id = (uint8_t)(1 + rng() % 4);
    StatusDecoder d;
    Seen s = feed_all(d, cat({noise, status(id, 0, params)}));
    if (s.events.empty() || s.events.back() != P || s.ids.back() != id || s.params.back() != params)
      ++lost;
  }
  // only a fake packet whose CRC happens to match could swallow the real one
  EXPECT_EQ(0, lost);
}

TEST(DxlDecoder, FuzzRandomBytesStayInBounds) {
  std::mt19937 rng(7);
  StatusDecoder d;
  for (int i = 0; i < 200000; ++i) {
    uint8_t b = (rng() % 2) ? (uint8_t)rng() : (uint8_t)((rng() % 2) ? 0xFF : 0xFD);
    if (d.feed(b) == P) {
      ASSERT_LE(d.packet().param_len, dxl::MAX_REPLY_DATA);
    }
  }
  Seen s = feed_all(d, cat({hex("00 00 00 00 00 00 00 00 00 00 00 00"), status(3, 0, {1, 2})}));
  ASSERT_FALSE(s.events.empty());
  EXPECT_EQ(P, s.events.back());
  EXPECT_EQ(Bytes({1, 2}), s.params.back());
}

// mutant dxl_status.cpp#u654 (the resync window shifting [3] into [1]): the
// packet refused for too many parameters is searched for a header in its
// last four bytes as received, 01 FF FD, not a doubled FF FF FD that a
// following 00 would complete into a phantom header.
TEST(DxlDecoder, TheTailOfAnOverflowingPacketIsSearchedAsReceived) {
  Bytes pk = hex("FF FF FD 00 01 9A 00 55 00");  // LEN 154: 150 parameters declared
  pk.insert(pk.end(), dxl::MAX_REPLY_DATA - 2, 0x01);
  pk.push_back(0x01);  // parameter 147
  pk.push_back(0xFF);  // parameter 148, the last that fits
  pk.push_back(0xFD);  // parameter 149: refused
  ASSERT_EQ(8u + 1 + dxl::MAX_REPLY_DATA + 1, pk.size());
  // what follows would be a packet from ID 2 if FF FF FD had been seen
  Bytes phantom = build(2, 0x55, {0x00});
  phantom.erase(phantom.begin(), phantom.begin() + 3);  // 00 02 04 00 55 00 CRC
  StatusDecoder d;
  Seen s = feed_all(d, cat({pk, phantom}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{M}), s.events);
  EXPECT_EQ(StatusDecoder::FAULT_PARAMS_OVERFLOW, d.last_fault());
  EXPECT_FALSE(d.in_packet());
  EXPECT_EQ(4u + phantom.size(), d.garbage_bytes());  // 01 01 FF FD, then the phantom's bytes
  EXPECT_EQ(0u, d.packets());
  // and the next real packet is found
  s = feed_all(d, status(3, 0, {7}));
  ASSERT_EQ((std::vector<StatusDecoder::Event>{P}), s.events);
  EXPECT_EQ(3, s.ids[0]);
  EXPECT_EQ(Bytes{7}, s.params[0]);
}
