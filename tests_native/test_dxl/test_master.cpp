// Transaction layer against a scripted fake port and a fake clock: replies
// in order, missing, late, out of order, garbage, exact time-outs, status
// return levels, broadcast, partial writes, clock wrap.
#include <gtest/gtest.h>

#include "dxl_master.h"
#include "dxl_test_util.h"

using namespace dxltest;
namespace x = dxl::xh430;

namespace {

typedef MasterFixture MasterTest;

}  // namespace

TEST_F(MasterTest, PingReplyOk) {
  ASSERT_TRUE(m.start_ping(1));
  EXPECT_EQ(hex("FF FF FD 00 01 03 00 01 19 4E"), port.sent);
  EXPECT_TRUE(m.busy());
  EXPECT_EQ(1, m.reply_count());
  port.arrive(150, status(1, 0, {0xF2, 0x03, 0x2E}));  // model 1010, firmware 46
  EXPECT_FALSE(poll_at(100));
  EXPECT_TRUE(poll_at(150));
  EXPECT_FALSE(m.busy());
  ASSERT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(1010, m.reply(0).value(x::MODEL_NUMBER));
  EXPECT_EQ(46, m.reply(0).data[2]);
  EXPECT_TRUE(m.all_ok());
  EXPECT_EQ(150u, m.last_duration_us());
}

// Read at 1 Mbps: request 14 bytes = 140 us, reply 11 + 4 data + 1 possible
// stuffing byte = 16 bytes = 160 us: the deadline is 300 us after the start.
TEST_F(MasterTest, ReadTimeoutFiresExactlyAtComputedTime) {
  port.now = 1000;
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  EXPECT_FALSE(poll_at(1000));
  EXPECT_FALSE(poll_at(1299));
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(0).status);
  EXPECT_TRUE(poll_at(1300));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  EXPECT_FALSE(m.all_ok());
  EXPECT_EQ(1u, m.stats().timeouts);
}

// 57600 baud, Return Delay Time 500 us, margin 1000 us:
// request 140e6/57600 = 2430.6 -> 2431, reply 160e6/57600 = 2777.8 -> 2778.
TEST_F(MasterTest, TimeoutIncludesBaudReturnDelayAndMargin) {
  port.set_baud(57600);
  m.set_return_delay_us(500);
  m.set_timeout_margin_us(1000);
  ASSERT_TRUE(m.start_read(3, x::PRESENT_POSITION));
  const uint32_t deadline = 2431 + 500 + 2778 + 1000;
  EXPECT_FALSE(poll_at(deadline - 1));
  EXPECT_TRUE(poll_at(deadline));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  // a one-byte read: reply 11 + 1 + 0 = 12 bytes -> 2083.3 -> 2084 (started
  // well after the guard that follows a time-out)
  port.now += 100000;
  ASSERT_TRUE(m.start_read(3, x::PRESENT_TEMPERATURE));
  uint32_t t0 = port.now;
  EXPECT_FALSE(poll_at(t0 + 2431 + 500 + 2084 + 1000 - 1));
  EXPECT_TRUE(poll_at(t0 + 2431 + 500 + 2084 + 1000));
}

TEST_F(MasterTest, ReplyJustBeforeDeadlineIsOk) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  port.arrive(299, status(1, 0, le32(2048)));
  EXPECT_TRUE(poll_at(299));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(2048, m.reply(0).value(x::PRESENT_POSITION));
}

// The poll comes late, but the bytes had arrived in time: they count.
TEST_F(MasterTest, LatePollStillDecodesBeforeJudging) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  port.arrive(200, status(1, 0, le32(-7)));
  EXPECT_TRUE(poll_at(5000));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(-7, m.reply(0).value(x::PRESENT_POSITION));
}

TEST_F(MasterTest, LateReplyDoesNotPoisonNextTransaction) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  // half the reply arrives before the deadline, the rest long after
  Bytes late = status(1, 0, le32(1111));
  port.arrive(250, Bytes(late.begin(), late.begin() + 8));
  port.arrive(400, Bytes(late.begin() + 8, late.end()));
  EXPECT_TRUE(poll_at(300));
  EXPECT_EQ(dxl::REPLY_MALFORMED, m.reply(0).status);  // cut short at the deadline
  // the tail of the late reply is in the port when the next read starts
  port.now = 500;
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  port.arrive(600, status(1, 0, le32(2222)));
  EXPECT_TRUE(poll_at(600));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(2222, m.reply(0).value(x::PRESENT_POSITION));
}

