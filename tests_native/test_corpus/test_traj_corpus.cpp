// The bad-input corpus of trajectory files (tests_native/corpus/traj/):
// every file goes through the device's own check, TrajSink (the streaming
// parser, then every safety rule with the default limits), with the message
// buffer an upload's verdict has (LINK_MAX_OUT_LINE), and the message must hold what the
// manifest says a user needs: the line and what was expected.
// CORPUS_DUMP=1 prints every message (to review the wording).
#include <gtest/gtest.h>

#include <stdio.h>
#include <stdlib.h>

#include <set>
#include <string>
#include <vector>

#include "app_traj_sink.h"
#include "corpus_manifest.h"
#include "link_config.h"
#include "traj_check.h"

namespace {

const size_t kUploadMessage = LINK_MAX_OUT_LINE;  // LinkHub::upload_finish's buffer for the store's verdict

std::string dir() { return corpus::root() + "tests_native/corpus/traj"; }

const std::vector<corpus::Entry>& entries() {
  static const std::vector<corpus::Entry> e = corpus::load(dir() + "/expected.txt");
  return e;
}

// What the device says about a file fed in chunks of `chunk` bytes; accepted = it would store it.
std::string verdict(const std::string& data, size_t chunk, bool* accepted) {
  static Trajectory t;
  TrajLimits lim;
  traj_default_limits(&lim);
  TrajSink sink;
  sink.setup(&t, &lim, PERSEUS_LEGACY_INTERVAL_MS, false);  // as App::upload_commit checks a file
  sink.begin();
  for (size_t pos = 0; pos < data.size(); pos += chunk) {
    const size_t n = data.size() - pos < chunk ? data.size() - pos : chunk;
    if (!sink.feed(data.data() + pos, n)) break;
  }
  char msg[kUploadMessage];
  msg[0] = '\0';
  *accepted = sink.finish(msg, sizeof msg);
  return msg;
}

class TrajCorpus : public ::testing::TestWithParam<corpus::Entry> {};

}  // namespace

TEST(TrajCorpusManifest, AtLeastFiftyFilesEachWithItsExpectation) {
  const std::vector<std::string> files = corpus::files(dir());
  std::set<std::string> ptj, listed;
  for (const std::string& f : files)
    if (f.size() > 4 && f.compare(f.size() - 4, 4, ".ptj") == 0) ptj.insert(f);
  for (const corpus::Entry& e : entries()) {
    EXPECT_TRUE(listed.insert(e.subject).second) << "listed twice: " << e.subject;
    EXPECT_TRUE(ptj.count(e.subject)) << "expected.txt line " << e.line << ": no file " << e.subject;
    EXPECT_FALSE(e.expect.empty()) << e.subject << ": no expected substring";
  }
  for (const std::string& f : ptj) EXPECT_TRUE(listed.count(f)) << f << " has no line in expected.txt";
  EXPECT_GE(ptj.size(), 50u);
}

TEST_P(TrajCorpus, DeviceNamesTheProblem) {
  const corpus::Entry& e = GetParam();
  std::string data;
  ASSERT_TRUE(corpus::read(dir() + "/" + e.subject, &data)) << e.subject;
  bool accepted = true;
  const std::string msg = verdict(data, data.size() ? data.size() : 1, &accepted);
  EXPECT_FALSE(accepted) << e.subject << " was accepted";
  EXPECT_FALSE(msg.empty()) << e.subject << ": refused without a message";
  if (getenv("CORPUS_DUMP")) printf("%-28s | %s\n", e.subject.c_str(), msg.c_str());
  const std::vector<std::string> miss = corpus::missing(msg, e.expect);
  if (e.has("@known-wrong")) {
    // Reported as unclear; once the firmware says it, this flips: drop the mark.
    EXPECT_FALSE(miss.empty()) << e.subject << ": the firmware now says it, remove @known-wrong: " << msg;
    RecordProperty("known_wrong", msg);
    return;
  }
  for (const std::string& m : miss) ADD_FAILURE() << e.subject << ": message lacks \"" << m << "\"\n  message: " << msg;
  // SD blocks, WiFi packets, USB lines: the chunking must not change the verdict.
  bool accepted1 = true;
  EXPECT_EQ(verdict(data, 1, &accepted1), msg) << e.subject << " fed a byte at a time";
  EXPECT_EQ(verdict(data, 7, &accepted1), msg) << e.subject << " fed 7 bytes at a time";
}

INSTANTIATE_TEST_SUITE_P(Files, TrajCorpus, ::testing::ValuesIn(entries()),
                         [](const ::testing::TestParamInfo<corpus::Entry>& i) {
                           return corpus::test_name(i.param.subject, i.index);
                         });

// The corpus must be able to fail: a valid file is accepted, so an entry
// for it would be caught.
TEST(TrajCorpusManifest, TheValidBaseFileIsAccepted) {
  const std::string ok =
      "PTRJ 1\nname push\nactuators 1 2 3 4\nunits ms count\nwaypoints 3\n0 2048 2048 2048 1\n"
      "1000 2100 2000 2048 1\n2000 2148 1950 2048 1\nend\n";
  bool accepted = false;
  std::string msg = verdict(ok, ok.size(), &accepted);
  EXPECT_TRUE(accepted) << msg;
  // The neighbours of line_97_bytes.ptj: 96 bytes is allowed, with LF or CR LF.
  std::string longest = ok;
  longest.replace(longest.find("name push"), 9, "name push #" + std::string(85, 'x'));
  msg = verdict(longest, longest.size(), &accepted);
  EXPECT_TRUE(accepted) << msg;
  std::string crlf;
  for (char c : longest) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  msg = verdict(crlf, 5, &accepted);
  EXPECT_TRUE(accepted) << msg;
}
