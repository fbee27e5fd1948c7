// The torque-check line (traj_torque.h): the parser's verdict for every form
// of the line, the rows' CRC equal to the host's (files gen_traj.py wrote,
// tests_native/vectors/torque), and show's line-by-line scan agreeing.
#include <gtest/gtest.h>
#include <stdio.h>
#include <string.h>
#include <fstream>
#include <sstream>
#include <string>
#include "crypto_crc32.h"
#include "traj_parse.h"
#include "traj_torque.h"

namespace {

Trajectory g_t;

const char kRows[] =
    "      0  2560  1024  2560  1025\n"
    "   1000  2304  1536  2304     1\n"
    "   2000  2048  2048  2048     1\n";

// The rows' CRC as the host computes it: "%d %d %d %d %d" joined by LF.
uint32_t rows_crc() {
  const char text[] = "0 2560 1024 2560 1025\n1000 2304 1536 2304 1\n2000 2048 2048 2048 1";
  return crypto::crc32_update(0, reinterpret_cast<const uint8_t*>(text), strlen(text));
}

std::string hex8(uint32_t v) {
  char b[9];
  snprintf(b, sizeof b, "%08x", v);
  return b;
}

std::string file(const std::string& comments, const std::string& rows = kRows, const std::string& tail = "end\n") {
  return "PTRJ 1\n" + comments + "name push\nactuators 1 2 3 4\nunits ms count\nwaypoints 3\n" + rows + tail;
}

// Parses text in chunks of `chunk` bytes; the verdict (kind 255 if the file is refused).
TorqueVerdict parse(const std::string& text, size_t chunk = 0) {
  TrajParser p;
  p.begin(&g_t, 200);
  bool ok = true;
  if (chunk == 0) chunk = text.size();
  for (size_t i = 0; i < text.size() && ok; i += chunk) ok = p.feed(text.data() + i, std::min(chunk, text.size() - i));
  if (ok) ok = p.finish();
  EXPECT_TRUE(ok) << p.error().message;
  TorqueVerdict v = g_t.torque;
  if (!ok) v.kind = 255;
  return v;
}

std::string text_of(const TorqueVerdict& v) {
  char b[48];
  return torque_verdict_text(v, b, sizeof b);
}

std::string slurp(const char* path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// show's way: the stored file line by line through TorqueStamp::scan.
TorqueVerdict scan(const std::string& text) {
  TorqueStamp s;
  s.begin();
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    size_t n = end - start;
    if (n && text[start + n - 1] == '\r') --n;
    s.scan(text.data() + start, n);
    start = end + 1;
  }
  return s.verdict();
}

}  // namespace

TEST(Torque, OkLineForTheseRows) {
  TorqueVerdict v = parse(file("# torque-check ok worst R2 40% crc " + hex8(rows_crc()) + "\n"));
  EXPECT_EQ(TORQUE_OK, v.kind);
  EXPECT_EQ(2, v.detail);
  EXPECT_EQ(40, v.percent);
  EXPECT_EQ("ok (worst R2 40%)", text_of(v));
}

TEST(Torque, FailLineIsFail) {
  TorqueVerdict v = parse(file("# torque-check FAIL worst R1 225% crc " + hex8(rows_crc()) + "\n"));
  EXPECT_EQ(TORQUE_FAIL, v.kind);
  EXPECT_EQ("fail (worst R1 225%)", text_of(v));
}

TEST(Torque, EditedRowsMakeItStale) {
  std::string rows = kRows;
  rows.replace(rows.find("2304     1"), 4, "2305");   // one count changed after the check
  TorqueVerdict v = parse(file("# torque-check ok worst R2 40% crc " + hex8(rows_crc()) + "\n", rows));
  EXPECT_EQ(TORQUE_STALE, v.kind);
  EXPECT_EQ("stale (rows edited after the check)", text_of(v));
}

TEST(Torque, SpacingOfTheRowsDoesNotMatter) {
  // the CRC is over the numbers as text, not the file's column layout
  const std::string rows = "0 2560 1024 2560 1025\n1000\t2304 1536 2304 1\n   2000 2048 2048 2048 1 # last\n";
  EXPECT_EQ(TORQUE_OK, parse(file("# torque-check ok worst R2 40% crc " + hex8(rows_crc()) + "\n", rows)).kind);
}

TEST(Torque, NoLineIsNone) {
  EXPECT_EQ(TORQUE_NONE, parse(file("# just a comment\n")).kind);
  EXPECT_EQ("none", text_of(parse(file(""))));
  // only a whole-line comment counts: on a data line it is a plain comment
  std::string rows = kRows;
  rows.insert(rows.find('\n'), " # torque-check ok worst R2 40% crc " + hex8(rows_crc()));
  EXPECT_EQ(TORQUE_NONE, parse(file("", rows)).kind);
}