TEST_F(MasterTest, WholeLateReplyIsStray) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  EXPECT_TRUE(poll_at(300));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  // a complete late packet arriving after the time-out, before anything new
  port.arrive(350, status(1, 0, le32(5)));
  EXPECT_TRUE(poll_at(350));  // not busy: nothing read, nothing changes
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  port.now = 360;
  ASSERT_TRUE(m.start_write(1, x::LED, 1));  // discards the stale packet
  EXPECT_EQ(2, port.discards);
  port.arrive(500, status(1, 0, {}));
  EXPECT_TRUE(poll_at(500));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(0u, m.stats().stray_packets);
}

// The late reply of a timed-out read, arriving in the next sync read, must
// not make the actuators listed before it look missing.
TEST_F(MasterTest, LateReplyAfterTimeoutIsNotTakenByTheNextSyncRead) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(200, status(1, 0, le32(1)));
  port.arrive(400, status(2, 0, le32(2)));
  port.arrive(600, status(3, 0, le32(3)));
  EXPECT_FALSE(poll_at(200));
  EXPECT_FALSE(poll_at(400));
  EXPECT_FALSE(poll_at(600));
  EXPECT_TRUE(poll_at(2000));  // ID 4 late
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(3).status);
  port.now = 2050;
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(2100, status(4, 0, le32(44)));  // the late one, after the discard
  const uint32_t t = 2100;
  port.arrive(t + 200, status(1, 0, le32(10)));
  port.arrive(t + 400, status(2, 0, le32(20)));
  port.arrive(t + 600, status(3, 0, le32(30)));
  port.arrive(t + 800, status(4, 0, le32(40)));
  EXPECT_FALSE(poll_at(t));
  EXPECT_FALSE(poll_at(t + 200));
  EXPECT_FALSE(poll_at(t + 400));
  EXPECT_FALSE(poll_at(t + 600));
  EXPECT_TRUE(poll_at(t + 800));
  // nobody is blamed for ID 4's slowness: IDs 1..3 answered in their turns,
  // and ID 4's own fresh reply is the one kept (the late copy came before
  // ID 1's reply: older than this read)
  for (uint8_t i = 0; i < 4; ++i) {
    EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << int(i);
    EXPECT_EQ(10 * (i + 1), m.reply(i).value(x::PRESENT_POSITION)) << int(i);
  }
  EXPECT_EQ(1u, m.stats().stray_packets);
}

// Sync read of 4 at 1 Mbps: request 10 + 4 + 4 = 18 bytes = 180 us; each
// reply (4 data bytes) is budgeted 160 us after the previous one settled.
TEST_F(MasterTest, SyncReadRepliesInOrder) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_EQ(4, m.reply_count());
  for (int i = 0; i < 4; ++i) port.arrive(200 + 150 * i, status((uint8_t)(i + 1), 0, le32(1000 + i)));
  EXPECT_FALSE(poll_at(200));
  EXPECT_FALSE(poll_at(350));
  EXPECT_FALSE(poll_at(500));
  EXPECT_TRUE(poll_at(650));
  ASSERT_TRUE(m.all_ok());
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(i + 1, m.reply((uint8_t)i).id);
    EXPECT_EQ(1000 + i, m.reply((uint8_t)i).value(x::PRESENT_POSITION));
  }
  EXPECT_EQ(1003, m.reply_from(4)->value(x::PRESENT_POSITION));
  EXPECT_EQ(nullptr, m.reply_from(9));
}

TEST_F(MasterTest, SyncReadMissingMiddleReply) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(200, status(1, 0, le32(1)));
  port.arrive(520, status(3, 0, le32(3)));  // ID 2 never answers
  port.arrive(600, status(4, 0, le32(4)));
  EXPECT_FALSE(poll_at(200));
  EXPECT_FALSE(poll_at(520));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);  // its own deadline passed
  EXPECT_EQ(dxl::REPLY_OK, m.reply(2).status);
  EXPECT_TRUE(poll_at(600));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_FALSE(m.all_ok());
}

TEST_F(MasterTest, SyncReadMissingLastReplyTimesOutFromPreviousReply) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(200, status(1, 0, le32(1)));
  port.arrive(350, status(2, 0, le32(2)));
  port.arrive(500, status(3, 0, le32(3)));
  EXPECT_FALSE(poll_at(200));
  EXPECT_FALSE(poll_at(350));
  EXPECT_FALSE(poll_at(500));
  // ID 4's slot: 160 us after ID 3 settled at 500
  EXPECT_FALSE(poll_at(659));
  EXPECT_TRUE(poll_at(660));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(3).status);
  EXPECT_EQ(3u, m.stats().replies_ok);
}

