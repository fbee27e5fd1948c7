// PERSEUS.CFG: every key, every class of bad value, the line rules, the
// WiFi/TCP consequences, and a fuzz run that must never misbehave.
#include <gtest/gtest.h>
#include <stdint.h>
#include <string.h>
#include <random>
#include <string>
#include "settings.h"
#include "settings_geometry.h"

namespace {

// Parses text in chunks of `chunk` bytes (0 = all at once).
struct Parsed {
  Settings s;
  SettingsParser p;
};

void parse(Parsed* r, const std::string& text, size_t chunk = 0) {
  r->p.begin(&r->s);
  if (chunk == 0) {
    r->p.feed(text.data(), text.size());
  } else {
    for (size_t off = 0; off < text.size(); off += chunk) r->p.feed(text.data() + off, std::min(chunk, text.size() - off));
  }
  r->p.finish();
}

// The refusals only (notes about WiFi/TCP left out), described.
std::vector<std::string> errors(const Parsed& r) {
  std::vector<std::string> out;
  char line[200];
  for (uint16_t i = 0; i < r.p.error_count(); ++i) {
    if (r.p.error(i).severity != SETTINGS_ERROR) continue;
    r.p.describe(i, line, sizeof(line));
    out.push_back(line);
  }
  return out;
}

std::vector<std::string> notes(const Parsed& r) {
  std::vector<std::string> out;
  char line[200];
  for (uint16_t i = 0; i < r.p.error_count(); ++i) {
    if (r.p.error(i).severity != SETTINGS_NOTE) continue;
    r.p.describe(i, line, sizeof(line));
    out.push_back(line);
  }
  return out;
}

const char* kKey = "00112233445566778899aabbccddeeff00112233445566778899AABBCCDDEEFF";

bool same(const Settings& a, const Settings& b) {
  return memcmp(&a, &b, sizeof(Settings)) == 0;
}

}  // namespace

TEST(Settings, DefaultsComeFromTheConfigHeader) {
  Settings s;
  memset(&s, 0x5A, sizeof(s));
  settings_defaults(&s);
  EXPECT_STREQ("", s.wifi_ssid);
  EXPECT_STREQ("", s.wifi_password);
  EXPECT_EQ(7777, s.tcp_port);
  EXPECT_FALSE(s.link_key_valid);
  EXPECT_EQ(1000000u, s.bus_baud);
  EXPECT_EQ(1, s.ids[0]);
  EXPECT_EQ(4, s.ids[3]);
  EXPECT_EQ(100, s.control_hz);
  EXPECT_EQ(0, s.return_delay_us);
  EXPECT_EQ(90, s.joint_limit_deg);
  EXPECT_EQ(1024, s.joint_min_count);
  EXPECT_EQ(3072, s.joint_max_count);
  EXPECT_EQ(1024, s.gripper_offset);
  EXPECT_EQ(2389, s.max_velocity_cps);
  EXPECT_EQ(20000u, s.max_accel_cps2);
  EXPECT_EQ(400, s.approach_velocity_cps);
  EXPECT_EQ(200, s.tracking_limit);
  EXPECT_EQ(3, s.max_missed_replies);
  EXPECT_EQ(10, s.step_tolerance);
  EXPECT_EQ(3000u, s.step_timeout_ms);
  EXPECT_EQ(200u, s.legacy_interval_ms);
  EXPECT_EQ(200, s.bus_watchdog_ms);
  EXPECT_EQ(20, s.log_keep);
  EXPECT_FALSE(s.wifi_enabled);
  EXPECT_FALSE(s.tcp_control);
}

TEST(Settings, EveryKeyIsRead) {
  Parsed r;
  parse(&r, std::string(
      "# PERSEUS.CFG for the lab\n"
      "wifi_ssid = Lab Net 5\n"
      "wifi_password = \"pass # word \"\n"
      "tcp_port = 8888\n"
      "link_key = ") + kKey + "\n"
      "bus_baud = 3000000\n"
      "ids = 11, 12,13 ,14\n"
      "control_hz = 200\n"
      "return_delay_us = 4\n"
      "joint_limit_deg = 81\n"
      "gripper_offset = 2000\n"
      "max_velocity_cps = 2000\n"
      "max_accel_cps2 = 15000\n"
      "approach_velocity_cps = 300\n"
      "tracking_limit = 150\n"
      "max_missed_replies = 5\n"
      "step_tolerance = 20\n"
      "step_timeout_ms = 5000\n"
      "legacy_interval_ms = 250\n"
      "bus_watchdog_ms = 100\n"
      "log_keep = 7\n");
  EXPECT_EQ(std::vector<std::string>(), errors(r));
  EXPECT_EQ(std::vector<std::string>(), notes(r));
  const Settings& s = r.s;
  EXPECT_STREQ("Lab Net 5", s.wifi_ssid);
  EXPECT_STREQ("pass # word ", s.wifi_password);
  EXPECT_EQ(8888, s.tcp_port);
  EXPECT_TRUE(s.link_key_valid);
  EXPECT_EQ(0x00, s.link_key[0]);
  EXPECT_EQ(0x11, s.link_key[1]);
  EXPECT_EQ(0xFF, s.link_key[31]);
  EXPECT_EQ(3000000u, s.bus_baud);
  EXPECT_EQ(11, s.ids[0]);
  EXPECT_EQ(12, s.ids[1]);
  EXPECT_EQ(13, s.ids[2]);
  EXPECT_EQ(14, s.ids[3]);
  EXPECT_EQ(200, s.control_hz);
  EXPECT_EQ(4, s.return_delay_us);
  EXPECT_EQ(81, s.joint_limit_deg);
  EXPECT_EQ(1126, s.joint_min_count) << "-81 deg -> 1126, as the spec's example";
  EXPECT_EQ(2969, s.joint_max_count);
  EXPECT_EQ(2000, s.gripper_offset);
  EXPECT_EQ(2000, s.max_velocity_cps);
  EXPECT_EQ(15000u, s.max_accel_cps2);
  EXPECT_EQ(300, s.approach_velocity_cps);
  EXPECT_EQ(150, s.tracking_limit);
  EXPECT_EQ(5, s.max_missed_replies);
  EXPECT_EQ(20, s.step_tolerance);
  EXPECT_EQ(5000u, s.step_timeout_ms);
  EXPECT_EQ(250u, s.legacy_interval_ms);
  EXPECT_EQ(100, s.bus_watchdog_ms);
  EXPECT_EQ(7, s.log_keep);
  EXPECT_TRUE(s.wifi_enabled);
  EXPECT_TRUE(s.tcp_control);
  EXPECT_EQ(21u, r.p.lines());
}

