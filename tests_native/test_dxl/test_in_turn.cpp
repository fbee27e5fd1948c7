// The Sync Read replies taken in turn straight from the port's chunk
// (Master::take_in_turn): the known header and its kept CRC, the body's CRC
// and FF FF FD test in one pass (crc16_body), no decoder copy. It must
// judge every reply exactly as the byte-by-byte decoder does; checked piece
// by piece against naive references, then whole streams delivered at once
// against the same streams delivered a byte at a time.
#include <gtest/gtest.h>

#include <random>

#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "dxl_crc.h"
#include "dxl_master.h"
#include "dxl_status.h"
#include "dxl_test_util.h"

using namespace dxltest;
namespace x = dxl::xh430;

namespace {

bool naive_ff_ff_fd(const uint8_t* p, size_t n) {
  for (size_t i = 2; i < n; ++i)
    if (p[i - 2] == 0xFF && p[i - 1] == 0xFF && p[i] == 0xFD) return true;
  return false;
}

// A byte that is often FF or FD, so the patterns and their near misses come up.
uint8_t biased(std::mt19937& rng) {
  switch (rng() % 4) {
    case 0: return 0xFF;
    case 1: return 0xFD;
    default: return (uint8_t)rng();
  }
}

std::string hex_of(const Bytes& b) {
  std::string s;
  char t[4];
  for (uint8_t c : b) {
    snprintf(t, sizeof t, "%02X ", c);
    s += t;
  }
  return s;
}

// A status packet's body in place: length-high and instruction bytes before it.
struct Body {
  uint8_t buf[40];
  uint8_t* body() { return buf + 2; }
  explicit Body(const Bytes& b) {
    buf[0] = 0x00;
    buf[1] = 0x55;
    for (size_t i = 0; i < b.size(); ++i) buf[2 + i] = b[i];
  }
};

TEST(Crc16Body, IsTheCrcWhenNoFfFfFdAndFalseWhenThereIsOne) {
  std::mt19937 rng(7);
  int found = 0;
  for (int round = 0; round < 20000; ++round) {
    const size_t len = 1 + rng() % 24;
    Bytes b(len);
    for (size_t i = 0; i < len; ++i) b[i] = biased(rng);
    Body in(b);
    const uint16_t start = (uint16_t)rng();
    uint16_t crc = start;
    const bool clean = dxl::crc16_body(&crc, in.body(), len);
    ASSERT_EQ(!naive_ff_ff_fd(b.data(), len), clean) << "round " << round << " len " << len;
    if (clean) {
      ASSERT_EQ(dxl::crc16(start, b.data(), len), crc) << "round " << round;
    }
    found += clean ? 0 : 1;
  }
  EXPECT_GT(found, 1000);  // both outcomes well exercised
}

TEST(Crc16Body, FindsThePatternAtEveryPlaceInEveryLength) {
  for (size_t len = 3; len <= 20; ++len)
    for (size_t at = 2; at < len; ++at) {
      Bytes b(len, 0x12);
      b[at - 2] = 0xFF;
      b[at - 1] = 0xFF;
      b[at] = 0xFD;
      Body in(b);
      uint16_t crc = 0;
      EXPECT_FALSE(dxl::crc16_body(&crc, in.body(), len)) << len << " " << at;
      b[at] = 0xFE;  // a near miss is clean
      Body miss(b);
      EXPECT_TRUE(dxl::crc16_body(&crc, miss.body(), len)) << len << " " << at;
    }
}

Bytes feedback(int32_t a, int32_t b, int16_t c) {
  Bytes d = {(uint8_t)c, (uint8_t)((uint16_t)c >> 8)};
  Bytes v = le32(a), p = le32(b);
  d.insert(d.end(), v.begin(), v.end());
  d.insert(d.end(), p.begin(), p.end());
  return d;
}

// A status packet with exactly this (unstuffed) body and a good CRC: what a
// servo that does not stuff would send.
Bytes raw_status(uint8_t id, const Bytes& body) {
  Bytes p = {0xFF, 0xFF, 0xFD, 0x00, id, (uint8_t)(body.size() + 3), 0x00, 0x55};
  p.insert(p.end(), body.begin(), body.end());
  const uint16_t c = ref_crc(p, p.size());
  p.push_back((uint8_t)c);
  p.push_back((uint8_t)(c >> 8));
  return p;
}

TEST(ExpectedStatus, TakesThatPacketAndNothingElse) {
  dxl::ExpectedStatus e;
  dxl::set_expected_status(&e, 3, 10);
  const Bytes good = status(3, 0, feedback(-3, 2048, 5));  // FD FF FF FF: FD and FF bytes, no pattern
  ASSERT_EQ(21u, good.size());
  Bytes buf = good;
  buf.push_back(0xAA);  // whatever follows is not read into
  EXPECT_EQ(21u, dxl::whole_expected_status(buf.data(), buf.size(), e));
  EXPECT_EQ(0u, dxl::whole_expected_status(good.data(), 20, e)) << "cut short";
  EXPECT_EQ(21u, dxl::whole_expected_status(status(3, 0x80, feedback(1, 2, 3)).data(), 21, e)) << "alert bit";
  EXPECT_EQ(0u, dxl::whole_expected_status(status(4, 0, feedback(1, 2, 3)).data(), 21, e)) << "another ID";
  const Bytes longer = status(3, 0, Bytes(11, 1));
  EXPECT_EQ(0u, dxl::whole_expected_status(longer.data(), longer.size(), e)) << "another length";
  Bytes bad = good;
  bad[12] ^= 0x04;
  EXPECT_EQ(0u, dxl::whole_expected_status(bad.data(), bad.size(), e)) << "a bit hit";
  // current FFFF then velocity ...FD: FF FF FD across two fields; the servo stuffs it
  const Bytes stuffed = status(3, 0, feedback(0x12345FD, 0, -1));
  EXPECT_EQ(22u, stuffed.size());
  EXPECT_EQ(0u, dxl::whole_expected_status(stuffed.data(), stuffed.size(), e)) << "stuffed";
  // the same pattern unstuffed, with the length asked for: not the reply asked for
  Bytes body = {0x00};
  const Bytes f = feedback(0x12345FD, 0, -1);
  body.insert(body.end(), f.begin(), f.end());
  const Bytes raw = raw_status(3, body);
  EXPECT_EQ(21u, raw.size());
  EXPECT_EQ(0u, dxl::whole_expected_status(raw.data(), raw.size(), e)) << "unstuffed FF FF FD";
  dxl::ExpectedStatus none;
  dxl::set_expected_status(&none, 3, 0);
  const Bytes empty = status(3, 0, Bytes());
  EXPECT_EQ(11u, dxl::whole_expected_status(empty.data(), empty.size(), none)) << "no parameters";
}

// The stuffed form of the expected packet: taken whole and unstuffed as the
// decoder does it, and nothing else (a plain one, a stuffing byte missing or
// wrong, a bit hit, another ID, more or fewer parameters than asked).
TEST(ExpectedStatus, TakesItsStuffedFormUnstuffed) {
  dxl::ExpectedStatus e;
  dxl::set_expected_status(&e, 3, 10);
  uint8_t out[1 + dxl::MAX_REPLY_DATA];
  const Bytes f = feedback(0x12345FD, 0, -1);  // current FF FF, velocity FD ...: stuffed once
  Bytes body = {0x00};
  body.insert(body.end(), f.begin(), f.end());
  const Bytes stuffed = status(3, 0, f);
  ASSERT_EQ(22u, stuffed.size());
  Bytes buf = stuffed;
  buf.push_back(0xFD);  // whatever follows is not read into
  ASSERT_EQ(22u, dxl::whole_expected_stuffed(buf.data(), buf.size(), e, out));
  EXPECT_EQ(body, Bytes(out, out + 11));
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(stuffed.data(), 21, e, out)) << "cut short";
  const Bytes plain = status(3, 0, feedback(-3, 2048, 5));
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(plain.data(), plain.size(), e, out)) << "not stuffed";
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(status(4, 0, f).data(), 22, e, out)) << "another ID";
  dxl::ExpectedStatus none;   // a reply without parameters: nothing to stuff
  dxl::set_expected_status(&none, 3, 0);
  const Bytes empty = status(3, 0, Bytes());
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(empty.data(), empty.size(), none, out)) << "no parameters";
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(stuffed.data(), 11, e, out)) << "less than a packet";
  // fewer bytes than a header: nothing past them is read. They end where readable
  // memory ends (a page with no access after them), so a read past them faults in
  // every build, not only under ASan.
  {
    const size_t page = (size_t)sysconf(_SC_PAGESIZE);
    uint8_t* two = static_cast<uint8_t*>(mmap(nullptr, 2 * page, PROT_READ | PROT_WRITE,
                                              MAP_PRIVATE | MAP_ANONYMOUS, -1, 0));
    ASSERT_NE(MAP_FAILED, (void*)two);
    ASSERT_EQ(0, mprotect(two + page, page, PROT_NONE));
    for (size_t n = 0; n < 8; ++n) {
      uint8_t* at = two + page - n;
      memcpy(at, stuffed.data(), n);
      EXPECT_EQ(0u, dxl::whole_expected_stuffed(at, n, e, out)) << n << " bytes";
    }
    munmap(two, 2 * page);
  }
  for (uint8_t inst : {0x54, 0x56, 0x82}) {   // not a status packet, its CRC made good
    Bytes other = stuffed;
    other[7] = inst;
    const uint16_t oc = ref_crc(other, other.size() - 2);
    other[20] = (uint8_t)oc;
    other[21] = (uint8_t)(oc >> 8);
    EXPECT_EQ(0u, dxl::whole_expected_stuffed(other.data(), other.size(), e, out)) << "instruction " << (int)inst;
  }
  const Bytes shorter = status(3, 0, Bytes(f.begin(), f.end() - 1));
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(shorter.data(), shorter.size(), e, out)) << "9 parameters";
  for (size_t i = 4; i < stuffed.size(); ++i) {
    Bytes hit = stuffed;
    hit[i] ^= 0x01;
    EXPECT_EQ(0u, dxl::whole_expected_stuffed(hit.data(), hit.size(), e, out)) << "bit hit at " << i;
  }
  // FF FF FD 00 and nothing near it, its CRC made good (the header is compared whole)
  for (size_t i = 0; i < 4; ++i) {
    for (int d : {-1, 1}) {
      Bytes head = stuffed;
      head[i] = (uint8_t)(head[i] + d);
      const uint16_t hc = ref_crc(head, head.size() - 2);
      head[20] = (uint8_t)hc;
      head[21] = (uint8_t)(hc >> 8);
      EXPECT_EQ(0u, dxl::whole_expected_stuffed(head.data(), head.size(), e, out)) << "header byte " << i << " " << d;
    }
  }
  // a length field longer than the stuffing its parameters can hold, the bytes there
  Bytes longer = stuffed;
  longer.insert(longer.end() - 2, {0x01, 0x02, 0x03, 0x04});
  longer[5] = (uint8_t)(longer.size() - 7);
  const uint16_t lc = ref_crc(longer, longer.size() - 2);
  longer[longer.size() - 2] = (uint8_t)lc;
  longer[longer.size() - 1] = (uint8_t)(lc >> 8);
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(longer.data(), longer.size(), e, out)) << "four bytes too many";
  // the stuffing byte (after FF FF FD at 9..11) replaced: bad stuffing, CRC made good
  Bytes wrong = stuffed;
  ASSERT_EQ(0xFD, wrong[12]);
  wrong[12] = 0xFC;
  const uint16_t c = ref_crc(wrong, wrong.size() - 2);
  wrong[20] = (uint8_t)c;
  wrong[21] = (uint8_t)(c >> 8);
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(wrong.data(), wrong.size(), e, out)) << "bad stuffing";
  // FF FF FD as the last three bytes without a stuffing byte: the length one short
  Bytes tail = {0x00, 1, 2, 3, 4, 5, 6, 7, 0xFF, 0xFF, 0xFD};
  Bytes t = raw_status(3, tail);
  t[5] = (uint8_t)(t[5] + 1);  // claims a stuffing byte, holds a CRC byte in its place
  const uint16_t tc = ref_crc(t, t.size() - 1);
  t[t.size() - 1] = (uint8_t)tc;
  t.push_back((uint8_t)(tc >> 8));
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(t.data(), t.size(), e, out)) << "pattern at the end";
}

