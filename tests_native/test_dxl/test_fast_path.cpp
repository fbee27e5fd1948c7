// The decoders' whole-packet fast path (take_whole): it takes the expected
// reply at once, and everything else (corrupt, cut short, wrong ID,
// stuffed, noise before it, a packet already half fed) is refused and left
// to feed(), so the events and counters are exactly what feeding byte by
// byte gives. Checked case by case and on random streams against a twin
// decoder fed one byte at a time.
#include <gtest/gtest.h>

#include <random>

#include "dxl_crc.h"
#include "dxl_fast.h"
#include "dxl_status.h"
#include "dxl_test_util.h"

using namespace dxltest;

namespace {

// What a StatusDecoder shows from outside.
std::string state_of(const dxl::StatusDecoder& d) {
  char buf[160];
  snprintf(buf, sizeof buf, "in=%d pk=%u gb=%u crc=%u mal=%u fault=%d", d.in_packet() ? 1 : 0, d.packets(),
           d.garbage_bytes(), d.crc_mismatches(), d.malformed(), (int)d.last_fault());
  return buf;
}

std::string packet_of(const dxl::StatusDecoder& d) {
  const dxl::StatusPacket& p = d.packet();
  std::string s = "id=" + std::to_string(p.id) + " err=" + std::to_string(p.error) + " data=";
  for (uint16_t i = 0; i < p.param_len; ++i) s += std::to_string(p.params[i]) + ",";
  return s;
}

// Events of feeding b[from..to) byte by byte, as text.
std::string feed_all(dxl::StatusDecoder& d, const Bytes& b, size_t from, size_t to) {
  std::string ev;
  for (size_t i = from; i < to; ++i) {
    dxl::StatusDecoder::Event e = d.feed(b[i]);
    if (e == dxl::StatusDecoder::PACKET) ev += "P(" + packet_of(d) + ")";
    else if (e != dxl::StatusDecoder::NONE) ev += "E" + std::to_string((int)e);
  }
  return ev;
}

// The master's way: take_whole where it takes, feed() otherwise.
std::string take_or_feed(dxl::StatusDecoder& d, const Bytes& b, size_t from, size_t to, int* taken) {
  std::string ev;
  for (size_t i = from; i < to;) {
    size_t n = d.take_whole(b.data() + i, to - i);
    if (n) {
      ev += "P(" + packet_of(d) + ")";
      i += n;
      ++*taken;
    } else {
      ev += feed_all(d, b, i, i + 1);
      ++i;
    }
  }
  return ev;
}

Bytes goal_reply(uint8_t id) { return status(id, 0, {0x11, 0x00, 0x22, 0x00, 0x33, 0x00, 0x00, 0x08, 0x00, 0x00}); }

// take_whole refuses b and leaves the decoder as it was; feed() then gives
// what a fresh decoder gives.
void expect_refused(const Bytes& b, const char* why) {
  dxl::StatusDecoder d, twin;
  EXPECT_EQ(0u, d.take_whole(b.data(), b.size())) << why;
  EXPECT_EQ(state_of(twin), state_of(d)) << why;
  EXPECT_EQ(feed_all(twin, b, 0, b.size()), feed_all(d, b, 0, b.size())) << why;
  EXPECT_EQ(state_of(twin), state_of(d)) << why;
}

// What a FastReplyDecoder shows from outside, and its section events.
std::string state_of(const dxl::FastReplyDecoder& d) {
  char buf[160];
  snprintf(buf, sizeof buf, "in=%d sec=%d hdr=%d n=%u gb=%u bad=%u mal=%u", d.in_packet() ? 1 : 0,
           d.in_section() ? 1 : 0, d.header_seen() ? 1 : 0, d.sections(), d.garbage_bytes(), d.bad_sections(),
           d.malformed());
  return buf;
}

std::string section_of(const dxl::FastReplyDecoder& d) {
  std::string s = "S(" + std::to_string(d.id()) + "," + std::to_string(d.error()) + "," +
                  std::to_string(d.intact() ? 1 : 0) + ":";
  for (uint16_t i = 0; i < d.data_len(); ++i) s += std::to_string(d.data()[i]) + ",";
  return s + ")";
}

std::string feed_all(dxl::FastReplyDecoder& d, const Bytes& b, size_t from, size_t to) {
  std::string ev;
  for (size_t i = from; i < to; ++i) {
    dxl::FastReplyDecoder::Event e = d.feed(b[i]);
    if (e == dxl::FastReplyDecoder::SECTION) ev += section_of(d);
    else if (e == dxl::FastReplyDecoder::MALFORMED) ev += "M";
  }
  return ev;
}

std::string take_or_feed(dxl::FastReplyDecoder& d, const Bytes& b, size_t from, size_t to, int* taken) {
  std::string ev;
  for (size_t i = from; i < to;) {
    size_t n = d.take_whole(b.data() + i, to - i);
    if (n) {
      for (uint8_t s = 0; s < d.sections(); ++s) {
        d.select(s);
        ev += section_of(d);
      }
      i += n;
      ++*taken;
    } else {
      ev += feed_all(d, b, i, i + 1);
      ++i;
    }
  }
  return ev;
}

Bytes fast_reply(int32_t base) {
  std::vector<FastSection> s;
  for (uint8_t i = 0; i < 4; ++i) s.push_back(FastSection{0, (uint8_t)(i + 1), le32(base + i)});
  return fast_status(s, 4);
}

// A whole reply with corrupt sections: taken at once, every section judged as feed() judges it.
void expect_fast_judged_as_feed(const Bytes& b, const char* why) {
  dxl::FastReplyDecoder d, twin;
  d.arm(4, 4);
  twin.arm(4, 4);
  ASSERT_EQ(b.size(), d.take_whole(b.data(), b.size())) << why;
  EXPECT_FALSE(d.clean()) << why;
  std::string whole;
  for (uint8_t s = 0; s < d.sections(); ++s) {
    d.select(s);
    whole += section_of(d);
  }
  EXPECT_EQ(feed_all(twin, b, 0, b.size()), whole) << why;
  EXPECT_EQ(state_of(twin), state_of(d)) << why;
}

void expect_fast_refused(const Bytes& b, const char* why) {
  dxl::FastReplyDecoder d, twin;
  d.arm(4, 4);
  twin.arm(4, 4);
  EXPECT_EQ(0u, d.take_whole(b.data(), b.size())) << why;
  EXPECT_EQ(state_of(twin), state_of(d)) << why;
  EXPECT_EQ(feed_all(twin, b, 0, b.size()), feed_all(d, b, 0, b.size())) << why;
  EXPECT_EQ(state_of(twin), state_of(d)) << why;
}

}  // namespace

