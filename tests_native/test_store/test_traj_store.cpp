// The trajectory store's behaviour, run on the fake card and on a real
// directory through native_fs (same tests, both file systems).
#include <gtest/gtest.h>
#include <memory>
#include "card.h"
#include "store_name.h"
#include "store_traj.h"
#include "test_util.h"

enum CardKind { FAKE, NATIVE };

class StoreTest : public ::testing::TestWithParam<CardKind> {
 protected:
  void SetUp() {
    if (GetParam() == FAKE) card.reset(new FakeCard());
    else card.reset(new NativeCard());
    ASSERT_TRUE(store.begin(card->fs(), err, sizeof(err))) << err;
  }
  // A fresh store on the same card, as after a reset.
  void reboot() {
    card->reset();
    store2.reset(new TrajStore());
    ASSERT_TRUE(store2->begin(card->fs(), err, sizeof(err))) << err;
  }
  std::unique_ptr<TestCard> card;
  TrajStore store;
  std::unique_ptr<TrajStore> store2;
  RecordingSink sink;
  char err[160];
  std::string msg;
};

TEST(StoreName, ValidNamesAreUpperCased) {
  char out[PERSEUS_NAME_MAX + 1];
  char e[100];
  const char* good[] = {"push", "A", "ABCDEFGH", "a_b-1", "Swing_2", "0", "--__"};
  const char* want[] = {"PUSH", "A", "ABCDEFGH", "A_B-1", "SWING_2", "0", "--__"};
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(store_name_normalize(good[i], out, e, sizeof(e))) << good[i];
    EXPECT_STREQ(want[i], out);
  }
}

TEST(StoreName, InvalidNamesAreNamedInTheMessage) {
  char out[PERSEUS_NAME_MAX + 1];
  char e[100];
  EXPECT_FALSE(store_name_normalize("TOO_LONG_NAME", out, e, sizeof(e)));
  EXPECT_STREQ("name 'TOO_LONG_NAME' is not 8.3 (1-8 of A-Z 0-9 _ -)", e);
  const char* bad[] = {"", "ABCDEFGHI", "a.b", "a b", "../x", "a/b", "p\xc3\xa9", "x\x01", "*"};
  for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); ++i) {
    EXPECT_FALSE(store_name_normalize(bad[i], out, e, sizeof(e))) << bad[i];
    EXPECT_NE(nullptr, strstr(e, "is not 8.3")) << e;
    for (const char* p = e; *p; ++p) EXPECT_TRUE(*p >= 0x20 && *p <= 0x7E) << "unprintable byte echoed";
  }
  EXPECT_FALSE(store_name_normalize(nullptr, out, e, sizeof(e)));
  EXPECT_STREQ("name '' is not 8.3 (1-8 of A-Z 0-9 _ -)", e);
}

TEST(StoreName, PathsAreUpperCase83) {
  EXPECT_TRUE(store_path_valid("TRAJ/PUSH.T0"));
  EXPECT_TRUE(store_path_valid("PERSEUS.CFG"));
  EXPECT_TRUE(store_path_valid("LOGS/R00001.CSV"));
  EXPECT_FALSE(store_path_valid("traj/push.t0"));
  EXPECT_FALSE(store_path_valid("TRAJ/PUSHPUSHX.T0"));
  EXPECT_FALSE(store_path_valid("TRAJ/PUSH.TXTX"));
  EXPECT_FALSE(store_path_valid("TRAJ//PUSH"));
  EXPECT_FALSE(store_path_valid("/TRAJ"));
  EXPECT_FALSE(store_path_valid("TRAJ/"));
  EXPECT_FALSE(store_path_valid("A.B.C"));
  EXPECT_FALSE(store_path_valid(""));
  EXPECT_FALSE(store_path_valid("TRAJ/.T0"));
}

// issue store_name.cpp#u492: a NUL inside the n bytes is no FAT character
TEST(StoreName, ANulByteInsideTheNameIsNot83) {
  EXPECT_TRUE(store_is_83("AB", 2));
  EXPECT_FALSE(store_is_83("A\0B", 3));
  EXPECT_FALSE(store_is_83("AB\0", 3));
  EXPECT_TRUE(store_is_83("AB.CS", 5));
  EXPECT_FALSE(store_is_83("AB.C\0", 5));
}

// issue store_traj.cpp#u3436: a load step with no load going says why it failed
TEST(StoreLoad, AStepWithoutALoadSaysSo) {
  FakeFs fs;
  TrajStore st;
  char err[160];
  ASSERT_TRUE(st.begin(&fs, err, sizeof(err))) << err;
  strcpy(err, "unchanged");
  EXPECT_EQ(TrajStore::STEP_FAILED, st.load_step(err, sizeof(err)));
  EXPECT_STREQ("no load in progress", err);
}

TEST(StoreCrc, MatchesZlibCheckValue) {
  EXPECT_EQ(0xCBF43926u, ref_crc32("123456789"));  // the reference the tests trust
}

TEST_P(StoreTest, FreshCardHasTrajDirAndNoEntries) {
  EXPECT_TRUE(store.ready());
  EXPECT_EQ(0, store.count());
  EXPECT_TRUE(card->fs()->exists("TRAJ"));
  StoreEntry e;
  EXPECT_FALSE(store.entry(0, &e));
}

TEST_P(StoreTest, UploadThenLoadRoundTrips) {
  std::string data = body(1300, 1);
  ASSERT_TRUE(upload(store, "push", data, sink, &msg)) << msg;
  char want[100];
  snprintf(want, sizeof(want), "stored PUSH: 1300 bytes, CRC-32 0x%08x, version 1", ref_crc32(data));
  EXPECT_EQ(want, msg);
  EXPECT_EQ(data, sink.data) << "the sink validated what the card holds";
  ASSERT_EQ(1, store.count());
  StoreEntry e;
  ASSERT_TRUE(store.entry(0, &e));
  EXPECT_STREQ("PUSH", e.name);
  EXPECT_EQ(1300u, e.size);
  EXPECT_EQ(ref_crc32(data), e.crc32);
  EXPECT_EQ(1u, e.seq);
  EXPECT_EQ(data, loaded(store, "Push"));
  std::vector<std::string> files = card->names("TRAJ");
  ASSERT_EQ(1u, files.size());
  EXPECT_EQ("PUSH.T0", files[0]);
  std::string raw = card->read("TRAJ/PUSH.T0");
  ASSERT_EQ(1340u, raw.size()) << "header record, content, commit record";
  const std::string record = store_record("PTH2", 1, 1300, ref_crc32(data));
  EXPECT_EQ(record, raw.substr(0, 20));
  EXPECT_EQ(data, raw.substr(20, 1300));
  EXPECT_EQ("PTC2" + record.substr(4, 12), raw.substr(1320, 16));
  EXPECT_EQ(store_record("PTC2", 1, 1300, ref_crc32(data)), raw.substr(1320));
}