// Random bodies rich in FF and FD, stuffed, sometimes hit: the stuffed form
// is taken exactly when the decoder, fed byte by byte, finds that packet
// stuffed and whole, with the same error byte and parameters.
// The parameters it unstuffs fill out[0 .. 1 + params): a reply as long as a
// reply buffer holds is taken, and an expectation beyond that is refused
// whatever the bytes (out would overflow).
TEST(ExpectedStatus, StuffedFormTakesNoMoreThanAReplyBufferHolds) {
  Bytes params(dxl::MAX_REPLY_DATA, 0x11);
  params[0] = 0xFF;   // FF FF FD at the start: stuffed once
  params[1] = 0xFF;
  params[2] = 0xFD;
  const Bytes full = status(3, 0, params);
  uint8_t out[1 + dxl::MAX_REPLY_DATA + 8];
  dxl::ExpectedStatus e;
  dxl::set_expected_status(&e, 3, dxl::MAX_REPLY_DATA);
  EXPECT_EQ(full.size(), dxl::whole_expected_stuffed(full.data(), full.size(), e, out)) << "as long as a buffer holds";
  EXPECT_EQ(params, Bytes(out + 1, out + 1 + dxl::MAX_REPLY_DATA));
  params.push_back(0x22);
  const Bytes longer = status(3, 0, params);
  dxl::ExpectedStatus over = e;   // what set_expected_status() never makes: one parameter more
  over.params = (uint16_t)(dxl::MAX_REPLY_DATA + 1);
  over.head_hi = e.head_hi + (1u << 8);   // its length field one more too
  EXPECT_EQ(0u, dxl::whole_expected_stuffed(longer.data(), longer.size(), over, out)) << "one more than a buffer holds";
}