// All silent: the wait lasts every slot's time one after another from the
// end of the request, and then all of them time out together (a slot whose
// own time has passed is not judged alone: its reply may only be late).
TEST_F(MasterTest, SyncReadAllSilentWaitsEverySlotThenTimesAllOut) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_FALSE(poll_at(180 + 160));
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(0).status);
  EXPECT_FALSE(poll_at(180 + 4 * 160 - 1));
  EXPECT_EQ(0u, m.stats().timeouts);
  EXPECT_TRUE(poll_at(180 + 4 * 160));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply((uint8_t)i).status);
  EXPECT_EQ(4u, m.stats().timeouts);
}

// Issue 21 §6: a delay common to the whole exchange (a loaded host, a slow
// pty: every reply late by the same 300 us, more than one slot's 160 us)
// times no slot out while the replies come in order; before, the first
// slot's own clock expired and R0 was blamed for everyone's delay.
TEST_F(MasterTest, CommonDelayTimesNoSlotOut) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  const uint32_t late = 300;
  for (int i = 0; i < 4; ++i) port.arrive(180 + late + 160 * (uint32_t)i, status((uint8_t)(i + 1), 0, le32(100 + i)));
  EXPECT_FALSE(poll_at(180 + 160));      // slot 0's own time is over, nothing has come
  EXPECT_FALSE(poll_at(180 + 160 + 50));
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(0).status);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(poll_at(180 + late + 160 * (uint32_t)i)) << i;
  EXPECT_TRUE(poll_at(180 + late + 3 * 160));
  for (uint8_t i = 0; i < 4; ++i) {
    EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << int(i);
    EXPECT_EQ(100 + i, m.reply(i).value(x::PRESENT_POSITION)) << int(i);
  }
  EXPECT_EQ(0u, m.stats().timeouts);
}

// The same common delay with ID 2 really missing: ID 2 is named, nobody else.
TEST_F(MasterTest, CommonDelayBlamesOnlyTheMissingServo) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  const uint32_t late = 300;
  port.arrive(180 + late, status(1, 0, le32(1)));
  port.arrive(180 + late + 320, status(3, 0, le32(3)));  // ID 2 never answers
  port.arrive(180 + late + 480, status(4, 0, le32(4)));
  EXPECT_FALSE(poll_at(180 + 160 + 10));
  EXPECT_FALSE(poll_at(180 + late));
  EXPECT_FALSE(poll_at(180 + late + 200));  // ID 2's own time is over: still awaited
  EXPECT_EQ(dxl::REPLY_PENDING, m.reply(1).status);
  EXPECT_FALSE(poll_at(180 + late + 320));  // ID 3 in ID 2's place: ID 2 is missing
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);
  EXPECT_TRUE(poll_at(180 + late + 480));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_EQ(1u, m.stats().timeouts);
}

// The last one missing behind a common delay: it is named once the wait
// (from the last reply, its own slot) is over.
TEST_F(MasterTest, CommonDelayThenLastMissingTimesOutFromTheLastReply) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  const uint32_t late = 300;
  for (int i = 0; i < 3; ++i) port.arrive(180 + late + 160 * (uint32_t)i, status((uint8_t)(i + 1), 0, le32(i)));
  const uint32_t last = 180 + late + 320;
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(poll_at(180 + late + 160 * (uint32_t)i));
  EXPECT_FALSE(poll_at(last + 159));
  EXPECT_TRUE(poll_at(last + 160));
  for (uint8_t i = 0; i < 3; ++i) EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << int(i);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(3).status);
}

TEST_F(MasterTest, OutOfOrderReplyMarksSkippedAsMissing) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(200, status(1, 0, le32(1)));
  port.arrive(300, status(3, 0, le32(3)));
  port.arrive(350, status(2, 0, le32(2)));  // too late: its turn has passed
  port.arrive(400, status(4, 0, le32(4)));
  EXPECT_TRUE(poll_at(400));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_EQ(1u, m.stats().stray_packets);
}

// Before anyone has answered, a packet ahead of its turn (a late one of the
// last transaction) does not settle the ones listed before it. ID 1's reply
// after it proves it old (replies come in list order): ID 3 did not answer
// this read, and its stale copy is not passed off as this read's.
TEST_F(MasterTest, FirstPacketAheadOfItsTurnDoesNotBlameTheOnesBefore) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(150, status(3, 0, le32(333)));  // left over from last time
  port.arrive(200, status(1, 0, le32(1)));
  port.arrive(350, status(2, 0, le32(2)));
  port.arrive(500, status(4, 0, le32(4)));
  EXPECT_FALSE(poll_at(150));
  EXPECT_FALSE(poll_at(200));
  EXPECT_FALSE(poll_at(350));
  EXPECT_TRUE(poll_at(500));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(2).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(3).status);
  EXPECT_EQ(3u, m.stats().replies_ok);
  EXPECT_EQ(1u, m.stats().stray_packets);
}