TEST_P(StoreTest, ReplaceUsesTheOtherSlotAndRemovesTheOld) {
  ASSERT_TRUE(upload(store, "PUSH", body(500, 1), sink, &msg)) << msg;
  std::string v2 = body(700, 2);
  ASSERT_TRUE(upload(store, "PUSH", v2, sink, &msg)) << msg;
  EXPECT_NE(std::string::npos, msg.find("version 2"));
  std::vector<std::string> files = card->names("TRAJ");
  ASSERT_EQ(1u, files.size());
  EXPECT_EQ("PUSH.T1", files[0]);
  EXPECT_EQ(v2, loaded(store, "PUSH"));
  std::string v3 = body(300, 3);
  ASSERT_TRUE(upload(store, "push", v3, sink, &msg)) << msg;
  files = card->names("TRAJ");
  ASSERT_EQ(1u, files.size());
  EXPECT_EQ("PUSH.T0", files[0]);
  StoreEntry e;
  ASSERT_TRUE(store.find("PUSH", &e));
  EXPECT_EQ(3u, e.seq);
  EXPECT_EQ(v3, loaded(store, "PUSH"));
  reboot();
  ASSERT_TRUE(store2->find("push", &e));
  EXPECT_EQ(3u, e.seq);
  EXPECT_EQ(v3, loaded(*store2, "PUSH"));
  EXPECT_EQ(0, store2->recovered());
}

TEST_P(StoreTest, WrongCrcIsRefusedAndThePreviousStays) {
  std::string v1 = body(400, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string v2 = body(1300, 2);
  EXPECT_FALSE(upload(store, "PUSH", v2, sink, &msg, 100, 0x1234abcd, true));
  char want[100];
  snprintf(want, sizeof(want), "CRC-32 mismatch: declared 0x1234abcd, received 0x%08x", ref_crc32(v2));
  EXPECT_EQ(want, msg);
  EXPECT_FALSE(store.uploading());
  EXPECT_EQ(v1, loaded(store, "PUSH"));
  EXPECT_EQ(1u, card->names("TRAJ").size()) << "the rejected slot is removed";
}

TEST_P(StoreTest, ShortUploadIsASizeMismatch) {
  std::string v1 = body(400, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string v2 = body(1300, 2);
  ASSERT_TRUE(store.upload_begin("PUSH", 1300, ref_crc32(v2), err, sizeof(err))) << err;
  ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(v2.data()), 1200, err, sizeof(err))) << err;
  EXPECT_EQ(1200u, store.upload_received());
  EXPECT_FALSE(store.upload_commit(sink, err, sizeof(err)));
  EXPECT_STREQ("size mismatch: got 1200 of 1300 bytes", err);
  EXPECT_EQ(v1, loaded(store, "PUSH"));
  EXPECT_EQ(1u, card->names("TRAJ").size());
}

TEST_P(StoreTest, TooManyBytesIsASizeMismatch) {
  ASSERT_TRUE(store.upload_begin("PUSH", 10, 0, err, sizeof(err))) << err;
  const uint8_t data[11] = {0};
  EXPECT_FALSE(store.upload_write(data, 11, err, sizeof(err)));
  EXPECT_STREQ("size mismatch: got more than the declared 10 bytes", err);
  EXPECT_FALSE(store.uploading());
  EXPECT_EQ(0u, card->names("TRAJ").size());
  EXPECT_FALSE(store.upload_write(data, 1, err, sizeof(err)));
  EXPECT_STREQ("no upload in progress", err);
}

TEST_P(StoreTest, InvalidContentIsRefusedWithTheSinksMessage) {
  std::string v1 = body(400, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string v2 = body(900, 2) + "BAD" + body(300, 3);
  sink.refuse_word = "BAD";
  sink.finishes = 0;
  EXPECT_FALSE(upload(store, "PUSH", v2, sink, &msg));
  EXPECT_EQ("line 3: found 'BAD' (test sink refuses it)", msg);
  EXPECT_EQ(1, sink.finishes);
  EXPECT_EQ(v1, loaded(store, "PUSH"));
  EXPECT_EQ(1u, card->names("TRAJ").size());
  // a brand-new name that is refused leaves nothing behind
  EXPECT_FALSE(upload(store, "NEW", v2, sink, &msg));
  EXPECT_FALSE(store.exists("NEW"));
  EXPECT_EQ(1u, card->names("TRAJ").size());
}

TEST_P(StoreTest, AbortedUploadLeavesThePrevious) {
  std::string v1 = body(400, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string v2 = body(3000, 2);
  ASSERT_TRUE(store.upload_begin("PUSH", 3000, ref_crc32(v2), err, sizeof(err))) << err;
  ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(v2.data()), 1500, err, sizeof(err))) << err;
  // another upload cannot start meanwhile, nor can the name be deleted
  EXPECT_FALSE(store.upload_begin("OTHER", 10, 0, err, sizeof(err)));
  EXPECT_STREQ("an upload of 'PUSH' is in progress", err);
  EXPECT_FALSE(store.remove("push", err, sizeof(err)));
  EXPECT_STREQ("'PUSH' is being uploaded", err);
  EXPECT_EQ(v1, loaded(store, "PUSH")) << "readable during the upload";
  store.upload_abort();
  EXPECT_FALSE(store.uploading());
  EXPECT_EQ(v1, loaded(store, "PUSH"));
  EXPECT_EQ(1u, card->names("TRAJ").size());
}