TEST(ExpectedStatus, StuffedFormAgreesWithTheDecoder) {
  std::mt19937 rng(31);
  int taken = 0;
  for (int round = 0; round < 20000; ++round) {
    const uint16_t params = (uint16_t)(1 + rng() % 14);
    dxl::ExpectedStatus e;
    dxl::set_expected_status(&e, 2, params);
    Bytes data(params + (rng() % 5 == 0 ? rng() % 3 : 0) - (rng() % 7 == 0 ? 1 : 0));
    for (size_t i = 0; i < data.size(); ++i) data[i] = biased(rng);
    Bytes p = status((uint8_t)(rng() % 9 == 0 ? 5 : 2), (uint8_t)(rng() % 4 == 0 ? 0x80 : 0), data);
    if (rng() % 4 == 0) p[rng() % p.size()] ^= (uint8_t)(1u << (rng() % 8));
    uint8_t out[1 + dxl::MAX_REPLY_DATA];
    const size_t k = dxl::whole_expected_stuffed(p.data(), p.size(), e, out);
    dxl::StatusDecoder d;
    bool got = false;
    for (size_t i = 0; i < p.size() && !got; ++i) got = d.feed(p[i]) == dxl::StatusDecoder::PACKET;
    const bool stuffed = p.size() > dxl::STATUS_OVERHEAD + params;
    const bool want = got && d.packet().id == 2 && d.packet().param_len == params && stuffed;
    ASSERT_EQ(want ? p.size() : 0u, k) << "round " << round << " " << hex_of(p);
    if (k) {
      ASSERT_EQ(d.packet().error, out[0]) << "round " << round;
      ASSERT_EQ(Bytes(d.packet().params, d.packet().params + params), Bytes(out + 1, out + 1 + params)) << round;
      ++taken;
    }
  }
  EXPECT_GT(taken, 500);  // the stuffed form came up often (848 of 20 000)
}

