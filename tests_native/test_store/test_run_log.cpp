// The run log: CSV format, bounded card writes, a RAM buffer that drops
// (and counts) rather than blocks, numbering, keep-N, reading logs back.
#include <gtest/gtest.h>
#include "fake_fs.h"
#include "perseus_version.h"
#include "store_log.h"

namespace {

TelemetrySample sample(uint32_t i) {
  TelemetrySample s = {};
  s.t_ms = i * 10;
  s.cycle = i;
  s.phase = 2;
  s.goal[0] = 2048;
  s.goal[1] = 1024;
  s.goal[2] = 3072;
  s.goal[3] = 1025;
  s.present[0] = 2047;
  s.present[1] = -3;
  s.present[2] = 3070;
  s.present[3] = 1024;
  s.health = 15;
  s.sent = static_cast<uint8_t>(i % 2);
  return s;
}

// Services until idle (bounded), returns the number of calls.
int drain(RunLog& log, uint32_t max_bytes) {
  int calls = 0;
  while (!log.idle() && calls < 10000) {
    log.service(max_bytes);
    ++calls;
  }
  return calls;
}

std::string read_log(RunLog& log, const char* name) {
  std::string out;
  uint8_t buf[300];
  size_t got = 0;
  char err[120];
  for (uint32_t off = 0;; off += static_cast<uint32_t>(got)) {
    if (!log.read_chunk(name, off, buf, sizeof(buf), &got, err, sizeof(err))) return std::string("<error: ") + err + ">";
    if (got == 0) break;
    out.append(reinterpret_cast<char*>(buf), got);
  }
  return out;
}

}  // namespace

class RunLogTest : public ::testing::Test {
 protected:
  void SetUp() { ASSERT_TRUE(log.begin(&fs, 5, err, sizeof(err))) << err; }
  FakeFs fs;
  RunLog log;
  char err[120];
};

TEST_F(RunLogTest, SampleLineFormat) {
  char line[STORE_LOG_LINE_MAX];
  size_t n = RunLog::format_sample(sample(7), line, sizeof(line));
  EXPECT_STREQ("70,7,2,2048,1024,3072,1025,2047,-3,3070,1024,15,1\n", line);
  EXPECT_EQ(strlen(line), n);
  TelemetrySample big = {};
  big.t_ms = 4294967295u;
  big.cycle = 4294967295u;
  big.phase = 255;
  for (int c = 0; c < 4; ++c) {
    big.goal[c] = 65535;
    big.present[c] = -32768;
  }
  big.health = 255;
  big.sent = 1;
  n = RunLog::format_sample(big, line, sizeof(line));
  EXPECT_STREQ("4294967295,4294967295,255,65535,65535,65535,65535,-32768,-32768,-32768,-32768,255,1\n", line);
  EXPECT_EQ(0u, RunLog::format_sample(big, line, 20)) << "a line that does not fit is refused, not cut";
}

TEST_F(RunLogTest, WholeRunProducesTheCsvFile) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err))) << err;
  EXPECT_TRUE(fs.files.count("LOGS/R00001.CSV"));
  EXPECT_EQ(1u, log.current_number());
  for (uint32_t i = 0; i < 200; ++i) {
    ASSERT_TRUE(log.append(sample(i)));
    log.service(512);
  }
  EXPECT_FALSE(log.idle());
  ASSERT_TRUE(log.close_run());
  EXPECT_FALSE(log.append(sample(999))) << "closed: no more samples";
  drain(log, 512);
  EXPECT_TRUE(log.idle());
  std::string text = fs.text("LOGS/R00001.CSV");
  std::string want =
      "# PERSEUS run log R00001: trajectory PUSH, mode smooth\n"
      "# firmware " + std::string(perseus_fw_version()) + "\n"
      "t_ms,cycle,phase,goal_r0,goal_r1,goal_r2,goal_grip,present_r0,present_r1,present_r2,present_grip,health,sent\n";
  char line[STORE_LOG_LINE_MAX];
  for (uint32_t i = 0; i < 200; ++i) {
    RunLog::format_sample(sample(i), line, sizeof(line));
    want += line;
  }
  want += "# end: 200 samples, 0 dropped, 0 write errors\n";
  EXPECT_EQ(want, text);
  EXPECT_EQ(want, read_log(log, "R00001"));
  EXPECT_EQ(want, read_log(log, "r00001.csv"));
}