// The first actuators missing: the replies that come ahead of their turn,
// in list order, are the real ones and stand once the first slot's wait is over.
TEST_F(MasterTest, FirstMissingTheOthersAheadOfTheirTurnStand) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(200, status(2, 0, le32(2)));
  port.arrive(250, status(3, 0, le32(3)));
  port.arrive(300, status(4, 0, le32(4)));
  EXPECT_FALSE(poll_at(300));
  EXPECT_FALSE(poll_at(180 + 160 - 1));
  EXPECT_TRUE(poll_at(180 + 160));  // only ID 1's slot was still awaited
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  for (uint8_t i = 1; i < 4; ++i) {
    EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << int(i);
    EXPECT_EQ(i + 1, m.reply(i).value(x::PRESENT_POSITION)) << int(i);
  }
  EXPECT_EQ(0u, m.stats().stray_packets);
}

// Issue 25 §1: a late old reply from ID 2 ahead of four fresh replies. The
// fresh in-turn reply is right (the old one came before ID 1's: older than
// this read); the stale copy is dropped and counted as stray, never kept.
// Delivered one at a time (the decoder) and all in one chunk (the in-turn
// fast path must hand an early copy to the decoder's judgement).
TEST_F(MasterTest, StaleEarlyCopyLosesToTheFreshInTurnReply) {
  for (int chunked = 0; chunked < 2; ++chunked) {
    port.now += 100000;
    m.reset_stats();
    ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
    const uint32_t t0 = port.now;
    port.arrive(t0 + 185, status(2, 0, le32(222)));  // last read's, late
    if (chunked) {
      Bytes fresh;
      for (uint8_t id = 1; id <= 4; ++id) {
        Bytes p = status(id, 0, le32(10 * id));
        fresh.insert(fresh.end(), p.begin(), p.end());
      }
      port.arrive(t0 + 300, fresh);
      EXPECT_FALSE(poll_at(t0 + 185));
      EXPECT_TRUE(poll_at(t0 + 300));
    } else {
      for (uint8_t id = 1; id <= 4; ++id) port.arrive(t0 + 200 + 100 * id, status(id, 0, le32(10 * id)));
      EXPECT_FALSE(poll_at(t0 + 185));
      for (uint8_t id = 1; id <= 3; ++id) EXPECT_FALSE(poll_at(t0 + 200 + 100 * id)) << int(id);
      EXPECT_TRUE(poll_at(t0 + 600));
    }
    for (uint8_t i = 0; i < 4; ++i) {
      EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << chunked << " " << int(i);
      EXPECT_EQ(10 * (i + 1), m.reply(i).value(x::PRESENT_POSITION)) << chunked << " " << int(i);
    }
    EXPECT_EQ(4u, m.stats().replies_ok) << chunked;
    EXPECT_EQ(1u, m.stats().stray_packets) << chunked;
  }
}

TEST_F(MasterTest, StalePacketOfALaterIdThenTheRealRepliesAllCount) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  port.arrive(190, status(3, 0, le32(333)));  // left over: ID 3 was slow last time
  port.arrive(200, status(1, 0, le32(1)));
  port.arrive(350, status(2, 0, le32(2)));
  port.arrive(500, status(3, 0, le32(3)));  // the real one replaces it
  port.arrive(650, status(4, 0, le32(4)));
  EXPECT_FALSE(poll_at(190));
  EXPECT_FALSE(poll_at(200));
  EXPECT_FALSE(poll_at(350));
  EXPECT_FALSE(poll_at(500));
  EXPECT_TRUE(poll_at(650));
  // nobody is blamed; ID 3's fresh reply is kept, the stale copy counted as stray
  for (uint8_t i = 0; i < 4; ++i) EXPECT_EQ(dxl::REPLY_OK, m.reply(i).status) << int(i);
  EXPECT_EQ(3, m.reply(2).value(x::PRESENT_POSITION));
  EXPECT_EQ(4u, m.stats().replies_ok);
  EXPECT_EQ(1u, m.stats().stray_packets);
}

TEST_F(MasterTest, UnknownIdIsStrayAndIgnored) {
  ASSERT_TRUE(m.start_read(2, x::PRESENT_POSITION));
  port.arrive(200, status(7, 0, le32(70)));
  port.arrive(250, status(2, 0, le32(20)));
  EXPECT_TRUE(poll_at(250));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(20, m.reply(0).value(x::PRESENT_POSITION));
  EXPECT_EQ(1u, m.stats().stray_packets);
}

