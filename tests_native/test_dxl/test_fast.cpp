// Fast Sync Read (0x8A): the encoder against the e-manual's example, the
// combined-reply decoder (per-section CRC check), and the master's
// per-actuator results when a section is lost, corrupt or cut short.
#include <gtest/gtest.h>

#include "dxl_fast.h"
#include "dxl_master.h"
#include "dxl_packet.h"
#include "dxl_test_util.h"

using namespace dxltest;
namespace x = dxl::xh430;

namespace {

typedef MasterFixture FastTest;

std::vector<FastSection> four(int32_t base) {
  std::vector<FastSection> s;
  for (uint8_t i = 0; i < 4; ++i) s.push_back(FastSection{0, (uint8_t)(i + 1), le32(base + i)});
  return s;
}

// Feed a whole packet to a decoder; the sections it reported, as (id, intact).
std::vector<std::pair<int, bool> > decode(dxl::FastReplyDecoder& d, const Bytes& b) {
  std::vector<std::pair<int, bool> > out;
  for (size_t i = 0; i < b.size(); ++i)
    if (d.feed(b[i]) == dxl::FastReplyDecoder::SECTION) out.push_back(std::make_pair(d.id(), d.intact()));
  return out;
}

}  // namespace

// The e-manual's example: IDs 3, 7, 4, Present Position (132, 4 bytes).
TEST(FastPacket, InstructionMatchesEmanualExample) {
  uint8_t buf[32];
  const uint8_t ids[3] = {3, 7, 4};
  size_t n = dxl::encode_fast_sync_read(buf, sizeof buf, 132, 4, ids, 3);
  EXPECT_EQ(hex("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2"), Bytes(buf, buf + n));
  EXPECT_EQ(0u, dxl::encode_fast_sync_read(buf, sizeof buf, 132, 4, ids, 0));
  const uint8_t dup[2] = {3, 3};
  EXPECT_EQ(0u, dxl::encode_fast_sync_read(buf, sizeof buf, 132, 4, dup, 2));
}

TEST(FastPacket, StatusWriterMatchesEmanualExample) {
  const Bytes want = hex(
      "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E");
  uint8_t buf[64];
  dxl::FastStatusWriter w(buf, sizeof buf);
  w.begin(3, 4);
  const uint8_t a[4] = {0xA6, 0, 0, 0}, b[4] = {0x1F, 0x08, 0, 0}, c[4] = {0xFF, 0x03, 0, 0};
  w.section(0, 3, a);
  w.section(0, 7, b);
  w.section(0, 4, c);
  EXPECT_EQ(want, Bytes(buf, buf + w.size()));
  // the reference builder agrees
  EXPECT_EQ(want, fast_status({{0, 3, le32(166)}, {0, 7, le32(2079)}, {0, 4, le32(1023)}}, 4));
  dxl::FastStatusWriter small(buf, 10);
  small.begin(3, 4);
  small.section(0, 3, a);
  EXPECT_EQ(0u, small.size());  // overflow is reported, never a truncated packet
}

TEST(FastDecoder, EmanualExampleDecodes) {
  dxl::FastReplyDecoder d;
  d.arm(4, 3);
  Bytes pkt = hex(
      "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E");
  std::vector<std::pair<int, bool> > got;
  for (size_t i = 0; i < pkt.size(); ++i) {
    if (d.feed(pkt[i]) == dxl::FastReplyDecoder::SECTION) {
      got.push_back(std::make_pair(d.id(), d.intact()));
      if (d.id() == 7) {
        EXPECT_EQ(Bytes({0x1F, 0x08, 0, 0}), Bytes(d.data(), d.data() + 4));
      }
    }
  }
  ASSERT_EQ(3u, got.size());
  EXPECT_EQ(std::make_pair(3, true), got[0]);
  EXPECT_EQ(std::make_pair(7, true), got[1]);
  EXPECT_EQ(std::make_pair(4, true), got[2]);
  EXPECT_FALSE(d.in_packet());
}