TEST(StatusFastPath, ExpectedReplyTakenWholeAsFeedWouldDecodeIt) {
  Bytes b = goal_reply(3);
  Bytes two = b;
  Bytes next = goal_reply(4);
  two.insert(two.end(), next.begin(), next.end());
  dxl::StatusDecoder d, twin;
  EXPECT_EQ(b.size(), d.take_whole(two.data(), two.size()));  // one packet, not the one behind it
  std::string slow = feed_all(twin, two, 0, b.size());
  EXPECT_EQ("P(" + packet_of(d) + ")", slow);
  EXPECT_EQ(state_of(twin), state_of(d));
  EXPECT_EQ(3, d.packet().id);
  EXPECT_EQ(10, d.packet().param_len);
  // and it carries on from there like the twin
  EXPECT_EQ(next.size(), d.take_whole(two.data() + b.size(), next.size()));
  feed_all(twin, two, b.size(), two.size());
  EXPECT_EQ(state_of(twin), state_of(d));
  EXPECT_EQ(packet_of(twin), packet_of(d));
}

TEST(StatusFastPath, RefusesWhatFeedMustJudge) {
  Bytes good = goal_reply(2);
  Bytes crc = good;
  crc[12] ^= 0x04;  // a data bit: CRC mismatch
  expect_refused(crc, "corrupt data");
  Bytes crcfield = good;
  crcfield.at(crcfield.size() - 1) ^= 0x80;
  expect_refused(crcfield, "corrupt CRC field");
  expect_refused(Bytes(good.begin(), good.end() - 1), "cut short by one byte");
  expect_refused(Bytes(good.begin(), good.begin() + 7), "only the header");
  Bytes bcast = status(0xFE, 0, {1, 2});
  expect_refused(bcast, "broadcast ID");
  Bytes high = status(253, 0, {1, 2});
  expect_refused(high, "ID above 252");
  Bytes inst = good;
  inst[7] = 0x02;
  expect_refused(inst, "not a status instruction");
  Bytes shortlen = hex("FF FF FD 00 01 03 00 55 00 00 00");
  expect_refused(shortlen, "length field below 4");
  Bytes longlen = good;
  longlen[5] = 0xFF;
  longlen[6] = 0x7F;
  expect_refused(longlen, "length beyond capacity");
  Bytes noise = good;
  noise.insert(noise.begin(), 0x42);
  expect_refused(noise, "noise before the header");
  Bytes ff = good;
  ff.insert(ff.begin(), 0xFF);
  expect_refused(ff, "a stray FF before the header");
  // FF FF FD in the parameters is stuffed on the wire: taken whole (StuffedPacketTakenWholeAsFeedWould);
  // a stuffing byte missing, or a header inside the parameters, left to feed() to name
  Bytes stuffed = status(5, 0, {0xFF, 0xFF, 0xFD, 0x01});
  Bytes unstuffed = stuffed;
  unstuffed.erase(unstuffed.begin() + 12);   // the FD after FF FF FD at 9..11 (error byte at 8)
  ASSERT_EQ(0xFD, unstuffed[11]);
  unstuffed[5] = (uint8_t)(unstuffed[5] - 1);   // the length field without the stuffing byte
  uint16_t c = ref_crc(unstuffed, unstuffed.size() - 2);
  unstuffed[unstuffed.size() - 2] = (uint8_t)(c & 0xFF);
  unstuffed[unstuffed.size() - 1] = (uint8_t)(c >> 8);
  expect_refused(unstuffed, "FF FF FD without its stuffing byte");
  // one parameter more than the decoder holds: feed() names the overflow
  expect_refused(status(1, 0, Bytes(dxl::MAX_REPLY_DATA + 1, 0x11)), "more parameters than the buffer holds");
}

