// The hub end to end over fake streams: replies, stop, authentication,
// control, uploads, output limits, watch.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "crypto_crc32.h"
#include "link_rig.h"

// Link seam: this program supplies crypto::ct_equal, so the one in
// perseus_fw (alone in its object file) is not linked and every comparison
// the hub makes is counted here. The real one is tested in test_crypto.
namespace crypto {
int ct_equal_calls = 0;
size_t ct_equal_last_n = 0;
bool ct_equal(const uint8_t* a, const uint8_t* b, size_t n) {
  ++ct_equal_calls;
  ct_equal_last_n = n;
  uint8_t d = 0;
  for (size_t i = 0; i < n; ++i) d = static_cast<uint8_t>(d | (a[i] ^ b[i]));
  return d == 0;
}
}  // namespace crypto

namespace {

std::string crc_hex(const std::string& d) {
  Text<9> t;
  t.add_hex32(crypto::crc32_update(0, reinterpret_cast<const uint8_t*>(d.data()), d.size()));
  return t.c_str();
}

bool has_line(const std::vector<std::string>& v, const std::string& prefix) {
  for (const std::string& l : v)
    if (l.compare(0, prefix.size(), prefix) == 0) return true;
  return false;
}

const std::string FILE_DATA = "PTRJ 1\nactuators 1 2 3 4\nunits ms count\nwaypoints 2\n0 2048 2048 2048 1\n"
                              "1000 2100 2000 2048 1\nend\n";

}  // namespace

// --- basics

TEST(Hub, BannerOnConnect) {
  Rig r;
  std::string banner;
  r.connect(0, &banner);
  EXPECT_EQ(banner, "* perseus link 1: tcp1 (auth to change anything; stop always works)");
  Rig nokey(false);
  nokey.connect(1, &banner);
  EXPECT_EQ(banner, "* perseus link 1: tcp2 (read-only: no link key configured; stop always works)");
}

TEST(Hub, HandlerGetsParsedCommands) {
  Rig r;
  EXPECT_EQ(r.cmd(r.console, "status"), "ok status");
  EXPECT_EQ(r.cmd(r.console, "show push"), "ok show");
  ASSERT_EQ(r.handler.commands.size(), 2u);
  EXPECT_EQ(r.handler.commands[1].verb, Verb::SHOW);
  EXPECT_STREQ(r.handler.commands[1].name, "push");
  EXPECT_EQ(r.handler.from[1], LinkHub::CONSOLE);
}

TEST(Hub, ReadOnlyCommandsNeedNoAuthOverTcp) {
  Rig r;
  FakeStream& t = r.connect(0);
  for (const char* c : {"status", "list", "show push", "log", "log run1"})
    EXPECT_EQ(r.cmd(t, c).substr(0, 3), "ok ") << c;
  EXPECT_EQ(r.cmd(t, "watch on"), "ok watch on");
  EXPECT_EQ(r.handler.commands.size(), 5u);
}

TEST(Hub, HelpListsEveryCommand) {
  Rig r;
  std::vector<std::string> all = r.exchange(r.console, "help");
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back(), "ok help");
  for (const char* c : {"| help", "| status", "| list", "| show NAME", "| run NAME [smooth|step]", "| stop",
                        "| delete NAME", "| log ", "| log NAME", "| torque on|off", "| scan", "| baud N",
                        "| put NAME SIZE CRC32", "| auth", "| watch on|off", "| release"})
    EXPECT_TRUE(has_line(all, c)) << c;
  EXPECT_TRUE(r.handler.commands.empty());
}

TEST(Hub, BadInputGetsANamedError) {
  Rig r;
  EXPECT_EQ(r.cmd(r.console, "rnu push"), "error command: unknown command 'rnu' (try help)");
  EXPECT_EQ(r.cmd(r.console, "run"), "error args: run takes NAME [smooth|step]");
  EXPECT_EQ(r.cmd(r.console, "run ABCDEFGHIJ"), "error name: 'ABCDEFGHIJ' is longer than 8 characters");
  EXPECT_EQ(r.cmd(r.console, std::string(300, 'q')), "error line: longer than 120 characters; ignored");
  EXPECT_EQ(r.cmd(r.console, std::string("li\x00st", 5)),
            "error line: byte 0x00 at column 3 is not printable text; line ignored");
  EXPECT_EQ(r.cmd(r.console, "\x1b[A"), "error line: byte 0x1b at column 1 is not printable text; line ignored");
  EXPECT_TRUE(r.handler.commands.empty());
  EXPECT_EQ(r.cmd(r.console, "status"), "ok status");  // and the session carries on
}

TEST(Hub, BlankLinesGetNoReply) {
  Rig r;
  r.console.send("\r\n  \n\n");
  r.service(5);
  EXPECT_TRUE(r.console.take_lines().empty());
}

TEST(Hub, OneCommandAtATimeRepliesInOrder) {
  Rig r;
  r.console.send("status\nlist\nscan\n");
  r.service(10);
  EXPECT_EQ(r.console.take_lines(), (std::vector<std::string>{"ok status", "ok list", "ok scan"}));
}

TEST(Hub, ReplyLeftOpenTimesOut) {
  Rig r;
  r.handler.answer = false;
  r.console.send("scan\n");
  r.service(1);
  EXPECT_TRUE(r.hub.session(0).reply_open());
  r.console.send("status\n");
  r.service(2);
  EXPECT_TRUE(r.console.take_lines().empty());  // status waits behind the open reply
  r.service(1, LINK_REPLY_TIMEOUT_MS - 10);
  EXPECT_TRUE(r.console.take_lines().empty());
  r.handler.answer = true;
  r.service(1, 10);
  r.service(3);
  EXPECT_EQ(r.console.take_lines(), (std::vector<std::string>{"error timeout: no reply within 30.0 s", "ok status"}));
}

