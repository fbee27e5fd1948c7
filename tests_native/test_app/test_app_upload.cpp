// Uploads over the console into the store, behind the device's checks; list,
// show and delete.
#include "app_rig.h"

namespace apptest {
namespace {

TEST_F(AppTest, UploadIsStoredListedAndShown) {
  ASSERT_TRUE(rig.boot());
  std::string data = wave_file();
  std::string r = rig.put("wave", data);
  EXPECT_TRUE(starts(r, "ok stored")) << r;
  EXPECT_TRUE(has(r, "version=1 waypoints=3 planned_ms=2000 format=ptrj")) << r;
  Reply l = rig.command("list");
  ASSERT_TRUE(l.ok()) << l.all();
  ASSERT_EQ(1u, l.data.size()) << l.all();
  EXPECT_EQ("WAVE size=" + std::to_string(data.size()) + " version=1 crc32=" + hex8(ref_crc32(data)), l.data[0]);
  EXPECT_EQ("ok 1 trajectory", l.final_line);
  Reply s = rig.command("show WAVE");
  ASSERT_TRUE(s.ok()) << s.all();
  std::string shown;
  for (size_t i = 0; i < s.data.size(); ++i) shown += s.data[i] + "\n";
  EXPECT_EQ(data, shown);
  EXPECT_TRUE(has(s.final_line, "9 lines torque=ok (worst R1 10%)")) << s.final_line;
}

TEST_F(AppTest, InvalidSecondVersionIsRefusedAndTheFirstStays) {
  ASSERT_TRUE(rig.boot());
  std::string good = wave_file();
  ASSERT_TRUE(starts(rig.put("WAVE", good), "ok stored"));
  // R1 beyond +90 deg (3072)
  std::string bad = ptrj({{0, 2148, 2048, 2048, 500}, {1000, 2148, 3100, 2048, 500}});
  std::string r = rig.put_replace("WAVE", bad);
  EXPECT_TRUE(starts(r, "error upload")) << r;
  EXPECT_TRUE(has(r, "R1")) << "names the channel: " << r;
  EXPECT_TRUE(has(r, "3100")) << "names the value: " << r;
  EXPECT_TRUE(has(r, "unchanged")) << r;
  Reply l = rig.command("list");
  ASSERT_EQ(1u, l.data.size()) << l.all();
  EXPECT_TRUE(has(l.data[0], "version=1 crc32=" + hex8(ref_crc32(good)))) << l.all();
  Reply s = rig.command("show WAVE");
  std::string shown;
  for (size_t i = 0; i < s.data.size(); ++i) shown += s.data[i] + "\n";
  EXPECT_EQ(good, shown);
  // a malformed file is refused too, naming its line
  r = rig.put_replace("WAVE", "PTRJ 1\nactuators 1 2 3 4\nunits ms count\nwaypoints 2\n0 2048 2048 2048 500\nend\n");
  EXPECT_TRUE(starts(r, "error upload")) << r;
  EXPECT_TRUE(has(r, "line")) << r;
}

TEST_F(AppTest, WrongCrcIsRefusedAndNothingStored) {
  ASSERT_TRUE(rig.boot());
  std::string data = wave_file();
  uint32_t crc = ref_crc32(data);
  std::string r = rig.put_crc("WAVE", data, crc ^ 1u);
  EXPECT_TRUE(starts(r, "error upload: crc mismatch")) << r;
  EXPECT_TRUE(has(r, hex8(crc))) << "says what the data has: " << r;
  Reply l = rig.command("list");
  EXPECT_EQ("ok 0 trajectories", l.final_line) << l.all();
  // the console is in step again: a command after the upload works
  Reply st = rig.command("status");
  EXPECT_TRUE(st.ok()) << st.all();
}

// Issue 21 §4: push_maneuver_v1 uploaded after push_maneuver_v2 replaced the
// push as PUSH_MAN with no warning, and `run PUSH_MAN` ran the swing. A
// different trajectory under a stored name goes only with `replace`.
TEST_F(AppTest, APutOverADifferentTrajectoryNeedsReplace) {
  ASSERT_TRUE(rig.boot());
  std::string push = wave_file();
  ASSERT_TRUE(starts(rig.put("PUSH_MAN", push), "ok stored"));
  std::string swing = ptrj({{0, 2048, 2048, 2048, 500}, {1500, 2148, 2048, 2048, 500}});
  std::string r = rig.put("PUSH_MAN", swing);
  EXPECT_EQ("error exists: PUSH_MAN already holds a different trajectory (" + std::to_string(push.size()) +
                " bytes, crc " + hex8(ref_crc32(push)) + ", version 1); put PUSH_MAN SIZE CRC32 replace replaces it",
            r);
  Reply l = rig.command("list");
  ASSERT_EQ(1u, l.data.size()) << l.all();
  EXPECT_TRUE(has(l.data[0], "version=1 crc32=" + hex8(ref_crc32(push)))) << l.all();
  // the console is in step: the refused data never started
  EXPECT_TRUE(rig.command("status").ok());
  // the same content again needs no replace (a retried upload)
  EXPECT_TRUE(starts(rig.put("PUSH_MAN", push), "ok stored")) << "same content";
  // and an explicit replace replaces
  r = rig.put_replace("PUSH_MAN", swing);
  EXPECT_TRUE(starts(r, "ok stored PUSH_MAN")) << r;
  EXPECT_TRUE(has(rig.command("list").data[0], "crc32=" + hex8(ref_crc32(swing))));
}

TEST_F(AppTest, SecondVersionReplacesTheFirst) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("WAVE", wave_file()), "ok stored"));
  std::string v2 = ptrj({{0, 2048, 2048, 2048, 500}, {1500, 2148, 2048, 2048, 500}});
  std::string r = rig.put_replace("WAVE", v2);
  EXPECT_TRUE(has(r, "version=2 waypoints=2 planned_ms=1500")) << r;
  Reply l = rig.command("list");
  ASSERT_EQ(1u, l.data.size()) << l.all();
  EXPECT_TRUE(has(l.data[0], "version=2 crc32=" + hex8(ref_crc32(v2)))) << l.all();
}