// A reply whose feedback holds FF FF FD (velocity -1, position xxFD: one Sync Read
// cycle in 256 while an actuator turns back) is taken whole, as feed() decodes it.
TEST(StatusFastPath, StuffedPacketTakenWholeAsFeedWould) {
  const std::vector<std::vector<uint8_t>> params = {
      {0xFF, 0xFF, 0xFF, 0xFF, 0xFD, 0x07, 0x00, 0x00},   // velocity -1, position 0x7FD
      {0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD, 0x00, 0x00},   // two patterns
      {0xFF, 0xFF, 0xFD, 0xFD, 0x01, 0x02, 0x03, 0x04},   // a real FD after the pattern
      {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0xFF, 0xFF},   // the pattern across the last byte and the CRC: none
  };
  for (size_t k = 0; k < params.size(); ++k) {
    Bytes b = status(2, 0, params[k]);
    Bytes two = b;
    Bytes next = goal_reply(3);
    two.insert(two.end(), next.begin(), next.end());
    dxl::StatusDecoder d, twin;
    ASSERT_EQ(b.size(), d.take_whole(two.data(), two.size())) << "case " << k;
    EXPECT_EQ(feed_all(twin, two, 0, b.size()), "P(" + packet_of(d) + ")") << "case " << k;
    EXPECT_EQ(state_of(twin), state_of(d)) << "case " << k;
    EXPECT_EQ(params[k], Bytes(d.packet().params, d.packet().params + d.packet().param_len)) << "case " << k;
  }
}

