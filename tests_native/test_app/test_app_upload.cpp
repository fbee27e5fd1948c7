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

}  // namespace
}  // namespace apptest