// A flipped bit in any byte of a section's data fails that section only:
// the ones after it still check out (the CRC difference carries over).
TEST(FastDecoder, CorruptionIsLocalisedToItsSection) {
  Bytes good = fast_status(four(1000), 4);
  for (size_t sec = 0; sec < 4; ++sec) {
    for (size_t byte = 0; byte < 6; ++byte) {  // ERR, ID and the four data bytes
      Bytes bad = good;
      bad[8 + sec * 8 + byte] ^= 0x10;
      dxl::FastReplyDecoder d;
      d.arm(4, 4);
      std::vector<std::pair<int, bool> > got = decode(d, bad);
      ASSERT_EQ(4u, got.size()) << "section " << sec << " byte " << byte;
      for (size_t k = 0; k < 4; ++k) EXPECT_EQ(k != sec, got[k].second) << "section " << sec << " byte " << byte << " k " << k;
    }
  }
}

// A byte corrupted on the wire, heard wrong by the actuators after it as
// well: their CRCs cover the wrong byte, the sender's covers the right one.
TEST(FastDecoder, CorruptionHeardByTheLaterActuatorsIsLocalisedToo) {
  std::vector<FastSection> secs = four(1000);
  Bytes p = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, 33, 0, 0x55};
  for (size_t i = 0; i < secs.size(); ++i) {
    Bytes sent = {secs[i].err, secs[i].id};
    sent.insert(sent.end(), secs[i].data.begin(), secs[i].data.end());
    Bytes mine = p;  // what the sender's CRC covers: the bytes it sent
    mine.insert(mine.end(), sent.begin(), sent.end());
    uint16_t c = ref_crc(mine, mine.size());
    if (i == 1) sent[3] ^= 0x08;  // ID 2's data is hit on the wire
    p.insert(p.end(), sent.begin(), sent.end());
    p.push_back((uint8_t)(c & 0xFF));
    p.push_back((uint8_t)(c >> 8));
  }
  dxl::FastReplyDecoder d;
  d.arm(4, 4);
  std::vector<std::pair<int, bool> > got = decode(d, p);
  ASSERT_EQ(4u, got.size());
  EXPECT_TRUE(got[0].second);
  EXPECT_FALSE(got[1].second);
  EXPECT_TRUE(got[2].second);
  EXPECT_TRUE(got[3].second);
}

// A corrupt CRC field throws its own section's check and the next one's
// (the next CRC covers it): never one further away.
TEST(FastDecoder, CorruptCrcFieldBlamesItsSectionAndTheNext) {
  Bytes bad = fast_status(four(1000), 4);
  bad[8 + 1 * 8 + 6] ^= 0x01;  // section 2's CRC low byte
  dxl::FastReplyDecoder d;
  d.arm(4, 4);
  std::vector<std::pair<int, bool> > got = decode(d, bad);
  ASSERT_EQ(4u, got.size());
  EXPECT_TRUE(got[0].second);
  EXPECT_FALSE(got[1].second);
  EXPECT_FALSE(got[2].second);
  EXPECT_TRUE(got[3].second);
}

TEST(FastDecoder, RejectsHeadersThatCannotBeOurReply) {
  dxl::FastReplyDecoder d;
  d.arm(4, 4);
  // an ordinary status packet (an old firmware's Instruction Error)
  Bytes st = status(1, 2, Bytes());
  int malformed = 0;
  for (size_t i = 0; i < st.size(); ++i) malformed += d.feed(st[i]) == dxl::FastReplyDecoder::MALFORMED;
  EXPECT_EQ(1, malformed);
  // LEN not 1 + k * (len + 4), or more sections than asked for
  Bytes odd = fast_status(four(0), 4);
  odd[5] = 30;
  EXPECT_TRUE(decode(d, odd).empty());
  Bytes many = fast_status(four(0), 4, 5);
  EXPECT_TRUE(decode(d, many).empty());
  EXPECT_EQ(3u, d.malformed());
  // then a good one still decodes
  EXPECT_EQ(4u, decode(d, fast_status(four(0), 4)).size());
}