TEST(StatusFastPath, NothingTakenWhileAPacketIsHalfFed) {
  Bytes a = goal_reply(1), b = goal_reply(2);
  dxl::StatusDecoder d;
  feed_all(d, a, 0, 9);  // a's header and more
  ASSERT_TRUE(d.in_packet());
  EXPECT_EQ(0u, d.take_whole(b.data(), b.size()));  // b would be a new header inside a: feed() decides
}

TEST(StatusFastPath, RandomStreamsDecodeAsByteByByte) {
  std::mt19937 rng(12);
  int taken = 0;
  for (int round = 0; round < 400; ++round) {
    Bytes stream;
    for (int k = 0; k < 6; ++k) {
      Bytes p = rng() % 4 ? goal_reply((uint8_t)(1 + rng() % 4)) : status((uint8_t)(rng() % 256), 0, {0xFF, 0xFF, 0xFD});
      switch (rng() % 6) {
        case 0: p[rng() % p.size()] ^= (uint8_t)(1u << (rng() % 8)); break;  // a bit hit
        case 1: p.resize(rng() % p.size()); break;                            // cut short
        case 2: p.insert(p.begin(), (uint8_t)rng()); break;                  // noise before
        default: break;
      }
      stream.insert(stream.end(), p.begin(), p.end());
    }
    dxl::StatusDecoder fast, slow;
    // chunked at random, as port reads come
    size_t i = 0;
    std::string ev_fast, ev_slow;
    while (i < stream.size()) {
      size_t n = 1 + rng() % 96;
      if (n > stream.size() - i) n = stream.size() - i;
      ev_fast += take_or_feed(fast, stream, i, i + n, &taken);
      ev_slow += feed_all(slow, stream, i, i + n);
      i += n;
    }
    ASSERT_EQ(ev_slow, ev_fast) << "round " << round;
    ASSERT_EQ(state_of(slow), state_of(fast)) << "round " << round;
  }
  EXPECT_GT(taken, 200);  // the fast path did take most good packets
}

TEST(FastSyncFastPath, ExpectedReplyTakenWholeAsFeedWouldDecodeIt) {
  Bytes b = fast_reply(2000);
  dxl::FastReplyDecoder d, twin;
  d.arm(4, 4);
  twin.arm(4, 4);
  int taken = 0;
  EXPECT_EQ(feed_all(twin, b, 0, b.size()), take_or_feed(d, b, 0, b.size(), &taken));
  EXPECT_EQ(1, taken);
  EXPECT_EQ(state_of(twin), state_of(d));
  d.select(2);
  EXPECT_EQ(3, d.id());
  EXPECT_EQ(le32(2002), Bytes(d.data(), d.data() + 4));
}

TEST(FastSyncFastPath, CorruptSectionsOfAWholeReplyAreJudgedAsFeedWould) {
  Bytes good = fast_reply(1500);
  for (size_t sec = 0; sec < 4; ++sec) {
    Bytes bad = good;
    bad[8 + sec * 8 + 3] ^= 0x20;  // one actuator's data: feed() blames that section alone
    expect_fast_judged_as_feed(bad, "corrupt section");
    Bytes badcrc = good;
    badcrc[8 + sec * 8 + 6] ^= 0x01;  // a CRC field heard wrong by us alone: it and the next fail
    expect_fast_judged_as_feed(badcrc, "corrupt CRC field");
    Bytes wrongid = good;
    wrongid[8 + sec * 8 + 1] = 9;  // an ID byte changed on the wire fails its CRC
    expect_fast_judged_as_feed(wrongid, "wrong ID byte");
  }
  // every bit of the first CRC field flipped: a difference of FFFF, still a corrupt section
  Bytes flipped = good;
  flipped[8 + 6] ^= 0xFF;
  flipped[8 + 7] ^= 0xFF;
  expect_fast_judged_as_feed(flipped, "first CRC field inverted");
  // the later actuators heard the corrupt byte too: their CRCs cover it, only its own section fails
  std::vector<FastSection> s;
  for (uint8_t i = 0; i < 4; ++i) s.push_back(FastSection{0, (uint8_t)(i + 1), le32(1500 + i)});
  Bytes heard = fast_status(s, 4);
  heard[8 + 8 + 3] ^= 0x20;
  for (size_t sec = 2; sec < 4; ++sec) {   // each later CRC over what it heard, the corrupt byte included
    uint16_t c = dxl::crc16(0, heard.data(), 8 + sec * 8 + 6);
    heard[8 + sec * 8 + 6] = (uint8_t)(c & 0xFF);
    heard[8 + sec * 8 + 7] = (uint8_t)(c >> 8);
  }
  expect_fast_judged_as_feed(heard, "corrupt byte heard by the later actuators");
  dxl::FastReplyDecoder d;
  d.arm(4, 4);
  ASSERT_EQ(heard.size(), d.take_whole(heard.data(), heard.size()));
  const bool want[4] = {true, false, true, true};
  for (uint8_t i = 0; i < 4; ++i) {
    d.select(i);
    EXPECT_EQ(want[i], d.intact()) << "section " << (int)i;
  }
  EXPECT_EQ(1u, d.bad_sections());
}