// One actuator's turn in a random Sync Read exchange.
Bytes random_reply(std::mt19937& rng, uint8_t id) {
  Bytes data(10);
  for (size_t i = 0; i < data.size(); ++i) data[i] = biased(rng);
  switch (rng() % 12) {
    case 0: return Bytes();                                            // silent
    case 1: return status(id, (uint8_t)(1 + rng() % 7), data);          // a result error
    case 2: return status(id, 0, Bytes(9 + 2 * (rng() % 2), 0x20));     // 9 or 11 bytes
    case 3: {                                                           // a bit hit
      Bytes p = status(id, 0, data);
      p[rng() % p.size()] ^= (uint8_t)(1u << (rng() % 8));
      return p;
    }
    case 4: return status((uint8_t)(5 + rng() % 3), 0, data);          // an ID not asked
    case 5: {                                                           // noise before
      Bytes p = status(id, 0, data);
      p.insert(p.begin(), biased(rng));
      return p;
    }
    case 6: {                                                           // unstuffed, length asked
      Bytes body = {0x00};
      body.insert(body.end(), data.begin(), data.end());
      body[1 + rng() % 8] = 0xFF;
      return raw_status(id, body);
    }
    default: return status(id, (uint8_t)(rng() % 3 ? 0 : 0x80), data);  // FF FF FD in data gets stuffed
  }
}