TEST_F(MasterTest, InterleavedGarbageBetweenReplies) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  Bytes all;
  const Bytes noise[4] = {hex("00 FF 13"), hex("FF FF FD 00 09 30"), hex("FD FD FF"), hex("55")};
  for (int i = 0; i < 4; ++i) {
    all.insert(all.end(), noise[i].begin(), noise[i].end());
    Bytes s = status((uint8_t)(i + 1), 0, le32(-100 * i));
    all.insert(all.end(), s.begin(), s.end());
  }
  port.arrive(200, all);
  EXPECT_TRUE(poll_at(200));
  ASSERT_TRUE(m.all_ok());
  EXPECT_EQ(-300, m.reply(3).value(x::PRESENT_POSITION));
}

TEST_F(MasterTest, CorruptedReplyReportedAsCrcError) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 2));
  Bytes bad = status(1, 0, le32(1));
  bad[9] ^= 0x01;
  port.arrive(200, bad);
  port.arrive(350, status(2, 0, le32(2)));
  EXPECT_TRUE(poll_at(350));
  EXPECT_EQ(dxl::REPLY_CRC_ERROR, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(1).status);
  // a corrupted last reply waits for its deadline (a good copy could follow), then says why
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  uint32_t t0 = port.now;
  port.arrive(t0 + 200, bad);
  EXPECT_FALSE(poll_at(t0 + 200));
  EXPECT_TRUE(poll_at(t0 + 300));
  EXPECT_EQ(dxl::REPLY_CRC_ERROR, m.reply(0).status);
}

TEST_F(MasterTest, GarbageThenGoodReplyIsOk) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  Bytes bad = status(1, 0, le32(1));
  bad[9] ^= 0x01;
  port.arrive(150, bad);  // e.g. a corrupted echo; the real reply follows
  port.arrive(250, status(1, 0, le32(8)));
  EXPECT_TRUE(poll_at(250));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(8, m.reply(0).value(x::PRESENT_POSITION));
}

TEST_F(MasterTest, WrongDataLengthIsMalformed) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  port.arrive(200, status(1, 0, {1, 2}));  // 2 bytes for a 4-byte read
  EXPECT_TRUE(poll_at(200));
  EXPECT_EQ(dxl::REPLY_MALFORMED, m.reply(0).status);
  EXPECT_EQ(0, m.reply(0).value(x::PRESENT_POSITION));  // too short to hold one
  EXPECT_EQ(1u, m.stats().malformed);
}

TEST_F(MasterTest, ServoErrorAndAlert) {
  ASSERT_TRUE(m.start_write(1, x::OPERATING_MODE, 3));
  port.arrive(200, status(1, dxl::ACCESS_ERROR, {}));  // EEPROM write while torque is on
  EXPECT_TRUE(poll_at(200));
  EXPECT_EQ(dxl::REPLY_SERVO_ERROR, m.reply(0).status);
  EXPECT_EQ(dxl::ACCESS_ERROR, m.reply(0).result());
  EXPECT_FALSE(m.reply(0).alert());
  // alert with result 0: the reply is good, the flag is reported
  ASSERT_TRUE(m.start_read(1, x::PRESENT_TEMPERATURE));
  port.arrive(port.now + 150, status(1, 0x80, {41}));
  EXPECT_TRUE(poll_at(port.now + 150));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_TRUE(m.reply(0).alert());
  EXPECT_EQ(0x80, m.reply(0).error);
  EXPECT_EQ(41, m.reply(0).value(x::PRESENT_TEMPERATURE));
}

TEST_F(MasterTest, StatusReturnLevel0) {
  m.set_status_return_level(0);
  ASSERT_TRUE(m.start_write(1, x::GOAL_POSITION, 2048));
  EXPECT_FALSE(m.busy());  // nothing will come back
  EXPECT_EQ(0, m.reply_count());
  EXPECT_TRUE(m.poll());
  ASSERT_TRUE(m.start_reboot(1));
  EXPECT_FALSE(m.busy());
  EXPECT_FALSE(m.start_read(1, x::PRESENT_POSITION));
  EXPECT_EQ(dxl::ERR_NO_REPLY_AT_LEVEL, m.last_error());
  EXPECT_FALSE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 4));
  EXPECT_EQ(dxl::ERR_NO_REPLY_AT_LEVEL, m.last_error());
  ASSERT_TRUE(m.start_ping(1));  // ping always answers
  EXPECT_EQ(1, m.reply_count());
  EXPECT_TRUE(m.busy());
}

