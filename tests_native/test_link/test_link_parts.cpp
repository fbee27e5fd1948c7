// The link's pieces on their own: command parser, line assembler, output
// buffer, stop scanner, text building.
#include <gtest/gtest.h>

#include <string>

#include "link_command.h"
#include "link_line.h"
#include "link_outbuf.h"
#include "link_stop.h"
#include "link_text.h"
#include "link_fakes.h"

using namespace hostlink;

namespace {

struct Parsed {
  bool ok;
  Command c;
  std::string err;
};

Parsed parse(const std::string& line) {
  Parsed p;
  char err[160];
  p.ok = parse_command(line.c_str(), p.c, err, sizeof err);
  p.err = err;
  return p;
}

std::string parse_error(const std::string& line) {
  Parsed p = parse(line);
  EXPECT_FALSE(p.ok) << line;
  return p.err;
}

// Feed a string; collect the results that are not NONE.
std::vector<LineAssembler::Result> feed_all(LineAssembler& a, const std::string& s,
                                            std::vector<std::string>* lines = nullptr) {
  std::vector<LineAssembler::Result> r;
  for (char ch : s) {
    LineAssembler::Result x = a.feed(static_cast<uint8_t>(ch));
    if (x != LineAssembler::NONE) {
      r.push_back(x);
      if (lines && x == LineAssembler::LINE) lines->push_back(a.line());
    }
  }
  return r;
}

int stops_in(StopScanner& s, const std::string& bytes) {
  int n = 0;
  for (char ch : bytes) n += s.feed(static_cast<uint8_t>(ch)) ? 1 : 0;
  return n;
}

const std::string HEX64 = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF";

}  // namespace

// --- parser: every command

TEST(Parser, CommandsWithoutArguments) {
  EXPECT_EQ(parse("help").c.verb, Verb::HELP);
  EXPECT_EQ(parse("status").c.verb, Verb::STATUS);
  EXPECT_EQ(parse("list").c.verb, Verb::LIST);
  EXPECT_EQ(parse("scan").c.verb, Verb::SCAN);
  EXPECT_EQ(parse("stop").c.verb, Verb::STOP);
  EXPECT_EQ(parse("release").c.verb, Verb::RELEASE);
  EXPECT_EQ(parse("log").c.verb, Verb::LOG);
  EXPECT_FALSE(parse("log").c.has_name);
}

TEST(Parser, NameCommands) {
  Parsed p = parse("show push");
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.c.verb, Verb::SHOW);
  EXPECT_STREQ(p.c.name, "push");
  p = parse("delete Swing_2");
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.c.verb, Verb::DELETE);
  EXPECT_STREQ(p.c.name, "Swing_2");
  p = parse("log run-0042");
  ASSERT_TRUE(p.ok);
  EXPECT_TRUE(p.c.has_name);
  EXPECT_STREQ(p.c.name, "run-0042");
}

TEST(Parser, RunModes) {
  Parsed p = parse("run push");
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.c.verb, Verb::RUN);
  EXPECT_EQ(p.c.mode, RunMode::SMOOTH);
  EXPECT_EQ(parse("run push step").c.mode, RunMode::STEP);
  EXPECT_EQ(parse("run push smooth").c.mode, RunMode::SMOOTH);
  EXPECT_EQ(parse("RUN push STEP").c.mode, RunMode::STEP);  // words in any case
}

TEST(Parser, OnOffCommands) {
  EXPECT_TRUE(parse("torque on").c.on);
  EXPECT_FALSE(parse("torque off").c.on);
  EXPECT_EQ(parse("torque OFF").c.verb, Verb::TORQUE);
  EXPECT_TRUE(parse("watch on").c.on);
  EXPECT_EQ(parse("watch off").c.verb, Verb::WATCH);
}

TEST(Parser, BaudTakesOnlyXh430Rates) {
  for (uint32_t b : {9600u, 57600u, 115200u, 1000000u, 2000000u, 3000000u, 4000000u, 4500000u}) {
    Parsed p = parse("baud " + std::to_string(b));
    ASSERT_TRUE(p.ok) << b;
    EXPECT_EQ(p.c.number, b);
  }
  EXPECT_EQ(parse_error("baud 12345"),
            "args: baud 12345 is not an XH430 rate (9600 57600 115200 1000000 2000000 3000000 4000000 4500000)");
  EXPECT_EQ(parse_error("baud fast"), "args: baud 'fast' is not a decimal number");
  EXPECT_EQ(parse_error("baud -9600"), "args: baud '-9600' is not a decimal number");
  EXPECT_EQ(parse_error("baud 4294967296"), "args: baud '4294967296' is not a decimal number");  // > 32 bits
}