struct BadCase {
  const char* line;
  const char* want;  // the whole described error
};

TEST(Settings, EveryBadValueClassIsNamedAndKeepsTheDefault) {
  const BadCase cases[] = {
      {"tcp_port = 0", "PERSEUS.CFG line 1: tcp_port: 0 is out of range (expected 1..65535)"},
      {"tcp_port = 65536", "PERSEUS.CFG line 1: tcp_port: 65536 is out of range (expected 1..65535)"},
      {"tcp_port = -1", "PERSEUS.CFG line 1: tcp_port: '-1' is not a whole number (expected 1..65535)"},
      {"tcp_port = +80", "PERSEUS.CFG line 1: tcp_port: '+80' is not a whole number (expected 1..65535)"},
      {"tcp_port = 0x50", "PERSEUS.CFG line 1: tcp_port: '0x50' is not a whole number (expected 1..65535)"},
      {"tcp_port = 80.5", "PERSEUS.CFG line 1: tcp_port: '80.5' is not a whole number (expected 1..65535)"},
      {"tcp_port =", "PERSEUS.CFG line 1: tcp_port: '' is not a whole number (expected 1..65535)"},
      {"tcp_port = 1234567890", "PERSEUS.CFG line 1: tcp_port: '1234567890' is not a whole number (expected 1..65535)"},
      {"tcp_port = 80 81", "PERSEUS.CFG line 1: tcp_port: '80 81' is not a whole number (expected 1..65535)"},
      {"control_hz = 5000", "PERSEUS.CFG line 1: control_hz: 5000 is out of range (expected 10..1000)"},
      {"control_hz = 9", "PERSEUS.CFG line 1: control_hz: 9 is out of range (expected 10..1000)"},
      {"return_delay_us = 501",
       "PERSEUS.CFG line 1: return_delay_us: 501 is odd (the servo counts in 2 us steps; expected an even 0..508)"},
      {"return_delay_us = 510", "PERSEUS.CFG line 1: return_delay_us: 510 is out of range (expected 0..508)"},
      {"joint_limit_deg = 91",
       "PERSEUS.CFG line 1: joint_limit_deg: 91 is out of range (expected 1..90): the file can only tighten the limit"},
      {"joint_limit_deg = 0", "PERSEUS.CFG line 1: joint_limit_deg: 0 is out of range (expected 1..90)"},
      {"gripper_offset = 3071", "PERSEUS.CFG line 1: gripper_offset: 3071 is out of range (expected 0..3070)"},
      {"max_velocity_cps = 2390", "PERSEUS.CFG line 1: max_velocity_cps: 2390 is out of range (expected 1..2389)"},
      {"max_accel_cps2 = 20001", "PERSEUS.CFG line 1: max_accel_cps2: 20001 is out of range (expected 1..20000)"},
      {"approach_velocity_cps = 0", "PERSEUS.CFG line 1: approach_velocity_cps: 0 is out of range (expected 1..2389)"},
      {"tracking_limit = 3000", "PERSEUS.CFG line 1: tracking_limit: 3000 is out of range (expected 1..2048)"},
      {"max_missed_replies = 0", "PERSEUS.CFG line 1: max_missed_replies: 0 is out of range (expected 1..100)"},
      {"step_tolerance = 201", "PERSEUS.CFG line 1: step_tolerance: 201 is out of range (expected 1..200)"},
      {"step_timeout_ms = 99", "PERSEUS.CFG line 1: step_timeout_ms: 99 is out of range (expected 100..600000)"},
      {"legacy_interval_ms = 3520", "PERSEUS.CFG line 1: legacy_interval_ms: 3520 is out of range (expected 1..3519)"},
      {"bus_watchdog_ms = 30",
       "PERSEUS.CFG line 1: bus_watchdog_ms: 30 is not a multiple of 20 (expected 0 = off, or 20..2540 in steps of 20)"},
      {"bus_watchdog_ms = 2560", "PERSEUS.CFG line 1: bus_watchdog_ms: 2560 is out of range (expected 0..2540)"},
      {"log_keep = 101", "PERSEUS.CFG line 1: log_keep: 101 is out of range (expected 0..100)"},
      {"bus_baud = 12345",
       "PERSEUS.CFG line 1: bus_baud: '12345' is not a Dynamixel rate (expected 9600, 57600, 115200, 1000000, 2000000, 3000000)"},
      {"bus_baud = 4000000",
       "PERSEUS.CFG line 1: bus_baud: '4000000' is beyond the Due's USART (expected 9600, 57600, 115200, 1000000, 2000000, 3000000)"},
      {"bus_baud = fast",
       "PERSEUS.CFG line 1: bus_baud: 'fast' is not a Dynamixel rate (expected 9600, 57600, 115200, 1000000, 2000000, 3000000)"},
      {"ids = 1,2,3", "PERSEUS.CFG line 1: ids: expected 4 IDs (R0 R1 R2 gripper), got 3"},
      {"ids = 1,2,3,4,5", "PERSEUS.CFG line 1: ids: expected 4 IDs (R0 R1 R2 gripper), got 5"},
      {"ids = 1,2,2,4", "PERSEUS.CFG line 1: ids: ID 2 is given twice (expected four different IDs)"},
      {"ids = 1,2,3,300", "PERSEUS.CFG line 1: ids: ID 300 is out of range (expected 0..252)"},
      {"ids = 1,2,3,", "PERSEUS.CFG line 1: ids: expected 4 IDs (R0 R1 R2 gripper), got a trailing ','"},
      {"ids = 1,,2,3", "PERSEUS.CFG line 1: ids: '' is not an ID (expected four different IDs 0..252, e.g. 1,2,3,4)"},
      {"ids = a,b,c,d", "PERSEUS.CFG line 1: ids: 'a' is not an ID (expected four different IDs 0..252, e.g. 1,2,3,4)"},
      {"ids =", "PERSEUS.CFG line 1: ids: expected 4 IDs (R0 R1 R2 gripper), got 0"},
      {"wifi_ssid = 123456789012345678901234567890123",
       "PERSEUS.CFG line 1: wifi_ssid: is 33 characters long (expected at most 32)"},
      {"wifi_password = secret7",
       "PERSEUS.CFG line 1: wifi_password: is 7 characters long (expected 8..63, or empty for an open network)"},
      {"link_key = 0011", "PERSEUS.CFG line 1: link_key: expected 64 hex digits (32 bytes), got 4 characters"},
      {"link_key = 00112233445566778899aabbccddeeff00112233445566778899aabbccddeefg",
       "PERSEUS.CFG line 1: link_key: character 64 is not a hex digit (expected 64 hex digits)"},
      {"link_key = 0000000000000000000000000000000000000000000000000000000000000000",
       "PERSEUS.CFG line 1: link_key: all zeros is not a key (expected 64 random hex digits)"},
      {"contrl_hz = 100", "PERSEUS.CFG line 1: contrl_hz: unknown key (the keys are listed in docs/configuration.md)"},
      {"control_hz 100", "PERSEUS.CFG line 1: control_hz: expected 'key = value' (no '=' after the key)"},
      {"= 100", "PERSEUS.CFG line 1: expected 'key = value', got no key before '='"},
      {"wifi_ssid = \"open", "PERSEUS.CFG line 1: wifi_ssid: missing closing '\"' (entry ignored)"},
      {"wifi_ssid = \"a\" b", "PERSEUS.CFG line 1: wifi_ssid: unexpected text after the closing '\"' (entry ignored)"},
  };
  Settings d;
  settings_defaults(&d);
  for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); ++i) {
    Parsed r;
    parse(&r, std::string(cases[i].line) + "\n");
    std::vector<std::string> e = errors(r);
    ASSERT_EQ(1u, e.size()) << cases[i].line;
    EXPECT_EQ(cases[i].want, e[0]) << cases[i].line;
    Settings got = r.s;
    EXPECT_TRUE(same(d, got)) << cases[i].line << ": the default did not stay";
  }
}