TEST_F(MasterTest, StatusReturnLevel1) {
  m.set_status_return_level(1);
  ASSERT_TRUE(m.start_write(1, x::LED, 1));
  EXPECT_FALSE(m.busy());
  ASSERT_TRUE(m.start_action(1));
  EXPECT_FALSE(m.busy());
  ASSERT_TRUE(m.start_read(1, x::LED));
  EXPECT_EQ(1, m.reply_count());
  EXPECT_TRUE(m.busy());
}

TEST_F(MasterTest, StatusReturnLevel2WriteExpectsEmptyReply) {
  ASSERT_TRUE(m.start_write(2, x::TORQUE_ENABLE, 1));
  EXPECT_EQ(1, m.reply_count());
  // write request 10 + 2 + 1 = 13 bytes = 130 us, empty reply 11 bytes + 0 = 110 us
  EXPECT_FALSE(poll_at(239));
  EXPECT_TRUE(poll_at(240));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
  port.now += 100000;  // past the guard that follows a time-out
  ASSERT_TRUE(m.start_reg_write(2, x::GOAL_POSITION, 100));
  port.arrive(port.now + 100, status(2, 0, {}));
  EXPECT_TRUE(poll_at(port.now + 100));
  EXPECT_TRUE(m.all_ok());
}

TEST_F(MasterTest, BroadcastGetsNoReplyExceptReads) {
  const int32_t goals[4] = {1024, 2048, 3072, 4095};
  ASSERT_TRUE(m.start_sync_write(x::GOAL_POSITION, IDS4, goals, 4));
  EXPECT_FALSE(m.busy());
  ASSERT_TRUE(m.start_write(dxl::BROADCAST_ID, x::LED, 0));
  EXPECT_FALSE(m.busy());
  ASSERT_TRUE(m.start_action(dxl::BROADCAST_ID));
  EXPECT_FALSE(m.busy());
  ASSERT_TRUE(m.start_reboot(dxl::BROADCAST_ID));
  EXPECT_FALSE(m.busy());
  const uint8_t led[1] = {1};
  const dxl::BulkWriteItem bw[2] = {{1, 65, 1, led}, {2, 65, 1, led}};
  ASSERT_TRUE(m.start_bulk_write(bw, 2));
  EXPECT_FALSE(m.busy());
  EXPECT_EQ(0, m.reply_count());
  EXPECT_FALSE(m.start_read(dxl::BROADCAST_ID, x::LED));
  EXPECT_EQ(dxl::ERR_BAD_ID, m.last_error());
  EXPECT_EQ(5u, m.stats().transactions);
}

TEST_F(MasterTest, BroadcastPingCollectsAnyIds) {
  ASSERT_TRUE(m.start_ping(dxl::BROADCAST_ID));
  port.arrive(300, status(4, 0, {0xF2, 0x03, 0x2E}));
  port.arrive(900, status(1, 0, {0xF2, 0x03, 0x2E}));
  port.arrive(1200, status(4, 0, {0xF2, 0x03, 0x2E}));  // the same ID twice: ignored
  EXPECT_FALSE(poll_at(1200));
  EXPECT_EQ(2, m.reply_count());
  EXPECT_EQ(4, m.reply(0).id);
  EXPECT_EQ(1, m.reply(1).id);
  // window: 100 us request + 253 slots of (15-byte reply 150 us + 3 ms)
  const uint32_t end = 100 + 253 * (150 + 3000);
  EXPECT_FALSE(poll_at(end - 1));
  EXPECT_TRUE(poll_at(end));
  EXPECT_TRUE(m.all_ok());
}

TEST_F(MasterTest, BusyRefusesAndKeepsTransaction) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  size_t sent = port.sent.size();
  EXPECT_FALSE(m.start_ping(2));
  EXPECT_EQ(dxl::ERR_BUSY, m.last_error());
  EXPECT_FALSE(m.start_write(1, x::LED, 1));
  EXPECT_EQ(dxl::ERR_BUSY, m.last_error());
  EXPECT_EQ(sent, port.sent.size());
  port.arrive(200, status(1, 0, le32(3)));
  EXPECT_TRUE(poll_at(200));
  EXPECT_EQ(1, m.reply(0).id);
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
}