TEST_P(StoreTest, UploadCutByAResetIsRecoveredAtBegin) {
  std::string v1 = body(400, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string v2 = body(3000, 2);
  ASSERT_TRUE(store.upload_begin("PUSH", 3000, ref_crc32(v2), err, sizeof(err))) << err;
  ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(v2.data()), 2000, err, sizeof(err))) << err;
  EXPECT_EQ(2u, card->names("TRAJ").size()) << "the partial slot is on the card";
  reboot();  // no abort: the board was reset mid-upload
  EXPECT_EQ(1, store2->recovered());
  EXPECT_EQ(1, store2->count());
  EXPECT_EQ(v1, loaded(*store2, "PUSH"));
  EXPECT_EQ(1u, card->names("TRAJ").size());
  ASSERT_TRUE(upload(*store2, "PUSH", v2, sink, &msg)) << msg;
  EXPECT_EQ(v2, loaded(*store2, "PUSH"));
}

TEST_P(StoreTest, DeleteRemovesBothSlots) {
  ASSERT_TRUE(upload(store, "PUSH", body(400, 1), sink, &msg)) << msg;
  ASSERT_TRUE(upload(store, "SWING", body(300, 2), sink, &msg)) << msg;
  ASSERT_TRUE(store.remove("push", err, sizeof(err))) << err;
  EXPECT_FALSE(store.exists("PUSH"));
  EXPECT_EQ(1, store.count());
  std::vector<std::string> files = card->names("TRAJ");
  ASSERT_EQ(1u, files.size());
  EXPECT_EQ("SWING.T0", files[0]);
  EXPECT_FALSE(store.remove("PUSH", err, sizeof(err)));
  EXPECT_STREQ("no trajectory named 'PUSH'", err);
  EXPECT_FALSE(store.remove("TOO_LONG_NAME", err, sizeof(err)));
  EXPECT_STREQ("name 'TOO_LONG_NAME' is not 8.3 (1-8 of A-Z 0-9 _ -)", err);
  EXPECT_EQ("<error: no trajectory named 'PUSH'>", loaded(store, "PUSH"));
  reboot();
  EXPECT_EQ(1, store2->count());
  EXPECT_FALSE(store2->exists("PUSH"));
  // a name deleted and uploaded again starts over at version 1
  ASSERT_TRUE(upload(*store2, "PUSH", body(100, 5), sink, &msg)) << msg;
  EXPECT_NE(std::string::npos, msg.find("version 1"));
}

TEST_P(StoreTest, ListingIsInNameOrder) {
  const char* names[] = {"ZETA", "alpha", "Mid_1", "B-2", "0START"};
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(upload(store, names[i], body(50 + i, i), sink, &msg)) << msg;
  ASSERT_EQ(5, store.count());
  const char* order[] = {"0START", "ALPHA", "B-2", "MID_1", "ZETA"};
  StoreEntry e;
  for (uint16_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(store.entry(i, &e));
    EXPECT_STREQ(order[i], e.name);
  }
  EXPECT_FALSE(store.entry(5, &e));
  reboot();
  ASSERT_EQ(5, store2->count());
  for (uint16_t i = 0; i < 5; ++i) {
    ASSERT_TRUE(store2->entry(i, &e));
    EXPECT_STREQ(order[i], e.name);
  }
}

TEST_P(StoreTest, ReadChunkReassemblesTheContent) {
  std::string data = body(1000, 7);
  ASSERT_TRUE(upload(store, "SHOW", data, sink, &msg)) << msg;
  std::string got;
  uint8_t buf[97];
  size_t n = 0;
  for (uint32_t off = 0;; off += static_cast<uint32_t>(n)) {
    ASSERT_TRUE(store.read_chunk("show", off, buf, sizeof(buf), &n, err, sizeof(err))) << err;
    if (n == 0) break;
    got.append(reinterpret_cast<char*>(buf), n);
  }
  EXPECT_EQ(data, got) << "the footer is never shown";
  ASSERT_TRUE(store.read_chunk("SHOW", 5000, buf, sizeof(buf), &n, err, sizeof(err)));
  EXPECT_EQ(0u, n);
  EXPECT_FALSE(store.read_chunk("NONE", 0, buf, sizeof(buf), &n, err, sizeof(err)));
  EXPECT_STREQ("no trajectory named 'NONE'", err);
}

TEST_P(StoreTest, SizeLimitsAndNamesAreCheckedAtBegin) {
  EXPECT_FALSE(store.upload_begin("PUSH", 0, 0, err, sizeof(err)));
  EXPECT_STREQ("size 0 is out of range (1..131072 bytes)", err);
  EXPECT_FALSE(store.upload_begin("PUSH", PERSEUS_STORE_MAX_BYTES + 1, 0, err, sizeof(err)));
  EXPECT_STREQ("size 131073 is out of range (1..131072 bytes)", err);
  EXPECT_FALSE(store.upload_begin("TOO_LONG_NAME", 10, 0, err, sizeof(err)));
  EXPECT_STREQ("name 'TOO_LONG_NAME' is not 8.3 (1-8 of A-Z 0-9 _ -)", err);
  EXPECT_FALSE(store.upload_commit(sink, err, sizeof(err)));
  EXPECT_STREQ("no upload in progress", err);
  EXPECT_EQ(0u, card->names("TRAJ").size());
}

TEST_P(StoreTest, CorruptedContentIsDetectedAtLoad) {
  std::string data = body(600, 4);
  ASSERT_TRUE(upload(store, "PUSH", data, sink, &msg)) << msg;
  std::string raw = card->read("TRAJ/PUSH.T0");
  raw[100] ^= 0x01;  // one bit rots on the card
  card->write("TRAJ/PUSH.T0", raw);
  reboot();
  EXPECT_TRUE(store2->exists("PUSH")) << "the footer is intact";
  std::string got = loaded(*store2, "PUSH");
  EXPECT_NE(std::string::npos, got.find("TRAJ/PUSH.T0 is corrupt: CRC-32 0x")) << got;
  EXPECT_NE(std::string::npos, got.find("committed as")) << got;
}

