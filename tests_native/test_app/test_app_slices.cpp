// Checks in slices (issue 12 §5): an upload's read-back check and a run's
// load + check go across many loop() calls, so none holds up the link, the
// log or `stop`; the reply comes at the end. And what may happen meanwhile:
// stop, a second upload or run, delete, the uploader leaving. Also the run
// log's account of samples held back or lost while loop() was away.
#include <algorithm>
#include <functional>
#include <sstream>

#include "../test_corpus/corpus_util.h"
#include "app_auth.h"
#include "app_traj_sink.h"
#include "traj_check.h"
#include "app_rig.h"
#include "crypto_hmac.h"
#include "link_text.h"

namespace apptest {
namespace {

using chaintest::A_TORQUE;


// The largest file: 1024 waypoints 100 ms apart, a slow safe swing of R0.
std::string big_file() {
  std::vector<std::vector<int> > rows;
  for (int k = 0; k < PERSEUS_MAX_WAYPOINTS; ++k) {
    const int p = k % 400;
    rows.push_back({k * 100, 2148 + (p < 200 ? p : 400 - p) / 2, 2048, 2048, 500});
  }
  return ptrj(rows);
}

class SliceTest : public AppTest {
 protected:
  // Boot with a link key, WAVE and BIG stored.
  void boot_with_key() {
    rig.config(std::string("link_key = ") + kKeyHex + "\n");
    boot_with_wave();
    std::string r = rig.put("BIG", big_file());
    ASSERT_TRUE(starts(r, "ok stored BIG")) << r;
  }
  Reply tcp(uint8_t slot, const std::string& line, int max_cycles = 3000) {
    return rig.command_on(rig.board.tcp[slot], *rig.tcp[slot], line, max_cycles);
  }
  // Connect TCP slot and authenticate with the key.
  void tcp_auth(uint8_t slot) { apptest::tcp_auth(rig, slot); }
  // Send put + data on the console; cycles until its reply (max_cycles: none).
  int console_put_cycles(const std::string& name, const std::string& data, std::string* reply, int max_cycles) {
    Reply r = rig.command("put " + name + " " + std::to_string(data.size()) + " " + hex8(ref_crc32(data)));
    EXPECT_TRUE(starts(r.final_line, "ok ready")) << r.final_line;
    rig.board.console_stream.input += data;
    for (int i = 1; i <= max_cycles; ++i) {
      rig.cycle();
      const std::vector<std::string>& v = rig.con.lines();
      for (size_t k = rig.con.cursor(); k < v.size(); ++k) {
        if (starts(v[k], "ok ") || starts(v[k], "error ")) {
          rig.con.set_cursor(k + 1);
          *reply = v[k];
          return i;
        }
      }
    }
    return -1;
  }
};

TEST_F(SliceTest, TheLargestUploadIsCheckedAcrossManyLoopCallsWhileStopWorks) {
  boot_with_key();
  rig.connect(0);
  std::string data = big_file();
  Reply r = rig.command("put BIG " + std::to_string(data.size()) + " " + hex8(ref_crc32(data)));
  ASSERT_TRUE(starts(r.final_line, "ok ready")) << r.final_line;
  rig.board.console_stream.input += data;
  rig.run(40);  // the data is in (1 KB a service); the check has begun
  EXPECT_TRUE(rig.lines_since(rig.con.cursor(), "ok stored").empty()) << "stored at once: not in slices";
  uint32_t cycles_before = rig.cycles;
  // stop from another session is answered while the check goes on
  Reply stop = tcp(0, "stop", 5);
  EXPECT_TRUE(starts(stop.final_line, "ok stop")) << stop.final_line;
  std::string end = rig.wait_reply_end(3000);
  EXPECT_TRUE(starts(end, "ok stored BIG")) << end;
  EXPECT_TRUE(has(end, "version=2 waypoints=1024")) << end;
  // 1024 waypoints at PERSEUS_CHECK_SLICE_WAYPOINTS a call (2 loop() calls a cycle here)
  EXPECT_GE(rig.cycles - cycles_before, (uint32_t)PERSEUS_MAX_WAYPOINTS / PERSEUS_CHECK_SLICE_WAYPOINTS / 2);
}

TEST_F(SliceTest, RunOfTheLargestFileRepliesOnceItsCheckIsDone) {
  boot_with_key();
  size_t from = rig.con.lines().size();
  rig.board.console_stream.input += "run BIG\n";
  rig.run(20);
  EXPECT_TRUE(rig.lines_since(from, "ok run").empty()) << "replied before the file was checked";
  EXPECT_EQ(-1, rig.board.servo_bus.first_write(1, A_TORQUE, 1)) << "nothing moves before the reply";
  std::string end = rig.wait_reply_end(3000);
  EXPECT_EQ("ok run BIG mode=smooth waypoints=1024 planned_ms=102300 torque=ok (worst R1 10%) log=R00001", end);
  EXPECT_FALSE(rig.wait_event("run started name=BIG", 200).empty());
  ASSERT_TRUE(rig.command("stop").ok());
}

TEST_F(SliceTest, StopWhileARunIsBeingCheckedMeansItNeverStarts) {
  boot_with_key();
  rig.connect(0);
  rig.board.console_stream.input += "run BIG\n";
  rig.run(10);
  Reply stop = tcp(0, "stop", 5);
  EXPECT_TRUE(starts(stop.final_line, "ok stop")) << stop.final_line;
  std::string end = rig.wait_reply_end(50);
  EXPECT_EQ("error stopped: stop came while BIG was being checked; not started", end);
  rig.run(300);
  EXPECT_TRUE(rig.lines_since(0, "* run started").empty());
  EXPECT_EQ(-1, rig.board.servo_bus.first_write(1, A_TORQUE, 1)) << "torque never switched on";
  EXPECT_TRUE(rig.command("run WAVE").ok()) << "the next run may start";
}

TEST_F(SliceTest, WhileARunIsCheckedItsFileCannotBeDeletedNorASecondRunStart) {
  boot_with_key();
  tcp_auth(0);
  rig.board.console_stream.input += "run BIG\n";
  rig.run(10);
  EXPECT_TRUE(starts(tcp(0, "delete BIG", 3).final_line, "error busy: 'BIG' is being read for a run"));
  EXPECT_EQ("error busy: BIG is being checked for a run; wait for its reply", tcp(0, "run WAVE", 3).final_line);
  EXPECT_TRUE(starts(rig.wait_reply_end(3000), "ok run BIG"));
  ASSERT_TRUE(rig.command("stop").ok());
}

TEST_F(SliceTest, WhileAnUploadIsCheckedRunsDeletesAndOtherUploadsWait) {
  boot_with_key();
  tcp_auth(0);
  std::string data = big_file();
  Reply r = rig.command("put NEW " + std::to_string(data.size()) + " " + hex8(ref_crc32(data)));
  ASSERT_TRUE(starts(r.final_line, "ok ready")) << r.final_line;
  rig.board.console_stream.input += data;
  rig.run(40);  // every byte is in (1 KB a service), the check under way
  EXPECT_EQ("error busy: an upload is being checked; try again when it is stored", tcp(0, "run WAVE", 3).final_line);
  EXPECT_TRUE(starts(tcp(0, "delete NEW", 3).final_line, "error busy:"));
  EXPECT_TRUE(starts(tcp(0, "put X 10 00000000", 3).final_line, "error busy: an upload from"));
  EXPECT_TRUE(starts(rig.wait_reply_end(3000), "ok stored NEW"));
  EXPECT_TRUE(tcp(0, "run WAVE").ok()) << "after it, the run goes";
  ASSERT_TRUE(rig.command("stop").ok());
}

TEST_F(SliceTest, TheUploaderLeavingMidCheckKeepsTheOldVersion) {
  boot_with_key();
  tcp_auth(0);
  std::string data = big_file();
  data.replace(data.find("2148"), 4, "2149");
  Reply r = tcp(0, "put BIG " + std::to_string(data.size()) + " " + hex8(ref_crc32(data)) + " replace");
  ASSERT_TRUE(starts(r.final_line, "ok ready")) << r.final_line;
  rig.board.tcp[0].input += data;
  rig.run(40);  // the data is in (1 KB a service), the check is under way
  rig.board.tcp[0].up = false;
  EXPECT_TRUE(has(rig.wait_event("upload 'BIG'", 20), "abandoned"));
  Reply l = rig.command("list");
  std::string all = l.all();
  EXPECT_TRUE(has(all, "BIG size=" + std::to_string(big_file().size()) + " version=1")) << all;
  EXPECT_TRUE(starts(rig.put_replace("BIG", data), "ok stored BIG")) << "the next upload works";
}

// --- the check alongside the upload (issue 23 section 5)

// put NAME over TCP slot 0 with its data; cycles until the data's last byte
// was read (*taken_at) and until the reply (the return value's line).
std::string tcp_put_timed(AppRig& rig, const std::string& name, const std::string& data, uint32_t* taken_at,
                          uint32_t* replied_at, int feed_first = -1, std::function<void()> midway = nullptr) {
  Reply r = rig.command_on(rig.board.tcp[0], *rig.tcp[0],
                           "put " + name + " " + std::to_string(data.size()) + " " + hex8(ref_crc32(data)) + " replace",
                           3000);
  EXPECT_TRUE(starts(r.final_line, "ok ready")) << r.final_line;
  TestStream& t = rig.board.tcp[0];
  size_t base = t.input.size();
  t.input += feed_first < 0 ? data : data.substr(0, static_cast<size_t>(feed_first));
  *taken_at = 0;
  for (int i = 0; i < 20000; ++i) {
    rig.cycle();
    if (feed_first >= 0 && t.input_pos == t.input.size()) {
      if (midway) midway();
      t.input += data.substr(static_cast<size_t>(feed_first));
      feed_first = -1;
    }
    if (*taken_at == 0 && feed_first < 0 && t.input_pos == base + data.size()) *taken_at = rig.cycles;
    const std::vector<std::string>& v = rig.tcp[0]->lines();
    for (size_t k = rig.tcp[0]->cursor(); k < v.size(); ++k) {
      if (starts(v[k], "ok ") || starts(v[k], "error ")) {
        rig.tcp[0]->set_cursor(k + 1);
        *replied_at = rig.cycles;
        return v[k];
      }
    }
  }
  return std::string();
}

TEST_F(SliceTest, OverTcpTheLargestUploadIsCheckedAsItComesAndItsVerdictFollowsTheLastByte) {
  boot_with_key();
  tcp_auth(0);
  std::string data = big_file();
  data.replace(data.find("2148"), 4, "2149");
  uint32_t taken = 0, replied = 0;
  std::string end = tcp_put_timed(rig, "BIG", data, &taken, &replied);
  EXPECT_TRUE(starts(end, "ok stored BIG")) << end;
  EXPECT_TRUE(has(end, "version=2 waypoints=1024")) << end;
  ASSERT_GT(taken, 0u);
  // after the last byte: at most PERSEUS_CHECK_LAG_BYTES + a write chunk left to check
  // (PERSEUS_CHECK_SLICE_BYTES a loop() call, 2 calls a cycle) and the CRC-only read
  // of the card; checking all of it then would take data.size() / 40 / 2 = 312 cycles
  const uint32_t lag_calls = (PERSEUS_CHECK_LAG_BYTES + STORE_WRITE_CHUNK) / PERSEUS_CHECK_SLICE_BYTES;
  const uint32_t reread_calls = (uint32_t)(data.size() / STORE_REREAD_BYTES) + 1;
  EXPECT_LE(replied - taken, (lag_calls + reread_calls + 8) / 2 + 1) << "cycles from the last byte to the verdict";
  Reply l = rig.command("list");
  EXPECT_TRUE(has(l.all(), "BIG size=" + std::to_string(data.size()) + " version=2")) << l.all();
}

// The console's bytes are lost when its queue is full: it is never held back.
TEST_F(SliceTest, OverTheConsoleTheUploadIsTakenAsFastAsItComes) {
  boot_with_key();
  std::string data = big_file();
  data.replace(data.find("2148"), 4, "2149");
  Reply r = rig.command("put BIG " + std::to_string(data.size()) + " " + hex8(ref_crc32(data)) + " replace");
  ASSERT_TRUE(starts(r.final_line, "ok ready")) << r.final_line;
  size_t base = rig.board.console_stream.input.size();
  rig.board.console_stream.input += data;
  rig.run((int)(data.size() / LINK_UPLOAD_BURST / 2) + 2);
  EXPECT_EQ(base + data.size(), rig.board.console_stream.input_pos) << "LINK_UPLOAD_BURST a service, not held back";
  std::string end = rig.wait_reply_end(3000);
  EXPECT_TRUE(starts(end, "ok stored BIG")) << end;
}

// Checked as it comes over TCP (from the card, held to its pace) or all at
// once: the same verdict, for every file of the corpus and the test vectors.
TEST_F(SliceTest, OverTcpEveryCorpusFileGetsTheVerdictOfTheWholeFile) {
  boot_with_key();
  tcp_auth(0);
  static Trajectory whole;
  TrajLimits lim;
  traj_default_limits(&lim);
  int files = 0, stored = 0;
  for (const char* sub : {"tests_native/corpus/traj", "tests_native/vectors/traj"}) {
    const std::string dir = corpus::root() + sub;
    for (const std::string& name : corpus::files(dir)) {
      std::string data;
      ASSERT_TRUE(corpus::read(dir + "/" + name, &data)) << name;
      if (data.empty()) continue;  // put refuses 0 bytes before any check
      TrajSink sink;
      sink.setup(&whole, &lim, PERSEUS_LEGACY_INTERVAL_MS, false);  // as stored: a legacy file untimed
      sink.begin();
      sink.feed(data.data(), data.size());
      char msg[200] = "";
      bool ok = sink.finish(msg, sizeof msg);
      uint32_t taken = 0, replied = 0;
      std::string end = tcp_put_timed(rig, "CORPUS", data, &taken, &replied);
      if (ok) {
        EXPECT_TRUE(starts(end, "ok stored CORPUS")) << name << ": " << end;
        ++stored;
      } else {
        EXPECT_EQ("error upload: " + std::string(msg) + "; 'CORPUS' unchanged", end) << name;
      }
      ++files;
    }
  }
  EXPECT_GE(files, 80);
  EXPECT_GE(stored, 4);
}

// A run's check takes the sink and the card's reader from the upload's check
// mid-upload; the upload's check then starts over from its first byte, so a
// fault before that point is still found.
TEST_F(SliceTest, ARunMidUploadTakesTheCheckWhichThenStartsOverFromTheFirstByte) {
  boot_with_key();
  tcp_auth(0);
  std::string data = big_file();
  // waypoint 3: R1 jumps beyond +90 deg (3072)
  size_t line = 0;
  for (int k = 0; k < 9; ++k) line = data.find('\n', line) + 1;   // 6 header lines, waypoints 0-2
  size_t f = data.find(' ', data.find(' ', line) + 1) + 1;       // R1's field
  data.replace(f, 4, "3100");
  uint32_t taken = 0, replied = 0;
  std::string run_reply;
  std::string end = tcp_put_timed(rig, "BIG", data, &taken, &replied, 8000, [&]() {
    Reply run = rig.command("run WAVE");
    run_reply = run.final_line;
  });
  EXPECT_TRUE(starts(run_reply, "ok run WAVE")) << run_reply;
  EXPECT_TRUE(starts(end, "error upload: unsafe: ")) << end;
  EXPECT_TRUE(has(end, "first: waypoint 3")) << end;  // R1 at 3100 makes segments 2-3 and 3-4 too fast
  EXPECT_TRUE(has(end, "'BIG' unchanged")) << end;
  ASSERT_TRUE(rig.command("stop").ok());
  Reply l = rig.command("list");
  EXPECT_TRUE(has(l.all(), "BIG size=" + std::to_string(big_file().size()) + " version=1")) << l.all();
}

// A run of an unknown name after an upload was called unsafe: the sink's
// verdict of the last file it had checked.
TEST_F(SliceTest, RunOfAnUnknownNameAfterAnUploadIsANameError) {
  boot_with_wave();
  EXPECT_EQ("error name: no trajectory named 'PUSH'", rig.command("run PUSH").final_line);
}

// Samples that found the telemetry queue full were lost without a word:
// the log's end line and the log event now count them.
TEST_F(SliceTest, SamplesTheQueueCouldNotHoldAreCountedAsDropped) {
  boot_with_key();
  ASSERT_TRUE(rig.command("run BIG").ok());
  ASSERT_FALSE(rig.wait_event("run started", 200).empty());
  const uint32_t started = rig.cycles;
  const int stall = PERSEUS_TELEMETRY_QUEUE + 100;
  for (int i = 0; i < stall; ++i) rig.control();  // loop() held up
  ASSERT_TRUE(rig.command("stop").ok());
  const uint32_t stopped = rig.cycles;
  std::string ev = rig.wait_event("log R00001", 3000);
  EXPECT_TRUE(has(ev, "incomplete")) << ev;
  std::string card = rig.board.card.text("LOGS/R00001.CSV");
  size_t at = card.find("# end: ");
  ASSERT_NE(std::string::npos, at) << card.substr(card.size() > 200 ? card.size() - 200 : 0);
  unsigned samples = 0, dropped = 0;
  ASSERT_EQ(2, sscanf(card.c_str() + at, "# end: %u samples, %u dropped", &samples, &dropped));
  // every cycle of the run is a line or counted as dropped: the 100 the
  // queue had no room for as well
  EXPECT_GE(samples + dropped, (unsigned)stall) << card.substr(at);
  EXPECT_LE(samples + dropped, stopped - started + 3) << card.substr(at);
  unsigned lines = 0;
  std::istringstream in(card);
  for (std::string l; std::getline(in, l);) lines += !l.empty() && l[0] >= '0' && l[0] <= '9';
  EXPECT_EQ(lines, samples);
}

// A stall shorter than the queue loses nothing, though its lines are more
// than the log's text ring holds: the samples wait in the queue.
TEST_F(SliceTest, AStallTheQueueCoversLosesNoSample) {
  boot_with_key();
  ASSERT_TRUE(rig.command("run BIG").ok());
  ASSERT_FALSE(rig.wait_event("run started", 200).empty());
  const int stall = PERSEUS_TELEMETRY_QUEUE - 16;
  ASSERT_GT(stall * 50, PERSEUS_LOG_BUFFER) << "the stall's lines must overflow the ring";
  for (int i = 0; i < stall; ++i) rig.control();
  rig.run(50);
  ASSERT_TRUE(rig.command("stop").ok());
  rig.wait_event("run stopped", 200);
  rig.run(200);
  std::string card = rig.board.card.text("LOGS/R00001.CSV");
  size_t at = card.find("# end: ");
  ASSERT_NE(std::string::npos, at);
  unsigned samples = 0, dropped = 0;
  ASSERT_EQ(2, sscanf(card.c_str() + at, "# end: %u samples, %u dropped", &samples, &dropped));
  EXPECT_EQ(0u, dropped) << card.substr(at);
  EXPECT_GT(samples, (unsigned)stall);
}

}  // namespace
}  // namespace apptest