TEST(Hub, LateReplyAfterCloseIsDropped) {
  Rig r;
  EXPECT_EQ(r.cmd(r.console, "status"), "ok status");
  r.hub.session(0).ok("again");  // nothing open: no stray closing line
  EXPECT_FALSE(r.hub.session(0).data("stray"));
  r.service(2);
  EXPECT_TRUE(r.console.take_lines().empty());
}

// --- stop

TEST(Hub, StopFromEveryoneWithoutAuth) {
  Rig r;
  FakeStream& t = r.connect(0);
  EXPECT_EQ(r.cmd(r.console, "stop"), "ok stopped: arm halted");
  EXPECT_EQ(r.cmd(t, "stop"), "ok stopped: arm halted");
  EXPECT_EQ(r.cmd(t, "STOP now"), "ok stopped: arm halted (words after stop ignored)");
  EXPECT_EQ(r.handler.stops, 3);
  EXPECT_TRUE(r.handler.commands.empty());  // stop is the hub's, not a plain command
}

TEST(Hub, StopWorksWithoutKeyAndWhileAnotherHasControl) {
  Rig nokey(false);
  FakeStream& t = nokey.connect(0);
  EXPECT_EQ(nokey.cmd(t, "stop"), "ok stopped: arm halted");
  Rig r;
  FakeStream& a = r.connect(0);
  FakeStream& b = r.connect(1);
  ASSERT_EQ(r.auth(a), "ok authenticated");
  ASSERT_EQ(r.cmd(a, "run push"), "ok run");
  EXPECT_EQ(r.cmd(b, "stop"), "ok stopped: arm halted");
  EXPECT_EQ(r.handler.stops, 1);
}

TEST(Hub, StopActsAtOnceEvenBehindALongReply) {
  Rig r;
  r.handler.use_pager = true;
  r.handler.pager.lines = 200;
  r.console.write_limit = 0;  // the peer reads nothing: the log reply is stuck
  r.console.send("log big\n");
  r.service(3);
  ASSERT_TRUE(r.hub.session(0).reply_open());
  r.console.send("stop\n");
  r.service(1);
  EXPECT_EQ(r.handler.stops, 1);  // the arm stopped before the reply could move on
  r.console.write_limit = (size_t)-1;
  r.service(400);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_GE(l.size(), 202u);
  // The stop's reply comes after the log's closing line, never inside it.
  EXPECT_EQ(l[l.size() - 2], "ok log 200 rows");
  EXPECT_EQ(l.back(), "ok stopped: arm halted");
}

// --- authentication

TEST(Auth, RightKeyAuthenticates) {
  Rig r;
  FakeStream& t = r.connect(0);
  std::string ch = r.cmd(t, "auth");
  // 32 nonce bytes from the entropy source, in hex
  EXPECT_EQ(ch, "ok challenge 0102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f20");
  EXPECT_EQ(r.cmd(t, "auth " + Rig::answer(ch, r.key)), "ok authenticated");
  EXPECT_TRUE(r.hub.session(1).authenticated());
  EXPECT_EQ(r.cmd(t, "run push step"), "ok run");
  EXPECT_EQ(r.handler.commands.back().mode, RunMode::STEP);
}

TEST(Auth, ChangingCommandsNeedIt) {
  Rig r;
  FakeStream& t = r.connect(0);
  EXPECT_EQ(r.cmd(t, "run push"), "error auth: 'run' needs authentication: send auth, then auth RESPONSE");
  for (const char* c : {"delete push", "torque on", "scan", "baud 57600", "put push 10 00000000"})
    EXPECT_EQ(r.cmd(t, c).substr(0, 11), "error auth:") << c;
  EXPECT_TRUE(r.handler.commands.empty());
  EXPECT_EQ(r.sink.begins, 0);
}

TEST(Auth, ConsoleIsTrusted) {
  Rig r;
  EXPECT_EQ(r.cmd(r.console, "auth"), "ok trusted: the USB console needs no authentication");
  EXPECT_EQ(r.cmd(r.console, "torque on"), "ok torque");
  Rig nokey(false);
  EXPECT_EQ(nokey.cmd(nokey.console, "run push"), "ok run");  // no key: the console still works
}

TEST(Auth, WrongKeyFailsAndBacksOff) {
  Rig r;
  FakeStream& t = r.connect(0);
  uint8_t wrong[32];
  for (int i = 0; i < 32; ++i) wrong[i] = r.key[i];
  wrong[31] ^= 1;
  EXPECT_EQ(r.auth(t, wrong), "error auth: wrong response (failure 1); auth refused for 1.0 s");
  EXPECT_FALSE(r.hub.session(1).authenticated());
  EXPECT_EQ(r.cmd(t, "run push"), "error auth: 'run' needs authentication: send auth, then auth RESPONSE");
  // during the back-off even the right key is refused, with the time left
  EXPECT_EQ(r.cmd(t, "auth"), "error auth: locked after 1 failed attempts; try again in 1.0 s");
}

// A response right in its first 16 bytes and wrong only in the last is refused:
// the whole 32-byte MAC is compared, not a prefix (issue 14 mutant).
TEST(Auth, ResponseRightOnlyInItsFirstHalfIsRefused) {
  for (int bad = 16; bad < 32; bad += 15) {
    Rig r;
    FakeStream& t = r.connect(0);
    std::string ch = r.cmd(t, "auth");
    std::string mac = Rig::answer(ch, r.key);
    ASSERT_EQ(mac.size(), 64u);
    // flip one hex digit of byte `bad` (both digits of the first 16 bytes stay right)
    char& d = mac[2 * bad + 1];
    d = d == '0' ? '1' : '0';
    EXPECT_EQ(r.cmd(t, "auth " + mac), "error auth: wrong response (failure 1); auth refused for 1.0 s")
        << "byte " << bad;
    EXPECT_FALSE(r.hub.session(1).authenticated());
  }
}

