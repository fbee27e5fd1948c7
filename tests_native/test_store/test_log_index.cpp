// The run-log index and its error texts at their edges: logs listed by the
// card in any order are kept in number order; a write that went through but
// whose close failed is a write failure, not a full card; a path without an
// extension. Native host tests (GoogleTest) over the fake card.
#include <gtest/gtest.h>

#include <string>

#include "fake_fs.h"
#include "store_log.h"
#include "store_name.h"

namespace {

// A card whose directory listing comes newest first (FAT lists in the order
// the entries were made, which need not be the numbers' order).
class ReversedListFs : public FakeFs {
 public:
  bool list(const char* dir, uint16_t index, char* name, uint32_t cap, uint32_t* size) {
    uint16_t n = 0;
    char tmp[32];
    while (FakeFs::list(dir, n, tmp, sizeof tmp, nullptr)) ++n;
    if (index >= n) return false;
    return FakeFs::list(dir, (uint16_t)(n - 1 - index), name, cap, size);
  }
};

TelemetrySample sample(uint32_t i) {
  TelemetrySample s = {};
  s.t_ms = i * 10;
  s.cycle = i;
  return s;
}

}  // namespace

TEST(RunLogIndex, LogsListedOutOfOrderAreKeptInNumberOrder) {
  ReversedListFs fs;
  fs.dirs.insert("LOGS");
  const char* names[] = {"LOGS/R00002.CSV", "LOGS/R00005.CSV", "LOGS/R00007.CSV", "LOGS/R00011.CSV"};
  for (const char* n : names) fs.files[n] = std::vector<uint8_t>(10, 'x');
  RunLog log;
  char err[120];
  ASSERT_TRUE(log.begin(&fs, 10, err, sizeof err)) << err;
  ASSERT_EQ(4, log.count());
  const uint32_t want[4] = {2, 5, 7, 11};
  for (uint16_t i = 0; i < 4; ++i) {
    LogEntry e;
    ASSERT_TRUE(log.entry(i, &e));
    EXPECT_EQ(want[i], e.number) << "entry " << i;
    EXPECT_EQ(10u, e.size) << "entry " << i;
  }
}

// The samples were written whole, the close (the sync to the card) failed.
TEST(RunLogIndex, CloseThatFailsAfterAWholeWriteIsAWriteFailure) {
  FakeFs fs;
  RunLog log;
  char err[120];
  ASSERT_TRUE(log.begin(&fs, 5, err, sizeof err)) << err;
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof err)) << err;
  for (uint32_t i = 0; i < 3; ++i) ASSERT_TRUE(log.append(sample(i)));
  log.close_run();
  fs.fail_at = fs.ops + 2;  // open_append, write, then close's sync fails
  log.service(4096);
  EXPECT_EQ(1u, log.write_errors());
  EXPECT_STREQ("write failed on LOGS/R00001.CSV", log.last_error());
}

TEST(StorePathJoin, NoExtensionNoDot) {
  char out[32];
  EXPECT_TRUE(store_path_join(out, sizeof out, "TRAJ", "PUSH", nullptr));
  EXPECT_STREQ("TRAJ/PUSH", out);
  EXPECT_TRUE(store_path_join(out, sizeof out, "TRAJ", "PUSH", ""));
  EXPECT_STREQ("TRAJ/PUSH", out);
  EXPECT_TRUE(store_path_join(out, sizeof out, nullptr, "PUSH", "T0"));
  EXPECT_STREQ("PUSH.T0", out);
}