// The sections whole so far are taken at once; feed() takes the rest as it
// comes, and the two together decode as feed() alone (a lost or late section
// no longer sends the whole reply byte by byte).
TEST(FastSyncFastPath, SectionsWholeSoFarAreTakenAndFeedTakesTheRest) {
  Bytes good = fast_reply(1500);
  Bytes hit = good;
  hit[8 + 8 + 3] ^= 0x20;  // and the same with section 1 corrupt
  std::vector<FastSection> three;   // three sections where four were declared: one lost
  for (uint8_t i = 0; i < 3; ++i) three.push_back(FastSection{0, (uint8_t)(i + 1), le32(7)});
  Bytes lost = fast_status(three, 4, 4);
  for (Bytes* b : {&good, &hit, &lost}) {
    for (size_t cut = 16; cut < b->size(); ++cut) {
      dxl::FastReplyDecoder d, twin;
      d.arm(4, 4);
      twin.arm(4, 4);
      const size_t took = d.take_whole(b->data(), cut);
      ASSERT_EQ(8 + (cut - 8) / 8 * 8, took) << "cut at " << cut;
      std::string ev;
      for (uint8_t s = 0; s < d.sections(); ++s) {
        d.select(s);
        ev += section_of(d);
      }
      EXPECT_TRUE(d.in_packet()) << "cut at " << cut;
      ev += feed_all(d, *b, took, b->size());
      EXPECT_EQ(feed_all(twin, *b, 0, b->size()), ev) << "cut at " << cut;
      EXPECT_EQ(state_of(twin), state_of(d)) << "cut at " << cut;
    }
  }
}

// After a corruption every later actuator heard (the difference back to zero),
// a later section whose difference equals what the first one would have
// carried is corrupt, not clean: what a clean section may show starts again
// from zero.
TEST(FastSyncFastPath, ADifferenceBackToZeroCarriesNothingFurther) {
  Bytes c = fast_reply(1500);           // section 0 corrupt as heard by us alone ...
  c[8 + 3] ^= 0x20;
  const uint16_t e0 = (uint16_t)(dxl::crc16(0, c.data(), 8 + 6) ^ (c[8 + 6] | (c[8 + 7] << 8)));
  ASSERT_NE(0, e0);
  // ... section 1 recomputed over what it heard (difference zero), section 2's CRC field off by
  // the difference section 0 would have carried over one section
  for (size_t sec = 1; sec < 4; ++sec) {
    uint16_t k = dxl::crc16(0, c.data(), 8 + sec * 8 + 6);
    if (sec == 2) k ^= dxl::crc16_zeros(e0, 8);
    c[8 + sec * 8 + 6] = (uint8_t)(k & 0xFF);
    c[8 + sec * 8 + 7] = (uint8_t)(k >> 8);
  }
  expect_fast_judged_as_feed(c, "a difference equal to a stale carry");
  dxl::FastReplyDecoder d;
  d.arm(4, 4);
  ASSERT_EQ(c.size(), d.take_whole(c.data(), c.size()));
  d.select(2);
  EXPECT_FALSE(d.intact());
}