TEST(Torque, LegacyFileIsNone) {
  const std::string legacy = "2560 2304 2048 1024 1536 2048 2560 2304 2048 1025 1 1\n";
  EXPECT_EQ(TORQUE_NONE, parse(legacy).kind);
  EXPECT_TRUE(g_t.legacy);
  EXPECT_EQ(TORQUE_NONE, scan(legacy).kind);
}

TEST(Torque, LineAfterEndCounts) {
  EXPECT_EQ(TORQUE_OK, parse(file("", kRows, "end\n# torque-check ok worst R0 1% crc " + hex8(rows_crc()) + "\n")).kind);
}

TEST(Torque, MalformedLinesAreNamed) {
  const std::string crc = hex8(rows_crc());
  struct Case {
    std::string line, why;
  } cases[] = {
      {"# torque-check ok worst R2 40%", "malformed (not 7 fields)"},
      {"# torque-check ok worst R2 40% crc " + crc + " extra", "malformed (not 7 fields)"},
      {"# torque-checked ok worst R2 40% crc " + crc, "malformed ('torque-check' runs on)"},
      {"# torque-check OK worst R2 40% crc " + crc, "malformed (verdict not ok or FAIL)"},
      {"# torque-check ok best R2 40% crc " + crc, "malformed (no 'worst')"},
      {"# torque-check ok worst R9 40% crc " + crc, "malformed (joint not R0 R1 R2)"},
      {"# torque-check ok worst R2 40 crc " + crc, "malformed (share not N%)"},
      {"# torque-check ok worst R2 4x% crc " + crc, "malformed (share not N%)"},
      {"# torque-check ok worst R2 40% crc " + crc.substr(1), "malformed (crc not 8 hex digits)"},
      {"# torque-check ok worst R2 40% crc 1a2b3c4g", "malformed (crc not 8 hex digits)"},
      {"# torque-check ok worst R2 40% sum " + crc, "malformed (crc not 8 hex digits)"},
  };
  for (const Case& c : cases) {
    TorqueVerdict v = parse(file(c.line + "\n"));
    EXPECT_EQ(TORQUE_MALFORMED, v.kind) << c.line;
    EXPECT_EQ(c.why, text_of(v)) << c.line;
  }
  // two lines: neither counts
  TorqueVerdict v = parse(file("# torque-check ok worst R2 40% crc " + crc + "\n#torque-check ok worst R2 40% crc " +
                               crc + "\n"));
  EXPECT_EQ("malformed (two torque-check lines)", text_of(v));
}

TEST(Torque, GeneratedFilesAgreeWithTheHostsCrc) {
  // written by gen_traj.py (tests_native/vectors/torque/README.md): the device's CRC is the host's
  const std::string ok = slurp("tests_native/vectors/torque/push_ok.ptj");
  ASSERT_FALSE(ok.empty());
  for (size_t chunk : {size_t(0), size_t(1), size_t(61)}) {
    TorqueVerdict v = parse(ok, chunk);
    EXPECT_EQ(TORQUE_OK, v.kind) << chunk;
    EXPECT_EQ("ok (worst R1 6%)", text_of(v));
  }
  EXPECT_EQ(23, g_t.count);
  const std::string fail = slurp("tests_native/vectors/torque/swing_fail.ptj");
  ASSERT_FALSE(fail.empty());
  EXPECT_EQ("fail (worst R2 225%)", text_of(parse(fail, 7)));
}

TEST(Torque, ShowScanAgreesWithTheParser) {
  const std::string ok = slurp("tests_native/vectors/torque/push_ok.ptj");
  EXPECT_EQ("ok (worst R1 6%)", text_of(scan(ok)));
  std::string edited = ok;
  edited.replace(edited.find(" 2559 "), 6, " 2558 ");
  EXPECT_EQ(TORQUE_STALE, parse(edited).kind);
  EXPECT_EQ(TORQUE_STALE, scan(edited).kind);
  EXPECT_EQ(TORQUE_NONE, scan(file("")).kind);
  EXPECT_EQ(TORQUE_OK, scan(file("# torque-check ok worst R2 40% crc " + hex8(rows_crc()) + "\n")).kind);
}

// The text of a verdict whose worst joint is past the last channel (no
// parser gives one) names a channel, detail mod 4, and reads nothing past
// the table of names.
TEST(Torque, AJointPastTheLastChannelStillNamesAChannel) {
  const char* const names[] = {"R0", "R1", "R2", "gripper"};
  for (unsigned d = 4; d < 256; ++d) {
    TorqueVerdict v;
    v.kind = d % 2 ? TORQUE_FAIL : TORQUE_OK;
    v.detail = (uint8_t)d;
    v.percent = 40;
    ASSERT_EQ(std::string(d % 2 ? "fail" : "ok") + " (worst " + names[d & 3] + " 40%)", text_of(v)) << d;
  }
}