// mutant link_command.cpp#u1932 (args < 1): a second rate is refused, not ignored.
TEST(Parser, BaudTakesExactlyOneRate) {
  const std::string usage = "args: baud takes N (9600 57600 115200 1000000 2000000 3000000 4000000 4500000)";
  EXPECT_EQ(parse_error("baud"), usage);
  EXPECT_EQ(parse_error("baud 57600 115200"), usage);
  EXPECT_EQ(parse_error("baud 57600 now"), usage);
  EXPECT_EQ(parse("baud 57600").c.number, 57600u);
}

TEST(Parser, Put) {
  Parsed p = parse("put push 1234 0BADf00d");
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.c.verb, Verb::PUT);
  EXPECT_STREQ(p.c.name, "push");
  EXPECT_EQ(p.c.number, 1234u);
  EXPECT_EQ(p.c.crc, 0x0badf00du);
  EXPECT_EQ(parse_error("put push 1234"), "args: put takes NAME SIZE CRC32 [replace]");
  EXPECT_FALSE(p.c.replace);
  Parsed r = parse("put push 1234 0BADf00d REPLACE");
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(r.c.replace);
  EXPECT_EQ(parse_error("put push 1234 0BADf00d now"), "args: put's last word may only be replace, not 'now'");
  EXPECT_EQ(parse_error("put push 1234 0BADf00d replace now"), "args: put takes NAME SIZE CRC32 [replace]");
  EXPECT_EQ(parse_error("put push 0 00000000"), "args: put SIZE 0 is outside 1..131072");
  EXPECT_EQ(parse_error("put push 131073 00000000"), "args: put SIZE 131073 is outside 1..131072");
  EXPECT_EQ(parse_error("put push 12k 00000000"), "args: put SIZE '12k' is not a decimal number");
  EXPECT_EQ(parse_error("put push 10 1234567"),
            "args: put CRC32 '1234567' must be 8 hex digits (zlib crc32 of the data)");
  EXPECT_EQ(parse_error("put push 10 123456789"),
            "args: put CRC32 '123456789' must be 8 hex digits (zlib crc32 of the data)");
  EXPECT_EQ(parse_error("put push 10 0x123456"),
            "args: put CRC32 '0x123456' must be 8 hex digits (zlib crc32 of the data)");
  EXPECT_EQ(parse_error("put push.txt 10 00000000"),
            "name: 'push.txt' has '.' (names use A-Z a-z 0-9 _ -)");
}

TEST(Parser, Auth) {
  Parsed p = parse("auth");
  ASSERT_TRUE(p.ok);
  EXPECT_FALSE(p.c.has_response);
  p = parse("auth " + HEX64);
  ASSERT_TRUE(p.ok);
  ASSERT_TRUE(p.c.has_response);
  EXPECT_EQ(p.c.response[0], 0x00);
  EXPECT_EQ(p.c.response[1], 0x11);
  EXPECT_EQ(p.c.response[31], 0xff);
  EXPECT_EQ(parse_error("auth 1234"),
            "args: auth RESPONSE must be 64 hex digits (HMAC-SHA256 of the challenge), got 4 characters");
  std::string bad = HEX64;
  bad[10] = 'g';
  EXPECT_EQ(parse_error("auth " + bad),
            "args: auth RESPONSE must be 64 hex digits (HMAC-SHA256 of the challenge), it holds a character "
            "that is not hex");
  EXPECT_EQ(parse_error("auth a b"), "args: auth takes [RESPONSE]");
}

TEST(Parser, StopNeverRefused) {
  Parsed p = parse("stop now please");
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.c.verb, Verb::STOP);
  EXPECT_TRUE(p.c.extra_words);
  EXPECT_FALSE(parse("  STOP  ").c.extra_words);
}

// --- parser: every kind of bad input