TEST(Auth, BackOffGrowsAndExpires) {
  Rig r;
  FakeStream& t = r.connect(0);
  uint8_t wrong[32] = {0};
  wrong[0] = 1;
  uint32_t expect_ms = 1000;
  for (int n = 1; n <= 8; ++n) {
    std::string want = "error auth: wrong response (failure " + std::to_string(n) + "); auth refused for " +
                       std::to_string(expect_ms / 1000) + ".0 s";
    EXPECT_EQ(r.auth(t, wrong), want);
    // just before the end still locked, then free again
    r.now += expect_ms - 200;
    EXPECT_EQ(r.cmd(t, "auth").substr(0, 30), "error auth: locked after " + std::to_string(n) + " fai");
    r.now += 200;
    expect_ms = expect_ms * 2 > LINK_BACKOFF_MAX_MS ? LINK_BACKOFF_MAX_MS : expect_ms * 2;
  }
  EXPECT_EQ(r.hub.auth_failures(), 8u);
  EXPECT_EQ(r.auth(t), "ok authenticated");  // after expiry the right key works, and resets the count
  EXPECT_EQ(r.hub.auth_failures(), 0u);
}

TEST(Auth, OldFailuresAreForgotten) {
  Rig r;
  FakeStream& t = r.connect(0);
  uint8_t wrong[32] = {9};
  r.auth(t, wrong);
  r.now += 2000;
  EXPECT_EQ(r.auth(t, wrong), "error auth: wrong response (failure 2); auth refused for 2.0 s");
  r.now += LINK_BACKOFF_FORGET_MS;
  EXPECT_EQ(r.auth(t, wrong), "error auth: wrong response (failure 1); auth refused for 1.0 s");
}

TEST(Auth, BackOffHoldsAcrossSessionsAndReconnects) {
  Rig r;
  FakeStream& a = r.connect(0);
  uint8_t wrong[32] = {7};
  r.auth(a, wrong);
  FakeStream& b = r.connect(1);
  EXPECT_EQ(r.cmd(b, "auth").substr(0, 24), "error auth: locked after");
  r.disconnect(0);
  r.connect(0);
  EXPECT_EQ(r.cmd(r.tcp[0], "auth").substr(0, 24), "error auth: locked after");
}

TEST(Auth, ReplayedResponseFails) {
  Rig r;
  FakeStream& t = r.connect(0);
  std::string ch = r.cmd(t, "auth");
  std::string resp = "auth " + Rig::answer(ch, r.key);
  EXPECT_EQ(r.cmd(t, resp), "ok authenticated");
  EXPECT_EQ(r.cmd(t, resp),
            "error auth: no challenge outstanding: send auth first (each challenge is good for one answer)");
  // on a new challenge the old answer is simply wrong
  r.cmd(t, "auth");
  EXPECT_EQ(r.cmd(t, resp).substr(0, 32), "error auth: wrong response (fail");
  // and the replay from another connection gets nowhere either
  FakeStream& u = r.connect(1);
  r.now += 5000;
  EXPECT_EQ(r.cmd(u, resp).substr(0, 34), "error auth: no challenge outstandi");
}

TEST(Auth, ResponseWithoutChallenge) {
  Rig r;
  FakeStream& t = r.connect(0);
  EXPECT_EQ(r.cmd(t, "auth " + std::string(64, '0')),
            "error auth: no challenge outstanding: send auth first (each challenge is good for one answer)");
  EXPECT_EQ(r.hub.auth_failures(), 0u);
}

TEST(Auth, ChallengeExpires) {
  Rig r;
  FakeStream& t = r.connect(0);
  std::string ch = r.cmd(t, "auth");
  r.now += LINK_CHALLENGE_MS;
  EXPECT_EQ(r.cmd(t, "auth " + Rig::answer(ch, r.key)),
            "error auth: the challenge expired after 30.0 s: send auth again");
  EXPECT_FALSE(r.hub.session(1).authenticated());
}

TEST(Auth, EachChallengeIsFresh) {
  Rig r;
  FakeStream& t = r.connect(0);
  std::string a = r.cmd(t, "auth"), b = r.cmd(t, "auth");
  EXPECT_NE(a, b);
  // only the latest challenge counts
  EXPECT_EQ(r.cmd(t, "auth " + Rig::answer(a, r.key)).substr(0, 26), "error auth: wrong response");
}

TEST(Auth, NoKeyConfigured) {
  Rig r(false);
  FakeStream& t = r.connect(0);
  EXPECT_EQ(r.cmd(t, "auth"), "error auth: no valid link key is configured on the device; TCP is read-only");
  EXPECT_EQ(r.cmd(t, "run push"),
            "error auth: no valid link key is configured on the device, so 'run' is refused over TCP (use the USB "
            "console)");
  EXPECT_EQ(r.cmd(t, "status"), "ok status");
  // an all-zero or short key is no key
  uint8_t zero[32] = {0};
  EXPECT_FALSE(r.hub.set_key(zero, 32));
  EXPECT_FALSE(r.hub.set_key(r.key, 16));
  EXPECT_FALSE(r.hub.key_valid());
  EXPECT_TRUE(r.hub.set_key(r.key, 32));
}

TEST(Auth, AMissingKeyBufferIsNoKeyAndDropsTheOldOne) {
  Rig r;  // starts with a key
  ASSERT_TRUE(r.hub.key_valid());
  EXPECT_FALSE(r.hub.set_key(nullptr, LINK_KEY_BYTES));
  EXPECT_FALSE(r.hub.key_valid());
  FakeStream& t = r.connect(0);
  EXPECT_EQ(r.cmd(t, "auth"), "error auth: no valid link key is configured on the device; TCP is read-only");
}

TEST(Auth, SessionDiesWithTheConnection) {
  Rig r;
  FakeStream& t = r.connect(0);
  ASSERT_EQ(r.auth(t), "ok authenticated");
  r.disconnect(0);
  EXPECT_EQ(r.handler.ended, std::vector<uint8_t>{1});
  FakeStream& again = r.connect(0);
  EXPECT_FALSE(r.hub.session(1).authenticated());
  EXPECT_EQ(r.cmd(again, "run push").substr(0, 11), "error auth:");
}