TEST_P(StoreTest, BeginKeepsTheNewerOfTwoCommittedSlotsAndDropsJunk) {
  std::string v1 = body(200, 1);
  std::string v2 = body(250, 2);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string old_slot = card->read("TRAJ/PUSH.T0");
  ASSERT_TRUE(upload(store, "PUSH", v2, sink, &msg)) << msg;
  // as if removing the old slot had failed: both committed slots present
  card->write("TRAJ/PUSH.T0", old_slot);
  // an uncommitted slot of another name and files that are not the store's
  card->write("TRAJ/GHOST.T1", "half an upl");
  card->write("TRAJ/README.TXT", "hello");
  card->write("TRAJ/GHOST.T2", "not a slot");
  reboot();
  EXPECT_EQ(2, store2->recovered());
  ASSERT_EQ(1, store2->count());
  StoreEntry e;
  ASSERT_TRUE(store2->find("PUSH", &e));
  EXPECT_EQ(2u, e.seq);
  EXPECT_EQ(v2, loaded(*store2, "PUSH"));
  std::vector<std::string> files = card->names("TRAJ");
  std::vector<std::string> want = {"GHOST.T2", "PUSH.T1", "README.TXT"};
  EXPECT_EQ(want, files);
}

TEST_P(StoreTest, FooterWithBadCrcIsNotCommitted) {
  std::string v1 = body(200, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string raw = card->read("TRAJ/PUSH.T0");
  raw[raw.size() - 9] ^= 0x40;  // the footer's length field: its own CRC no longer checks
  card->write("TRAJ/PUSH.T0", raw);
  reboot();
  EXPECT_EQ(0, store2->count());
  EXPECT_EQ(1, store2->recovered());
}

// Both slots committed (v1 in T0, v2 in T1, as if removing the old one had
// failed), then one fault put into the newer slot: v1 must be current again.
// Each case has exactly one fault, so each check is needed on its own
// (issue 14 §2: deleting the record CRC check failed no test).
class StoreRecordFault : public StoreTest {
 protected:
  // Uploads v1 and v2, restores v1's slot; returns v2's slot file.
  std::string two_committed_slots() {
    EXPECT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
    std::string old_slot = card->read("TRAJ/PUSH.T0");
    EXPECT_TRUE(upload(store, "PUSH", v2, sink, &msg)) << msg;
    card->write("TRAJ/PUSH.T0", old_slot);
    return card->read("TRAJ/PUSH.T1");
  }
  // After a reboot: v1 current, the faulty slot removed.
  void expect_older_current(const std::string& what) {
    reboot();
    StoreEntry e;
    ASSERT_TRUE(store2->find("PUSH", &e)) << what;
    EXPECT_EQ(1u, e.seq) << what << ": the faulty slot was taken as committed";
    EXPECT_EQ(v1, loaded(*store2, "PUSH")) << what;
    EXPECT_EQ(1, store2->recovered()) << what;
    EXPECT_EQ(std::vector<std::string>{"PUSH.T0"}, card->names("TRAJ")) << what;
  }
  std::string v1 = body(200, 1);
  std::string v2 = body(250, 2);
};

TEST_P(StoreRecordFault, BothSlotsIntactTheNewerWins) {
  two_committed_slots();
  reboot();
  StoreEntry e;
  ASSERT_TRUE(store2->find("PUSH", &e));
  EXPECT_EQ(2u, e.seq);
  EXPECT_EQ(v2, loaded(*store2, "PUSH"));
}

TEST_P(StoreRecordFault, CommitRecordWhoseOnlyFaultIsItsCrc) {
  std::string raw = two_committed_slots();
  raw[raw.size() - 1] ^= 0x01;  // the commit record's own CRC; magic, sequence, length all right
  card->write("TRAJ/PUSH.T1", raw);
  expect_older_current("commit record CRC");
}

TEST_P(StoreRecordFault, HeaderWhoseOnlyFaultIsItsCrc) {
  std::string raw = two_committed_slots();
  raw[19] ^= 0x01;  // the header record's own CRC
  card->write("TRAJ/PUSH.T1", raw);
  expect_older_current("header CRC");
}

TEST_P(StoreRecordFault, CommitRecordWhoseOnlyFaultIsItsSequence) {
  std::string raw = two_committed_slots();
  // sequence 7 in a commit record whose own CRC checks: the header says 2
  raw.replace(raw.size() - 20, 20, store_record(raw.substr(raw.size() - 20, 4), 7, 250, ref_crc32(v2)));
  card->write("TRAJ/PUSH.T1", raw);
  expect_older_current("commit record sequence");
}

// The commit record's content CRC is one bit off from the header's, its own
// CRC checks: header and commit disagree on the content, so the slot is not
// committed (issue 25: a compare of 8 bytes instead of 12 left the CRC out).
TEST_P(StoreRecordFault, CommitRecordWhoseOnlyFaultIsItsContentCrc) {
  std::string raw = two_committed_slots();
  raw.replace(raw.size() - 20, 20, store_record(raw.substr(raw.size() - 20, 4), 2, 250, ref_crc32(v2) ^ 1u));
  card->write("TRAJ/PUSH.T1", raw);
  expect_older_current("commit record content CRC");
}

TEST_P(StoreRecordFault, SequenceChangedWithoutItsCrc) {
  std::string raw = two_committed_slots();
  put_le32(raw, raw.size() - 16, 7);  // the CRC no longer checks
  card->write("TRAJ/PUSH.T1", raw);
  expect_older_current("sequence without CRC");
}

TEST_P(StoreRecordFault, CommitRecordOneByteLate) {
  std::string raw = two_committed_slots();
  raw.insert(20 + 100, "x");  // one byte more than the header declares
  card->write("TRAJ/PUSH.T1", raw);
  expect_older_current("length");
}

// issue 10 §3: upload bytes ending in a well-formed commit record (at a card
// write), cut by a reset: the previous version stays current.
TEST_P(StoreTest, ForgedCommitInTheDataIsNotCommittedAfterAReset) {
  std::string v1 = body(400, 1);
  ASSERT_TRUE(upload(store, "PUSH", v1, sink, &msg)) << msg;
  std::string raw = card->read("TRAJ/PUSH.T0");
  const std::string magic = raw.substr(raw.size() - 20, 4);
  const uint32_t before = static_cast<uint32_t>(raw.size() - v1.size() - 20);  // bytes before the content
  std::string v2 = body(3000, 2);
  const uint32_t crc = 0x5EED5EEDu;  // declared; the reset comes before it is checked
  v2.replace(512 - 20, 20, store_record(magic, 1000, before + 512 - 20, crc));
  v2.replace(1024 - 20, 20, store_record(magic, 2, 3000, crc));  // the store's own record, early
  v2.replace(1536 - 20, 20, store_record("PTS1", 1000, before + 1536 - 20, crc));
  ASSERT_TRUE(store.upload_begin("PUSH", 3000, crc, err, sizeof(err))) << err;
  // two card writes: the file ends in the store's own record, 1976 bytes early
  ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(v2.data()), 1024, err, sizeof(err))) << err;
  ASSERT_EQ(store_record(magic, 2, 3000, crc), card->read("TRAJ/PUSH.T1").substr(20 + 1024 - 20));
  reboot();  // no abort: the board was reset mid-upload
  StoreEntry e;
  ASSERT_TRUE(store2->find("PUSH", &e)) << "the good version was deleted";
  EXPECT_EQ(1u, e.seq);
  EXPECT_EQ(v1, loaded(*store2, "PUSH"));
  EXPECT_EQ(1, store2->recovered());
  EXPECT_EQ(std::vector<std::string>{"PUSH.T0"}, card->names("TRAJ"));
}