TEST_F(RunLogTest, ServiceDoesAtMostOneBoundedWrite) {
  ASSERT_TRUE(log.open_run("PUSH", "step", err, sizeof(err)));
  for (uint32_t i = 0; i < 30; ++i) ASSERT_TRUE(log.append(sample(i)));  // most of the 2 KB ring
  uint32_t before = log.buffered();
  ASSERT_GT(before, 1000u);
  size_t writes = fs.write_sizes.size();
  log.service(300);
  ASSERT_EQ(writes + 1, fs.write_sizes.size());
  EXPECT_EQ(300u, fs.write_sizes.back());
  EXPECT_EQ(before - 300, log.buffered());
  log.service(100000);
  ASSERT_EQ(writes + 2, fs.write_sizes.size());
  EXPECT_LE(fs.write_sizes.back(), static_cast<uint32_t>(PERSEUS_LOG_BUFFER));
  // every call, however the ring wraps, stays within max_bytes
  for (uint32_t i = 0; i < 3000; ++i) {
    log.append(sample(i));
    size_t w = fs.write_sizes.size();
    log.service(128);
    ASSERT_LE(fs.write_sizes.size(), w + 1);
    if (fs.write_sizes.size() > w) {
      ASSERT_LE(fs.write_sizes.back(), 128u);
    }
  }
}

TEST_F(RunLogTest, SmallAmountsWaitForASector) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_EQ(0u, log.buffered()) << "the header went to the card when the run opened";
  size_t writes = fs.write_sizes.size();
  for (uint32_t i = 0; i < 10; ++i) log.append(sample(i));
  ASSERT_LT(log.buffered(), 512u);
  log.service(4096);
  EXPECT_EQ(writes, fs.write_sizes.size()) << "under 512 bytes: wait";
  for (uint32_t i = 10; i < 20; ++i) log.append(sample(i));
  log.service(4096);
  EXPECT_EQ(writes + 1, fs.write_sizes.size()) << "over 512 bytes now";
  EXPECT_EQ(0u, log.buffered());
}

// issue 10 §6: a card that cannot take the log is told when the run opens,
// not found later as an empty log; no file is left and no number used up.
TEST_F(RunLogTest, FullCardRefusesTheRunsLogAtOpen) {
  fs.capacity = 60;  // room for part of the header line only
  EXPECT_FALSE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_STREQ("card full: cannot write LOGS/R00001.CSV", err);
  EXPECT_FALSE(log.running());
  EXPECT_EQ(0, log.count());
  EXPECT_FALSE(fs.exists("LOGS/R00001.CSV"));
  fs.capacity = static_cast<size_t>(-1);
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err))) << err;
  EXPECT_EQ(1u, log.current_number());
}

TEST_F(RunLogTest, ReadOnlyCardRefusesTheRunsLogAtOpen) {
  fs.read_only = true;
  EXPECT_FALSE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_STREQ("cannot create LOGS/R00001.CSV (card missing, full or read-only?)", err);
  EXPECT_EQ(0, log.count());
}

TEST_F(RunLogTest, HeaderWriteFailureRemovesTheFile) {
  fs.fail_at = fs.ops + 1;  // open_new, then the header's write fails
  EXPECT_FALSE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_STREQ("write failed on LOGS/R00001.CSV", err);
  EXPECT_FALSE(fs.exists("LOGS/R00001.CSV"));
}

// The card fills while the run goes on: counted, the last error kept, the
// rest given up once closed so the next run can start.
TEST_F(RunLogTest, CardThatFillsMidRunIsCountedAndGivenUp) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  const size_t header = fs.text("LOGS/R00001.CSV").size();
  ASSERT_GT(header, 100u);
  fs.capacity = header + 600;  // the only file on this card
  for (uint32_t i = 0; i < 40; ++i) {
    log.append(sample(i));
    log.service(512);
  }
  log.close_run();
  drain(log, 512);
  EXPECT_TRUE(log.idle());
  EXPECT_GT(log.write_errors(), 0u);
  EXPECT_GT(log.lost(), 0u);
  EXPECT_STREQ("card full: LOGS/R00001.CSV stopped growing", log.last_error());
  EXPECT_EQ(header + 600, fs.text("LOGS/R00001.CSV").size()) << "what fitted is on the card";
}

