// Issue 23 §3: the chain's configuration read-back (addresses 9..115, 107
// parameters, a 118-byte status) is taken whole in the control interrupt.
// Read through chunks of 96 bytes it missed the whole-packet path and was
// decoded byte by byte: about 14 k cycles of one control interrupt, measured
// on the Due image in the virtual Due (docs/virtual-due.md).
#include <gtest/gtest.h>

#include "dxl_master.h"
#include "dxl_test_util.h"

using namespace dxltest;

namespace {

TEST(LongReply, TheReadBackReplyIsTakenInOnePiece) {
  for (int in_place = 0; in_place < 2; ++in_place) {
    FakePort port(1000000);
    port.in_place = in_place != 0;
    dxl::Master m(port);
    ASSERT_TRUE(m.start_read(3, 9, 107));
    Bytes params;
    for (int i = 0; i < 107; ++i) params.push_back(static_cast<uint8_t>(i == 2 ? 0xFE : i));  // no FF FF FD
    const Bytes reply = status(3, 0, params);
    ASSERT_EQ(118u, reply.size());
    port.arrive(0, reply);
    port.now = 2000;
    EXPECT_TRUE(m.poll()) << in_place;
    ASSERT_TRUE(m.all_ok()) << in_place;
    EXPECT_EQ(107u, m.reply(0).len);
    EXPECT_EQ(0xFE, m.reply(0).data[2]);
    // one chunk held it: taken in its turn whole, never fed to the byte-by-byte decoder
    EXPECT_EQ(0u, m.decoder().packets()) << in_place;
    EXPECT_EQ(0u, m.decoder().garbage_bytes()) << in_place;
    EXPECT_EQ(reply.size(), m.stats().bytes_received);
    // (the port's own buffer, as on the Due: one chunk with data, then an empty look)
    if (in_place) {
      EXPECT_LE(port.peeks, 2) << "the reply took more than one chunk";
    }
  }
}

}  // namespace