// A card written by firmware from before the header (content + "PTS1"
// footer) keeps its trajectories: listed, loaded, and replaced as usual.
TEST_P(StoreTest, SlotsFromBeforeTheHeaderAreStillRead) {
  std::string v1 = body(300, 4);
  card->write("TRAJ/OLD.T1", v1 + store_record("PTS1", 5, 300, ref_crc32(v1)));
  reboot();
  StoreEntry e;
  ASSERT_TRUE(store2->find("OLD", &e));
  EXPECT_EQ(5u, e.seq);
  EXPECT_EQ(300u, e.size);
  EXPECT_EQ(v1, loaded(*store2, "OLD"));
  uint8_t buf[64];
  size_t n = 0;
  ASSERT_TRUE(store2->read_chunk("OLD", 280, buf, sizeof(buf), &n, err, sizeof(err))) << err;
  EXPECT_EQ(v1.substr(280), std::string(reinterpret_cast<char*>(buf), n));
  std::string v2 = body(200, 5);
  ASSERT_TRUE(upload(*store2, "OLD", v2, sink, &msg)) << msg;
  EXPECT_NE(std::string::npos, msg.find("version 6")) << msg;
  EXPECT_EQ(std::vector<std::string>{"OLD.T0"}, card->names("TRAJ"));
  EXPECT_EQ(v2, loaded(*store2, "OLD"));
}

TEST_P(StoreTest, ManyTrajectoriesUpToTheIndexSize) {
  char name[9];
  for (int i = 0; i < PERSEUS_STORE_MAX_TRAJ; ++i) {
    snprintf(name, sizeof(name), "T%03d", i);
    ASSERT_TRUE(upload(store, name, body(20, i), sink, &msg)) << msg;
  }
  EXPECT_EQ(PERSEUS_STORE_MAX_TRAJ, store.count());
  EXPECT_FALSE(store.upload_begin("ONEMORE", 10, 0, err, sizeof(err)));
  EXPECT_STREQ("store full: 64 trajectories (delete one first)", err);
  ASSERT_TRUE(upload(store, "T005", body(30, 99), sink, &msg)) << "replacing still works: " << msg;
  reboot();
  EXPECT_EQ(PERSEUS_STORE_MAX_TRAJ, store2->count());
  EXPECT_EQ(body(30, 99), loaded(*store2, "T005"));
}

TEST_P(StoreTest, LargestFileRoundTrips) {
  std::string data = body(PERSEUS_STORE_MAX_BYTES, 3);
  ASSERT_TRUE(upload(store, "BIG", data, sink, &msg, 1460)) << msg;
  EXPECT_EQ(data, loaded(store, "BIG"));
}

INSTANTIATE_TEST_SUITE_P(Cards, StoreTest, ::testing::Values(FAKE, NATIVE),
                         [](const ::testing::TestParamInfo<CardKind>& i) {
                           return std::string(i.param == FAKE ? "Fake" : "Native");
                         });
INSTANTIATE_TEST_SUITE_P(Cards, StoreRecordFault, ::testing::Values(FAKE, NATIVE),
                         [](const ::testing::TestParamInfo<CardKind>& i) {
                           return std::string(i.param == FAKE ? "Fake" : "Native");
                         });

// --- the commit and the load in slices (loop() calls each step once)

// A sink that counts what each step gives it, and settles in `settles` calls.
class SliceSink : public RecordingSink {
 public:
  size_t largest_feed = 0;
  int settles_left = 0;
  int feeds = 0;
  bool feed(const char* d, size_t n) {
    ++feeds;
    if (n > largest_feed) largest_feed = n;
    return RecordingSink::feed(d, n);
  }
  bool settle() {
    if (settles_left == 0) return true;
    --settles_left;
    return false;
  }
};

// Starts an upload of data as name and writes every byte (no commit yet).
void write_all(TrajStore& st, const char* name, const std::string& data) {
  char e[160] = "";
  ASSERT_TRUE(st.upload_begin(name, static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e)) << e;
  ASSERT_TRUE(st.upload_write(reinterpret_cast<const uint8_t*>(data.data()), data.size(), e, sizeof e)) << e;
}

TEST_P(StoreTest, CommitStepsAreBoundedAndTheLastOneStores) {
  std::string data = body(5000, 4);
  write_all(store, "PUSH", data);
  SliceSink s;
  s.settles_left = 7;
  int steps = 0;
  TrajStore::Step r;
  while ((r = store.upload_commit_step(s, err, sizeof err)) == TrajStore::STEP_MORE) {
    ++steps;
    ASSERT_TRUE(store.committing());
    ASSERT_FALSE(store.exists("PUSH")) << "listed before its commit record";
    ASSERT_LT(steps, 10000);
  }
  ASSERT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_LE(s.largest_feed, (size_t)PERSEUS_CHECK_SLICE_BYTES);
  EXPECT_GE(steps, (int)(data.size() / PERSEUS_CHECK_SLICE_BYTES) + 7) << "every slice and settle a call of its own";
  EXPECT_EQ(data, s.data);
  EXPECT_EQ(1, s.finishes);
  EXPECT_TRUE(store.exists("PUSH"));
  EXPECT_FALSE(store.committing());
}