TEST(Auth, UsesTheConstantTimeCompare) {
  Rig r;
  FakeStream& t = r.connect(0);
  int before = crypto::ct_equal_calls;
  ASSERT_EQ(r.auth(t), "ok authenticated");
  EXPECT_EQ(crypto::ct_equal_calls, before + 1);
  EXPECT_EQ(crypto::ct_equal_last_n, 32u);  // the whole MAC, not a prefix
  uint8_t wrong[32] = {3};
  r.auth(t, wrong);
  EXPECT_EQ(crypto::ct_equal_calls, before + 2);
}

TEST(Auth, FailedReauthDropsAuthAndControl) {
  Rig r;
  FakeStream& t = r.connect(0);
  ASSERT_EQ(r.auth(t), "ok authenticated");
  ASSERT_EQ(r.cmd(t, "run push"), "ok run");
  EXPECT_EQ(r.hub.controller(), 1);
  uint8_t wrong[32] = {5};
  r.auth(t, wrong);
  EXPECT_FALSE(r.hub.session(1).authenticated());
  EXPECT_EQ(r.hub.controller(), LinkHub::NO_SESSION);
}

// --- control

TEST(Control, FirstChangingSessionTakesItOthersAreRefused) {
  Rig r;
  FakeStream& a = r.connect(0);
  FakeStream& b = r.connect(1);
  ASSERT_EQ(r.auth(a), "ok authenticated");
  ASSERT_EQ(r.auth(b), "ok authenticated");
  EXPECT_EQ(r.hub.controller(), LinkHub::NO_SESSION);  // authenticating alone takes nothing
  std::vector<std::string> l = r.exchange(a, "run push");
  EXPECT_EQ(l.back(), "ok run");
  EXPECT_TRUE(has_line(l, "* tcp1 has control"));
  EXPECT_EQ(r.hub.controller(), 1);
  EXPECT_EQ(r.cmd(b, "torque off"),
            "error busy: tcp1 has control until it disconnects or sends release ('stop' always works)");
  EXPECT_EQ(r.cmd(b, "put x 5 00000000").substr(0, 11), "error busy:");
  // the other can still look
  EXPECT_EQ(r.cmd(b, "status"), "ok status");
  EXPECT_EQ(r.cmd(b, "watch on"), "ok watch on");
  EXPECT_EQ(r.cmd(a, "delete old"), "ok delete");
}

TEST(Control, ReleasedWhenTheSessionEnds) {
  Rig r;
  FakeStream& a = r.connect(0);
  FakeStream& b = r.connect(1);
  r.auth(a);
  r.auth(b);
  r.cmd(a, "scan");
  EXPECT_EQ(r.cmd(b, "scan").substr(0, 11), "error busy:");
  r.disconnect(0);
  EXPECT_EQ(r.hub.controller(), LinkHub::NO_SESSION);
  EXPECT_TRUE(has_line(b.take_lines(), "* tcp1 released control (disconnected)"));
  EXPECT_EQ(r.cmd(b, "scan"), "ok scan");
  EXPECT_EQ(r.hub.controller(), 2);
}

TEST(Control, ReleaseCommand) {
  Rig r;
  FakeStream& a = r.connect(0);
  FakeStream& b = r.connect(1);
  r.auth(a);
  r.auth(b);
  EXPECT_EQ(r.cmd(a, "release"), "ok you did not hold control");
  r.cmd(a, "torque on");
  EXPECT_EQ(r.cmd(a, "release"), "ok released control");
  EXPECT_EQ(r.cmd(b, "torque off"), "ok torque");
  EXPECT_EQ(r.cmd(r.console, "release"), "ok the console never holds control");
}

TEST(Control, ConsoleIsNeverLockedOutAndTakesNothing) {
  Rig r;
  FakeStream& a = r.connect(0);
  r.auth(a);
  r.cmd(a, "run push");
  EXPECT_EQ(r.cmd(r.console, "torque off"), "ok torque");  // physical access wins
  EXPECT_EQ(r.hub.controller(), 1);                          // and tcp1 keeps control
  Rig q;
  EXPECT_EQ(q.cmd(q.console, "run push"), "ok run");
  EXPECT_EQ(q.hub.controller(), LinkHub::NO_SESSION);
  FakeStream& t = q.connect(2);
  q.auth(t);
  EXPECT_EQ(q.cmd(t, "run push"), "ok run");
}

TEST(Control, SlotsAndBusy) {
  Rig r;
  EXPECT_EQ(r.hub.free_tcp_slot(), 0);
  r.connect(0);
  r.connect(1);
  EXPECT_EQ(r.hub.free_tcp_slot(), 2);
  r.connect(2);
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);  // keyless and new: the newcomer waits its turn
  for (int i = 0; i < 3; ++i) ASSERT_EQ(r.auth(r.tcp[i]), "ok authenticated");
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);  // every session taken: a moment for a close in flight
  r.service(2, LINK_GATE_DEFER_MS);
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::GATE_SLOT);  // then the stop gate
  r.gate.up = true;
  r.service();
  EXPECT_EQ(r.hub.free_tcp_slot(), -1);  // the gate taken too
  r.disconnect(1);
  EXPECT_EQ(r.hub.free_tcp_slot(), 1);
  EXPECT_STREQ(LinkHub::busy_line(), "error busy: all TCP sessions are in use\n");
}

// --- upload