TEST_F(MasterTest, InvalidArgumentsNameTheProblemAndSendNothing) {
  const uint8_t dup[2] = {1, 1};
  const uint8_t bad[2] = {1, 253};
  const uint8_t many[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  const int32_t v[2] = {0, 0};
  struct Case {
    bool ok;
    dxl::MasterError want;
  } cases[] = {
      {m.start_read(253, x::LED), dxl::ERR_BAD_ID},
      {m.start_read(1, 0, 0), dxl::ERR_BAD_ARGUMENT},
      {m.start_read(1, 0, dxl::MAX_REPLY_DATA + 1), dxl::ERR_REPLY_TOO_LONG},
      {m.start_write(1, x::PRESENT_POSITION, 5), dxl::ERR_READ_ONLY},
      {m.start_write(1, x::LED, 256), dxl::ERR_VALUE_RANGE},
      {m.start_write(1, 65, nullptr, 1), dxl::ERR_BAD_ARGUMENT},
      {m.start_reg_write(1, x::MOVING, 1), dxl::ERR_READ_ONLY},
      {m.start_factory_reset(1, 0x07), dxl::ERR_BAD_OPTION},
      {m.start_factory_reset(dxl::BROADCAST_ID, 0xFF), dxl::ERR_BAD_ID},
      {m.start_sync_read(x::PRESENT_POSITION, dup, 2), dxl::ERR_DUPLICATE_ID},
      {m.start_sync_read(x::PRESENT_POSITION, bad, 2), dxl::ERR_BAD_ID},
      {m.start_sync_read(x::PRESENT_POSITION, many, 9), dxl::ERR_TOO_MANY},
      {m.start_sync_read(x::PRESENT_POSITION, many, 0), dxl::ERR_BAD_ARGUMENT},
      {m.start_sync_write(x::GOAL_POSITION, dup, v, 2), dxl::ERR_DUPLICATE_ID},
      {m.start_sync_write(x::PRESENT_POSITION, many, v, 2), dxl::ERR_READ_ONLY},
      {m.start_ping(0xFF), dxl::ERR_BAD_ID},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    EXPECT_FALSE(cases[i].ok) << i;
  }
  // last_error() reflects each refusal in turn
  EXPECT_FALSE(m.start_write(1, x::LED, -1));
  EXPECT_EQ(dxl::ERR_VALUE_RANGE, m.last_error());
  EXPECT_STRNE("unknown error", dxl::master_error_name(m.last_error()));
  EXPECT_FALSE(m.start_sync_read(x::PRESENT_POSITION, dup, 2));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  const dxl::BulkReadItem br[2] = {{1, 132, 4}, {1, 126, 2}};
  EXPECT_FALSE(m.start_bulk_read(br, 2));
  EXPECT_EQ(dxl::ERR_DUPLICATE_ID, m.last_error());
  EXPECT_TRUE(port.sent.empty());
  EXPECT_EQ(0u, m.stats().transactions);
  EXPECT_FALSE(m.busy());
}

TEST_F(MasterTest, PacketLargerThanTransmitBuffer) {
  uint8_t big[DXL_MAX_TX_PACKET] = {0};
  EXPECT_FALSE(m.start_write(1, 0, big, sizeof big));
  EXPECT_EQ(dxl::ERR_DOES_NOT_FIT, m.last_error());
  EXPECT_FALSE(m.busy());
  EXPECT_TRUE(port.sent.empty());
}

// The port's queue takes 5 bytes at a time: the rest goes out in later
// polls and the reply deadline counts from the end of the last chunk.
TEST_F(MasterTest, PartialWritesAreContinued) {
  port.tx_room = 5;
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));  // 14 bytes
  EXPECT_EQ(5u, port.sent.size());
  EXPECT_FALSE(poll_at(500));  // queue still full
  EXPECT_EQ(5u, port.sent.size());
  port.tx_room = 5;
  EXPECT_FALSE(poll_at(1000));
  EXPECT_EQ(10u, port.sent.size());
  port.tx_room = 5;
  EXPECT_FALSE(poll_at(2000));
  ASSERT_EQ(14u, port.sent.size());
  uint8_t expect[32];
  size_t n = dxl::encode_read(expect, sizeof expect, 1, 132, 4);
  EXPECT_EQ(Bytes(expect, expect + n), port.sent);
  // last 4 bytes queued at 2000 -> on the wire until 2040; reply 160 us
  EXPECT_FALSE(poll_at(2199));
  EXPECT_TRUE(poll_at(2200));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
}

TEST_F(MasterTest, StalledPortTimesOut) {
  port.tx_room = 0;
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  EXPECT_FALSE(poll_at(10000));
  EXPECT_TRUE(poll_at(140 + DXL_TX_STALL_US));
  EXPECT_EQ(dxl::ERR_TX_STALLED, m.last_error());
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
}

TEST_F(MasterTest, ClockWrapAround) {
  port.now = 0xFFFFFF00u;
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  EXPECT_FALSE(poll_at(0xFFFFFF00u + 299));  // = 43 after the wrap
  EXPECT_TRUE(poll_at(0xFFFFFF00u + 300));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(0).status);
}