TEST_F(FastTest, AllFourInOnePacket) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  Bytes want = hex("FF FF FD 00 FE 0B 00 8A 84 00 04 00 01 02 03 04");
  ASSERT_EQ(want.size() + 2, port.sent.size());
  EXPECT_EQ(want, Bytes(port.sent.begin(), port.sent.begin() + (long)want.size()));
  Bytes reply = fast_status(four(2000), 4);
  EXPECT_EQ(40u, reply.size());
  EXPECT_EQ(40u, dxl::Master::fast_status_bytes(4, 4));
  port.arrive(100, reply);
  EXPECT_TRUE(poll_at(100));
  ASSERT_TRUE(m.all_ok());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(2000 + i, m.reply((uint8_t)i).value(x::PRESENT_POSITION));
  EXPECT_EQ(4u, m.stats().replies_ok);
}

TEST_F(FastTest, CorruptSectionBlamesOnlyItsActuator) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  Bytes reply = fast_status(four(2000), 4);
  reply[8 + 2 * 8 + 3] ^= 0x40;  // ID 3's data
  port.arrive(100, reply);
  EXPECT_TRUE(poll_at(100));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_CRC_ERROR, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_EQ(2003, m.reply(3).value(x::PRESENT_POSITION));
  EXPECT_EQ(1u, m.stats().crc_errors);
}

// A corrupt ID byte: the section is still the one in ID 2's place.
TEST_F(FastTest, CorruptIdByteIsBlamedOnTheSlotNotTheNamedId) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  Bytes reply = fast_status(four(2000), 4);
  reply[8 + 1 * 8 + 1] = 4;  // ID 2's section claims to be ID 4
  port.arrive(100, reply);
  EXPECT_TRUE(poll_at(100));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_CRC_ERROR, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
}

// ID 2 is silent: the others' sections still check out (each actuator's CRC
// covers what was on the wire); ID 2 is still awaited after its own time (its
// section may only be late) and is missing once ID 3's comes in its place.
// The request is 18 bytes: the replies are timed from 180 us.
TEST_F(FastTest, MissingActuatorTimesOutAlone) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  std::vector<FastSection> s = four(2000);
  s.erase(s.begin() + 1);
  Bytes reply = fast_status(s, 4, 4);  // still declares four
  port.arrive(200, Bytes(reply.begin(), reply.begin() + 16));
  port.arrive(400, Bytes(reply.begin() + 16, reply.end()));
  EXPECT_FALSE(poll_at(200));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  // ID 2's slot: its 8 bytes at 1 Mbps after ID 1's section = 80 us
  EXPECT_FALSE(poll_at(280));
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(1).status);
  EXPECT_TRUE(poll_at(400));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_EQ(2003, m.reply(3).value(x::PRESENT_POSITION));
  EXPECT_EQ(1u, m.stats().timeouts);
}

// The combined reply late as a whole (by more than the first section's
// time): no section times out.
TEST_F(FastTest, CommonDelayTimesNoSectionOut) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(180 + 400, fast_status(four(2000), 4));
  EXPECT_FALSE(poll_at(180 + 160));  // the first section's own time (header included)
  EXPECT_FALSE(poll_at(180 + 300));
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(0).status);
  EXPECT_TRUE(poll_at(180 + 400));
  ASSERT_TRUE(m.all_ok());
  EXPECT_EQ(0u, m.stats().timeouts);
}

// The first listed actuator is silent: the next one's section (header
// included) names it, so only ID 1 is missing.
TEST_F(FastTest, MissingFirstActuator) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  std::vector<FastSection> s = four(2000);
  s.erase(s.begin());
  port.arrive(300, fast_status(s, 4, 4));
  EXPECT_TRUE(poll_at(300));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  for (int i = 1; i < 4; ++i) EXPECT_EQ(dxl::REPLY_OK, m.reply((uint8_t)i).status) << i;
}

