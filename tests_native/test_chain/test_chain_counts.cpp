// The chain's counters at their ends: the exchange count of a new chain, the
// corrupt-reply count where it saturates, and scan results that a second
// scan replaces rather than adds to. Native host tests against the fake bus.
#include <gtest/gtest.h>

#include "chain_rig.h"

using namespace chaintest;

TEST_F(ChainTest, ANewChainHasMadeNoExchanges) {
  EXPECT_EQ(0u, rig.chain.exchanges());
  rig.bring_up();
  rig.torque_on();
  const uint32_t before = rig.chain.exchanges();
  ASSERT_TRUE(rig.next_fresh());
  ASSERT_TRUE(rig.next_fresh());
  EXPECT_EQ(before + 2, rig.chain.exchanges());
}

// Every bad reply adds a whole count (2 units) up to 500 units: 250 replies.
TEST_F(ChainTest, CorruptCountSaturatesAt250) {
  rig.bring_up();
  rig.torque_on();
  ASSERT_TRUE(rig.next_fresh());
  rig.bus.servo(2).corrupt = 400;
  int most = 0;
  for (int i = 0; i < 300; ++i) {
    ASSERT_TRUE(rig.next_fresh());
    if (rig.fb.corrupt[1] > most) most = rig.fb.corrupt[1];
  }
  EXPECT_FALSE(rig.fb.read_ok[1]);
  EXPECT_EQ(250, most);
  EXPECT_EQ(250, rig.fb.corrupt[1]);
}

TEST_F(ChainTest, ASecondScanReplacesTheFirstsHits) {
  ChainJobResult r = rig.run_job(JOB_SCAN);
  ASSERT_TRUE(r.ok) << r.message;
  const ChainScanHit* hits = nullptr;
  ASSERT_EQ(4, rig.chain.scan_hits(&hits));
  rig.bus.unplug(4);
  r = rig.run_job(JOB_SCAN);
  ASSERT_TRUE(r.ok) << r.message;
  ASSERT_EQ(3, rig.chain.scan_hits(&hits));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(i + 1, hits[i].id) << i;
  // another job keeps the last scan's hits
  r = rig.run_job(JOB_TORQUE_OFF);
  EXPECT_EQ(3, rig.chain.scan_hits(&hits));
}