TEST(Settings, SecretsAreNeverEchoed) {
  Parsed r;
  parse(&r, "wifi_password = hunter2\nlink_key = zzzzsecretzzzz\n");
  char line[200];
  for (uint16_t i = 0; i < r.p.error_count(); ++i) {
    r.p.describe(i, line, sizeof(line));
    EXPECT_EQ(nullptr, strstr(line, "hunter2")) << line;
    EXPECT_EQ(nullptr, strstr(line, "secret")) << line;
  }
}

// Issue 10 §5: a malformed secret line (no '=', a pasted key or password
// alone, junk bytes, an overlong line) must not show any part of the value
// in the report `status` prints to anyone on the network.
TEST(Settings, MalformedSecretLinesEchoNoPartOfTheSecret) {
  const char* lines[] = {
      "link_key:0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef\n",
      "link_key0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef\n",
      "LINK_KEY 0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef\n",
      "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef\n",
      "link_key:0123456789abcdef0123456789abcdef\x01 = x\n",
      "wifi_password:SuperSecret\n",
      "wifi_passwordSuperSecret = x\n",
      "SuperSecret\n",
      "wifi_password:SuperSecret\x7f\n",
  };
  for (const char* l : lines) {
    Parsed r;
    parse(&r, l);
    ASSERT_GT(r.p.error_count(), 0u) << l;
    char line[200];
    for (uint16_t i = 0; i < r.p.error_count(); ++i) {
      r.p.describe(i, line, sizeof(line));
      EXPECT_EQ(nullptr, strstr(line, "0123")) << line;
      EXPECT_EQ(nullptr, strstr(line, "Sup")) << line;
    }
  }
  // the key is still named where it was written
  Parsed r;
  parse(&r, "link_key:0123456789abcdef\n");
  std::vector<std::string> e = errors(r);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0], "PERSEUS.CFG line 1: link_key: expected 'key = value' (no '=' after the key)");
}