// A read right after a sync write: its reply cannot start before both
// packets have left the wire.
TEST_F(MasterTest, QueuedPacketsDelayTheReplyDeadline) {
  const int32_t goals[4] = {1, 2, 3, 4};
  ASSERT_TRUE(m.start_sync_write(x::GOAL_POSITION, IDS4, goals, 4));  // 34 bytes = 340 us
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));                  // + 140 us
  EXPECT_FALSE(poll_at(340 + 140 + 160 - 1));
  EXPECT_TRUE(poll_at(340 + 140 + 160));
}

TEST_F(MasterTest, SyncWriteBytesMatchEncoder) {
  const int32_t goals[3] = {2048, -1, 0x00FDFFFF};  // the last one forces stuffing
  const uint8_t ids[3] = {1, 2, 3};
  ASSERT_TRUE(m.start_sync_write(x::GOAL_POSITION, ids, goals, 3));
  Bytes body = {0x74, 0, 4, 0};
  for (int i = 0; i < 3; ++i) {
    body.push_back(ids[i]);
    Bytes v = le32(goals[i]);
    body.insert(body.end(), v.begin(), v.end());
  }
  EXPECT_EQ(build(0xFE, 0x83, body), port.sent);
  EXPECT_EQ(port.sent.size(), (size_t)m.stats().bytes_sent);
}

TEST_F(MasterTest, BulkReadDifferentLengthsAndBlockValues) {
  const dxl::BulkReadItem items[2] = {{1, 122, 26}, {2, 146, 1}};  // 122..147, temperature
  ASSERT_TRUE(m.start_bulk_read(items, 2));
  EXPECT_EQ(build(0xFE, 0x92, {1, 122, 0, 26, 0, 2, 146, 0, 1, 0}), port.sent);
  Bytes block(26, 0);
  block[0] = 1;                           // Moving
  Bytes pos = le32(-42);
  for (int i = 0; i < 4; ++i) block[132 - 122 + i] = pos[i];
  block[146 - 122] = 39;                  // temperature
  // request 20 bytes = 200 us; first reply 11 + 26 + 9 = 46 bytes = 460 us
  port.arrive(600, status(1, 0, block));
  EXPECT_FALSE(poll_at(600));
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(-42, m.reply(0).value_in_block(x::PRESENT_POSITION, 122));
  EXPECT_EQ(1, m.reply(0).value_in_block(x::MOVING, 122));
  EXPECT_EQ(39, m.reply(0).value_in_block(x::PRESENT_TEMPERATURE, 122));
  EXPECT_EQ(0, m.reply(0).value_in_block(x::GOAL_POSITION, 122));  // outside the block
  // second: 12 bytes = 120 us after the first settled at 600
  EXPECT_FALSE(poll_at(719));
  EXPECT_TRUE(poll_at(720));
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);
}

TEST_F(MasterTest, AbortSettlesPending) {
  ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, IDS4, 3));
  port.arrive(200, status(1, 0, le32(1)));
  EXPECT_FALSE(poll_at(200));
  m.abort();
  EXPECT_FALSE(m.busy());
  EXPECT_EQ(dxl::REPLY_OK, m.reply(0).status);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(1).status);
  EXPECT_EQ(dxl::REPLY_TIMEOUT, m.reply(2).status);
}

TEST_F(MasterTest, StatisticsCountBytesAndOutcomes) {
  ASSERT_TRUE(m.start_read(1, x::PRESENT_POSITION));
  Bytes r = status(1, 0, le32(1));
  port.arrive(200, r);
  EXPECT_TRUE(poll_at(200));
  ASSERT_TRUE(m.start_read(2, x::PRESENT_POSITION));
  EXPECT_TRUE(poll_at(10000));
  const dxl::MasterStats& s = m.stats();
  EXPECT_EQ(2u, s.transactions);
  EXPECT_EQ(28u, s.bytes_sent);
  EXPECT_EQ(r.size(), (size_t)s.bytes_received);
  EXPECT_EQ(1u, s.replies_ok);
  EXPECT_EQ(1u, s.timeouts);
  m.reset_stats();
  EXPECT_EQ(0u, m.stats().transactions);
  EXPECT_STREQ("time-out", dxl::reply_status_name(dxl::REPLY_TIMEOUT));
}

TEST_F(MasterTest, ZeroBaudPortRefused) {
  port.set_baud(0);
  EXPECT_FALSE(m.start_ping(1));
  EXPECT_EQ(dxl::ERR_BAD_BAUD, m.last_error());
}