// The master's judgement of one Sync Read of IDs 1..4 (10 bytes each) whose
// replies are `stream`, delivered at t=200 all at once or a byte per
// microsecond, then time enough for every slot to settle; read out of the
// port, or shown in place (in_place).
std::string judged(const Bytes& stream, bool bytewise, bool in_place = false) {
  FakePort port(1000000);
  port.in_place = in_place;
  dxl::Master m(port);
  m.set_return_delay_us(0);
  m.set_timeout_margin_us(0);
  if (!m.start_sync_read(126, 10, IDS4, 4)) return "refused";
  if (bytewise) {
    for (size_t i = 0; i < stream.size(); ++i) port.arrive(200 + (uint32_t)i, Bytes(1, stream[i]));
    for (size_t i = 0; i < stream.size(); ++i) {
      port.now = 200 + (uint32_t)i;
      m.poll();
    }
  } else {
    port.arrive(200, stream);
    port.now = 200;
    m.poll();
  }
  port.now = 200 + 100000;
  m.poll();
  std::string s = m.busy() ? "busy;" : "";
  for (uint8_t i = 0; i < m.reply_count(); ++i) {
    const dxl::Reply& r = m.reply(i);
    s += std::to_string(r.id) + ":" + dxl::reply_status_name(r.status) + " e" + std::to_string(r.error) + " [";
    if (r.status == dxl::REPLY_OK || r.status == dxl::REPLY_SERVO_ERROR || r.status == dxl::REPLY_MALFORMED)
      for (uint16_t k = 0; k < r.len; ++k) s += std::to_string(r.data[k]) + ",";
    s += "] ";
  }
  const dxl::MasterStats& st = m.stats();
  s += "ok" + std::to_string(st.replies_ok) + " to" + std::to_string(st.timeouts) + " crc" +
       std::to_string(st.crc_errors) + " mal" + std::to_string(st.malformed) + " srv" +
       std::to_string(st.servo_errors);
  // (strays not compared: bytes after the reply that ends the transaction are
  // decoded when they came in its chunk, and left unread when they come later)
  return s;
}


TEST(SyncReadInTurn, RepliesAtOnceAreJudgedAsByteByByte) {
  std::mt19937 rng(21);
  int all_ok = 0;
  for (int round = 0; round < 1500; ++round) {
    Bytes stream;
    uint8_t order[4] = {1, 2, 3, 4};
    if (rng() % 8 == 0) std::swap(order[rng() % 4], order[rng() % 4]);  // one answers out of turn
    for (int k = 0; k < 4; ++k) {
      const Bytes p = random_reply(rng, order[k]);
      stream.insert(stream.end(), p.begin(), p.end());
    }
    const std::string whole = judged(stream, false);
    ASSERT_EQ(judged(stream, true), whole) << "round " << round << "\n" << hex_of(stream);
    ASSERT_EQ(judged(stream, false, true), whole) << "in place, round " << round << "\n" << hex_of(stream);
    ASSERT_EQ(judged(stream, true, true), whole) << "in place, bytewise, round " << round << "\n" << hex_of(stream);
    if (whole.find("ok4 ") != std::string::npos) ++all_ok;
  }
  EXPECT_GT(all_ok, 50);  // the usual case, all four in turn, came up often
}

