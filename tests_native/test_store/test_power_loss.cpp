// Atomic replace, proven exhaustively on the fake card: a failure or a power
// loss at EVERY mutating operation of an upload or a delete leaves either the
// old or the new version, byte for byte, and never a partial file listed.
#include <gtest/gtest.h>
#include "fake_fs.h"
#include "store_log.h"
#include "store_traj.h"
#include "test_util.h"

namespace {

const char* mode_name(FakeFs::CutMode m) {
  return m == FakeFs::CUT_CLEAN ? "clean" : m == FakeFs::CUT_TORN ? "torn write" : "unsynced lost";
}

// A card holding PUSH = old (if not empty), with the store's directory made.
FakeFs card_with(const std::string& old) {
  FakeFs fs;
  TrajStore st;
  RecordingSink sink;
  char err[160];
  EXPECT_TRUE(st.begin(&fs, err, sizeof(err)));
  if (!old.empty()) {
    EXPECT_TRUE(upload(st, "PUSH", old, sink));
  }
  fs.ops = 0;
  fs.write_sizes.clear();
  return fs;
}

// Mutating operations a full upload of data takes on a card like base.
long ops_of_upload(const FakeFs& base, const std::string& data) {
  FakeFs fs = base;
  TrajStore st;
  RecordingSink sink;
  char err[160];
  st.begin(&fs, err, sizeof(err));
  long before = fs.ops;
  EXPECT_TRUE(upload(st, "PUSH", data, sink));
  return fs.ops - before;
}

// After the reset: PUSH is old or new exactly, and the card holds one slot
// (or none, when there was no old version and the new one did not commit).
// Returns 0 = old, 1 = new.
int check_after_reset(FakeFs& fs, const std::string& old, const std::string& neu, const std::string& where) {
  fs.power_cycle();
  TrajStore st;
  char err[160];
  EXPECT_TRUE(st.begin(&fs, err, sizeof(err))) << where << ": " << err;
  std::vector<std::string> files = fs.in_dir("TRAJ");
  if (!st.exists("PUSH")) {
    EXPECT_TRUE(old.empty()) << where << ": the previous version was lost";
    EXPECT_EQ(0, st.count()) << where;
    EXPECT_EQ(0u, files.size()) << where << ": a stale slot is left";
    return 0;
  }
  EXPECT_EQ(1, st.count()) << where;
  EXPECT_EQ(1u, files.size()) << where << ": stale slot not recovered";
  std::string got = loaded(st, "PUSH");
  StoreEntry e;
  st.find("PUSH", &e);
  if (got == old) return 0;
  EXPECT_EQ(neu, got) << where << ": neither the old nor the new version";
  EXPECT_EQ(neu.size(), e.size) << where;
  return 1;
}

}  // namespace

class PowerLoss : public ::testing::TestWithParam<FakeFs::CutMode> {};

TEST_P(PowerLoss, AtEveryWriteOfAReplace) {
  const std::string old = body(1100, 1);
  const std::string neu = body(1700, 2);  // several 512-byte flushes
  FakeFs base = card_with(old);
  long total = ops_of_upload(base, neu);
  ASSERT_GT(total, 6);
  int last = 0;
  int olds = 0;
  for (long k = 0; k <= total; ++k) {
    FakeFs fs = base;
    fs.cut_at = fs.ops + k;
    fs.cut_mode = GetParam();
    TrajStore st;
    RecordingSink sink;
    char err[160];
    st.begin(&fs, err, sizeof(err));
    upload(st, "PUSH", neu, sink);  // fails from the cut on
    std::string where = std::string(mode_name(GetParam())) + " cut at write " + std::to_string(k) + "/" +
                        std::to_string(total);
    int v = check_after_reset(fs, old, neu, where);
    EXPECT_GE(v, last) << where << ": went back to the old version after a later cut";
    last = v;
    olds += v == 0;
    // and the store works on that card afterwards
    TrajStore again;
    again.begin(&fs, err, sizeof(err));
    const std::string third = body(333, 3);
    EXPECT_TRUE(upload(again, "PUSH", third, sink)) << where;
    EXPECT_EQ(third, loaded(again, "PUSH")) << where;
  }
  EXPECT_GT(olds, 0);
  EXPECT_EQ(1, last) << "a cut after the last write keeps the new version";
}