TEST(Upload, ExactSizeIsStored) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.auth(t);
  std::string put = "put push " + std::to_string(FILE_DATA.size()) + " " + crc_hex(FILE_DATA);
  EXPECT_EQ(r.cmd(t, put), "ok ready push " + std::to_string(FILE_DATA.size()) + " bytes");
  EXPECT_TRUE(r.hub.uploading());
  t.send(FILE_DATA);
  r.service(5);
  std::vector<std::string> l = t.take_lines();
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0], "ok stored push " + std::to_string(FILE_DATA.size()) + " bytes crc " + crc_hex(FILE_DATA) +
                      ": 3 waypoints");
  EXPECT_EQ(r.sink.name, "push");
  EXPECT_EQ(r.sink.committed, FILE_DATA);
  EXPECT_EQ(r.sink.crc, crypto::crc32_update(0, reinterpret_cast<const uint8_t*>(FILE_DATA.data()),
                                             FILE_DATA.size()));
  EXPECT_EQ(r.sink.aborts, 0);
  EXPECT_FALSE(r.hub.uploading());
}

TEST(Upload, DataInTheSameChunkAndTheNextCommandAfterIt) {
  Rig r;
  std::string d(3000, '\0');
  for (size_t i = 0; i < d.size(); ++i) d[i] = static_cast<char>(i * 31 + 7);  // every byte value, newlines too
  r.console.send("put big " + std::to_string(d.size()) + " " + crc_hex(d) + "\r\n" + d + "status\n");
  r.service(20);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0], "ok ready big 3000 bytes");
  EXPECT_EQ(l[1].substr(0, 25), "ok stored big 3000 bytes ");
  EXPECT_EQ(l[2], "ok status");
  EXPECT_EQ(r.sink.committed, d);  // the CRLF's LF is not data, the binary bytes are
}

TEST(Upload, CrOnlyPutLineDataMayStartWithoutLf) {
  Rig r;
  std::string d = "xyz";
  r.console.send("put a 3 " + crc_hex(d) + "\r" + d);
  r.service(5);
  EXPECT_EQ(r.sink.committed, d);
}

TEST(Upload, SlowTrickleIsNotAStall) {
  Rig r;
  r.console.read_limit = 1;
  std::string d(200, 'k');
  r.console.send("put slow 200 " + crc_hex(d) + "\n" + d);
  r.service(400, 1000);  // one byte a second: each gap well under the 5 s stall
  EXPECT_EQ(r.sink.committed, d);
}

TEST(Upload, StallAbortsWithByteCount) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.auth(t);
  ASSERT_EQ(r.cmd(t, "put push 500 12345678").substr(0, 8), "ok ready");
  t.send(std::string(123, 'a'));
  r.service(3);
  r.service(1, 4999);
  EXPECT_TRUE(r.hub.uploading());  // 5 s not yet over
  r.service(3);
  std::vector<std::string> l = t.take_lines();
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0], "error upload: stalled: no data for 5.0 s; 123 of 500 bytes arrived; 'push' unchanged");
  EXPECT_EQ(r.sink.aborts, 1);
  EXPECT_EQ(r.sink.commits, 0);
  EXPECT_FALSE(r.hub.uploading());
  EXPECT_EQ(r.cmd(t, "status"), "ok status");  // back to commands
}

// The check alongside the upload (issue 23 section 5) holds a TCP upload
// back to its pace; the console, whose bytes would be lost, never.
TEST(Upload, AStreamThatHoldsItsInputIsTakenNoFasterThanTheSinkHasRoom) {
  Rig r;
  FakeStream& t = r.connect(0);
  t.holds = true;
  r.auth(t);
  std::string d(600, 'h');
  ASSERT_EQ(r.cmd(t, "put held 600 " + crc_hex(d)).substr(0, 8), "ok ready");
  t.send(d);
  r.sink.room = 100;
  r.service(1);
  EXPECT_EQ(r.sink.data.size(), 100u);
  r.sink.room = 0;  // the check is behind: held back far longer than the 5 s stall, no stall
  r.service(8, 1000);
  EXPECT_EQ(r.sink.data.size(), 100u);
  EXPECT_TRUE(r.hub.uploading());
  EXPECT_TRUE(t.take_lines().empty());
  r.sink.room = (size_t)-1;
  r.service(3);
  EXPECT_EQ(r.sink.committed, d);
  EXPECT_EQ(t.take_lines(), std::vector<std::string>{"ok stored held 600 bytes crc " + crc_hex(d) + ": 3 waypoints"});
}

// mutant link_hub_upload.cpp#u358 (size + received): the upload's reads stop
// at its last byte; what follows stays in the stream for the next command.
TEST(Upload, TheHubReadsNoFurtherThanTheUploadsLastByte) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.auth(t);
  std::string d(100, 'u');  // more than one LINK_IN_CHUNK, so the last read asks for the rest only
  ASSERT_GT(d.size(), (size_t)LINK_IN_CHUNK);
  ASSERT_LT(d.size(), (size_t)(2 * LINK_IN_CHUNK));
  ASSERT_EQ(r.cmd(t, "put tail 100 " + crc_hex(d)), "ok ready tail 100 bytes");
  ASSERT_EQ(t.unread(), 0u);
  const std::string next = "status\n";
  t.send(d + next);
  r.service(1);
  EXPECT_EQ(t.take_lines(), std::vector<std::string>{"ok stored tail 100 bytes crc " + crc_hex(d) + ": 3 waypoints"});
  EXPECT_EQ(r.sink.committed, d);
  EXPECT_EQ(t.unread(), next.size()) << "the next command is still the stream's";
  EXPECT_TRUE(r.hub.takes_input(0)) << "no bytes read ahead wait in the session";
  r.service(3);
  EXPECT_EQ(t.take_lines(), std::vector<std::string>{"ok status"});
}

TEST(Upload, TheConsoleIsNeverHeldBack) {
  Rig r;
  r.sink.room = 0;
  std::string d(600, 'c');
  r.console.send("put fast 600 " + crc_hex(d) + "\n" + d);
  r.service(3);
  EXPECT_EQ(r.sink.committed, d);
}