TEST(SyncReadInTurn, FeedbackWithFdAndFfBytesIsTakenAsSent) {
  FakePort port(1000000);
  dxl::Master m(port);
  ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 4));
  Bytes stream;
  for (uint8_t id = 1; id <= 4; ++id) {
    const Bytes p = status(id, 0, feedback(-3, -259 * id, (int16_t)-id));  // FD FF FF FF, ...
    stream.insert(stream.end(), p.begin(), p.end());
  }
  port.arrive(0, stream);
  port.now = 300;
  EXPECT_TRUE(m.poll());
  ASSERT_TRUE(m.all_ok());
  for (uint8_t i = 0; i < 4; ++i) {
    EXPECT_EQ(-3, m.reply(i).value_in_block(x::PRESENT_VELOCITY, 126));
    EXPECT_EQ(-259 * (i + 1), m.reply(i).value_in_block(x::PRESENT_POSITION, 126));
    EXPECT_EQ(-(i + 1), m.reply(i).value_in_block(x::PRESENT_CURRENT, 126));
  }
}

// The port's own buffer, shown in place: the replies are taken from it and
// consumed, noise longer than a chunk before them included (it takes rounds).
TEST(PortInPlace, SyncReadRepliesAreTakenFromThePortsBuffer) {
  FakePort port(1000000);
  port.in_place = true;
  dxl::Master m(port);
  ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 4));
  Bytes stream(130, 0x5A);  // noise: more than DXL_RX_CHUNK bytes
  for (uint8_t id = 1; id <= 4; ++id) {
    const Bytes p = status(id, 0, feedback(id, 1000 * id, 0));
    stream.insert(stream.end(), p.begin(), p.end());
  }
  port.arrive(0, stream);
  port.now = 300;
  EXPECT_TRUE(m.poll());
  ASSERT_TRUE(m.all_ok());
  for (uint8_t i = 0; i < 4; ++i) EXPECT_EQ(1000 * (i + 1), m.reply(i).value_in_block(x::PRESENT_POSITION, 126));
  EXPECT_TRUE(port.shown.empty());
  EXPECT_GE(port.peeks, 3);  // 214 bytes in rounds of at most DXL_RX_CHUNK
  EXPECT_EQ(stream.size(), m.stats().bytes_received);
}

TEST(PortInPlace, FastSyncReadIsTakenFromThePortsBuffer) {
  for (int in_place = 0; in_place < 2; ++in_place) {
    FakePort port(1000000);
    port.in_place = in_place != 0;
    dxl::Master m(port);
    ASSERT_TRUE(m.start_fast_sync_read(126, 10, IDS4, 4));
    std::vector<FastSection> secs;
    for (uint8_t id = 1; id <= 4; ++id) secs.push_back(FastSection{0, id, feedback(-3, 500 * id, -2)});
    Bytes stream = fast_status(secs, 10);
    stream.insert(stream.begin(), 3, 0x00);  // noise first
    port.arrive(0, stream);
    port.now = 300;
    EXPECT_TRUE(m.poll()) << in_place;
    ASSERT_TRUE(m.all_ok()) << in_place;
    for (uint8_t i = 0; i < 4; ++i) {
      EXPECT_EQ(500 * (i + 1), m.reply(i).value_in_block(x::PRESENT_POSITION, 126)) << in_place;
      EXPECT_EQ(-3, m.reply(i).value_in_block(x::PRESENT_VELOCITY, 126)) << in_place;
    }
    EXPECT_TRUE(port.shown.empty());
  }
}