TEST_P(PowerLoss, AtEveryWriteOfAFirstUpload) {
  const std::string neu = body(1300, 5);
  FakeFs base = card_with("");
  long total = ops_of_upload(base, neu);
  int last = 0;
  for (long k = 0; k <= total; ++k) {
    FakeFs fs = base;
    fs.cut_at = fs.ops + k;
    fs.cut_mode = GetParam();
    TrajStore st;
    RecordingSink sink;
    char err[160];
    st.begin(&fs, err, sizeof(err));
    upload(st, "PUSH", neu, sink);
    std::string where = std::string(mode_name(GetParam())) + " cut at write " + std::to_string(k);
    int v = check_after_reset(fs, "", neu, where);
    EXPECT_GE(v, last) << where;
    last = v;
  }
  EXPECT_EQ(1, last);
}

TEST_P(PowerLoss, AtEveryWriteOfADelete) {
  // The hard case: two committed slots on the card while the store runs
  // (removing the old slot after a replace failed). A delete cut anywhere
  // must never bring the older version back.
  const std::string old = body(800, 1);
  const std::string current = body(900, 2);
  FakeFs base = card_with(old);
  long upload_ops = ops_of_upload(base, current);
  bool gone_seen = false;
  int cases = 0;
  for (long k = 0; k < 6; ++k) {
    FakeFs fs = base;
    TrajStore st;
    RecordingSink sink;
    char err[160];
    ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
    fs.fail_at = fs.ops + upload_ops - 1;  // the replace's last operation: removing the old slot
    ASSERT_TRUE(upload(st, "PUSH", current, sink));
    ASSERT_EQ(2u, fs.in_dir("TRAJ").size()) << "both committed slots are on the card";
    fs.cut_at = fs.ops + k;
    fs.cut_mode = GetParam();
    bool removed = st.remove("PUSH", err, sizeof(err));
    fs.power_cycle();
    TrajStore after;
    ASSERT_TRUE(after.begin(&fs, err, sizeof(err)));
    if (after.exists("PUSH")) {
      EXPECT_FALSE(removed) << "cut at " << k << ": deleted, yet listed after the reset";
      EXPECT_FALSE(gone_seen) << "cut at " << k << ": came back";
      EXPECT_EQ(current, loaded(after, "PUSH")) << "cut at " << k << ": an older version came back";
    } else {
      gone_seen = true;
      EXPECT_EQ(0u, fs.in_dir("TRAJ").size()) << "cut at " << k;
    }
    ++cases;
  }
  EXPECT_TRUE(gone_seen);
  EXPECT_EQ(6, cases);
}

TEST_P(PowerLoss, DuringBeginRecoveryItself) {
  const std::string old = body(700, 1);
  FakeFs base = card_with(old);
  {
    TrajStore st;
    char err[160];
    st.begin(&base, err, sizeof(err));
    std::string partial = body(300, 9);
    st.upload_begin("PUSH", 2000, 0, err, sizeof(err));
    st.upload_write(reinterpret_cast<const uint8_t*>(partial.data()), partial.size(), err, sizeof(err));
    st.upload_write(reinterpret_cast<const uint8_t*>(partial.data()), partial.size(), err, sizeof(err));
    base.put("TRAJ/OTHER.T1", "stale");
  }
  for (long k = 0; k < 4; ++k) {
    FakeFs fs = base;
    fs.cut_at = fs.ops + k;
    fs.cut_mode = GetParam();
    TrajStore st;
    char err[160];
    st.begin(&fs, err, sizeof(err));
    EXPECT_EQ(0, check_after_reset(fs, old, "", "recovery cut at " + std::to_string(k)));
  }
}