TEST(Settings, KeysAreCaseInsensitiveAndCommentsAnywhere) {
  Parsed r;
  parse(&r,
        "   # indented comment\n"
        "\n"
        "\t \n"
        "CONTROL_HZ=250   # faster\n"
        "Log_Keep\t=\t3#three\n"
        "wifi_ssid = \"#hash \\\"quoted\\\" \\\\ net\"  # comment after a quote\n");
  EXPECT_EQ(std::vector<std::string>(), errors(r));
  EXPECT_EQ(250, r.s.control_hz);
  EXPECT_EQ(3, r.s.log_keep);
  EXPECT_STREQ("#hash \"quoted\" \\ net", r.s.wifi_ssid);
}

TEST(Settings, DuplicateKeyIsAnErrorAndNeitherValueCounts) {
  Parsed r;
  parse(&r, "control_hz = 200\nlog_keep = 5\ncontrol_hz = 300\nCONTROL_HZ = 400\n");
  std::vector<std::string> e = errors(r);
  ASSERT_EQ(2u, e.size());
  EXPECT_EQ("PERSEUS.CFG line 3: control_hz: given twice (first on line 1): neither is used, the default stays", e[0]);
  EXPECT_EQ("PERSEUS.CFG line 4: CONTROL_HZ: given twice (first on line 1): neither is used, the default stays", e[1]);
  EXPECT_EQ(100, r.s.control_hz);
  EXPECT_EQ(5, r.s.log_keep);
}

// issue settings_apply.cpp#u854: a duplicate legacy_interval_ms goes back to the default too
TEST(Settings, DuplicateLegacyIntervalKeepsTheDefault) {
  Parsed r;
  parse(&r, "legacy_interval_ms = 250\nlegacy_interval_ms = 300\n");
  std::vector<std::string> e = errors(r);
  ASSERT_EQ(1u, e.size());
  EXPECT_EQ("PERSEUS.CFG line 2: legacy_interval_ms: given twice (first on line 1): neither is used, the default stays",
            e[0]);
  EXPECT_EQ(200u, r.s.legacy_interval_ms);
}

TEST(Settings, DuplicateLinkKeyDisablesTcpControl) {
  Parsed r;
  parse(&r, std::string("link_key = ") + kKey + "\nlink_key = " + kKey + "\n");
  EXPECT_FALSE(r.s.link_key_valid);
  EXPECT_FALSE(r.s.tcp_control);
  std::vector<std::string> n = notes(r);
  ASSERT_FALSE(n.empty());
  EXPECT_NE(std::string::npos, n.back().find("link_key: invalid: TCP control refused"));
}

TEST(Settings, OverlongLinesAreRefusedAndTheNextLineIsRead) {
  std::string exact = "wifi_ssid = " + std::string(116, 'x');  // 128 bytes: too long an SSID, not too long a line
  ASSERT_EQ(128u, exact.size());
  std::string over = "wifi_ssid = " + std::string(117, 'y');  // 129 bytes
  Parsed r;
  parse(&r, exact + "\r\n" + over + "\ncontrol_hz = 20\n" + std::string(5000, 'z') + "\nlog_keep = 1\n");
  std::vector<std::string> e = errors(r);
  ASSERT_EQ(3u, e.size());
  EXPECT_EQ("PERSEUS.CFG line 1: wifi_ssid: is 116 characters long (expected at most 32)", e[0]);
  EXPECT_EQ("PERSEUS.CFG line 2: wifi_ssid: line is longer than 128 bytes (ignored)", e[1]);
  // an unknown first word is not shown: it may be a pasted secret
  EXPECT_EQ("PERSEUS.CFG line 4: line is longer than 128 bytes (ignored)", e[2]);
  EXPECT_EQ(20, r.s.control_hz);
  EXPECT_EQ(1, r.s.log_keep);
  EXPECT_EQ(5u, r.p.lines());
}

TEST(Settings, BinaryJunkIsRefusedLineByLine) {
  std::string text("control_hz = 2\x00" "00\n", 18);
  text += "log_keep = \xff\xfe\n";
  text += "tcp_port = 12\r34\n";
  text += "step_tolerance = 7\n";
  Parsed r;
  parse(&r, text);
  std::vector<std::string> e = errors(r);
  ASSERT_EQ(3u, e.size());
  EXPECT_EQ("PERSEUS.CFG line 1: control_hz: byte 0x00 at column 15 is not printable ASCII (line ignored)", e[0]);
  EXPECT_EQ("PERSEUS.CFG line 2: log_keep: byte 0xff at column 12 is not printable ASCII (line ignored)", e[1]);
  EXPECT_EQ("PERSEUS.CFG line 3: tcp_port: byte 0x0d at column 14 is not printable ASCII (line ignored)", e[2]);
  EXPECT_EQ(100, r.s.control_hz);
  EXPECT_EQ(7, r.s.step_tolerance);
}