// Nobody answers: the wait is every slot's time one after another (header
// included in each while none came: Return Delay Time + its wire time),
// then all four time out together.
TEST_F(FastTest, SilentChainWaitsEverySlotThenTimesAllOut) {
  m.set_return_delay_us(20);
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_FALSE(poll_at(360));  // 180 + 20 + 160: the first slot's own time
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(0).status);
  EXPECT_FALSE(poll_at(899));  // 180 + 4 x 180
  EXPECT_EQ(0u, m.stats().timeouts);
  EXPECT_TRUE(poll_at(900));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply((uint8_t)i).status);
}

// Cut short in ID 3's section: ID 3 is malformed (it was cut), ID 4 a time-out.
TEST_F(FastTest, CutShortInASection) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  Bytes reply = fast_status(four(2000), 4);
  port.arrive(100, Bytes(reply.begin(), reply.begin() + 28));
  EXPECT_FALSE(poll_at(100));
  EXPECT_TRUE(poll_at(1000));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_MALFORMED, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(3).status);
}

TEST_F(FastTest, ServoErrorInASection) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  std::vector<FastSection> s = four(2000);
  s[3].err = 0x80;  // alert only: data still good
  s[1].err = dxl::ACCESS_ERROR;
  port.arrive(100, fast_status(s, 4));
  EXPECT_TRUE(poll_at(100));
  EXPECT_EQ(dxl::REPLY_SERVO_ERROR, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_TRUE(m.reply(3).alert());
}

// An ordinary status packet (an actuator that does not know 0x8A answers
// Instruction Error) is a malformed reply for the slot, not data.
TEST_F(FastTest, OldFirmwareRefusalIsMalformed) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 1));
  port.arrive(50, status(1, dxl::INSTRUCTION_ERROR, Bytes()));
  EXPECT_FALSE(poll_at(50));
  EXPECT_TRUE(poll_at(1000));
  EXPECT_EQ(dxl::REPLY_MALFORMED, m.reply(0).status);
}

// A late reply to an abandoned read lies in the input when the next one
// starts: it is dropped, and the next read takes only its own reply.
TEST_F(FastTest, LateFastReplyIsNotTakenByTheNextTransaction) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_TRUE(poll_at(5000));  // all silent
  port.arrive(5100, fast_status(four(1), 4));
  port.now = 5200;
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(5300, fast_status(four(500), 4));
  EXPECT_TRUE(poll_at(5300));
  ASSERT_TRUE(m.all_ok());
  EXPECT_EQ(500, m.reply(0).value(x::PRESENT_POSITION));
}

TEST_F(FastTest, RefusesWhatItCannotHold) {
  EXPECT_FALSE(m.start_fast_sync_read(0, dxl::MAX_FAST_DATA + 1, IDS4, 4));
  EXPECT_EQ(dxl::ERR_FAST_TOO_LONG, m.last_error());
  EXPECT_FALSE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 0));
  EXPECT_EQ(dxl::ERR_BAD_ARGUMENT, m.last_error());
  const uint8_t dup[2] = {1, 1};
  EXPECT_FALSE(m.start_fast_sync_read(x::PRESENT_POSITION, dup, 2));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  m.set_status_return_level(0);
  EXPECT_FALSE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_EQ(dxl::ERR_NO_REPLY_AT_LEVEL, m.last_error());
  EXPECT_TRUE(port.sent.empty());
}

// After a fast read, an ordinary sync read decodes with the ordinary decoder.
TEST_F(FastTest, SyncReadAfterFastRead) {
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 2));
  port.arrive(50, fast_status({{0, 1, le32(7)}, {0, 2, le32(8)}}, 4));
  EXPECT_TRUE(poll_at(50));
  EXPECT_TRUE(m.all_ok());
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 2));
  port.arrive(100, status(1, 0, le32(9)));
  port.arrive(100, status(2, 0, le32(10)));
  EXPECT_TRUE(poll_at(100));
  EXPECT_TRUE(m.all_ok());
  EXPECT_EQ(10, m.reply(1).value(x::PRESENT_POSITION));
}