namespace {

// Upload data that carries well-formed commit records ending at each
// 512-byte card write, each with a higher sequence than the card's: with the
// commit magic the store itself writes (read off a committed slot) and the
// old footer-only "PTS1" one; claiming the length of the bytes before it,
// or the declared length, or the exact record the store would append.
std::string forged_upload(const FakeFs& card, const std::string& old, uint32_t declared, uint32_t declared_crc) {
  std::string slot;
  for (std::map<std::string, std::vector<uint8_t> >::const_iterator it = card.files.begin(); it != card.files.end();
       ++it)
    if (it->first.compare(0, 10, "TRAJ/PUSH.") == 0) slot.assign(it->second.begin(), it->second.end());
  EXPECT_GT(slot.size(), old.size());
  const std::string magic = slot.substr(slot.size() - 20, 4);  // the commit record ends the slot
  const uint32_t content_at = static_cast<uint32_t>(slot.size() - old.size() - 20);
  std::string data = body(declared, 7);
  for (uint32_t end = 512, k = 0; end <= declared; end += 512, ++k) {
    std::string r;
    switch (k % 4) {
      case 0: r = store_record("PTS1", 1000, content_at + end - 20, 0); break;
      case 1: r = store_record(magic, 1000, content_at + end - 20, 0); break;
      case 2: r = store_record(magic, 2, declared, declared_crc); break;  // the record the store would write
      default: r = store_record(magic, 1000, declared, declared_crc); break;
    }
    data.replace(end - 20, 20, r);
  }
  return data;
}

}  // namespace