// More sections than the whole path's mask holds: left to feed(), which
// judges each as it comes.
TEST(FastSyncFastPath, ThirtyThreeSectionsAreLeftToFeed) {
  std::vector<FastSection> s;
  for (uint8_t i = 0; i < 33; ++i) s.push_back(FastSection{0, (uint8_t)(i + 1), le32(100 + i)});
  Bytes b = fast_status(s, 4);
  b[8 + 32 * 8 + 3] ^= 0x01;   // the last section corrupt
  dxl::FastReplyDecoder d, twin;
  d.arm(4, 40);
  twin.arm(4, 40);
  EXPECT_EQ(0u, d.take_whole(b.data(), b.size()));
  std::string ev = feed_all(d, b, 0, b.size());
  EXPECT_EQ(feed_all(twin, b, 0, b.size()), ev);
  EXPECT_NE(std::string::npos, ev.find("S(1,0,1:")) << ev;   // the first one intact
  EXPECT_EQ(1u, d.bad_sections());
  // thirty-two are taken whole, each judged on its own
  s.pop_back();
  Bytes w = fast_status(s, 4);
  w[8 + 31 * 8 + 3] ^= 0x01;
  dxl::FastReplyDecoder e;
  e.arm(4, 40);
  ASSERT_EQ(w.size(), e.take_whole(w.data(), w.size()));
  e.select(0);
  EXPECT_TRUE(e.intact());
  e.select(31);
  EXPECT_FALSE(e.intact());
}

// select() describes the sections take_whole() took; once feed() has taken
// over the rest of the reply it changes nothing.
TEST(FastSyncFastPath, SelectAfterFeedTookOverChangesNothing) {
  Bytes b = fast_reply(1500);
  dxl::FastReplyDecoder d;
  d.arm(4, 4);
  ASSERT_EQ(8u + 16u, d.take_whole(b.data(), 8 + 16 + 3));   // two sections whole, the third begun
  std::string ev = feed_all(d, b, 24, b.size());
  ASSERT_FALSE(ev.empty());
  const std::string last = section_of(d);
  d.select(0);
  EXPECT_EQ(last, section_of(d));
  EXPECT_EQ(nullptr, d.whole_section(0));
}

TEST(FastSyncFastPath, RefusesWhatFeedMustJudge) {
  Bytes good = fast_reply(1500);
  expect_fast_refused(Bytes(good.begin(), good.begin() + 15), "the first section not whole yet");
  Bytes plain = status(1, 0, le32(5));
  expect_fast_refused(plain, "an ordinary status packet");
  Bytes lenbad = good;
  lenbad[5] = 40;  // not 1 + n x 8
  expect_fast_refused(lenbad, "length not a whole number of sections");
  Bytes noise = good;
  noise.insert(noise.begin(), 0xFF);
  expect_fast_refused(noise, "a stray FF before the header");
}

TEST(FastSyncFastPath, RandomStreamsDecodeAsByteByByte) {
  std::mt19937 rng(34);
  int taken = 0;
  for (int round = 0; round < 400; ++round) {
    Bytes stream;
    for (int k = 0; k < 4; ++k) {
      Bytes p = fast_reply((int32_t)(rng() % 4096));
      switch (rng() % 5) {
        case 0: p[rng() % p.size()] ^= (uint8_t)(1u << (rng() % 8)); break;
        case 1: p.resize(rng() % p.size()); break;
        case 2: p.insert(p.begin(), (uint8_t)rng()); break;
        default: break;
      }
      stream.insert(stream.end(), p.begin(), p.end());
    }
    dxl::FastReplyDecoder fast, slow;
    fast.arm(4, 4);
    slow.arm(4, 4);
    size_t i = 0;
    std::string ev_fast, ev_slow;
    while (i < stream.size()) {
      size_t n = 1 + rng() % 96;
      if (n > stream.size() - i) n = stream.size() - i;
      ev_fast += take_or_feed(fast, stream, i, i + n, &taken);
      ev_slow += feed_all(slow, stream, i, i + n);
      i += n;
    }
    ASSERT_EQ(ev_slow, ev_fast) << "round " << round;
    ASSERT_EQ(state_of(slow), state_of(fast)) << "round " << round;
  }
  EXPECT_GT(taken, 150);
}