// The steady cycle's reply (every section whole, in list order; a corrupt
// one as its slot's CRC error) is settled at once by the in-order shortcut;
// anything else goes section by section through on_fast()
// (FastWhole.SettlesAsFedByteByByte: the same result).
TEST(FastWhole, ACleanReplyInListOrderIsSettledAtOnce) {
  struct Case {
    const char* name;
    Bytes reply;
    uint32_t shortcut;
  };
  std::vector<Case> cases;
  cases.push_back(Case{"in order", fast_status(four(2000), 4), 1});
  {
    std::vector<FastSection> s = four(7);
    std::swap(s[1], s[2]);
    cases.push_back(Case{"two swapped", fast_status(s, 4), 0});
  }
  {
    Bytes b = fast_status(four(7), 4);
    b[8 + 8 + 3] ^= 0x10;   // section 1's data, heard by us alone
    cases.push_back(Case{"a corrupt section", b, 1});
  }
  {
    std::vector<FastSection> s = four(7);
    s.pop_back();
    cases.push_back(Case{"three of four", fast_status(s, 4, 3), 0});
  }
  for (const Case& c : cases) {
    FakePort port(1000000);
    dxl::Master m(port);
    m.set_return_delay_us(0);
    ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
    port.arrive(100, c.reply);
    port.now = 200;   // the transmission is over and the whole reply is in
    m.poll();
    EXPECT_EQ(c.shortcut, m.stats().fast_in_order) << c.name;
    if (c.shortcut) {
      EXPECT_FALSE(m.busy()) << c.name;
    }
    if (std::string(c.name) == "in order") {
      EXPECT_TRUE(m.all_ok());
    }
    if (std::string(c.name) == "a corrupt section") {
      EXPECT_EQ(dxl::REPLY_CRC_ERROR, m.reply(1).status);
      EXPECT_EQ(0u, m.reply(1).len);
      for (uint8_t i : {0, 2, 3}) EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << (int)i;
      EXPECT_EQ(1u, m.stats().crc_errors);
      EXPECT_EQ(3u, m.stats().replies_ok);
    }
  }
}