TEST(Upload, StallTimeIsConfigurable) {
  Rig r;
  r.hub.set_upload_stall_ms(250);
  r.console.send("put push 10 00000000\n");
  r.service(2);
  r.console.take_lines();
  r.service(1, 300);
  r.service(2);
  EXPECT_EQ(r.console.take_lines(),
            std::vector<std::string>{"error upload: stalled: no data for 0.3 s; 0 of 10 bytes arrived; 'push' unchanged"});
}

TEST(Upload, ConnectionLostAborts) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.auth(t);
  r.cmd(t, "put push 500 12345678");
  t.send(std::string(100, 'a'));
  r.service(3);
  r.disconnect(0);
  EXPECT_EQ(r.sink.aborts, 1);
  EXPECT_EQ(r.sink.commits, 0);
  EXPECT_FALSE(r.hub.uploading());
  r.service(1);
  std::vector<std::string> l = r.console.take_lines();
  EXPECT_TRUE(has_line(l, "* upload 'push' from tcp1 abandoned: connection lost after 100 of 500 bytes; 'push' unchanged"));
}

TEST(Upload, WrongCrcReportedBySink) {
  Rig r;
  r.sink.refuse_commit = true;
  std::string d = "PTRJ 1\nwaypoints 0\n";
  r.console.send("put push " + std::to_string(d.size()) + " " + crc_hex(d) + "\n" + d);
  r.service(5);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[1], "error upload: line 3: waypoints 0 is outside 2..1024; 'push' unchanged");
  EXPECT_EQ(r.sink.commits, 1);
  EXPECT_EQ(r.sink.aborts, 0);  // a refused commit cleans up itself
}

TEST(Upload, LinkChecksTheCrcBeforeCommit) {
  Rig r;
  r.console.send("put push 4 deadbeef\nabcd");
  r.service(5);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[1], "error upload: crc mismatch: the data has " + crc_hex("abcd") + ", put said deadbeef; 'push' unchanged");
  EXPECT_EQ(r.sink.commits, 0);
  EXPECT_EQ(r.sink.aborts, 1);
}

TEST(Upload, SinkRefusesBegin) {
  Rig r;
  r.sink.refuse_begin = true;
  EXPECT_EQ(r.cmd(r.console, "put push 4 00000000"), "error upload: card not present");
  EXPECT_FALSE(r.hub.uploading());
  EXPECT_EQ(r.cmd(r.console, "status"), "ok status");
}

TEST(Upload, WriteFailureSwallowsTheRestThenReports) {
  Rig r;
  r.sink.fail_write_after = 1000;
  std::string d(2500, 'w');
  r.console.send("put big 2500 " + crc_hex(d) + "\n" + d + "list\n");
  r.service(20);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[1], "error upload: card full; 'big' unchanged");
  EXPECT_EQ(l[2], "ok list");  // the data was not taken for commands
  EXPECT_EQ(r.sink.aborts, 1);
  EXPECT_EQ(r.sink.commits, 0);
}

TEST(Upload, OneAtATime) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.auth(t);
  r.cmd(t, "put a 100 00000000");
  EXPECT_EQ(r.cmd(r.console, "put b 100 00000000"), "error busy: an upload from tcp1 is in progress");
  EXPECT_EQ(r.sink.begins, 1);
}

TEST(Upload, StopInsideUploadDataIsData) {
  Rig r;
  std::string d = "stop\n";
  r.console.send("put s 5 " + crc_hex(d) + "\n" + d);
  r.service(5);
  EXPECT_EQ(r.handler.stops, 0);
  EXPECT_EQ(r.sink.committed, d);
}

// A check in slices: the reply waits for the last one; commands after the
// data wait behind it; another session's stop works meanwhile.
TEST(Upload, CommitInSlicesRepliesWhenDone) {
  Rig r;
  r.sink.again_left = 6;
  FakeStream& t = r.connect(0);
  std::string d = "abcdef";
  r.console.send("put s 6 " + crc_hex(d) + "\n" + d + "status\n");
  r.service(3);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_EQ(l.size(), 1u);  // ok ready only: the commit is still going
  EXPECT_TRUE(r.hub.uploading());
  EXPECT_EQ(r.cmd(t, "stop").substr(0, 7), "ok stop");
  EXPECT_EQ(r.handler.stops, 1);
  r.service(10);
  l = r.console.take_lines();
  ASSERT_GE(l.size(), 2u);
  EXPECT_EQ(l[l.size() - 2].substr(0, 15), "ok stored s 6 b");
  EXPECT_EQ(l.back(), "ok status");
  EXPECT_EQ(r.sink.commits, 7);
  EXPECT_EQ(r.sink.committed, d);
  EXPECT_FALSE(r.hub.uploading());
}

// The uploader going away mid-check: the check is dropped, not finished.
TEST(Upload, DisconnectMidCommitAbortsTheCheck) {
  Rig r;
  r.sink.again_left = 1000;
  FakeStream& t = r.connect(0);
  r.auth(t);
  std::string d = "abcdef";
  r.cmd(t, "put s 6 " + crc_hex(d));
  t.send(d);
  r.service(3);
  int commits = r.sink.commits;
  EXPECT_GE(commits, 1);
  r.disconnect(0);
  r.service(3);
  EXPECT_EQ(r.sink.aborts, 1);
  EXPECT_EQ(r.sink.commits, commits);  // never called again
  EXPECT_TRUE(r.sink.committed.empty());
  EXPECT_FALSE(r.hub.uploading());
  EXPECT_EQ(r.cmd(r.console, "put b 6 " + crc_hex(d)), "ok ready b 6 bytes");  // the next upload may start
}

// --- output limits, events, telemetry

