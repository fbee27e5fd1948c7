// A trajectory under a name of the longest length (8, file "ABCDEFGH.T0",
// 11 characters) is found again by a fresh store after a reset. Native host
// test (GoogleTest) on the fake card.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "card.h"
#include "store_traj.h"
#include "test_util.h"

TEST(StoreLongName, ALongestNameIsIndexedAfterAReset) {
  FakeCard card;
  std::unique_ptr<TrajStore> st(new TrajStore());
  char err[160];
  ASSERT_TRUE(st->begin(card.fs(), err, sizeof err)) << err;
  RecordingSink sink;
  std::string msg;
  const std::string data = body(400, 1);
  ASSERT_TRUE(upload(*st, "ABCDEFGH", data, sink, &msg)) << msg;
  card.reset();
  std::unique_ptr<TrajStore> again(new TrajStore());
  ASSERT_TRUE(again->begin(card.fs(), err, sizeof err)) << err;
  StoreEntry e;
  EXPECT_TRUE(again->find("ABCDEFGH", &e));
  EXPECT_EQ(1, again->count());
  EXPECT_EQ(data, loaded(*again, "ABCDEFGH"));
}