TEST(Parser, UnknownCommandNamesIt) {
  EXPECT_EQ(parse_error("rnu push"), "command: unknown command 'rnu' (try help)");
  EXPECT_EQ(parse_error("stopwatch"), "command: unknown command 'stopwatch' (try help)");
  // a long word is quoted only in part
  EXPECT_EQ(parse_error(std::string(60, 'z')), "command: unknown command 'zzzzzzzzzzzzzzzzzzzzzzzz...' (try help)");
}

TEST(Parser, WrongArgumentCounts) {
  EXPECT_EQ(parse_error("run"), "args: run takes NAME [smooth|step]");
  EXPECT_EQ(parse_error("run a smooth extra"), "args: run takes NAME [smooth|step]");
  EXPECT_EQ(parse_error("status now"), "args: status takes no arguments");
  EXPECT_EQ(parse_error("help me"), "args: help takes no arguments");
  EXPECT_EQ(parse_error("show"), "args: show takes NAME");
  EXPECT_EQ(parse_error("delete a b"), "args: delete takes NAME");
  EXPECT_EQ(parse_error("log a b"), "args: log takes [NAME]");
  EXPECT_EQ(parse_error("torque"), "args: torque takes on|off");
  EXPECT_EQ(parse_error("scan 1 2 3 4 5 6 7"), "args: scan takes no arguments");
  EXPECT_EQ(parse_error("put a 1 2 3 4 5"), "args: put takes NAME SIZE CRC32 [replace]");
}

TEST(Parser, BadKeywords) {
  EXPECT_EQ(parse_error("run push fast"), "args: run mode must be smooth or step, not 'fast'");
  EXPECT_EQ(parse_error("torque maybe"), "args: torque takes on|off, not 'maybe'");
  EXPECT_EQ(parse_error("watch 1"), "args: watch takes on|off, not '1'");
}

TEST(Parser, BadNames) {
  EXPECT_EQ(parse_error("show ABCDEFGHIJ"), "name: 'ABCDEFGHIJ' is longer than 8 characters");
  EXPECT_EQ(parse_error("run a/b"), "name: 'a/b' has '/' (names use A-Z a-z 0-9 _ -)");
  EXPECT_EQ(parse_error("delete ../x"), "name: '../x' has '.' (names use A-Z a-z 0-9 _ -)");
  EXPECT_TRUE(parse("show ABCDEFGH").ok);  // exactly 8
}

TEST(Parser, BlankAndWhitespace) {
  Parsed p = parse("");
  EXPECT_TRUE(p.ok);
  EXPECT_EQ(p.c.verb, Verb::NONE);
  EXPECT_EQ(parse(" \t ").c.verb, Verb::NONE);
  p = parse("\t run \t  push   step  ");
  ASSERT_TRUE(p.ok);
  EXPECT_STREQ(p.c.name, "push");
  EXPECT_EQ(p.c.mode, RunMode::STEP);
}

TEST(Parser, ErrorFitsSmallBuffer) {
  char err[16];
  Command c;
  EXPECT_FALSE(parse_command("rnu", c, err, sizeof err));
  EXPECT_EQ(std::string(err), "command: unknow");  // cut, terminated, no overrun
}

TEST(Parser, WhichVerbsChangeState) {
  for (Verb v : {Verb::PUT, Verb::RUN, Verb::DELETE, Verb::TORQUE, Verb::BAUD, Verb::SCAN})
    EXPECT_TRUE(verb_changes_state(v)) << verb_word(v);
  for (Verb v : {Verb::HELP, Verb::STATUS, Verb::LIST, Verb::SHOW, Verb::STOP, Verb::LOG, Verb::AUTH, Verb::WATCH,
                 Verb::RELEASE})
    EXPECT_FALSE(verb_changes_state(v)) << verb_word(v);
}

// --- line assembler

TEST(LineAssembler, LfCrAndCrlfEachEndOneLine) {
  LineAssembler a;
  std::vector<std::string> lines;
  auto r = feed_all(a, "status\nlist\rhelp\r\nscan\n", &lines);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(lines, (std::vector<std::string>{"status", "list", "help", "scan"}));
}

TEST(LineAssembler, EmptyLinesIgnored) {
  LineAssembler a;
  std::vector<std::string> lines;
  auto r = feed_all(a, "\n\r\n\r\r\nstatus\n\n", &lines);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(lines[0], "status");
}

TEST(LineAssembler, TabKept) {
  LineAssembler a;
  std::vector<std::string> lines;
  feed_all(a, "run\tpush\n", &lines);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "run\tpush");
}