// A reply taken whole (in one chunk: the in-order shortcut where it applies)
// settles every slot as the same reply fed a byte per poll does (each section
// through on_fast()): in order, with servo errors, alerts, IDs out of order,
// an unknown ID, too few sections, a corrupt one.
TEST(FastWhole, SettlesAsFedByteByByte) {
  struct Case {
    const char* name;
    std::vector<FastSection> s;
    int declared;
  };
  std::vector<Case> cases;
  cases.push_back(Case{"in order", four(2000), -1});
  {
    std::vector<FastSection> s = four(100);
    s[1].err = dxl::ACCESS_ERROR;
    s[3].err = 0x80;
    cases.push_back(Case{"servo error and alert", s, -1});
  }
  {
    std::vector<FastSection> s = four(7);
    std::swap(s[1], s[2]);
    cases.push_back(Case{"two swapped", s, -1});
  }
  {
    std::vector<FastSection> s = four(7);
    s[0].id = 9;
    cases.push_back(Case{"unknown ID first", s, -1});
  }
  {
    std::vector<FastSection> s = four(7);
    s.pop_back();
    cases.push_back(Case{"three of four", s, 3});
  }
  {
    std::vector<FastSection> s = four(7);
    s.erase(s.begin());
    cases.push_back(Case{"first missing", s, 3});
  }
  for (size_t c = 0; c < cases.size(); ++c) {
    Bytes reply = fast_status(cases[c].s, 4, cases[c].declared);
    FakePort whole_port(1000000), fed_port(1000000);
    dxl::Master whole(whole_port), fed(fed_port);
    for (dxl::Master* m : {&whole, &fed}) {
      m->set_return_delay_us(0);
      m->set_timeout_margin_us(0);
      ASSERT_TRUE(m->start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
    }
    whole_port.arrive(100, reply);
    for (size_t i = 0; i < reply.size(); ++i) fed_port.arrive((uint32_t)(100 + i), Bytes{reply[i]});
    whole_port.now = 100;
    whole.poll();
    for (uint32_t t = 100; t < 100 + reply.size(); ++t) {
      fed_port.now = t;
      fed.poll();
    }
    // then both run to their deadlines
    for (uint32_t t = 200; t < 5000; t += 50) {
      whole_port.now = fed_port.now = t;
      whole.poll();
      fed.poll();
    }
    SCOPED_TRACE(cases[c].name);
    ASSERT_FALSE(whole.busy());
    ASSERT_FALSE(fed.busy());
    for (uint8_t i = 0; i < 4; ++i) {
      EXPECT_EQ(fed.reply(i).status, whole.reply(i).status) << "slot " << (int)i;
      EXPECT_EQ(fed.reply(i).error, whole.reply(i).error) << "slot " << (int)i;
      if (fed.reply(i).status == dxl::REPLY_OK) {
        EXPECT_EQ(fed.reply(i).value(x::PRESENT_POSITION), whole.reply(i).value(x::PRESENT_POSITION));
      }
    }
    const dxl::MasterStats& a = whole.stats();
    const dxl::MasterStats& b = fed.stats();
    EXPECT_EQ(b.replies_ok, a.replies_ok);
    EXPECT_EQ(b.timeouts, a.timeouts);
    EXPECT_EQ(b.crc_errors, a.crc_errors);
    EXPECT_EQ(b.malformed, a.malformed);
    EXPECT_EQ(b.servo_errors, a.servo_errors);
    EXPECT_EQ(b.stray_packets, a.stray_packets);
    EXPECT_EQ(b.bytes_received, a.bytes_received);
  }
}

// The control cycle's exchange in one transaction: on the wire, exactly the
// typed Sync Write and then the Fast Sync Read, as each alone would send
// them; the replies are the read's, judged as in AllFourInOnePacket.
TEST_F(FastTest, SyncWriteThenReadSendsBothPacketsAndTakesTheReadsReplies) {
  const int32_t goals[4] = {100, 2048, 4095, 253};  // 253 = 0xFD: the FD scan runs too
  ASSERT_TRUE(m.start_sync_write(x::GOAL_POSITION, IDS4, goals, 4));
  const Bytes write_alone = port.sent;
  port.sent.clear();
  ASSERT_TRUE(m.start_fast_sync_read(x::PRESENT_POSITION, IDS4, 4));
  const Bytes read_alone = port.sent;
  port.arrive(50, fast_status(four(7), 4));
  EXPECT_TRUE(poll_at(50));
  port.sent.clear();
  const uint32_t before = m.stats().transactions;

  ASSERT_TRUE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::FAST_SYNC_READ,
                                           x::PRESENT_POSITION.address, x::PRESENT_POSITION.size, IDS4, 4));
  Bytes both = write_alone;
  both.insert(both.end(), read_alone.begin(), read_alone.end());
  EXPECT_EQ(both, port.sent);
  EXPECT_EQ(before + 1, m.stats().transactions);
  EXPECT_EQ(4, m.reply_count());
  EXPECT_FALSE(poll_at(100));  // the read's replies are awaited
  port.arrive(200, fast_status(four(2000), 4));
  EXPECT_TRUE(poll_at(200));
  ASSERT_TRUE(m.all_ok());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(2000 + i, m.reply((uint8_t)i).value(x::PRESENT_POSITION));
}

// A Sync Read behind the write as well (the chain's fallback for old firmware).
TEST_F(FastTest, SyncWriteThenSyncReadIsTheSameAsBothAlone) {
  const int32_t goals[4] = {1, 2, 3, 4};
  ASSERT_TRUE(m.start_sync_write(x::GOAL_POSITION, IDS4, goals, 4));
  Bytes both = port.sent;
  port.sent.clear();
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  both.insert(both.end(), port.sent.begin(), port.sent.end());
  m.abort();
  port.sent.clear();
  for (int cycle = 0; cycle < 2; ++cycle) {  // encoded, then from the kept request
    ASSERT_TRUE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::SYNC_READ,
                                             x::PRESENT_POSITION.address, x::PRESENT_POSITION.size, IDS4, 4));
    EXPECT_EQ(both, port.sent) << cycle;
    EXPECT_EQ(4, m.reply_count());
    m.abort();
    port.sent.clear();
  }
}