// issue store_log.cpp#u2559: a write that errors is "write failed", one cut short is "card full"
TEST_F(RunLogTest, MidRunWriteErrorIsAWriteFailureNotCardFull) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  for (uint32_t i = 0; i < 5; ++i) log.append(sample(i));
  fs.fail_at = fs.ops + 1;  // open_append, then the write fails outright
  fs.fail_mode = FakeFs::FAIL_ERROR;
  log.service(64);  // 5 lines are more than 64 bytes: one write of 64
  EXPECT_EQ(1u, log.write_errors());
  EXPECT_STREQ("write failed on LOGS/R00001.CSV", log.last_error());
}

TEST_F(RunLogTest, MidRunShortWriteIsCardFull) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  for (uint32_t i = 0; i < 5; ++i) log.append(sample(i));
  fs.fail_at = fs.ops + 1;  // open_append, then the write stops half way
  fs.fail_mode = FakeFs::FAIL_SHORT;
  log.service(64);  // 5 lines are more than 64 bytes: one write of 64
  EXPECT_EQ(1u, log.write_errors());
  EXPECT_STREQ("card full: LOGS/R00001.CSV stopped growing", log.last_error());
}

TEST_F(RunLogTest, FullBufferDropsAndCountsNeverBlocks) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  uint32_t accepted = 0;
  uint32_t refused = 0;
  for (uint32_t i = 0; i < 1000; ++i) {
    if (log.append(sample(i))) ++accepted;
    else ++refused;
  }
  EXPECT_GE(accepted, (PERSEUS_LOG_BUFFER - 80u - STORE_LOG_LINE_MAX) / STORE_LOG_LINE_MAX);  // a ring's worth
  EXPECT_EQ(1000u, accepted + refused);
  EXPECT_EQ(refused, log.dropped());
  EXPECT_LE(log.buffered(), static_cast<uint32_t>(PERSEUS_LOG_BUFFER));
  log.service(1024);
  EXPECT_TRUE(log.append(sample(5000))) << "room again after a write";
  log.close_run();
  drain(log, 1024);
  std::string text = fs.text("LOGS/R00001.CSV");
  char want[80];
  snprintf(want, sizeof(want), "# end: %u samples, %u dropped, 0 write errors\n", accepted + 1, refused);
  ASSERT_GT(text.size(), strlen(want));
  EXPECT_EQ(want, text.substr(text.size() - strlen(want)));
}

TEST_F(RunLogTest, NumbersContinueAfterTheHighestOnTheCard) {
  fs.put("LOGS/R00007.CSV", "old\n");
  fs.put("LOGS/R00003.CSV", "older\n");
  fs.put("LOGS/NOTES.TXT", "not a log\n");
  RunLog l2;
  ASSERT_TRUE(l2.begin(&fs, 10, err, sizeof(err)));
  EXPECT_EQ(2, l2.count());
  ASSERT_TRUE(l2.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_EQ(8u, l2.current_number());
  EXPECT_TRUE(fs.files.count("LOGS/R00008.CSV"));
  LogEntry e;
  ASSERT_TRUE(l2.entry(0, &e));
  EXPECT_STREQ("R00003", e.name);
  EXPECT_EQ(6u, e.size);
  ASSERT_TRUE(l2.entry(2, &e));
  EXPECT_STREQ("R00008", e.name);
  EXPECT_FALSE(l2.entry(3, &e));
  EXPECT_FALSE(l2.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_STREQ("the log of run R00008 is still being written", err);
}

TEST_F(RunLogTest, KeepsTheNewestN) {
  log.set_keep(3);
  for (int run = 0; run < 6; ++run) {
    ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err))) << err;
    log.append(sample(1));
    log.close_run();
    drain(log, 512);
  }
  EXPECT_EQ(3, log.count());
  std::vector<std::string> files = fs.in_dir("LOGS");
  std::vector<std::string> want = {"LOGS/R00004.CSV", "LOGS/R00005.CSV", "LOGS/R00006.CSV"};
  EXPECT_EQ(want, files);
  EXPECT_EQ("<error: no run log named 'R00001' (try `log` for the list)>", read_log(log, "R00001"));
  EXPECT_EQ("<error: no run log named 'X1' (try `log` for the list)>", read_log(log, "X1"));
  // and after a reset the numbering and the index come back from the card
  RunLog l2;
  ASSERT_TRUE(l2.begin(&fs, 3, err, sizeof(err)));
  EXPECT_EQ(3, l2.count());
  ASSERT_TRUE(l2.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_EQ(7u, l2.current_number());
  EXPECT_EQ(3, l2.count());
}