TEST(LineAssembler, OverlongLineDroppedThenNextLineFine) {
  LineAssembler a;
  std::vector<std::string> lines;
  std::string exact(LINK_MAX_LINE, 'a');
  auto r = feed_all(a, exact + "\n" + exact + "b\nstatus\n", &lines);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], LineAssembler::LINE);
  EXPECT_EQ(r[1], LineAssembler::TOO_LONG);
  EXPECT_EQ(r[2], LineAssembler::LINE);
  EXPECT_EQ(lines[0].size(), (size_t)LINK_MAX_LINE);
  EXPECT_EQ(lines[1], "status");
}

TEST(LineAssembler, HugeLineUsesNoMoreThanItsBuffer) {
  LineAssembler a;
  auto r = feed_all(a, std::string(100000, 'x') + "\n");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], LineAssembler::TOO_LONG);
}

TEST(LineAssembler, NulAndBinaryRejectedWithColumn) {
  LineAssembler a;
  auto r = feed_all(a, std::string("ru\0n x\n", 7));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], LineAssembler::BAD_BYTE);
  EXPECT_EQ(a.bad_byte(), 0x00);
  EXPECT_EQ(a.bad_column(), 3u);
  r = feed_all(a, "ok\xff\xfe\n");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0], LineAssembler::BAD_BYTE);
  EXPECT_EQ(a.bad_byte(), 0xff);
  EXPECT_EQ(a.bad_column(), 3u);
  std::vector<std::string> lines;
  r = feed_all(a, "list\n", &lines);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "list");
}

TEST(LineAssembler, RemembersCrEnding) {
  LineAssembler a;
  feed_all(a, "put a 1 00000000\r");
  EXPECT_TRUE(a.ended_with_cr());
  feed_all(a, "\nput a 1 00000000\n");
  EXPECT_FALSE(a.ended_with_cr());
}

// --- output buffer

TEST(OutBuffer, WholeLinesOrNothing) {
  uint8_t mem[LINK_OUT_CAPACITY];
  OutBuffer o(mem, sizeof mem);
  std::string text(100, 't');
  size_t n = 0;
  while (o.put_line("| ", text.c_str(), 0)) ++n;
  EXPECT_EQ(n, LINK_OUT_CAPACITY / 103);
  size_t used = o.used();
  EXPECT_EQ(used, n * 103);
  EXPECT_FALSE(o.put_line("| ", text.c_str(), 0));
  EXPECT_EQ(o.used(), used);  // a refused line leaves no partial bytes
}

TEST(OutBuffer, KeepLeavesRoom) {
  uint8_t mem[LINK_OUT_CAPACITY];
  OutBuffer o(mem, sizeof mem);
  EXPECT_FALSE(o.put_line("* ", "x", LINK_OUT_CAPACITY - 3));  // needs 4
  EXPECT_TRUE(o.put_line("* ", "x", LINK_OUT_CAPACITY - 4));
}

TEST(OutBuffer, ControlBytesCannotBreakFraming) {
  uint8_t mem[LINK_OUT_CAPACITY];
  OutBuffer o(mem, sizeof mem);
  FakeStream s;
  o.put_line("| ", "a\nb\rc\x01", 0);
  o.drain(s);
  EXPECT_EQ(s.output, "| a?b?c?\n");
}

TEST(OutBuffer, LongTextCut) {
  uint8_t mem[LINK_OUT_CAPACITY];
  OutBuffer o(mem, sizeof mem);
  FakeStream s;
  o.put_line("| ", std::string(500, 'z').c_str(), 0);
  o.drain(s);
  ASSERT_EQ(s.output.size(), (size_t)LINK_MAX_OUT_LINE);
  EXPECT_EQ(s.output.substr(s.output.size() - 4), "...\n");
}