TEST(Settings, CrlfAndLfAndNoFinalNewlineGiveTheSameResult) {
  std::string lf = std::string("wifi_ssid = lab\nlink_key = ") + kKey + "\ncontrol_hz = 50\nbad line\nids = 4,3,2,1";
  std::string crlf;
  for (char c : lf) {
    if (c == '\n') crlf += "\r\n";
    else crlf += c;
  }
  Parsed a, b, c;
  parse(&a, lf);
  parse(&b, crlf + "\r\n");
  parse(&c, crlf, 1);
  EXPECT_TRUE(same(a.s, b.s));
  EXPECT_TRUE(same(a.s, c.s));
  EXPECT_EQ(errors(a), errors(b));
  EXPECT_EQ(errors(a), errors(c));
  EXPECT_EQ(4, a.s.ids[0]);
  EXPECT_EQ(1, a.s.ids[3]);
  EXPECT_EQ(50, a.s.control_hz);
  ASSERT_EQ(1u, errors(a).size());
}

TEST(Settings, ByteOrderMarkIsSkipped) {
  Parsed r;
  parse(&r, "\xef\xbb\xbf" "control_hz = 500\n");
  EXPECT_EQ(std::vector<std::string>(), errors(r));
  EXPECT_EQ(500, r.s.control_hz);
}

// issue settings.cpp#u2274: after a byte-order mark, a bad byte right after it (column 4) is found
TEST(Settings, BadByteRightAfterAByteOrderMarkIsNamed) {
  Parsed r;
  parse(&r, "\xef\xbb\xbf\x7f" "control_hz = 500\nlog_keep = 4\n");
  std::vector<std::string> e = errors(r);
  ASSERT_EQ(1u, e.size());
  EXPECT_EQ("PERSEUS.CFG line 1: byte 0x7f at column 4 is not printable ASCII (line ignored)", e[0]);
  EXPECT_EQ(100, r.s.control_hz);
  EXPECT_EQ(4, r.s.log_keep);
}

TEST(Settings, MissingFileMeansDefaultsWithWifiOff) {
  Parsed r;
  r.p.begin(&r.s);
  r.p.finish_missing();
  Settings d;
  settings_defaults(&d);
  d.joint_min_count = 1024;
  d.joint_max_count = 3072;
  EXPECT_TRUE(same(d, r.s));
  EXPECT_FALSE(r.s.wifi_enabled);
  EXPECT_FALSE(r.s.tcp_control);
  std::vector<std::string> n = notes(r);
  ASSERT_EQ(3u, n.size());
  EXPECT_EQ("note: PERSEUS.CFG: not found: all defaults, WiFi off", n[0]);
  EXPECT_EQ("note: PERSEUS.CFG: wifi_ssid: not set: WiFi off", n[1]);
  EXPECT_EQ("note: PERSEUS.CFG: link_key: not set: TCP control refused (changing commands need a 64-hex-digit key)",
            n[2]);
  EXPECT_EQ(0u, r.p.refused());
}

TEST(Settings, WifiAndTcpRules) {
  {
    Parsed r;  // SSID but no key: WiFi on, TCP control refused and said so
    parse(&r, "wifi_ssid = lab\nwifi_password = longenough\n");
    EXPECT_TRUE(r.s.wifi_enabled);
    EXPECT_FALSE(r.s.tcp_control);
    std::vector<std::string> n = notes(r);
    ASSERT_EQ(1u, n.size());
    EXPECT_EQ("note: PERSEUS.CFG: link_key: not set: TCP control refused (changing commands need a 64-hex-digit key)",
              n[0]);
  }
  {
    Parsed r;  // an invalid key: the entry is refused and TCP control too
    parse(&r, "wifi_ssid = lab\nlink_key = abc\n");
    EXPECT_TRUE(r.s.wifi_enabled);
    EXPECT_FALSE(r.s.tcp_control);
    std::vector<std::string> n = notes(r);
    ASSERT_EQ(1u, n.size());
    EXPECT_EQ("note: PERSEUS.CFG line 2: link_key: invalid: TCP control refused (changing commands need a valid key)",
              n[0]);
  }
  {
    Parsed r;  // a password without SSID: WiFi stays off
    parse(&r, std::string("wifi_password = longenough\nlink_key = ") + kKey + "\n");
    EXPECT_FALSE(r.s.wifi_enabled);
    EXPECT_TRUE(r.s.tcp_control);
    std::vector<std::string> n = notes(r);
    ASSERT_EQ(1u, n.size());
    EXPECT_EQ("note: PERSEUS.CFG: wifi_ssid: not set but wifi_password is: WiFi off", n[0]);
  }
  {
    Parsed r;  // an empty SSID is "not configured"; empty password = open network
    parse(&r, "wifi_ssid =\nwifi_password = \"\"\n");
    EXPECT_FALSE(r.s.wifi_enabled);
    EXPECT_EQ(std::vector<std::string>(), errors(r));
  }
}