// The typed Sync Write is built in place; it must be the packet the
// stuffing encoder builds, also when the values spell FF FF FD.
TEST(SyncWriteInPlace, SameBytesAsTheStuffingEncoder) {
  namespace x = dxl::xh430;
  const uint8_t ids[4] = {1, 2, 3, 4};
  const int32_t cases[][4] = {
      {1024, 2048, 3072, 4095},
      {0x00FDFFFF, 7, 0x7FFFFFFF, 0},        // FF FF FD inside one value
      {0x7FFFFFFF, 0x7FFFFFFD, 0x7FFFFFFF, 1},  // ... and FF FF across an ID into FD
      {0x0000FDFF, 0x00FFFFFD, 0, 0x01FFFFFF},
      {(int32_t)0xFDFFFF00u, 0x00FDFF00, 0xFDFF, (int32_t)0xFFFFFDFFu},  // high three bytes; near misses
      {0xFD, 0xFFFD, 0xFFFFFD, (int32_t)0xFFFFFFFDu},
  };
  for (size_t c = 0; c < sizeof cases / sizeof cases[0]; ++c) {
    for (uint8_t n = 1; n <= 4; ++n) {
      FakePort port(1000000);
      dxl::Master m(port);
      ASSERT_TRUE(m.start_sync_write(x::GOAL_VELOCITY, ids, cases[c], n)) << c;
      uint8_t data[16];
      for (uint8_t i = 0; i < n; ++i) dxl::put_value(x::GOAL_VELOCITY, cases[c][i], data + 4 * i);
      uint8_t want[64];
      size_t len = dxl::encode_sync_write(want, sizeof want, x::GOAL_VELOCITY.address, 4, ids, data, n);
      ASSERT_GT(len, 0u);
      EXPECT_EQ(Bytes(want, want + len), port.sent) << "case " << c << " n " << (int)n;
    }
  }
}

// The periodic read's request is kept between cycles: asked again with the
// same or other arguments, the bytes on the wire are what the encoders give.
TEST(ReadRequestKept, SameBytesAsEncodingEveryTime) {
  FakePort port(1000000);
  dxl::Master m(port);
  const uint8_t a[4] = {1, 2, 3, 4}, b[4] = {1, 2, 4, 3}, dup[2] = {5, 5};
  struct Ask {
    bool fast;
    uint16_t addr, len;
    const uint8_t* ids;
    uint8_t n;
  } asks[] = {{true, 126, 10, a, 4}, {true, 126, 10, a, 4}, {false, 126, 10, a, 4}, {false, 126, 10, a, 4},
              {true, 126, 10, b, 4}, {true, 132, 4, b, 4}, {true, 132, 4, b, 3}, {false, 132, 4, b, 3},
              {true, 126, 10, a, 4}};
  for (size_t k = 0; k < sizeof asks / sizeof asks[0]; ++k) {
    const Ask& q = asks[k];
    port.sent.clear();
    m.abort();
    ASSERT_TRUE(q.fast ? m.start_fast_sync_read(q.addr, q.len, q.ids, q.n) : m.start_sync_read(q.addr, q.len, q.ids, q.n))
        << k;
    uint8_t want[64];
    size_t len = q.fast ? dxl::encode_fast_sync_read(want, sizeof want, q.addr, q.len, q.ids, q.n)
                        : dxl::encode_sync_read(want, sizeof want, q.addr, q.len, q.ids, q.n);
    EXPECT_EQ(Bytes(want, want + len), port.sent) << "ask " << k;
    EXPECT_EQ(q.n, m.reply_count());
  }
  m.abort();
  // a bad list is still refused after a good one was kept
  EXPECT_FALSE(m.start_fast_sync_read(126, 10, dup, 2));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  EXPECT_FALSE(m.start_sync_read(126, 10, nullptr, 4));
}