// Bad arguments of either half: refused, named, nothing sent, nothing armed.
TEST_F(FastTest, SyncWriteThenReadRefusesEitherHalfsBadArguments) {
  const int32_t goals[4] = {1, 2, 3, 4};
  const uint8_t dup[4] = {1, 2, 2, 4};
  const uint16_t a = x::PRESENT_POSITION.address, n = x::PRESENT_POSITION.size;
  EXPECT_FALSE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, nullptr, 4, dxl::FAST_SYNC_READ, a, n, IDS4, 4));
  EXPECT_EQ(dxl::ERR_BAD_ARGUMENT, m.last_error());
  EXPECT_FALSE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::FAST_SYNC_READ, a, n, dup, 4));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  EXPECT_FALSE(m.start_sync_write_then_read(x::GOAL_POSITION, dup, goals, 4, dxl::FAST_SYNC_READ, a, n, IDS4, 4));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  EXPECT_FALSE(m.start_sync_write_then_read(x::PRESENT_POSITION, IDS4, goals, 4, dxl::FAST_SYNC_READ, a, n, IDS4, 4));
  EXPECT_EQ(dxl::ERR_READ_ONLY, m.last_error());
  EXPECT_FALSE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::FAST_SYNC_READ, a,
                                            (uint16_t)(dxl::MAX_FAST_DATA + 1), IDS4, 4));
  EXPECT_EQ(dxl::ERR_FAST_TOO_LONG, m.last_error());
  EXPECT_FALSE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::READ, a, n, IDS4, 4));
  EXPECT_EQ(dxl::ERR_BAD_ARGUMENT, m.last_error());
  EXPECT_TRUE(port.sent.empty());
  EXPECT_FALSE(m.busy());
  m.set_status_return_level(0);
  EXPECT_FALSE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::SYNC_READ, a, n, IDS4, 4));
  EXPECT_EQ(dxl::ERR_NO_REPLY_AT_LEVEL, m.last_error());
  EXPECT_TRUE(port.sent.empty());
}

// A port that takes the pair a few bytes at a time: the rest goes out on
// later polls, the replies are awaited only once the last byte is out, and
// they are the read's. A port that stops taking bytes times the whole
// exchange out, every slot a time-out, the stall named.
TEST_F(FastTest, SyncWriteThenReadFinishesAPartialWriteAndTimesOutAStall) {
  const int32_t goals[4] = {10, 20, 30, 40};
  const uint16_t a = x::PRESENT_POSITION.address, n = x::PRESENT_POSITION.size;
  port.tx_room = 20;
  ASSERT_TRUE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::FAST_SYNC_READ, a, n, IDS4, 4));
  EXPECT_EQ(20u, port.sent.size());
  port.tx_room = 20;
  EXPECT_FALSE(poll_at(300));
  EXPECT_EQ(40u, port.sent.size());
  port.tx_room = SIZE_MAX;
  EXPECT_FALSE(poll_at(600));
  EXPECT_EQ(34u + 18u, port.sent.size());  // the 34-byte Sync Write and the 18-byte request
  port.arrive(700, fast_status(four(500), 4));
  EXPECT_TRUE(poll_at(700));
  ASSERT_TRUE(m.all_ok());
  EXPECT_EQ(503, m.reply(3).value(x::PRESENT_POSITION));

  port.sent.clear();
  port.tx_room = 10;
  ASSERT_TRUE(m.start_sync_write_then_read(x::GOAL_POSITION, IDS4, goals, 4, dxl::FAST_SYNC_READ, a, n, IDS4, 4));
  port.tx_room = 0;
  EXPECT_FALSE(poll_at(800));
  EXPECT_TRUE(poll_at(800 + 1000 + DXL_TX_STALL_US));
  EXPECT_EQ(dxl::ERR_TX_STALLED, m.last_error());
  for (uint8_t i = 0; i < 4; ++i) EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(i).status);
}