TEST(Settings, CrossChecksAdjustAndSaySo) {
  {
    Parsed r;
    parse(&r, "max_velocity_cps = 300\n");
    EXPECT_EQ(300, r.s.approach_velocity_cps) << "the default approach (400) is above the new limit";
    std::vector<std::string> n = notes(r);
    ASSERT_FALSE(n.empty());
    EXPECT_EQ("note: PERSEUS.CFG: approach_velocity_cps: 400 is above max_velocity_cps 300: using 300", n[0]);
  }
  {
    Parsed r;
    parse(&r, "control_hz = 10\n");
    EXPECT_EQ(300, r.s.bus_watchdog_ms) << "3 periods of 100 ms";
    std::vector<std::string> n = notes(r);
    ASSERT_FALSE(n.empty());
    EXPECT_EQ("note: PERSEUS.CFG: bus_watchdog_ms: 200 is shorter than 3 control periods at 10 Hz: using 300", n[0]);
  }
  {
    Parsed r;
    parse(&r, "control_hz = 30\nbus_watchdog_ms = 60\n");
    EXPECT_EQ(100, r.s.bus_watchdog_ms) << "3 x 33.3 ms rounds up to 100";
    EXPECT_EQ("note: PERSEUS.CFG line 2: bus_watchdog_ms: 60 is shorter than 3 control periods at 30 Hz: using 100",
              notes(r)[0]);
  }
  {
    Parsed r;
    parse(&r, "control_hz = 10\nbus_watchdog_ms = 0\n");
    EXPECT_EQ(0, r.s.bus_watchdog_ms) << "0 = off is allowed";
  }
  {
    Parsed r;
    parse(&r, "joint_limit_deg = 45\n");
    EXPECT_EQ(1536, r.s.joint_min_count);
    EXPECT_EQ(2560, r.s.joint_max_count);
  }
}

TEST(Settings, ReportListIsBoundedButCountsEverything) {
  std::string text;
  for (int i = 0; i < 100; ++i) text += "nonsense_" + std::to_string(i) + " = 1\n";
  text += "control_hz = 123\n";
  Parsed r;
  parse(&r, text);
  EXPECT_EQ(SETTINGS_MAX_ERRORS, r.p.error_count());
  EXPECT_EQ(100u, r.p.refused());
  EXPECT_EQ(102u, r.p.error_total()) << "100 errors and the WiFi and TCP notes";
  EXPECT_EQ(123, r.s.control_hz);
  EXPECT_EQ(1u, r.p.error(0).line);
  EXPECT_STREQ("nonsense_0", r.p.error(0).key);
  EXPECT_EQ(0u, r.p.error(500).line) << "out of range: an empty report, not a crash";
  char tiny[8];
  r.p.describe(0, tiny, sizeof(tiny));
  EXPECT_STREQ("PERSEUS", tiny);
}

TEST(Settings, FeedAfterFinishIsIgnored) {
  Parsed r;
  parse(&r, "control_hz = 200\n");
  r.p.feed("control_hz = 300\n", 17);
  r.p.finish();
  EXPECT_EQ(200, r.s.control_hz);
}

// Random bytes, random structure, random chunking: nothing out of bounds
// (run under -DPERSEUS_SANITIZE=ON to have ASan check), every value within
// its documented range, and the chunking never changes the result.
TEST(SettingsFuzz, RandomInputNeverMisbehaves) {
  std::mt19937 rng(20240601);
  const char* pieces[] = {"control_hz", "=", " ", "\t", "#", "\"", "\\", "\r", "\n", "1", "99999", "ids", "1,2,3,4",
                          ",", "link_key", kKey, "wifi_ssid", "bus_watchdog_ms", "20", "log_keep", "\xef\xbb\xbf",
                          "bus_baud", "1000000", "return_delay_us", "7"};
  const size_t npieces = sizeof(pieces) / sizeof(pieces[0]);
  for (int iter = 0; iter < 3000; ++iter) {
    std::string text;
    size_t parts = rng() % 200;
    for (size_t i = 0; i < parts; ++i) {
      if (rng() % 3 == 0) {
        size_t n = rng() % 20;
        for (size_t k = 0; k < n; ++k) text.push_back(static_cast<char>(rng() & 0xFF));
      } else {
        text += pieces[rng() % npieces];
      }
      if (rng() % 50 == 0) text += std::string(rng() % 300, 'a');
    }
    Parsed whole, bytes;
    parse(&whole, text);
    parse(&bytes, text, 1 + rng() % 7);
    ASSERT_TRUE(same(whole.s, bytes.s)) << "iteration " << iter;
    ASSERT_EQ(whole.p.error_total(), bytes.p.error_total()) << "iteration " << iter;
    const Settings& s = whole.s;
    ASSERT_GE(s.control_hz, 10);
    ASSERT_LE(s.control_hz, 1000);
    ASSERT_LE(s.return_delay_us, 508);
    ASSERT_EQ(0, s.return_delay_us % 2);
    ASSERT_EQ(0, s.bus_watchdog_ms % 20);
    ASSERT_TRUE(s.bus_watchdog_ms == 0 || s.bus_watchdog_ms * s.control_hz >= 3000u);
    ASSERT_LE(s.joint_limit_deg, 90);
    ASSERT_LE(s.approach_velocity_cps, s.max_velocity_cps);
    ASSERT_LE(s.log_keep, 100);
    ASSERT_LT(strlen(s.wifi_ssid), sizeof(s.wifi_ssid));
    ASSERT_LT(strlen(s.wifi_password), sizeof(s.wifi_password));
    for (int a = 0; a < 4; ++a) {
      ASSERT_LE(s.ids[a], 252);
      for (int b = a + 1; b < 4; ++b) ASSERT_NE(s.ids[a], s.ids[b]);
    }
    ASSERT_EQ(s.tcp_control, s.link_key_valid);
    ASSERT_EQ(s.wifi_enabled, s.wifi_ssid[0] != 0);
    char line[200];
    for (uint16_t i = 0; i < whole.p.error_count(); ++i) {
      whole.p.describe(i, line, sizeof(line));
      for (const char* p = line; *p; ++p) ASSERT_TRUE(*p >= 0x20 && *p <= 0x7E) << "unprintable in a report";
    }
  }
}