// The typed Sync Write keeps its checked ID list and its header's CRC
// between cycles: one master asked again and again, with the same or other
// lists, entries and values (FF FF FD among them), sends what the encoder
// builds every time, and still refuses a bad list after a good one.
TEST(SyncWriteKept, SameBytesAsEncodingEveryTime) {
  namespace x = dxl::xh430;
  FakePort port(1000000);
  dxl::Master m(port);
  const uint8_t a[4] = {1, 2, 3, 4}, b[4] = {1, 2, 4, 3}, c3[3] = {7, 8, 9};
  const int32_t plain[4] = {1024, 2048, 3072, 4095}, spelled[4] = {0x00FDFFFF, 7, 0x7FFFFFFF, 0};
  struct Ask {
    const dxl::Entry* e;
    const uint8_t* ids;
    uint8_t n;
    const int32_t* v;
  } asks[] = {{&x::GOAL_POSITION, a, 4, plain}, {&x::GOAL_POSITION, a, 4, plain},  {&x::GOAL_POSITION, b, 4, plain},
              {&x::GOAL_VELOCITY, b, 4, spelled}, {&x::GOAL_VELOCITY, b, 4, plain}, {&x::GOAL_POSITION, b, 3, plain},
              {&x::GOAL_POSITION, c3, 3, plain},  {&x::GOAL_PWM, c3, 3, plain},     {&x::GOAL_POSITION, a, 4, plain}};
  for (size_t k = 0; k < sizeof asks / sizeof asks[0]; ++k) {
    const Ask& q = asks[k];
    port.sent.clear();
    m.abort();
    int32_t v[4];
    for (uint8_t i = 0; i < q.n; ++i) v[i] = q.e->size == 4 ? q.v[i] : q.v[i] % 800;
    ASSERT_TRUE(m.start_sync_write(*q.e, q.ids, v, q.n)) << k << " error " << (int)m.last_error();
    uint8_t data[16];
    for (uint8_t i = 0; i < q.n; ++i) dxl::put_value(*q.e, v[i], data + q.e->size * i);
    uint8_t want[64];
    size_t len = dxl::encode_sync_write(want, sizeof want, q.e->address, q.e->size, q.ids, data, q.n);
    ASSERT_GT(len, 0u);
    EXPECT_EQ(Bytes(want, want + len), port.sent) << "ask " << k;
  }
  m.abort();
  const uint8_t dup[4] = {1, 2, 2, 4}, bad[4] = {1, 2, 3, 254};
  EXPECT_FALSE(m.start_sync_write(x::GOAL_POSITION, dup, plain, 4));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  EXPECT_FALSE(m.start_sync_write(x::GOAL_POSITION, bad, plain, 4));
  EXPECT_EQ(dxl::ERR_BAD_ID, m.last_error());
  EXPECT_FALSE(m.start_sync_write(x::GOAL_POSITION, nullptr, plain, 4));
}

// The kept request goes out from where it is kept: a port that takes it a
// few bytes at a time still gets every byte, in order.
TEST(ReadRequestKept, SentInPiecesFromWhereItIsKept) {
  FakePort port(1000000);
  dxl::Master m(port);
  const uint8_t ids[4] = {1, 2, 3, 4};
  ASSERT_TRUE(m.start_fast_sync_read(126, 10, ids, 4));
  m.abort();
  uint8_t want[64];
  const size_t len = dxl::encode_fast_sync_read(want, sizeof want, 126, 10, ids, 4);
  for (int round = 0; round < 2; ++round) {
    port.sent.clear();
    port.tx_room = 3;
    ASSERT_TRUE(m.start_fast_sync_read(126, 10, ids, 4));  // the kept bytes
    for (int k = 0; k < 20 && port.sent.size() < len; ++k) {
      port.tx_room = 3;
      port.now += 10;
      m.poll();
    }
    EXPECT_EQ(Bytes(want, want + len), port.sent) << "round " << round;
    m.abort();
  }
  port.tx_room = SIZE_MAX;
}
