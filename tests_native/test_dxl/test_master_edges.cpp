// Edges of the transaction layer: a block value past the bytes a reply
// carries, wire times beyond the 32-bit shortcut, and the caller's ID list
// read no further than its count when the kept request is compared.
#include <gtest/gtest.h>

#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "dxl_master.h"
#include "dxl_test_util.h"

using namespace dxltest;
namespace x = dxl::xh430;

namespace {

typedef MasterFixture MasterEdges;

// Bytes placed at the very end of a readable page whose next page is
// inaccessible: reading one byte past them faults.
class GuardedBytes {
 public:
  explicit GuardedBytes(const Bytes& b) : page_((size_t)sysconf(_SC_PAGESIZE)), base_(nullptr), p_(nullptr) {
    void* m = mmap(nullptr, 2 * page_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return;
    base_ = static_cast<uint8_t*>(m);
    if (mprotect(base_ + page_, page_, PROT_NONE) != 0) return;
    p_ = base_ + page_ - b.size();
    memcpy(p_, b.data(), b.size());
  }
  ~GuardedBytes() {
    if (base_) munmap(base_, 2 * page_);
  }
  const uint8_t* data() const { return p_; }

 private:
  size_t page_;
  uint8_t* base_;
  uint8_t* p_;
};

}  // namespace

// mutant dxl_master.cpp#u125 (off % e.size): an entry starting inside the
// block but ending past the bytes received reads 0, not the slot's stale bytes.
TEST(ReplyBlock, AnEntryEndingPastTheReceivedBytesReadsZero) {
  dxl::Reply r;
  memset(&r, 0, sizeof r);
  for (size_t i = 0; i < sizeof r.data; ++i) r.data[i] = 0x11;  // left over from a longer reply
  r.len = 4;  // 130..133 received
  EXPECT_EQ(0, r.value_in_block(x::PRESENT_POSITION, 130));  // 132..135: off 2, 2 + 4 > 4
  r.len = 2;  // 126..127 received
  EXPECT_EQ(0x1111, r.value_in_block(x::PRESENT_CURRENT, 126));  // 126..127 whole
  EXPECT_EQ(0, r.value_in_block(x::PRESENT_VELOCITY, 126));      // 128..131: off 2, nothing received
  r.len = 6;  // 130..135 received
  EXPECT_EQ(0x11111111, r.value_in_block(x::PRESENT_POSITION, 130));
}

// mutant dxl_master.cpp#u519 (the 32-bit sum for any byte count): above 429
// bytes, bytes * 10^7 no longer fits 32 bits; the wire time must not wrap.
TEST(WireTime, LongTransfersDoNotWrapThirtyTwoBits) {
  EXPECT_EQ(4000u, dxl::Master::wire_time_us(400, 1000000));
  EXPECT_EQ(4300u, dxl::Master::wire_time_us(430, 1000000));
  EXPECT_EQ(10000u, dxl::Master::wire_time_us(1000, 1000000));
  EXPECT_EQ(173612u, dxl::Master::wire_time_us(1000, 57600));  // 1e10 / 57600 = 173611.1
  EXPECT_EQ(100000000u, dxl::Master::wire_time_us(10000000, 1000000));
}

// mutant dxl_master_start.cpp#u1144 (break in the four-at-a-time loop of
// same_ids): comparing a list of fewer than four IDs with the kept request
// reads only those IDs of the caller's array, never past its end.
TEST_F(MasterEdges, TheKeptSyncReadComparesOnlyTheCallersIds) {
  GuardedBytes ids(Bytes{3, 5});
  ASSERT_NE(nullptr, ids.data());
  const Bytes request = build(0xFE, 0x82, {132, 0, 4, 0, 3, 5});
  for (int cycle = 0; cycle < 3; ++cycle) {  // encoded, then compared with the kept request
    port.sent.clear();
    ASSERT_TRUE(m.start_sync_read(x::PRESENT_POSITION, ids.data(), 2)) << cycle;
    EXPECT_EQ(request, port.sent) << cycle;
    m.abort();
  }
}

TEST_F(MasterEdges, TheKeptSyncWriteComparesOnlyTheCallersIds) {
  GuardedBytes ids(Bytes{7});
  ASSERT_NE(nullptr, ids.data());
  const int32_t goal[1] = {2048};
  Bytes body = {116, 0, 4, 0, 7};
  Bytes v = le32(2048);
  body.insert(body.end(), v.begin(), v.end());
  const Bytes packet = build(0xFE, 0x83, body);
  for (int cycle = 0; cycle < 3; ++cycle) {  // checked, then the list kept from the last cycle
    port.sent.clear();
    ASSERT_TRUE(m.start_sync_write(x::GOAL_POSITION, ids.data(), goal, 1)) << cycle;
    EXPECT_EQ(packet, port.sent) << cycle;
    for (int i = 0; i < 10 && m.busy(); ++i) poll_at(port.now + 1000);
    ASSERT_FALSE(m.busy()) << cycle;  // a broadcast write: no reply awaited
  }
}