// --- the arm geometry keys (issue 14)

TEST(SettingsGeometry, DefaultsAreTheConfigHeadersInMillimetres) {
  Settings s;
  settings_defaults(&s);
  EXPECT_EQ(s.root_offset_mm, 40);
  EXPECT_EQ(s.link_mm[0], 100);
  EXPECT_EQ(s.link_mm[1], 100);
  EXPECT_EQ(s.link_mm[2], 200);
  EXPECT_EQ(s.link_clearance_mm, 30);
  EXPECT_EQ(s.body_xmin_mm, -150);
  EXPECT_EQ(s.body_xmax_mm, 150);
  EXPECT_EQ(s.body_ymin_mm, -300);
  EXPECT_EQ(s.body_ymax_mm, 0);
  // and as the checks' limits they are exactly traj_default_limits()
  TrajLimits from_file, builtin;
  traj_default_limits(&from_file);
  traj_default_limits(&builtin);
  from_file.link_clearance_m = 0;
  from_file.geometry.link_m[2] = 0;
  settings_apply_geometry(s, &from_file);
  // field by field: a memcmp also compared the struct's padding, which holds
  // whatever the stack had (it failed now and then in a clean build)
  EXPECT_EQ(from_file.link_clearance_m, builtin.link_clearance_m);
  EXPECT_EQ(from_file.geometry.root_offset_m, builtin.geometry.root_offset_m);
  for (int j = 0; j < PERSEUS_JOINTS; ++j) EXPECT_EQ(from_file.geometry.link_m[j], builtin.geometry.link_m[j]) << j;
  EXPECT_EQ(from_file.geometry.body_xmin_m, builtin.geometry.body_xmin_m);
  EXPECT_EQ(from_file.geometry.body_xmax_m, builtin.geometry.body_xmax_m);
  EXPECT_EQ(from_file.geometry.body_ymin_m, builtin.geometry.body_ymin_m);
  EXPECT_EQ(from_file.geometry.body_ymax_m, builtin.geometry.body_ymax_m);
  EXPECT_EQ(from_file.collision_samples, builtin.collision_samples);
}

TEST(SettingsGeometry, EveryKeyIsReadAndApplied) {
  Parsed r;
  parse(&r, "root_offset_mm = 55\nlink0_mm = 120\nlink1_mm = 80\nlink2_mm = 250\nlink_clearance_mm = 45\n"
            "body_xmin_mm = -200\nbody_xmax_mm = 180\nbody_ymin_mm = -400\nBODY_YMAX_MM = \"-5\"\n");
  EXPECT_TRUE(errors(r).empty());
  EXPECT_EQ(r.s.root_offset_mm, 55);
  EXPECT_EQ(r.s.link_mm[0], 120);
  EXPECT_EQ(r.s.link_mm[1], 80);
  EXPECT_EQ(r.s.link_mm[2], 250);
  EXPECT_EQ(r.s.link_clearance_mm, 45);
  EXPECT_EQ(r.s.body_xmin_mm, -200);
  EXPECT_EQ(r.s.body_xmax_mm, 180);
  EXPECT_EQ(r.s.body_ymin_mm, -400);
  EXPECT_EQ(r.s.body_ymax_mm, -5);
  TrajLimits l;
  traj_default_limits(&l);
  const uint32_t velocity = l.max_velocity_cps;
  settings_apply_geometry(r.s, &l);
  EXPECT_FLOAT_EQ(l.geometry.root_offset_m, 0.055f);
  EXPECT_FLOAT_EQ(l.geometry.link_m[0], 0.12f);
  EXPECT_FLOAT_EQ(l.geometry.link_m[1], 0.08f);
  EXPECT_FLOAT_EQ(l.geometry.link_m[2], 0.25f);
  EXPECT_FLOAT_EQ(l.link_clearance_m, 0.045f);
  EXPECT_FLOAT_EQ(l.geometry.body_xmin_m, -0.2f);
  EXPECT_FLOAT_EQ(l.geometry.body_xmax_m, 0.18f);
  EXPECT_FLOAT_EQ(l.geometry.body_ymin_m, -0.4f);
  EXPECT_FLOAT_EQ(l.geometry.body_ymax_m, -0.005f);
  EXPECT_EQ(l.max_velocity_cps, velocity);   // nothing else touched
}