TEST_F(RunLogTest, LogKeepZeroMeansOff) {
  log.set_keep(0);
  EXPECT_FALSE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_STREQ("run logs are off (log_keep = 0)", err);
  EXPECT_FALSE(log.append(sample(1)));
  EXPECT_EQ(0u, log.dropped());
  EXPECT_TRUE(log.idle());
}

TEST_F(RunLogTest, FailingCardIsCountedAndClosingGivesUp) {
  ASSERT_TRUE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  for (uint32_t i = 0; i < 30; ++i) log.append(sample(i));
  fs.cut_at = fs.ops;  // the card dies: every later write fails
  log.service(512);
  EXPECT_EQ(1u, log.write_errors());
  EXPECT_NE(nullptr, strstr(log.last_error(), "LOGS/R00001.CSV")) << log.last_error();
  log.close_run();
  int calls = drain(log, 512);
  EXPECT_TRUE(log.idle());
  EXPECT_LE(calls, 10);
  EXPECT_GE(log.write_errors(), 5u);
}

TEST_F(RunLogTest, HostileNamesInTheHeaderAreCleaned) {
  ASSERT_TRUE(log.open_run("A,B\n", "x\x01y", err, sizeof(err)));
  log.close_run();
  drain(log, 512);
  std::string text = fs.text("LOGS/R00001.CSV");
  EXPECT_EQ(0u, text.find("# PERSEUS run log R00001: trajectory A?B?, mode x?y\n"));
}

// Printable ASCII is kept as it is, up to '~'; DEL and a comma are not.
TEST_F(RunLogTest, HeaderKeepsPrintableAsciiUpToTheTilde) {
  ASSERT_TRUE(log.open_run("A~Z", "x\x7fy", err, sizeof(err)));
  log.close_run();
  drain(log, 512);
  std::string text = fs.text("LOGS/R00001.CSV");
  EXPECT_EQ(0u, text.find("# PERSEUS run log R00001: trajectory A~Z, mode x?y\n")) << text.substr(0, 80);
}

// Only R#####.CSV files are run logs: an extension one letter off (either
// side of each letter of CSV) is another file, neither counted nor numbered.
TEST_F(RunLogTest, OnlyCsvFilesAreRunLogs) {
  for (const char* f : {"LOGS/R00009.CZV", "LOGS/R00008.ASV", "LOGS/R00007.DSV", "LOGS/R00006.CSW",
                        "LOGS/R00005.CSU", "LOGS/R00004.BSV", "LOGS/R00003.CRV", "LOGS/R00002.CTV"})
    fs.put(f, "not a log\n");
  RunLog l2;
  ASSERT_TRUE(l2.begin(&fs, 10, err, sizeof(err)));
  EXPECT_EQ(0, l2.count());
  ASSERT_TRUE(l2.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_EQ(1u, l2.current_number());
}

TEST(RunLogNoCard, NotReady) {
  FakeFs fs;
  fs.refuse_mkdir = true;
  RunLog log;
  char err[120];
  EXPECT_FALSE(log.begin(&fs, 5, err, sizeof(err)));
  EXPECT_STREQ("cannot create directory LOGS (no card, or write-protected?)", err);
  EXPECT_FALSE(log.open_run("PUSH", "smooth", err, sizeof(err)));
  EXPECT_STREQ("run log not ready (no card, or begin failed)", err);
  log.service(512);
  EXPECT_TRUE(log.idle());
}

// Before begin() (no card yet) the log holds nothing: the status it feeds
// shows no bytes waiting for the card.
TEST(RunLogFresh, NothingIsBufferedBeforeBegin) {
  RunLog fresh;
  EXPECT_EQ(0u, fresh.buffered());
  EXPECT_EQ(0u, fresh.samples());
}