// Storage of any size (the stop gate's is two lines): the same rules, and
// none at all refuses every line instead of writing anywhere.
TEST(OutBuffer, SmallStorageWrapsAndNoneRefuses) {
  OutBuffer none;
  EXPECT_EQ(0u, none.capacity());
  EXPECT_FALSE(none.put_line("* ", "x", 0));
  uint8_t mem[LINK_GATE_OUT_CAPACITY + 8];
  mem[LINK_GATE_OUT_CAPACITY] = 0xEE;
  OutBuffer o(mem, LINK_GATE_OUT_CAPACITY);
  FakeStream s;
  s.write_limit = 5;
  std::string expect;
  for (int round = 0; round < 40; ++round) {
    std::string text = std::string(LINK_MAX_OUT_LINE - 4, (char)('a' + round % 26));
    while (!o.put_line("| ", text.c_str(), 0)) o.drain(s);
    expect += "| " + text + "\n";
  }
  s.write_limit = (size_t)-1;
  o.drain(s);
  EXPECT_EQ(s.output, expect);
  EXPECT_EQ(0xEE, mem[LINK_GATE_OUT_CAPACITY]) << "nothing written past the storage";
}

TEST(OutBuffer, DrainsAsTheStreamAllowsAcrossTheWrap) {
  uint8_t mem[LINK_OUT_CAPACITY];
  OutBuffer o(mem, sizeof mem);
  FakeStream s;
  s.write_limit = 7;
  std::string expect;
  for (int round = 0; round < 50; ++round) {
    std::string text = "line " + std::to_string(round) + std::string(round % 13, '.');
    while (!o.put_line("| ", text.c_str(), 0)) o.drain(s);
    expect += "| " + text + "\n";
    o.drain(s);
  }
  s.write_limit = (size_t)-1;
  o.drain(s);
  EXPECT_EQ(s.output, expect);
  EXPECT_EQ(o.used(), 0u);
}

// --- stop scanner

TEST(StopScanner, StopLines) {
  StopScanner s;
  EXPECT_EQ(stops_in(s, "stop\n"), 1);
  EXPECT_EQ(stops_in(s, "STOP\r\n"), 1);  // once, not again at the LF
  EXPECT_EQ(stops_in(s, "  \tStop\r"), 1);
  EXPECT_EQ(stops_in(s, "stop now\n"), 1);
}

TEST(StopScanner, FiresWhenTheWordEnds) {
  StopScanner s;
  EXPECT_FALSE(s.feed('s'));
  EXPECT_FALSE(s.feed('t'));
  EXPECT_FALSE(s.feed('o'));
  EXPECT_FALSE(s.feed('p'));
  EXPECT_TRUE(s.feed(' '));  // no need to wait for the line end
  EXPECT_FALSE(s.feed('x'));
  EXPECT_FALSE(s.feed('\n'));
}

TEST(StopScanner, NotStop) {
  StopScanner s;
  EXPECT_EQ(stops_in(s, "stopwatch\n"), 0);
  EXPECT_EQ(stops_in(s, "run stop\n"), 0);
  EXPECT_EQ(stops_in(s, "xstop\n"), 0);
  EXPECT_EQ(stops_in(s, "sto\n"), 0);
  EXPECT_EQ(stops_in(s, "s t o p\n"), 0);
}

TEST(StopScanner, AfterJunkAndAcrossCalls) {
  StopScanner s;
  EXPECT_EQ(stops_in(s, std::string("\x00\xff garbage", 10)), 0);
  EXPECT_EQ(stops_in(s, "\nst"), 0);  // new line starts
  EXPECT_EQ(stops_in(s, "op"), 0);
  EXPECT_EQ(stops_in(s, "\n"), 1);
  EXPECT_EQ(stops_in(s, "status\nstop\nlist\nstop\n"), 2);
}

// --- text

TEST(Text, BuildsAndCuts) {
  Text<32> t;
  t.add("a=").add_u32(4294967295u).add(" b=").add_i32(-17).add(" ").add_hex32(0xCBF43926);
  EXPECT_STREQ(t.c_str(), "a=4294967295 b=-17 cbf43926");
  EXPECT_FALSE(t.overflow());
  t.add("0123456789");
  EXPECT_TRUE(t.overflow());
  EXPECT_EQ(t.length(), 31u);
  Text<16> m;
  m.add_ms(4000).add(" ").add_ms(1);
  EXPECT_STREQ(m.c_str(), "4.0 s 0.1 s");
}

TEST(Text, HexDecode) {
  uint8_t b[2];
  EXPECT_TRUE(hex_decode("aB0f", 4, b, 2));
  EXPECT_EQ(b[0], 0xab);
  EXPECT_EQ(b[1], 0x0f);
  EXPECT_FALSE(hex_decode("aB0", 3, b, 2));
  EXPECT_FALSE(hex_decode("zz00", 4, b, 2));
}