TEST_P(StoreTest, ResetMidCommitKeepsTheOldVersion) {
  ASSERT_TRUE(upload(store, "PUSH", body(300, 1), sink, &msg)) << msg;
  std::string neu = body(3000, 2);
  write_all(store, "PUSH", neu);
  SliceSink s;
  for (int i = 0; i < 20; ++i) ASSERT_EQ(TrajStore::STEP_MORE, store.upload_commit_step(s, err, sizeof err));
  reboot();  // power cut: the new slot has no commit record
  EXPECT_EQ(1u, store2->recovered());
  StoreEntry e;
  ASSERT_TRUE(store2->find("PUSH", &e));
  EXPECT_EQ(1u, e.seq);
  EXPECT_EQ(body(300, 1), loaded(*store2, "PUSH"));
}

TEST_P(StoreTest, AbortMidCommitDropsTheNewSlotAndFreesTheReader) {
  ASSERT_TRUE(upload(store, "PUSH", body(300, 1), sink, &msg)) << msg;
  write_all(store, "PUSH", body(3000, 2));
  SliceSink s;
  for (int i = 0; i < 5; ++i) ASSERT_EQ(TrajStore::STEP_MORE, store.upload_commit_step(s, err, sizeof err));
  store.upload_abort();
  EXPECT_FALSE(store.committing());
  EXPECT_FALSE(store.uploading());
  EXPECT_EQ(body(300, 1), loaded(store, "PUSH")) << "the reader is free, the old version whole";
}