TEST(Output, TelemetryOnlyToWatchersAndDroppedWhenFull) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.cmd(r.console, "watch on");
  EXPECT_EQ(r.hub.watchers(), 1);
  r.console.write_limit = 0;  // the console stops reading
  for (int i = 0; i < 100; ++i) r.hub.telemetry("1,2,3,4,5,6,7,8,9,10,11,12");
  r.service(2);
  const size_t line = 29;  // "~ " + 26 + LF; lines are taken while they leave LINK_REPLY_ROOM free
  EXPECT_EQ(r.hub.session(0).telemetry_dropped(), 100u - ((LINK_OUT_CAPACITY - LINK_REPLY_ROOM - line) / line + 1));
  EXPECT_GE(r.hub.session(0).output_free(), (size_t)LINK_REPLY_ROOM);  // room kept for replies
  EXPECT_TRUE(t.take_lines().empty());  // not watching: nothing
  r.console.write_limit = (size_t)-1;
  r.service(2);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_FALSE(l.empty());
  EXPECT_EQ(l[0], "~ 1,2,3,4,5,6,7,8,9,10,11,12");
  uint32_t dropped = r.hub.session(0).telemetry_dropped();
  r.hub.telemetry("x");
  r.service(1);
  l = r.console.take_lines();
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0], "* dropped " + std::to_string(dropped) + " lines (output full)");
  EXPECT_EQ(l[1], "~ x");
  EXPECT_EQ(r.cmd(r.console, "watch off"), "ok watch off (" + std::to_string(dropped) + " telemetry lines dropped)");
  EXPECT_EQ(r.hub.watchers(), 0);
}

TEST(Output, EventsToAllSessionsDroppedAndCountedWhenFull) {
  Rig r;
  FakeStream& t = r.connect(0);
  t.write_limit = 0;
  for (int i = 0; i < 100; ++i) {
    r.hub.event("run push finished");
    r.service(1);
  }
  // the 20-byte events fill the buffer down to the room kept for a closing line
  EXPECT_EQ(r.hub.session(1).events_dropped(), 100u - (LINK_OUT_CAPACITY - LINK_MAX_OUT_LINE) / 20);
  EXPECT_EQ(r.hub.session(0).events_dropped(), 0u);
  EXPECT_EQ(r.console.take_lines().size(), 100u);
  t.write_limit = (size_t)-1;
  r.service(1);
  EXPECT_EQ(t.take_lines().size(), (LINK_OUT_CAPACITY - LINK_MAX_OUT_LINE) / 20);
  r.hub.event("next");
  r.service(1);
  std::vector<std::string> l = t.take_lines();
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[l.size() - 2], "* dropped " + std::to_string(r.hub.session(1).events_dropped()) + " lines (output full)");
  EXPECT_EQ(l.back(), "* next");
}

TEST(Output, CommandsWaitForRoomInsteadOfLosingReplies) {
  Rig r;
  r.console.write_limit = 0;
  r.handler.data_lines = 2;  // 154-byte replies
  std::string many;
  for (int i = 0; i < 30; ++i) many += "status\n";
  r.console.send(many);
  r.service(200);
  EXPECT_EQ(r.handler.commands.size(), 5u);  // back-pressure: taken only while a reply fits
  EXPECT_GT(r.console.unread(), 0u);         // the rest wait in the stream
  r.console.write_limit = 5;                 // a slow reader
  r.service(5000);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_EQ(l.size(), 90u);
  for (size_t i = 0; i < l.size(); i += 3) {
    EXPECT_EQ(l[i].substr(0, 8), "| line 0");
    EXPECT_EQ(l[i + 2], "ok status");
  }
}

TEST(Output, LongReplyThroughAPagerIsComplete) {
  Rig r;
  r.handler.use_pager = true;
  r.handler.pager.lines = 2000;  // about 100 KB, through a 1 KB buffer
  r.console.write_limit = 100;
  std::vector<std::string> l = r.exchange(r.console, "log big", 100000);
  ASSERT_EQ(l.size(), 2001u);
  for (uint32_t i = 0; i < 2000; ++i) ASSERT_EQ(l[i].substr(0, 6 + std::to_string(i).size()), "| row " + std::to_string(i));
  EXPECT_EQ(l.back(), "ok log 2000 rows");
}

TEST(Output, LongPagerLinesToASlowReaderAreNeverDropped) {
  // lines near the longest a device line can be, through a reader that takes
  // 7 bytes a call: each line waits for room, none is skipped
  struct LongPager : public Pager {
    uint32_t sent = 0;
    Step line(Session&, TextBuf& t) override {
      if (sent == 300) {
        t.add("300 long lines");
        return DONE;
      }
      t.add(("L" + std::to_string(sent) + " " + std::string(140, 'y')).c_str());
      return DATA;
    }
    void next() override { ++sent; }
  } p;
  struct Handler : public FakeHandler {
    Pager* pager_to_use = nullptr;
    void on_command(Session& s, const Command&) override { s.pager(*pager_to_use); }
  };
  Handler h;
  h.pager_to_use = &p;
  FakeSink sink;
  FakeEntropy entropy;
  LinkHub hub(h, sink, entropy);
  FakeStream con;
  hub.attach_console(&con);
  con.write_limit = 7;
  con.send("log big\n");
  uint32_t now = 1000;
  std::vector<std::string> l;
  for (int i = 0; i < 20000 && (l.empty() || l.back()[0] == '|' || l.back()[0] == '*'); ++i) {
    hub.service(now += 10);
    for (const std::string& x : con.take_lines()) l.push_back(x);
  }
  ASSERT_FALSE(l.empty());
  l.erase(l.begin());  // the banner
  ASSERT_EQ(301u, l.size());
  for (uint32_t i = 0; i < 300; ++i) ASSERT_EQ("| L" + std::to_string(i) + " " + std::string(140, 'y'), l[i]);
  EXPECT_EQ("ok 300 long lines", l.back());
}