// issue 10 §3: an upload whose bytes end (at a card write) in a well-formed
// commit record, cut by a reset, must not become the current version, and the
// good version must not be deleted at the next boot. Cut at every write.
TEST_P(PowerLoss, ForgedCommitInTheUploadNeverCommits) {
  const std::string old = body(1100, 1);
  FakeFs base = card_with(old);
  const uint32_t declared = 4 * 512 + 100;
  // the reset comes before the commit, so the declared CRC need not match the
  // bytes: the records carry the declared one, as the store's would
  const uint32_t crc = 0x5EED5EEDu;
  const std::string data = forged_upload(base, old, declared, crc);
  ASSERT_EQ(declared, data.size());
  long total = 0;
  {
    FakeFs fs = base;
    TrajStore st;
    RecordingSink sink;
    char err[160];
    st.begin(&fs, err, sizeof(err));
    long before = fs.ops;
    std::string msg;
    EXPECT_FALSE(upload(st, "PUSH", data, sink, &msg, 100, crc, true));
    EXPECT_EQ(0u, msg.find("CRC-32 mismatch: declared 0x5eed5eed")) << msg;
    total = fs.ops - before;
  }
  ASSERT_GT(total, 8);
  for (long k = 0; k <= total; ++k) {
    FakeFs fs = base;
    fs.cut_at = fs.ops + k;
    fs.cut_mode = GetParam();
    TrajStore st;
    RecordingSink sink;
    char err[160];
    st.begin(&fs, err, sizeof(err));
    upload(st, "PUSH", data, sink, 0, 100, crc, true);
    std::string where = std::string(mode_name(GetParam())) + " cut at write " + std::to_string(k) + "/" +
                        std::to_string(total);
    fs.power_cycle();
    TrajStore after;
    ASSERT_TRUE(after.begin(&fs, err, sizeof(err))) << where;
    StoreEntry e;
    ASSERT_TRUE(after.find("PUSH", &e)) << where << ": the good version was deleted";
    EXPECT_EQ(1u, e.seq) << where << ": a forged version is current";
    EXPECT_EQ(old, loaded(after, "PUSH")) << where;
    EXPECT_EQ(1u, fs.in_dir("TRAJ").size()) << where << ": stale slot not recovered";
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, PowerLoss,
                         ::testing::Values(FakeFs::CUT_CLEAN, FakeFs::CUT_TORN, FakeFs::CUT_LOSE_UNSYNCED),
                         [](const ::testing::TestParamInfo<FakeFs::CutMode>& i) {
                           return std::string(i.param == FakeFs::CUT_CLEAN ? "Clean"
                                              : i.param == FakeFs::CUT_TORN ? "Torn" : "LoseUnsynced");
                         });

// A write that fails (power stays on) at any operation: the upload reports
// it, the previous version stays current, nothing partial remains listed.
TEST(StoreFaults, FailedWriteAtEveryOperation) {
  const std::string old = body(900, 1);
  const std::string neu = body(1600, 2);
  FakeFs base = card_with(old);
  long total = ops_of_upload(base, neu);
  for (int mode = 0; mode < 2; ++mode) {
    for (long k = 0; k < total; ++k) {
      FakeFs fs = base;
      TrajStore st;
      RecordingSink sink;
      char err[160];
      ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
      fs.fail_at = fs.ops + k;
      fs.fail_mode = mode ? FakeFs::FAIL_SHORT : FakeFs::FAIL_ERROR;
      std::string msg;
      bool ok = upload(st, "PUSH", neu, sink, &msg);
      std::string where = "failure at op " + std::to_string(k) + (mode ? " (short write)" : "");
      std::string got = loaded(st, "PUSH");
      if (ok) {
        EXPECT_EQ(neu, got) << where;  // only the old slot's removal can fail harmlessly
      } else {
        EXPECT_EQ(old, got) << where << ": " << msg;
        EXPECT_FALSE(msg.empty()) << where;
        EXPECT_TRUE(msg.find("write failed at byte") != std::string::npos ||
                    msg.find("card full") != std::string::npos ||
                    msg.find("cannot create") != std::string::npos)
            << where << ": " << msg;
        EXPECT_EQ(1, st.count()) << where;
      }
      EXPECT_FALSE(st.uploading()) << where;
      TrajStore after;
      ASSERT_TRUE(after.begin(&fs, err, sizeof(err)));
      EXPECT_EQ(1u, fs.in_dir("TRAJ").size()) << where << ": leftover slot after recovery";
      EXPECT_EQ(ok ? neu : old, loaded(after, "PUSH")) << where;
    }
  }
}

TEST(StoreFaults, ShortWriteSaysCardFullAtTheByte) {
  FakeFs fs = card_with("");
  TrajStore st;
  RecordingSink sink;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  // ops: open_new, write (header), close(sync), then the first flush: open_append, write...
  fs.fail_at = fs.ops + 4;
  fs.fail_mode = FakeFs::FAIL_SHORT;
  std::string msg;
  EXPECT_FALSE(upload(st, "PUSH", body(1300, 1), sink, &msg));
  EXPECT_EQ("card full: write stopped at byte 256", msg);
}

TEST(StoreFaults, FailedWriteNamesTheByte) {
  FakeFs fs = card_with("");
  TrajStore st;
  RecordingSink sink;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  fs.fail_at = fs.ops + 7;  // the second flush's write (after the header and the first flush)
  std::string msg;
  EXPECT_FALSE(upload(st, "PUSH", body(1300, 1), sink, &msg));
  EXPECT_EQ("write failed at byte 512 of TRAJ/PUSH.T0", msg);
}

// issue store_traj.cpp#u4260: a header write that errors (-1) is a write failure, not a full card
TEST(StoreFaults, HeaderWriteErrorIsAWriteFailureNotCardFull) {
  FakeFs fs = card_with("");
  TrajStore st;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  fs.fail_at = fs.ops + 1;  // open_new, then the header's write fails outright
  fs.fail_mode = FakeFs::FAIL_ERROR;
  EXPECT_FALSE(st.upload_begin("PUSH", 100, 0, err, sizeof(err)));
  EXPECT_STREQ("write failed at byte 0 of TRAJ/PUSH.T0 (header)", err);
  EXPECT_FALSE(st.uploading());
  EXPECT_EQ(0u, fs.in_dir("TRAJ").size());
}

TEST(StoreFaults, ShortHeaderWriteIsCardFull) {
  FakeFs fs = card_with("");
  TrajStore st;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  fs.fail_at = fs.ops + 1;  // open_new, then the header's write stops half way
  fs.fail_mode = FakeFs::FAIL_SHORT;
  EXPECT_FALSE(st.upload_begin("PUSH", 100, 0, err, sizeof(err)));
  EXPECT_STREQ("card full: cannot write the header of TRAJ/PUSH.T0", err);
  EXPECT_EQ(0u, fs.in_dir("TRAJ").size());
}

// issue store_traj.cpp#u5890: a commit record that does not read back commits nothing
TEST(StoreFaults, CommitRecordThatDoesNotReadBackIsNotCommitted) {
  const std::string old = body(500, 1);
  const std::string neu = body(1000, 2);
  FakeFs base = card_with(old);
  // the reads a whole commit takes, counted on a copy of the card: the last
  // one is the commit record's, read back by read_slot()
  long commit_reads = 0;
  {
    FakeFs dry = base;
    TrajStore st;
    RecordingSink sink;
    char err[160];
    ASSERT_TRUE(st.begin(&dry, err, sizeof(err)));
    ASSERT_TRUE(st.upload_begin("PUSH", 1000, ref_crc32(neu), err, sizeof(err)));
    ASSERT_TRUE(st.upload_write(reinterpret_cast<const uint8_t*>(neu.data()), neu.size(), err, sizeof(err)));
    long before = dry.reads;
    ASSERT_TRUE(st.upload_commit(sink, err, sizeof(err))) << err;
    commit_reads = dry.reads - before;
    ASSERT_GE(commit_reads, 3);
  }
  FakeFs fs = base;
  TrajStore st;
  RecordingSink sink;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  ASSERT_TRUE(st.upload_begin("PUSH", 1000, ref_crc32(neu), err, sizeof(err)));
  ASSERT_TRUE(st.upload_write(reinterpret_cast<const uint8_t*>(neu.data()), neu.size(), err, sizeof(err)));
  fs.fail_read_at = fs.reads + commit_reads - 1;
  EXPECT_FALSE(st.upload_commit(sink, err, sizeof(err)));
  EXPECT_STREQ("commit record of TRAJ/PUSH.T1 did not read back", err);
  EXPECT_FALSE(st.uploading());
  EXPECT_EQ(old, loaded(st, "PUSH"));
  std::vector<std::string> left = fs.in_dir("TRAJ");
  ASSERT_EQ(1u, left.size());
  EXPECT_EQ("TRAJ/PUSH.T0", left[0]);
}

TEST(StoreFaults, ReadBackFailureDuringVerifyAborts) {
  const std::string old = body(500, 1);
  FakeFs fs = card_with(old);
  TrajStore st;
  RecordingSink sink;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  const std::string neu = body(1000, 2);
  ASSERT_TRUE(st.upload_begin("PUSH", 1000, ref_crc32(neu), err, sizeof(err)));
  ASSERT_TRUE(st.upload_write(reinterpret_cast<const uint8_t*>(neu.data()), neu.size(), err, sizeof(err)));
  fs.fail_read_at = fs.reads + 2;
  EXPECT_FALSE(st.upload_commit(sink, err, sizeof(err)));
  EXPECT_STREQ("read failed at byte 512 of TRAJ/PUSH.T1", err);
  EXPECT_EQ(old, loaded(st, "PUSH"));
  EXPECT_EQ(1u, fs.in_dir("TRAJ").size());
}

TEST(StoreFaults, NoCardMeansNotReady) {
  FakeFs fs;
  fs.refuse_mkdir = true;
  TrajStore st;
  char err[160];
  EXPECT_FALSE(st.begin(&fs, err, sizeof(err)));
  EXPECT_STREQ("cannot create directory TRAJ (no card, or write-protected?)", err);
  EXPECT_FALSE(st.ready());
  EXPECT_FALSE(st.upload_begin("PUSH", 10, 0, err, sizeof(err)));
  EXPECT_STREQ("store not ready (no card, or begin failed)", err);
  RecordingSink sink;
  EXPECT_FALSE(st.load("PUSH", sink, err, sizeof(err)));
  EXPECT_STREQ("store not ready (no card, or begin failed)", err);
}

TEST(StoreFaults, UploadAndRunLogShareTheCard) {
  // The card allows one writer: the store and the log never hold one across calls.
  FakeFs fs;
  TrajStore st;
  RunLog log;
  RecordingSink sink;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err)));
  ASSERT_TRUE(log.begin(&fs, 5, err, sizeof(err)));
  ASSERT_TRUE(log.open_run("SWING", "smooth", err, sizeof(err))) << err;
  const std::string neu = body(5000, 3);
  ASSERT_TRUE(st.upload_begin("PUSH", 5000, ref_crc32(neu), err, sizeof(err)));
  TelemetrySample s = {};
  for (size_t off = 0; off < neu.size(); off += 250) {
    ASSERT_TRUE(st.upload_write(reinterpret_cast<const uint8_t*>(neu.data() + off), 250, err, sizeof(err))) << err;
    for (int i = 0; i < 10; ++i) {
      s.cycle++;
      log.append(s);
    }
    log.service(512);
  }
  ASSERT_TRUE(st.upload_commit(sink, err, sizeof(err))) << err;
  log.close_run();
  for (int i = 0; i < 100 && !log.idle(); ++i) log.service(512);
  EXPECT_TRUE(log.idle());
  EXPECT_EQ(0u, log.write_errors());
  EXPECT_EQ(neu, loaded(st, "PUSH"));
}