// Only the file being loaded is protected: another one is deleted as usual.
TEST_P(StoreTest, WhileOneFileIsLoadedAnotherCanBeDeleted) {
  ASSERT_TRUE(upload(store, "PUSH", body(3000, 1), sink, &msg)) << msg;
  ASSERT_TRUE(upload(store, "OTHER", body(300, 2), sink, &msg)) << msg;
  SliceSink run;
  ASSERT_TRUE(store.load_begin("push", run, err, sizeof err)) << err;
  ASSERT_EQ(TrajStore::STEP_MORE, store.load_step(err, sizeof err));
  ASSERT_TRUE(store.loading());
  EXPECT_TRUE(store.remove("OTHER", err, sizeof err)) << err;
  StoreEntry e;
  EXPECT_FALSE(store.find("OTHER", &e));
  TrajStore::Step r;
  while ((r = store.load_step(err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  EXPECT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_EQ(body(3000, 1), run.data);
}

TEST_P(StoreTest, OneReaderAtATimeAndNoDeleteOfTheFileBeingLoaded) {
  ASSERT_TRUE(upload(store, "PUSH", body(3000, 1), sink, &msg)) << msg;
  SliceSink run;
  ASSERT_TRUE(store.load_begin("push", run, err, sizeof err)) << err;
  ASSERT_EQ(TrajStore::STEP_MORE, store.load_step(err, sizeof err));
  EXPECT_TRUE(store.loading());
  EXPECT_FALSE(store.remove("PUSH", err, sizeof err));
  EXPECT_STREQ("'PUSH' is being read for a run", err);
  SliceSink other;
  EXPECT_FALSE(store.load_begin("PUSH", other, err, sizeof err));
  EXPECT_STREQ("card busy: loading 'PUSH'; try again", err);
  // an upload's check waits for the load
  write_all(store, "NEW", body(500, 3));
  SliceSink up;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(TrajStore::STEP_MORE, store.upload_commit_step(up, err, sizeof err));
  EXPECT_EQ(0, up.begins) << "not started while the load holds the reader";
  TrajStore::Step r;
  while ((r = store.load_step(err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  ASSERT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_EQ(body(3000, 1), run.data);
  while ((r = store.upload_commit_step(up, err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  EXPECT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_TRUE(store.remove("PUSH", err, sizeof err)) << err;
}

// --- the check alongside the upload (issue 23 section 5)

// Writes data in pieces of `piece` bytes; after each, the check takes every
// slice it can (loop() calls upload_check_step once per call). The sink never
// sees a byte before it is on the card.
void write_checking(TrajStore& st, const std::string& data, size_t piece, SliceSink& s, int* slices) {
  char e[160] = "";
  for (size_t at = 0; at < data.size(); at += piece) {
    size_t n = std::min(piece, data.size() - at);
    ASSERT_TRUE(st.upload_write(reinterpret_cast<const uint8_t*>(data.data() + at), n, e, sizeof e)) << e;
    while (st.upload_check_behind()) {
      st.upload_check_step();
      ++*slices;
      ASSERT_LE(s.data.size(), at + n);
      ASSERT_EQ(data.substr(0, s.data.size()), s.data) << "the check reads the upload's own bytes, in order";
      ASSERT_LT(*slices, 100000);
    }
    EXPECT_EQ(st.upload_checked(), s.data.size());
    EXPECT_GE(s.data.size() + STORE_WRITE_CHUNK, at + n) << "it caught up with what is on the card";
  }
}

TEST_P(StoreTest, TheCheckAlongsideTheUploadLeavesLittleForTheCommit) {
  std::string data = body(25003, 5);
  char e[160] = "";
  ASSERT_TRUE(store.upload_begin("BIG", static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e)) << e;
  SliceSink s;
  ASSERT_TRUE(store.upload_check_begin(s));
  EXPECT_TRUE(store.upload_checking());
  EXPECT_FALSE(store.committing());
  EXPECT_FALSE(store.upload_check_begin(s)) << "one check at a time";
  int slices = 0;
  write_checking(store, data, 97, s, &slices);
  EXPECT_LE(s.largest_feed, (size_t)PERSEUS_CHECK_SLICE_BYTES);
  size_t before = s.data.size();
  s.settles_left = 3;
  int steps = 0;
  TrajStore::Step r;
  while ((r = store.upload_commit_step(s, err, sizeof err)) == TrajStore::STEP_MORE) {
    ++steps;
    ASSERT_TRUE(store.committing());
    ASSERT_FALSE(store.exists("BIG")) << "listed before its commit record";
  }
  ASSERT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_EQ(data, s.data);
  EXPECT_EQ(1, s.begins) << "the commit went on with the check, not from the first byte";
  EXPECT_EQ(1, s.finishes);
  // after the last byte: the unflushed tail (< one write chunk), the settles, the
  // CRC-only read of the whole file (STORE_REREAD_BYTES a step) and the first step
  EXPECT_LT(data.size() - before, (size_t)STORE_WRITE_CHUNK);
  int reread = (int)((data.size() + STORE_REREAD_BYTES - 1) / STORE_REREAD_BYTES);
  EXPECT_LE(steps, (int)((data.size() - before) / PERSEUS_CHECK_SLICE_BYTES) + 2 + 3 + reread + 1);
  EXPECT_LT(steps, (int)(data.size() / PERSEUS_CHECK_SLICE_BYTES) / 10) << "a tenth of checking it all at the end";
  EXPECT_TRUE(store.exists("BIG"));
  EXPECT_EQ(data, loaded(store, "BIG"));
}

// The last write fills a sector: the check has read it all before the commit.
TEST_P(StoreTest, AnUploadOfWholeSectorsIsCheckedOnceToTheEnd) {
  for (int refuse = 0; refuse < 2; ++refuse) {
    std::string data = body(4 * STORE_WRITE_CHUNK, 9 + refuse);
    if (refuse) data.replace(700, 3, "BAD");
    char e[160] = "";
    const char* name = refuse ? "SECTB" : "SECTA";
    ASSERT_TRUE(store.upload_begin(name, static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e)) << e;
    SliceSink s;
    s.refuse_word = "BAD";
    ASSERT_TRUE(store.upload_check_begin(s));
    for (size_t at = 0; at < data.size(); at += 128) {
      ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(data.data() + at), 128, e, sizeof e)) << e;
      for (int i = 0; i < 100 && store.upload_check_behind(); ++i) store.upload_check_step();
    }
    EXPECT_FALSE(store.upload_check_behind()) << "all read before the commit";
    EXPECT_EQ(data.size(), store.upload_checked());
    if (!refuse) {
      EXPECT_EQ(data, s.data);
    }
    for (int i = 0; i < 5; ++i) store.upload_check_step();  // nothing left to take: no harm
    EXPECT_TRUE(store.upload_checking());
    TrajStore::Step r;
    while ((r = store.upload_commit_step(s, err, sizeof err)) == TrajStore::STEP_MORE) {
    }
    EXPECT_EQ(refuse ? TrajStore::STEP_FAILED : TrajStore::STEP_DONE, r) << err;
    EXPECT_EQ(1, s.begins) << "not started over at the commit";
    EXPECT_EQ(1, s.finishes);
    EXPECT_EQ(!refuse, store.exists(name));
  }
}

TEST_P(StoreTest, TheCheckAlongsideTheUploadStillReportsARefusalAndKeepsTheOldVersion) {
  ASSERT_TRUE(upload(store, "PUSH", body(300, 1), sink, &msg)) << msg;
  std::string data = body(4000, 6);
  data.replace(2500, 3, "BAD");
  char e[160] = "";
  ASSERT_TRUE(store.upload_begin("PUSH", static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e)) << e;
  SliceSink s;
  s.refuse_word = "BAD";
  ASSERT_TRUE(store.upload_check_begin(s));
  int slices = 0;
  char w[160] = "";
  for (size_t at = 0; at < data.size(); at += 200) {
    size_t n = std::min<size_t>(200, data.size() - at);
    ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(data.data() + at), n, w, sizeof w)) << w;
    while (store.upload_check_behind() && ++slices < 100000) store.upload_check_step();
  }
  EXPECT_TRUE(s.refused) << "refused while the bytes still came";
  TrajStore::Step r;
  while ((r = store.upload_commit_step(s, err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  EXPECT_EQ(TrajStore::STEP_FAILED, r);
  EXPECT_STREQ("line 3: found 'BAD' (test sink refuses it)", err);
  EXPECT_FALSE(store.uploading());
  StoreEntry en;
  ASSERT_TRUE(store.find("PUSH", &en));
  EXPECT_EQ(1u, en.seq);
  EXPECT_EQ(body(300, 1), loaded(store, "PUSH"));
}

// A run's load takes the reader from the check; the commit starts the check over.
TEST_P(StoreTest, ADroppedCheckStartsOverAtTheCommit) {
  ASSERT_TRUE(upload(store, "OTHER", body(900, 2), sink, &msg)) << msg;
  std::string data = body(3000, 7);
  char e[160] = "";
  ASSERT_TRUE(store.upload_begin("NEW", static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e)) << e;
  SliceSink s;
  ASSERT_TRUE(store.upload_check_begin(s));
  int slices = 0;
  write_checking(store, data.substr(0, 1500), 100, s, &slices);
  ASSERT_GT(s.data.size(), 0u);
  store.upload_check_drop();
  EXPECT_FALSE(store.upload_checking());
  EXPECT_FALSE(store.upload_check_behind());
  SliceSink run;
  ASSERT_TRUE(store.load_begin("OTHER", run, err, sizeof err)) << err;
  EXPECT_FALSE(store.upload_check_begin(s)) << "the load holds the reader";
  TrajStore::Step r;
  while ((r = store.load_step(err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  ASSERT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_EQ(body(900, 2), run.data);
  ASSERT_TRUE(store.upload_write(reinterpret_cast<const uint8_t*>(data.data() + 1500), data.size() - 1500, e, sizeof e))
      << e;
  while ((r = store.upload_commit_step(s, err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  ASSERT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_EQ(2, s.begins);
  EXPECT_EQ(data, s.data) << "checked whole, from the first byte";
}

// The card changed under the check (a fault): the read-back CRC still catches it.
TEST_P(StoreTest, TheCheckAlongsideTheUploadKeepsTheReadBackCrc) {
  std::string data = body(2000, 8);
  char e[160] = "";
  ASSERT_TRUE(store.upload_begin("PUSH", static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e)) << e;
  SliceSink s;
  ASSERT_TRUE(store.upload_check_begin(s));
  int slices = 0;
  write_checking(store, data, 250, s, &slices);
  // a byte the check has already read changes on the card (a later write gone astray)
  ASSERT_GT(s.data.size(), 1000u);
  std::string file = card->read("TRAJ/PUSH.T0");
  file[STORE_RECORD_BYTES + 1000] ^= 0x20;
  card->write("TRAJ/PUSH.T0", file);
  TrajStore::Step r;
  while ((r = store.upload_commit_step(s, err, sizeof err)) == TrajStore::STEP_MORE) {
  }
  EXPECT_EQ(TrajStore::STEP_FAILED, r);
  EXPECT_NE(nullptr, strstr(err, "read-back CRC-32 mismatch")) << err;
  EXPECT_FALSE(store.exists("PUSH"));
}

// --- a slot that changed on the card after begin() listed it (issue 25)

// Cut short behind the store's back: the load says how many content bytes
// the card still has of how many were committed.
TEST_P(StoreTest, ALoadOfAFileCutShortSaysHowMuchIsLeft) {
  std::string data = body(600, 4);
  ASSERT_TRUE(upload(store, "PUSH", data, sink, &msg)) << msg;
  std::string raw = card->read("TRAJ/PUSH.T0");
  ASSERT_EQ(data.size() + 2 * STORE_RECORD_BYTES, raw.size());
  card->write("TRAJ/PUSH.T0", raw.substr(0, STORE_RECORD_BYTES + 250));
  EXPECT_EQ("<error: TRAJ/PUSH.T0 is truncated: 250 of 600 content bytes>", loaded(store, "PUSH"));
  // shorter than the header: none of the content is left
  card->write("TRAJ/PUSH.T0", raw.substr(0, 7));
  EXPECT_EQ("<error: TRAJ/PUSH.T0 is truncated: 0 of 600 content bytes>", loaded(store, "PUSH"));
}

// A card that cannot tell a file's size: the load does not take the file as whole.
TEST(StoreCard, ALoadIsRefusedWhenTheCardCannotTellTheSize) {
  FakeFs fs;
  TrajStore st;
  char err[160] = "";
  ASSERT_TRUE(st.begin(&fs, err, sizeof err)) << err;
  RecordingSink s;
  std::string msg;
  ASSERT_TRUE(upload(st, "PUSH", body(600, 4), s, &msg)) << msg;
  fs.size_fails = true;
  RecordingSink run;
  EXPECT_FALSE(st.load("PUSH", run, err, sizeof err));
  EXPECT_NE(nullptr, strstr(err, "TRAJ/PUSH.T0")) << err;
  EXPECT_FALSE(st.loading());
}

// --- the reader shared by a load and an upload's check (issue 25)

TEST_P(StoreTest, NoUploadHasReceivedNothing) {
  TrajStore fresh;
  EXPECT_EQ(0u, fresh.upload_received());
  EXPECT_EQ(0u, store.upload_received());
}

// Ending a load (a run stopped while its file was read) ends that, and
// leaves an upload's check that holds the reader going.
TEST_P(StoreTest, AbortingALoadLeavesAnUploadsCheckAlone) {
  std::string data = body(3000, 3);
  ASSERT_TRUE(store.upload_begin("NEW", static_cast<uint32_t>(data.size()), ref_crc32(data), err, sizeof err)) << err;
  SliceSink s;
  ASSERT_TRUE(store.upload_check_begin(s));
  store.load_abort();
  EXPECT_TRUE(store.upload_checking());
  int slices = 0;
  write_checking(store, data, 500, s, &slices);
  EXPECT_GT(slices, 0);
  ASSERT_TRUE(store.upload_commit(s, err, sizeof err)) << err;
  EXPECT_EQ(data, s.data);
}

// loop() services the check and the commit in the same calls: once the
// commit has begun, the check's step leaves the reader to it, so the sink
// sees every byte once and the commit stores.
TEST_P(StoreTest, TheChecksStepLeavesTheReaderToTheCommit) {
  std::string data = body(5000, 6);
  ASSERT_TRUE(store.upload_begin("NEW", static_cast<uint32_t>(data.size()), ref_crc32(data), err, sizeof err)) << err;
  SliceSink s;
  ASSERT_TRUE(store.upload_check_begin(s));
  int slices = 0;
  write_checking(store, data, 700, s, &slices);
  TrajStore::Step r;
  int steps = 0;
  do {
    store.upload_check_step();
    r = store.upload_commit_step(s, err, sizeof err);
    ASSERT_LT(++steps, 10000);
  } while (r == TrajStore::STEP_MORE);
  ASSERT_EQ(TrajStore::STEP_DONE, r) << err;
  EXPECT_EQ(data, s.data);
  EXPECT_EQ(1, s.finishes);
  EXPECT_EQ(data, loaded(store, "NEW"));
}

// The commit's CRC-only read takes STORE_REREAD_BYTES a call even when the
// card hands back a sector one byte short: the short read costs no call.
namespace {
struct RereadRun {
  int steps = 0;
  long first_reread_read = -1;   // index of the first read of the first call that read many times
  std::string msg;
};
RereadRun commit_checked(const std::string& data, long short_read_at) {
  RereadRun out;
  FakeFs fs;
  TrajStore st;
  char e[160] = "";
  if (!st.begin(&fs, e, sizeof e)) {
    out.msg = e;
    return out;
  }
  fs.short_read_at = short_read_at;
  SliceSink s;
  st.upload_begin("NEW", static_cast<uint32_t>(data.size()), ref_crc32(data), e, sizeof e);
  st.upload_check_begin(s);
  int slices = 0;
  write_checking(st, data, 512, s, &slices);
  TrajStore::Step r;
  do {
    const long before = fs.reads;
    r = st.upload_commit_step(s, e, sizeof e);
    if (out.first_reread_read < 0 && fs.reads - before > 2) out.first_reread_read = before;
    ++out.steps;
  } while (r == TrajStore::STEP_MORE && out.steps < 10000);
  out.msg = r == TrajStore::STEP_DONE ? "stored" : e;
  return out;
}
}  // namespace

TEST(StoreCard, ACommitsReReadUsesItsWholeBudgetAfterAShortRead) {
  const std::string data = body(2 * STORE_REREAD_BYTES, 8);
  RereadRun plain = commit_checked(data, -1);
  ASSERT_EQ("stored", plain.msg);
  ASSERT_GE(plain.first_reread_read, 0) << "no call read the card more than twice";
  RereadRun shorted = commit_checked(data, plain.first_reread_read);
  ASSERT_EQ("stored", shorted.msg);
  EXPECT_EQ(plain.steps, shorted.steps);
}