TEST(SettingsGeometry, BadValuesAreNamedAndKeepTheDefault) {
  const BadCase cases[] = {
      {"link0_mm = 9", "PERSEUS.CFG line 1: link0_mm: 9 is out of range (expected 10..1000)"},
      {"link2_mm = 1001", "PERSEUS.CFG line 1: link2_mm: 1001 is out of range (expected 10..1000)"},
      {"link1_mm = -20", "PERSEUS.CFG line 1: link1_mm: '-20' is not a whole number (expected 10..1000)"},
      {"root_offset_mm = 501", "PERSEUS.CFG line 1: root_offset_mm: 501 is out of range (expected 0..500)"},
      {"link_clearance_mm = 0", "PERSEUS.CFG line 1: link_clearance_mm: 0 is out of range (expected 1..500)"},
      {"link_clearance_mm = 2.5", "PERSEUS.CFG line 1: link_clearance_mm: '2.5' is not a whole number (expected 1..500)"},
      {"body_xmin_mm = -2001", "PERSEUS.CFG line 1: body_xmin_mm: -2001 is out of range (expected -2000..2000)"},
      {"body_ymax_mm = 2001", "PERSEUS.CFG line 1: body_ymax_mm: 2001 is out of range (expected -2000..2000)"},
      {"body_ymin_mm = --3", "PERSEUS.CFG line 1: body_ymin_mm: '--3' is not a whole number of mm (expected -2000..2000)"},
      {"body_ymin_mm = -", "PERSEUS.CFG line 1: body_ymin_mm: '-' is not a whole number of mm (expected -2000..2000)"},
      {"body_xmax_mm = +5", "PERSEUS.CFG line 1: body_xmax_mm: '+5' is not a whole number of mm (expected -2000..2000)"},
      {"body_xmax_mm =", "PERSEUS.CFG line 1: body_xmax_mm: '' is not a whole number of mm (expected -2000..2000)"},
      {"body_xmax_mm = -150",
       "PERSEUS.CFG line 1: body_xmin_mm: -150 is not below body_xmax_mm -150: both keep their defaults"},
      {"body_ymin_mm = 10",
       "PERSEUS.CFG line 1: body_ymin_mm: 10 is not below body_ymax_mm 0: both keep their defaults"},
  };
  Settings d;
  settings_defaults(&d);
  for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); ++i) {
    Parsed r;
    parse(&r, std::string(cases[i].line) + "\n");
    std::vector<std::string> e = errors(r);
    ASSERT_EQ(1u, e.size()) << cases[i].line;
    EXPECT_EQ(cases[i].want, e[0]) << cases[i].line;
    EXPECT_TRUE(same(d, r.s)) << cases[i].line << ": the default did not stay";
  }
  // given twice: neither counts
  Parsed r;
  parse(&r, "link1_mm = 50\nlink1_mm = 60\n");
  ASSERT_EQ(errors(r).size(), 1u);
  EXPECT_EQ(r.s.link_mm[1], 100);
}

TEST(SettingsGeometry, GeometriesThatRefuseEverythingAreNoted) {
  // a box around the R0 axis: every pose collides
  Parsed r;
  parse(&r, "body_ymax_mm = 50\n");
  EXPECT_TRUE(errors(r).empty());
  bool noted = false;
  for (const std::string& n : notes(r))
    noted = noted || n == "note: PERSEUS.CFG: root_offset_mm: the R0 axis (0, 40) is inside the body box: "
                          "every trajectory is refused";
  EXPECT_TRUE(noted);
  // a clearance above L1: inside the joint limits the L0-L2 gap is L1 in every pose
  Parsed c;
  parse(&c, "link1_mm = 25\n");
  noted = false;
  for (const std::string& n : notes(c))
    noted = noted || n == "note: PERSEUS.CFG line 1: link_clearance_mm: 30 is above link1_mm 25, the L0-L2 gap in "
                          "every pose: every trajectory is refused";
  EXPECT_TRUE(noted) << (notes(c).empty() ? "" : notes(c)[0]);
}

TEST(Settings, OnControllerLostIsExactlyHoldOrContinue) {
  Parsed r;
  parse(&r, "# nothing\n");
  EXPECT_TRUE(r.s.hold_on_controller_lost);  // the default holds the arm
  parse(&r, "on_controller_lost = continue\n");
  EXPECT_TRUE(errors(r).empty());
  EXPECT_FALSE(r.s.hold_on_controller_lost);
  parse(&r, "on_controller_lost = hold\n");
  EXPECT_TRUE(errors(r).empty());
  EXPECT_TRUE(r.s.hold_on_controller_lost);
  // a word that only begins with one of them is neither
  parse(&r, "on_controller_lost = holding\n");
  ASSERT_EQ(1u, errors(r).size());
  EXPECT_EQ("PERSEUS.CFG line 1: on_controller_lost: 'holding' is not hold or continue", errors(r)[0]);
  EXPECT_TRUE(r.s.hold_on_controller_lost);
  parse(&r, "on_controller_lost = continued\n");
  ASSERT_EQ(1u, errors(r).size());
  EXPECT_EQ("PERSEUS.CFG line 1: on_controller_lost: 'continued' is not hold or continue", errors(r)[0]);
  EXPECT_TRUE(r.s.hold_on_controller_lost);
}

TEST(Settings, TorqueCheckRequireOrWarn) {
  Parsed r;
  parse(&r, "# nothing\n");
  EXPECT_FALSE(r.s.torque_check_warn);   // the default refuses a smooth run without the host's ok
  parse(&r, "torque_check = warn\n");
  EXPECT_TRUE(errors(r).empty());
  EXPECT_TRUE(r.s.torque_check_warn);
  parse(&r, "torque_check = require\n");
  EXPECT_FALSE(r.s.torque_check_warn);
  parse(&r, "torque_check = maybe\n");
  ASSERT_EQ(1u, errors(r).size());
  EXPECT_EQ("PERSEUS.CFG line 1: torque_check: 'maybe' is not require or warn", errors(r)[0]);
  EXPECT_FALSE(r.s.torque_check_warn);
  parse(&r, "torque_check = warn\ntorque_check = warn\n");   // twice: neither counts
  EXPECT_FALSE(r.s.torque_check_warn);
}