TEST(Output, ASlowReaderIsWaitedForNotCut) {
  // one byte a call, a call every 250 ms: the reply takes minutes, and ends whole
  Rig r;
  r.handler.use_pager = true;
  r.handler.pager.lines = 60;
  r.console.write_limit = 1;
  r.console.send("log slow\n");
  std::vector<std::string> l;
  for (int i = 0; i < 10000 && (l.empty() || !Rig::is_final(l.back())); ++i) {
    r.service(1, 250);
    for (const std::string& x : r.console.take_lines()) l.push_back(x);
  }
  ASSERT_FALSE(l.empty());
  EXPECT_EQ("ok log 60 rows", l.back());
  EXPECT_EQ(61u, l.size());
  EXPECT_GT(r.now, 1000u + 2 * LINK_READER_STALL_MS) << "the reply was not slow enough to test anything";
}

TEST(Output, AReaderThatReadsNothingEndsTheReplySayingHowFarItGot) {
  Rig r;
  r.handler.use_pager = true;
  r.handler.pager.lines = 1000;
  r.console.write_limit = 0;  // the peer reads nothing at all
  r.console.send("log big\n");
  r.service(3);
  ASSERT_TRUE(r.hub.session(0).reply_open());
  r.service(LINK_READER_STALL_MS / 100 - 5, 100);  // just short of the bound: still waiting
  EXPECT_TRUE(r.hub.session(0).reply_open());
  r.service(10, 100);
  EXPECT_FALSE(r.hub.session(0).reply_open()) << "a reader that never reads holds the reply";
  EXPECT_TRUE(r.handler.pager.cancelled);
  r.console.write_limit = (size_t)-1;
  r.service(2);
  std::vector<std::string> l = r.console.take_lines();
  ASSERT_FALSE(l.empty());
  size_t data = 0;
  for (const std::string& x : l) data += x[0] == '|';
  EXPECT_EQ(data, r.handler.pager.sent);
  EXPECT_EQ("error timeout: the reader took no output for 20.0 s; the reply was cut after " + std::to_string(data) +
                " lines",
            l.back());
  // the session goes on
  r.handler.use_pager = false;
  EXPECT_EQ("ok status", r.cmd(r.console, "status"));
}

TEST(Output, PagerCancelledWhenThePeerLeaves) {
  Rig r;
  r.handler.use_pager = true;
  r.handler.pager.lines = 1000;
  FakeStream& t = r.connect(0);
  t.send("log big\n");
  r.service(5);
  r.disconnect(0);
  EXPECT_TRUE(r.handler.pager.cancelled);
}

TEST(Output, OverlongDirectReplyIsReportedNotCut) {
  Rig r;
  r.handler.data_lines = 30;  // 30 x 70 bytes written at once: more than the buffer
  std::vector<std::string> l = r.exchange(r.console, "list");
  EXPECT_EQ(l.back(), "error overflow: the reply did not fit the output buffer; lines were lost");
}

TEST(Output, EventsBetweenReplyLinesKeepFraming) {
  Rig r;
  r.handler.use_pager = true;
  r.handler.pager.lines = 20;
  r.console.send("log x\n");
  std::vector<std::string> l;
  for (int i = 0; i < 50; ++i) {
    r.hub.event("fault ID 2 overload");
    r.service(1);
    for (const std::string& x : r.console.take_lines()) l.push_back(x);
  }
  int data = 0, events = 0;
  for (const std::string& x : l) {
    if (x[0] == '|') ++data;
    if (x[0] == '*') ++events;
  }
  EXPECT_EQ(data, 20);
  EXPECT_EQ(events, 50);
  EXPECT_TRUE(has_line(l, "ok log 20 rows"));
}

// --- robustness

TEST(Robustness, RandomBytesNeverBreakTheFraming) {
  // 200 KB of random bytes (with some newlines and command words mixed in),
  // in random chunk sizes, on the console and a TCP session: the hub keeps
  // answering, and every line it writes is well-formed.
  Rig r;
  FakeStream& t = r.connect(0);
  uint32_t seed = 12345;
  auto rnd = [&seed]() {
    seed = seed * 1103515245u + 12345u;
    return (seed >> 8) & 0xFFFFFF;
  };
  const char* words[] = {"status\n", "put x 5 00000000\n", "auth\n", "watch on\n", "stop\n", "help\n", "\r\n"};
  std::vector<std::string> out;
  for (int round = 0; round < 2000; ++round) {
    for (FakeStream* s : {&r.console, &t}) {
      std::string junk;
      size_t n = rnd() % 200;
      for (size_t i = 0; i < n; ++i) junk += static_cast<char>(rnd() % 7 == 0 ? '\n' : rnd() & 0xFF);
      if (rnd() % 5 == 0) junk += words[rnd() % 7];
      s->send(junk);
    }
    r.hub.telemetry("1,2,3");
    r.service(1, rnd() % 50);
    for (FakeStream* s : {&r.console, &t})
      for (const std::string& l : s->take_lines()) out.push_back(l);
  }
  ASSERT_GT(out.size(), 1000u);
  for (const std::string& l : out) {
    ASSERT_LE(l.size() + 1, (size_t)LINK_MAX_OUT_LINE) << l;
    bool marked = l.compare(0, 3, "ok ") == 0 || l.compare(0, 6, "error ") == 0 || l.compare(0, 2, "| ") == 0 ||
                  l.compare(0, 2, "* ") == 0 || l.compare(0, 2, "~ ") == 0;
    ASSERT_TRUE(marked) << l;
    for (char c : l) ASSERT_TRUE(c >= 0x20 && c <= 0x7E) << l;
  }
  // The junk stops (what is still queued is dropped); a line end closes any
  // partial junk line; any upload the junk started stalls out. Then both work.
  for (FakeStream* s : {&r.console, &t}) {
    s->input_pos = s->input.size();
    s->send("\n");
  }
  r.service(1, LINK_UPLOAD_STALL_MS + 1);
  r.service(20);
  EXPECT_FALSE(r.hub.uploading());
  r.console.take_lines();
  t.take_lines();
  EXPECT_EQ(r.cmd(r.console, "status"), "ok status");
  EXPECT_EQ(r.cmd(t, "status"), "ok status");
}