// A transaction's start drops what was shown and not taken (a late reply of the last one).
TEST(PortInPlace, StaleBytesShownBeforeAStartAreDropped) {
  FakePort port(1000000);
  port.in_place = true;
  dxl::Master m(port);
  ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 1));
  port.now = 100000;
  EXPECT_TRUE(m.poll());  // timed out
  port.arrive(100000, status(1, 0, feedback(1, 111, 0)));  // its reply, late
  size_t n = 0;
  port.peek(&n);
  EXPECT_EQ(21u, n);
  ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 1));
  EXPECT_TRUE(port.shown.empty());
  port.arrive(100000, status(1, 0, feedback(1, 222, 0)));
  port.now = 100400;
  EXPECT_TRUE(m.poll());
  ASSERT_TRUE(m.all_ok());
  EXPECT_EQ(222, m.reply(0).value_in_block(x::PRESENT_POSITION, 126));
}

}  // namespace

namespace {

// Issue 25 §1: the in-turn path is what the control cycle's budget rests on
// (with it off the worst cycle rose from 7 856 to 9 625 of 8 400 cycles):
// four whole replies in one chunk, read out or shown in place, are taken
// without the decoder ever seeing a packet of them, noise before them too.
TEST(SyncReadInTurn, WholeRepliesInTurnBypassTheDecoder) {
  for (int in_place = 0; in_place < 2; ++in_place) {
    FakePort port(1000000);
    port.in_place = in_place != 0;
    dxl::Master m(port);
    ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 4));
    Bytes stream;
    for (uint8_t id = 1; id <= 4; ++id) {
      const Bytes p = status(id, 0, feedback(id, 100 * id, 0));
      stream.insert(stream.end(), p.begin(), p.end());
    }
    port.arrive(0, stream);
    port.now = 300;
    EXPECT_TRUE(m.poll()) << in_place;
    ASSERT_TRUE(m.all_ok()) << in_place;
    EXPECT_EQ(0u, m.decoder().packets()) << in_place;
    EXPECT_EQ(0u, m.decoder().garbage_bytes()) << in_place;
    // the same replies behind a byte of noise: the noise is the decoder's, the replies are not
    ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 4));
    Bytes noisy(1, 0x00);
    noisy.insert(noisy.end(), stream.begin(), stream.end());
    port.arrive(300, noisy);
    port.now = 600;
    EXPECT_TRUE(m.poll()) << in_place;
    ASSERT_TRUE(m.all_ok()) << in_place;
    EXPECT_EQ(1u, m.decoder().garbage_bytes()) << in_place;
    EXPECT_EQ(0u, m.decoder().packets()) << in_place;
  }
}

// Issue 23 §3: feedback that spells FF FF FD comes stuffed (a negative
// velocity's FF FF before a position byte FD). Through the decoder such a
// reply cost the Sync Read cycle about 1 200 cycles, over the budget; in turn
// it is unstuffed in one pass, and read the same.
TEST(SyncReadInTurn, StuffedRepliesInTurnBypassTheDecoder) {
  for (int in_place = 0; in_place < 2; ++in_place) {
    FakePort port(1000000);
    port.in_place = in_place != 0;
    dxl::Master m(port);
    ASSERT_TRUE(m.start_sync_read(126, 10, IDS4, 4));
    Bytes stream;
    for (uint8_t id = 1; id <= 4; ++id) {
      const int32_t position = id % 2 ? 0x7FD : 0x800 + id;  // 1 and 3 stuffed
      const Bytes p = status(id, 0, feedback(-256, position, 7));
      stream.insert(stream.end(), p.begin(), p.end());
    }
    ASSERT_EQ(4u * 21 + 2, stream.size());
    port.arrive(0, stream);
    port.now = 300;
    EXPECT_TRUE(m.poll()) << in_place;
    ASSERT_TRUE(m.all_ok()) << in_place;
    EXPECT_EQ(0u, m.decoder().packets()) << in_place;
    for (uint8_t i = 0; i < 4; ++i) {
      EXPECT_EQ((i + 1) % 2 ? 0x7FD : 0x801 + i, m.reply(i).value_in_block(x::PRESENT_POSITION, 126)) << (int)i;
      EXPECT_EQ(-256, m.reply(i).value_in_block(x::PRESENT_VELOCITY, 126)) << (int)i;
    }
  }
}

}  // namespace