TEST_F(AppTest, DeleteRemovesAndUnknownNamesAreNamed) {
  ASSERT_TRUE(rig.boot());
  ASSERT_TRUE(starts(rig.put("WAVE", wave_file()), "ok stored"));
  Reply d = rig.command("delete wave");
  EXPECT_TRUE(d.ok()) << d.all();
  EXPECT_EQ("ok 0 trajectories", rig.command("list").final_line);
  Reply again = rig.command("delete WAVE");
  EXPECT_TRUE(starts(again.final_line, "error name:")) << again.all();
  EXPECT_TRUE(has(again.final_line, "WAVE")) << again.all();
  Reply show = rig.command("show NOPE");
  EXPECT_EQ("error name: no trajectory named NOPE", show.final_line);
}

// A valid stamped PTRJ file of n rows, a slow swing of R0 (about 20 bytes a row).
std::string swing_file(int n) {
  std::vector<std::vector<int> > rows;
  for (int k = 0; k < n; ++k) rows.push_back({k * 100, 2148 + (k % 40 < 20 ? k % 40 : 40 - k % 40), 2048, 2048, 500});
  return ptrj(rows);
}

// From a connection that keeps what is not read (TCP), an upload is held
// back while, and only while, it is PERSEUS_CHECK_LAG_BYTES ahead of its check.
TEST_F(AppTest, AnUploadIsHeldBackOnlyWhileItsCheckLagsBehind) {
  ASSERT_TRUE(rig.boot());
  EXPECT_EQ(static_cast<size_t>(-1), rig.app->upload_room()) << "no upload, no check: nothing to hold back";
  const std::string data = swing_file(200);
  ASSERT_GT(data.size(), 2u * PERSEUS_CHECK_LAG_BYTES);
  char err[160] = "";
  ASSERT_TRUE(rig.app->upload_begin("NEW", static_cast<uint32_t>(data.size()), ref_crc32(data), err, sizeof err)) << err;
  EXPECT_EQ(static_cast<size_t>(PERSEUS_CHECK_LAG_BYTES), rig.app->upload_room()) << "nothing received yet";
  const uint8_t* d = reinterpret_cast<const uint8_t*>(data.data());
  ASSERT_TRUE(rig.app->upload_write(d, PERSEUS_CHECK_LAG_BYTES + 100, err, sizeof err)) << err;
  EXPECT_EQ(0u, rig.app->upload_room()) << "received 1124 bytes, none checked: no room";
  rig.run(100);   // loop() lets the check catch up with what is on the card
  const size_t room = rig.app->upload_room();
  EXPECT_GT(room, 0u);
  EXPECT_LE(room, static_cast<size_t>(PERSEUS_CHECK_LAG_BYTES));
  ASSERT_TRUE(rig.app->upload_write(d + PERSEUS_CHECK_LAG_BYTES + 100, data.size() - PERSEUS_CHECK_LAG_BYTES - 100,
                                    err, sizeof err)) << err;
  hostlink::UploadSink::Commit c;
  int calls = 0;
  while ((c = rig.app->upload_commit(err, sizeof err)) == hostlink::UploadSink::COMMIT_AGAIN) ASSERT_LT(++calls, 5000);
  EXPECT_EQ(hostlink::UploadSink::COMMIT_STORED, c) << err;
}

// A streamed (PTRJ) upload whose check began while a run held the run
// buffer keeps that check at the commit once the run is over: only a
// legacy file, which needs the buffer, is checked over again.
TEST_F(AppTest, AStreamedUploadCheckedDuringARunKeepsItsCheckAtTheCommit) {
  boot_with_wave();
  ASSERT_TRUE(rig.command("run WAVE").ok());
  ASSERT_FALSE(rig.wait_event("run started", 1000).empty());
  const std::string data = swing_file(300);
  char err[160] = "";
  ASSERT_TRUE(rig.app->upload_begin("NEW", static_cast<uint32_t>(data.size()), ref_crc32(data), err, sizeof err)) << err;
  ASSERT_TRUE(rig.app->upload_write(reinterpret_cast<const uint8_t*>(data.data()), data.size(), err, sizeof err)) << err;
  rig.run(5);   // the check starts while the run is on
  ASSERT_FALSE(rig.wait_event("run finished", 1000).empty());
  rig.run(data.size() / PERSEUS_CHECK_SLICE_BYTES);   // and catches up with the card
  hostlink::UploadSink::Commit c;
  int calls = 0;
  while ((c = rig.app->upload_commit(err, sizeof err)) == hostlink::UploadSink::COMMIT_AGAIN) ASSERT_LT(++calls, 5000);
  ASSERT_EQ(hostlink::UploadSink::COMMIT_STORED, c) << err;
  EXPECT_TRUE(has(err, "format=ptrj")) << err;
  // what is left: the last write chunk, the settle and the CRC-only read; checking
  // all of it again would take data.size() / PERSEUS_CHECK_SLICE_BYTES calls
  const int most = (int)(STORE_WRITE_CHUNK / PERSEUS_CHECK_SLICE_BYTES + data.size() / STORE_REREAD_BYTES + 8);
  EXPECT_LE(calls, most) << "calls of the commit for a " << data.size() << "-byte file";
  EXPECT_GT((int)(data.size() / PERSEUS_CHECK_SLICE_BYTES), most);
}

}  // namespace
}  // namespace apptest
