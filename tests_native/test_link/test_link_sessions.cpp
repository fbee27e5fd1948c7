// Issue 10 §1, §3 (second half), §5: sessions that lock everyone out, the
// stop gate, quiet and dead peers, half-close, the per-source back-off and
// its wrap-safety, the bound on a whole upload, a broken random source.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "crypto_crc32.h"
#include "link_guard.h"
#include "link_rig.h"

namespace {

bool has_prefix(const std::vector<std::string>& v, const std::string& prefix) {
  for (const std::string& l : v)
    if (l.compare(0, prefix.size(), prefix) == 0) return true;
  return false;
}

// Fill every TCP session with an authenticated client that then says
// nothing (keyless ones make room for a newcomer: see Preempt.* below).
void fill_sessions(Rig& r) {
  for (int i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) {
    r.connect(i);
    ASSERT_EQ(r.auth(r.tcp[i]), "ok authenticated");
    r.tcp[i].take_lines();
  }
}

std::string crc_of(const std::string& d) {
  Text<9> t;
  t.add_hex32(crypto::crc32_update(0, reinterpret_cast<const uint8_t*>(d.data()), d.size()));
  return t.c_str();
}

}  // namespace

// --- the stop gate

TEST(Sessions, StopFromANewConnectionWhenEverySessionIsTaken) {
  Rig r;
  fill_sessions(r);
  ASSERT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);
  r.service(2, LINK_GATE_DEFER_MS);
  ASSERT_EQ(r.hub.free_tcp_slot(), LinkHub::GATE_SLOT);
  r.gate.up = true;
  r.gate.send("stop\n");
  r.service(3);
  EXPECT_EQ(r.handler.stops, 1);
  EXPECT_EQ(r.gate.take_lines(), std::vector<std::string>{"ok stopped: arm halted"});
  EXPECT_TRUE(r.gate.closed_by_device);
  EXPECT_TRUE(r.handler.commands.empty());
  r.service();
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);
  r.service(2, LINK_GATE_DEFER_MS);
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::GATE_SLOT);  // ready for the next one
}

TEST(Sessions, NewcomerWaitsAMomentForACloseStillOnItsWay) {
  Rig r;
  fill_sessions(r);
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);  // the board leaves the newcomer waiting
  r.tcp[1].eof = true;                                    // the FIN of slot 1 arrives just after
  r.service(1, 5);
  EXPECT_EQ(r.hub.free_tcp_slot(), 1);  // a real session, not the gate
}

TEST(Sessions, GateTakesNothingButStopAndClosesInBoundedTime) {
  Rig r;
  fill_sessions(r);
  r.gate.up = true;
  r.gate.send("torque on\n");
  r.service(3);
  std::vector<std::string> l = r.gate.take_lines();
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0].substr(0, 50), "error busy: all TCP sessions are in use; this conn");
  EXPECT_TRUE(r.gate.closed_by_device);
  EXPECT_TRUE(r.handler.commands.empty());
  EXPECT_EQ(r.handler.stops, 0);
  // a silent one is told and closed after LINK_GATE_MS
  r.gate.closed_by_device = false;
  r.gate.input.clear();
  r.gate.input_pos = 0;
  r.gate.up = true;
  r.service(1, LINK_GATE_MS - 10);
  EXPECT_FALSE(r.gate.closed_by_device);
  r.service(3, 10);
  EXPECT_TRUE(r.gate.closed_by_device);
  EXPECT_TRUE(has_prefix(r.gate.take_lines(), "error busy: all TCP sessions are in use"));
}

// mutant link_hub.cpp#u2482 ((2+1) * LINK_IN_CHUNK): bounded work per call,
// the gate reads two chunks a service at most, however much waits.
TEST(Sessions, GateReadsAtMostTwoChunksAService) {
  Rig r;
  fill_sessions(r);
  r.gate.up = true;
  r.gate.send(std::string(3 * LINK_IN_CHUNK, '\n') + "stop\n");  // blank lines, then stop
  r.service(1);
  EXPECT_EQ(r.gate.input_pos, (size_t)(2 * LINK_IN_CHUNK));
  EXPECT_TRUE(r.gate.take_lines().empty());
  EXPECT_EQ(r.handler.stops, 0);
  r.service(3);
  EXPECT_EQ(r.handler.stops, 1);
  EXPECT_EQ(r.gate.take_lines(), std::vector<std::string>{"ok stopped: arm halted"});
  EXPECT_TRUE(r.gate.closed_by_device);
}

TEST(Sessions, GateStopWithoutLineEndBeforeHalfClose) {
  Rig r;
  fill_sessions(r);
  r.gate.up = true;
  r.gate.send("stop");  // printf stop | nc -N
  r.gate.eof = true;
  r.service(3);
  EXPECT_EQ(r.handler.stops, 1);
  EXPECT_EQ(r.gate.take_lines(), std::vector<std::string>{"ok stopped: arm halted"});
}

// --- quiet sessions

// An unauthenticated session lives LINK_UNAUTH_LIFETIME_MS from its connect,
// whatever it sends: the property is tested against each behaviour a
// stranger may show (the documented keep-alive among them, which used to
// keep a keyless session open for ever).
TEST(Sessions, StrangerIsClosedAtItsLifetimeWhateverItSends) {
  const char* const behaviours[] = {"", "x", "\n", "status\n", "help\n", "garbage \x01\x02\n", "half a li"};
  for (const char* what : behaviours) {
    Rig r;
    FakeStream& t = r.connect(0);
    uint32_t t0 = r.now;
    while (r.now - t0 + 1000 < LINK_UNAUTH_LIFETIME_MS) {
      t.send(what);
      r.service(1, 1000);
      t.take_lines();
    }
    EXPECT_FALSE(t.closed_by_device) << "behaviour '" << what << "'";
    r.service(3, 1000);
    EXPECT_TRUE(t.closed_by_device) << "behaviour '" << what << "'";
    EXPECT_TRUE(has_prefix(t.take_lines(), "* closing tcp1: not authenticated within 30.0 s of connecting"))
        << "behaviour '" << what << "'";
    r.service();
    EXPECT_EQ(r.hub.free_tcp_slot(), 0);
    ASSERT_EQ(r.handler.ended.size(), 1u);
  }
}

TEST(Sessions, BlankLineIsAnAuthenticatedSessionsKeepAlive) {
  Rig r;
  FakeStream& t = r.connect(0);
  ASSERT_EQ(r.auth(t), "ok authenticated");
  for (int i = 0; i < 10; ++i) {
    r.service(1, LINK_IDLE_AUTH_MS / 2);
    t.send("\n");
    r.service(2);
  }
  EXPECT_FALSE(t.closed_by_device);
  EXPECT_EQ(r.cmd(t, "status"), "ok status");
}

// --- a newcomer makes room (issue 21 §1): the operator always gets a session

TEST(Preempt, NewcomerClosesTheOldestKeylessSessionOnceItHadItsChance) {
  Rig r;
  r.connect(0);
  r.service(1, 300);
  r.connect(1);
  r.service(1, 300);
  r.connect(2);
  // all three keyless and younger than LINK_PREEMPT_MIN_AGE_MS: the newcomer waits
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);
  EXPECT_FALSE(r.tcp[0].closed_by_device);
  r.service(1, LINK_PREEMPT_MIN_AGE_MS - 600);
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);  // tcp1 is 600 ms short of it... almost
  r.service(1, 600);
  EXPECT_EQ(r.hub.free_tcp_slot(), 0);  // the oldest, not the first in the table
  EXPECT_TRUE(r.tcp[0].closed_by_device);
  EXPECT_TRUE(has_prefix(r.tcp[0].take_lines(), "* closing tcp1: every session is in use and a newer connection"));
  EXPECT_FALSE(r.tcp[1].closed_by_device);
  EXPECT_FALSE(r.tcp[2].closed_by_device);
}

TEST(Preempt, OldestIsChosenByAgeNotBySlot) {
  Rig r;
  r.connect(2);
  r.service(1, 200);
  r.connect(0);
  r.service(1, 200);
  r.connect(1);
  r.service(1, LINK_PREEMPT_MIN_AGE_MS);
  r.service();
  EXPECT_EQ(r.hub.free_tcp_slot(), 2);
  EXPECT_TRUE(r.tcp[2].closed_by_device);
  EXPECT_FALSE(r.tcp[0].closed_by_device);
}

TEST(Preempt, AuthenticatedSessionsAreNeverPreempted) {
  Rig r;
  FakeStream& a = r.connect(0);
  ASSERT_EQ(r.auth(a), "ok authenticated");
  r.connect(1);
  FakeStream& c = r.connect(2);
  ASSERT_EQ(r.auth(c), "ok authenticated");
  r.service(1, 10 * LINK_PREEMPT_MIN_AGE_MS);
  r.service();
  EXPECT_EQ(r.hub.free_tcp_slot(), 1);  // the one keyless session, though the others are older
  EXPECT_FALSE(a.closed_by_device);
  EXPECT_FALSE(c.closed_by_device);
  r.connect(1);
  ASSERT_EQ(r.auth(r.tcp[1]), "ok authenticated");
  r.service(1, 10 * LINK_PREEMPT_MIN_AGE_MS);
  // every session authenticated: the newcomer goes to the stop gate, nobody is closed
  int slot = r.hub.free_tcp_slot();
  r.service(2, LINK_GATE_DEFER_MS);
  if (slot == LinkHub::WAIT_SLOT) slot = r.hub.free_tcp_slot();
  EXPECT_EQ(slot, LinkHub::GATE_SLOT);
  for (int i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) EXPECT_FALSE(r.tcp[i].closed_by_device) << i;
}

// Asking is what makes room: a board that asks only when someone waits
// closes nobody while nobody waits (the hub's service never pre-empts).
TEST(Preempt, NoNewcomerNoPreemption) {
  Rig r;
  for (int i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) r.connect(i);
  r.service(20, LINK_PREEMPT_MIN_AGE_MS);
  for (int i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) EXPECT_FALSE(r.tcp[i].closed_by_device) << i;
}

// The operator's fresh session survives any number of strangers arriving
// after it for LINK_PREEMPT_MIN_AGE_MS, and for good once authenticated.
TEST(Preempt, OperatorAuthenticatesWhileStrangersKeepArriving) {
  Rig r;
  for (int i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) r.connect(i);
  r.service(1, LINK_PREEMPT_MIN_AGE_MS);
  r.service();
  int slot = r.hub.free_tcp_slot();
  ASSERT_GE(slot, 0);
  FakeStream& op = r.connect(slot);
  for (int k = 0; k < 50; ++k) {  // a stranger every 20 ms takes whatever it may
    r.service(1, 20);
    int s = r.hub.free_tcp_slot();
    if (s >= 0 && s < LINK_MAX_TCP_SESSIONS) r.connect(s);
    if (k == 10) {
      ASSERT_EQ(r.auth(op), "ok authenticated");
    }
  }
  EXPECT_FALSE(op.closed_by_device);
  EXPECT_EQ(r.cmd(op, "torque on"), "ok torque");
}

// --- UDP stop

TEST(DatagramStop, StopIsDoneAndAnsweredToItsSender) {
  Rig r;
  FakeDatagram d;
  r.hub.attach_datagram(&d);
  d.queue("stop\n");
  r.service();
  EXPECT_EQ(r.handler.stops, 1);
  EXPECT_EQ(d.replies, std::vector<std::string>{"ok stopped: arm halted\n"});
  d.queue("stop");  // no line end, and CRLF
  d.queue("stop\r\n");
  r.service();
  EXPECT_EQ(r.handler.stops, 3);
}

TEST(DatagramStop, NothingButStopIsTaken) {
  Rig r;
  FakeDatagram d;
  r.hub.attach_datagram(&d);
  d.queue("torque on\n");
  d.queue(std::string("\x01\x02\xff", 3));
  d.queue(std::string(500, 'a'));
  r.service();
  EXPECT_EQ(r.handler.stops, 0);
  EXPECT_TRUE(r.handler.commands.empty());
  ASSERT_EQ(d.replies.size(), 3u);
  EXPECT_EQ(d.replies[0].substr(0, 35), "error udp: only 'stop' is taken ove");
  EXPECT_EQ(d.replies[1].substr(0, 40), "error udp: a datagram is one line of pri");
  EXPECT_EQ(d.replies[2].substr(0, 40), "error udp: a datagram is one line of pri");
}

// A flood of junk costs bounded work per service and cannot hide a stop.
TEST(DatagramStop, StopInAFloodIsDoneWithinAFewServices) {
  Rig r;
  FakeDatagram d;
  r.hub.attach_datagram(&d);
  for (int i = 0; i < 200; ++i) d.queue("status\n");
  d.queue("stop\n");
  for (int i = 0; i < 200; ++i) d.queue("garbage\n");
  int calls = 0;
  while (r.handler.stops == 0 && calls < 1000) {
    size_t before = d.waiting();
    r.service();
    EXPECT_LE(before - d.waiting(), (size_t)LINK_DATAGRAM_BURST);
    ++calls;
  }
  EXPECT_EQ(r.handler.stops, 1);
  EXPECT_EQ(calls, (200 + LINK_DATAGRAM_BURST) / LINK_DATAGRAM_BURST);
}

// Every session full and a stranger in the gate: the datagram stop still works.
TEST(DatagramStop, WorksWhenEverySessionAndTheGateAreTaken) {
  Rig r;
  fill_sessions(r);
  r.gate.up = true;  // a silent client holds the gate
  FakeDatagram d;
  r.hub.attach_datagram(&d);
  r.service(2);
  d.queue("stop\n");
  r.service();
  EXPECT_EQ(r.handler.stops, 1);
  EXPECT_EQ(d.replies.size(), 1u);
}

// --- what the board may sleep on

TEST(Sessions, ASessionWaitingForOutputRoomTakesNoInput) {
  Rig r;
  FakeStream& t = r.connect(0);
  t.write_limit = 0;  // reads nothing
  EXPECT_TRUE(r.hub.takes_input(0));
  for (int i = 0; i < 200; ++i) t.send("help\n");
  r.service(200);
  EXPECT_FALSE(r.hub.takes_input(0)) << "its input would wake a sleeping loop at once, forever";
  EXPECT_TRUE(r.hub.has_output(0));
  t.write_limit = (size_t)-1;  // it reads again
  r.service(50);
  EXPECT_TRUE(r.hub.takes_input(0) || t.unread() > 0);
}

// A line that waits behind an open reply belongs to its peer: if that peer
// goes, the next one on the slot is not answered for it.
TEST(Sessions, ANewPeerGetsNoAnswerToTheLineItsPredecessorLeftWaiting) {
  Rig r;
  r.handler.answer = false;  // the first command's reply stays open
  FakeStream& t = r.connect(0);
  t.send("status\n" + std::string(LINK_MAX_LINE + 10, 'x') + "\n");
  r.service(10);
  ASSERT_EQ(r.handler.commands.size(), 1u);
  ASSERT_TRUE(r.hub.session(1).reply_open());
  ASSERT_TRUE(t.take_lines().empty());  // the long line's error waits behind the open reply
  r.disconnect(0);
  r.handler.answer = true;
  // a new peer on the same slot
  t.input.clear();
  t.input_pos = 0;
  t.output.clear();
  t.up = true;
  r.service(10);
  EXPECT_EQ(t.take_lines(),
            (std::vector<std::string>{"* perseus link 1: tcp1 (auth to change anything; stop always works)"}));
  EXPECT_EQ(r.cmd(t, "status"), "ok status");
}

TEST(Sessions, DeadControllerLosesControlInBoundedTime) {
  Rig r;
  FakeStream& a = r.connect(0);
  FakeStream& b = r.connect(1);
  ASSERT_EQ(r.auth(a), "ok authenticated");
  ASSERT_EQ(r.auth(b), "ok authenticated");  // b stays: a keyless one would reach its lifetime
  ASSERT_EQ(r.cmd(a, "torque on"), "ok torque");
  ASSERT_EQ(r.hub.controller(), 1);
  b.take_lines();
  // a's laptop drops off the WiFi: nothing more comes, nothing is closed
  for (uint32_t ms = 0; ms < LINK_IDLE_AUTH_MS + 2000; ms += 1000) {
    b.send("\n");  // b stays alive
    r.service(1, 1000);
  }
  EXPECT_EQ(r.hub.controller(), LinkHub::NO_SESSION);
  EXPECT_TRUE(a.closed_by_device);
  EXPECT_TRUE(has_prefix(b.take_lines(), "* tcp1 released control (quiet)"));
  EXPECT_EQ(r.cmd(b, "torque off"), "ok torque");
}

TEST(Sessions, PeerThatNeverReadsItsReplyHoldsNoSlot) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.handler.use_pager = true;
  r.handler.pager.lines = 100000;
  t.write_limit = 0;  // takes nothing
  t.send("log big\n");
  r.service(LINK_UNAUTH_LIFETIME_MS / 500 + 10, 500);
  EXPECT_TRUE(t.closed_by_device);
  EXPECT_TRUE(r.handler.pager.cancelled);
}

// --- closing and half-closing peers

TEST(Sessions, ClosedPeerFreesItsSlotAtOnce) {
  Rig r;
  fill_sessions(r);
  // the peer on slot 2 closes (its FIN arrived) just after the hub's service
  r.tcp[2].eof = true;
  EXPECT_EQ(r.hub.free_tcp_slot(), 2);  // no service in between
  // the same when the board already knows the connection is gone
  r.service();
  r.connect(2);
  r.tcp[2].up = false;
  EXPECT_EQ(r.hub.free_tcp_slot(), 2);
}

TEST(Sessions, QuickReconnectsAreNeverRefused) {
  Rig r;
  r.connect(0);
  r.connect(1);
  int refused = 0;
  for (int k = 0; k < 200; ++k) {
    int slot = r.hub.free_tcp_slot();
    if (slot != 2) {
      ++refused;
      continue;
    }
    std::string banner;
    r.connect(2, &banner);
    EXPECT_EQ(banner.substr(0, 20), "* perseus link 1: tc");
    r.tcp[2].eof = true;  // closes at once, as a port scanner or a retrying client does
  }
  EXPECT_EQ(refused, 0);
}

TEST(Sessions, HalfCloseStillGetsTheWholeReply) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.handler.data_lines = 3;
  t.send("status\nlist\n");
  t.eof = true;
  r.service(20);
  std::vector<std::string> l = t.take_lines();
  ASSERT_EQ(l.size(), 8u);
  EXPECT_EQ(l[3], "ok status");
  EXPECT_EQ(l[7], "ok list");
  EXPECT_TRUE(t.closed_by_device);
}

TEST(Sessions, HalfCloseWithALongPagedReply) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.handler.use_pager = true;
  r.handler.pager.lines = 500;
  t.write_limit = 100;
  t.send("log run1");  // no line end, then FIN
  t.eof = true;
  r.service(2000);
  std::vector<std::string> l = t.take_lines();
  ASSERT_EQ(l.size(), 501u);
  EXPECT_EQ(l.back(), "ok log 500 rows");
  EXPECT_TRUE(t.closed_by_device);
}

// --- authentication back-off: per source, capped globally, wrap-safe

TEST(Auth, StrangerFailingKeepsNobodyElseOut) {
  Rig r;
  r.tcp[0].source = 0x0A000063;  // 10.0.0.99, read when the session begins
  FakeStream& stranger = r.connect(0);
  uint8_t wrong[32] = {3};
  for (int n = 0; n < 6; ++n) {
    if (n > 0) r.now += 60000;  // a wrong answer every minute
    EXPECT_EQ(r.auth(stranger, wrong).substr(0, 27), "error auth: wrong response ");
  }
  r.tcp[1].source = 0x0A000002;  // the operator
  FakeStream& op = r.connect(1);
  EXPECT_EQ(r.auth(op), "ok authenticated");
  EXPECT_EQ(r.cmd(stranger, "auth").substr(0, 25), "error auth: locked after ");
}

// The cap holds back the sources that failed, never one that has not.
TEST(Auth, ManySourcesTogetherHitTheGlobalCap) {
  Rig r;
  uint8_t wrong[32] = {4};
  for (uint32_t n = 0; n < LINK_AUTH_GLOBAL_FAILS; ++n) {
    r.tcp[0].source = 0x0A000100 + n;
    FakeStream& t = r.connect(0);
    EXPECT_EQ(r.auth(t, wrong).substr(0, 27), "error auth: wrong response ");
    r.disconnect(0);
  }
  // a source that failed, its own 1 s back-off long over: the cap holds it
  r.now += 5000;
  r.tcp[0].source = 0x0A000100 + LINK_AUTH_GLOBAL_FAILS - 1;
  FakeStream& t = r.connect(0);
  EXPECT_EQ(r.cmd(t, "auth").substr(0, 51), "error auth: too many failed attempts from all clien");
  r.disconnect(0);
  // the operator, who never failed, is heard at once
  r.tcp[0].source = 0x0A0001FF;
  FakeStream& op = r.connect(0);
  EXPECT_EQ(r.auth(op), "ok authenticated");
  r.disconnect(0);
  r.now += LINK_AUTH_GLOBAL_WINDOW_MS;
  r.tcp[0].source = 0x0A000100 + LINK_AUTH_GLOBAL_FAILS - 1;
  FakeStream& again = r.connect(0);
  EXPECT_EQ(r.auth(again), "ok authenticated");
}

// Issue 21 §2: wrong answers from 12 addresses in turn (more than the table
// holds, so each is forgotten before it comes back) kept the global cap on,
// and the operator got in 1 time in 50 over 150 s. Now every try of the
// operator's succeeds at once, whatever the strangers do.
TEST(Auth, StrangersInTurnNeverKeepTheOperatorOut) {
  Rig r;
  uint8_t wrong[32] = {9};
  int tries = 0, in = 0;
  for (uint32_t ms = 0; ms < 150000; ms += 500) {
    r.tcp[1].source = 0x0A000200 + (ms / 500) % 12;  // 12 strangers, one every 0.5 s
    FakeStream& st = r.connect(1);
    r.auth(st, wrong);
    r.disconnect(1);
    if (ms % 3000 == 0) {
      r.tcp[0].source = 0x0A0002FE;  // the operator, every 3 s
      FakeStream& op = r.connect(0);
      ++tries;
      if (r.auth(op) == "ok authenticated") ++in;
      r.disconnect(0);
    }
    r.service(1, 500);
  }
  EXPECT_EQ(in, tries);
  EXPECT_GT(r.hub.auth_failures(), 0u);
}

// The table forgets the source whose last failure is oldest (pinned: the
// newest would let the strangers keep one entry of their own for ever).
TEST(Auth, TableForgetsTheOldestFailureFirst) {
  AuthGuard g;
  uint32_t now = 1000;
  for (uint32_t n = 0; n < LINK_AUTH_SOURCES; ++n) {
    AuthGuard::Source s = {0x0B000000u + n, 1};
    g.failed(s, now);
    now += 10;
  }
  // source 0 fails again: now the newest; source 1 is the oldest
  AuthGuard::Source s0 = {0x0B000000u, 1};
  g.failed(s0, now);
  now += 10;
  AuthGuard::Source extra = {0x0B0000FFu, 1};
  g.failed(extra, now);
  EXPECT_EQ(g.failures(s0), 2u);
  EXPECT_EQ(g.failures(extra), 1u);
  AuthGuard::Source s1 = {0x0B000001u, 1};
  EXPECT_EQ(g.failures(s1), 0u) << "the oldest failure is the one forgotten";
  for (uint32_t n = 2; n < LINK_AUTH_SOURCES; ++n) {
    AuthGuard::Source s = {0x0B000000u + n, 1};
    EXPECT_EQ(g.failures(s), 1u) << n;
  }
}

// 100 ms after a failure, before the clock wraps, with the wait's end past
// the wrap: still refused (a wait kept as an absolute end time would say go).
TEST(Auth, BackOffHoldsJustBeforeTheWrapToo) {
  AuthGuard g;
  AuthGuard::Source s = {0x0C000001u, 1};
  uint32_t t = 0xFFFFFFFFu - 500;
  EXPECT_EQ(g.failed(s, t), (uint32_t)LINK_BACKOFF_BASE_MS);
  EXPECT_EQ(g.wait_left(s, t + 100), (uint32_t)LINK_BACKOFF_BASE_MS - 100);
  EXPECT_EQ(g.wait_left(s, t + 900), (uint32_t)LINK_BACKOFF_BASE_MS - 900);  // past the wrap
  EXPECT_EQ(g.wait_left(s, t + LINK_BACKOFF_BASE_MS), 0u);
}

TEST(Auth, BackOffIsWrapSafeAtTheClockEnd) {
  Rig r;
  r.now = 0xFFFFFFFFu - 300;  // 49.7 days of uptime, 0.3 s before the wrap
  r.service();
  FakeStream& t = r.connect(0);
  uint8_t wrong[32] = {5};
  EXPECT_EQ(r.auth(t, wrong), "error auth: wrong response (failure 1); auth refused for 1.0 s");
  r.now += 500;  // past the wrap, 0.5 s later
  EXPECT_EQ(r.cmd(t, "auth").substr(0, 40), "error auth: locked after 1 failed attemp");
  r.now += 600;
  EXPECT_EQ(r.auth(t), "ok authenticated");
}

TEST(Auth, AnOldFailureNeverComesBackAfterTwentyFiveDays) {
  Rig r;
  FakeStream& t = r.connect(0);
  uint8_t wrong[32] = {6};
  r.auth(t, wrong);
  // 25 days go by (the console keeps the loop busy; the TCP peer keeps alive)
  for (uint32_t d = 0; d < 25u * 24u * 60u; ++d) {
    t.send("\n");
    r.service(1, 60000);
  }
  std::string got = r.auth(t);
  EXPECT_EQ(got, "ok authenticated");
}

TEST(Auth, ChallengeExpiryIsWrapSafe) {
  Rig r;
  r.now = 0xFFFFFFFFu - 1000;
  FakeStream& t = r.connect(0);
  std::string ch = r.cmd(t, "auth");
  r.now += 5000;  // across the wrap, well inside LINK_CHALLENGE_MS
  EXPECT_EQ(r.cmd(t, "auth " + Rig::answer(ch, r.key)), "ok authenticated");
}

TEST(Auth, NoRandomSourceRefusesAuthentication) {
  Rig r;
  r.entropy.broken = true;
  FakeStream& t = r.connect(0);
  std::string got = r.cmd(t, "auth");
  EXPECT_EQ(got.substr(0, 51), "error auth: the device has no working random source") << got;
  // an answer recorded against an all-zero challenge gets nowhere
  uint8_t zeros[32] = {0}, mac[32];
  crypto::hmac_sha256(r.key, 32, zeros, 32, mac);
  Text<80> hex;
  hex.add_hex(mac, 32);
  EXPECT_EQ(r.cmd(t, std::string("auth ") + hex.c_str()).substr(0, 42), "error auth: no challenge outstanding: send");
  EXPECT_EQ(r.cmd(t, "torque on").substr(0, 16), "error auth: 'tor");
  EXPECT_EQ(r.handler.commands.size(), 0u);
  // the source recovers: authentication works again
  r.entropy.broken = false;
  EXPECT_EQ(r.auth(t), "ok authenticated");
}

TEST(AuthGuard, SourcesAreForgottenAndTheTableNeverOverflows) {
  AuthGuard g;
  uint32_t now = 5;
  for (uint32_t n = 0; n < 3 * LINK_AUTH_SOURCES; ++n) {
    AuthGuard::Source s = {0x0B000000u + n, 1};
    g.failed(s, now);
    now += LINK_AUTH_GLOBAL_WINDOW_MS;  // never the global cap
  }
  AuthGuard::Source last = {0x0B000000u + 3 * LINK_AUTH_SOURCES - 1, 1};
  EXPECT_EQ(g.failures(last), 1u);
  EXPECT_GT(g.wait_left(last, now - LINK_AUTH_GLOBAL_WINDOW_MS), 0u);
  g.age(now + LINK_BACKOFF_FORGET_MS);
  EXPECT_EQ(g.remembered(), 0u);
  // unknown peers (0): one entry per session
  AuthGuard::Source a = {0, 1}, b = {0, 2};
  g.failed(a, now);
  EXPECT_GT(g.wait_left(a, now), 0u);
  EXPECT_EQ(g.wait_left(b, now), 0u);
}

// --- uploads: the whole upload is bounded, not only the gap between bytes

// Issue 21 §6: a 127 KB upload at about 1 KB/s was stored, and then its
// session closed at once as quiet: upload bytes did not count as activity.
TEST(Upload, ASlowUploadIsActivityAndKeepsItsSession) {
  Rig r;
  FakeStream& t = r.connect(0);
  ASSERT_EQ(r.auth(t), "ok authenticated");
  const size_t size = 127 * 1024;  // 127 s at 1 KB/s: beyond the 2 min quiet limit
  std::string d(size, 'u');
  ASSERT_EQ(r.cmd(t, "put slow " + std::to_string(size) + " " + crc_of(d)).substr(0, 8), "ok ready");
  std::vector<std::string> got;
  for (size_t sent = 0; sent < size; sent += 1024) {
    t.send(d.substr(sent, 1024));
    r.service(1, 1000);
    for (const std::string& l : t.take_lines()) got.push_back(l);
  }
  r.service(5);
  for (const std::string& l : t.take_lines()) got.push_back(l);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.back().substr(0, 16), "ok stored slow 1") << ::testing::PrintToString(got);
  r.service(3, 1000);
  EXPECT_FALSE(t.closed_by_device) << ::testing::PrintToString(t.take_lines());
  EXPECT_EQ(r.cmd(t, "status"), "ok status");
}

TEST(Upload, DrippingClientCannotHoldTheUploadOpen) {
  Rig r;
  FakeStream& t = r.connect(0);
  ASSERT_EQ(r.auth(t), "ok authenticated");
  std::string d(1000, 'q');
  ASSERT_EQ(r.cmd(t, "put drip 1000 " + crc_of(d)).substr(0, 8), "ok ready");
  uint32_t limit = LINK_UPLOAD_BASE_MS + 1000u * 1000u / LINK_UPLOAD_MIN_BPS;
  size_t sent = 0;
  std::vector<std::string> l;
  for (uint32_t ms = 0; ms < limit + 10000 && l.empty(); ms += 4000) {
    t.send(d.substr(sent++, 1));  // a byte every 4 s: never a 5 s stall
    r.service(1, 4000);
    l = t.take_lines();
  }
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0].substr(0, 24), "error upload: too slow: ") << l[0];
  EXPECT_NE(l[0].find(" of 1000 bytes in 12."), std::string::npos) << l[0];
  EXPECT_NE(l[0].find("(the whole upload must arrive within 11.0 s); 'drip' unchanged"), std::string::npos) << l[0];
  EXPECT_FALSE(r.hub.uploading());
  EXPECT_EQ(r.sink.aborts, 1);
  EXPECT_EQ(r.sink.commits, 0);
}

TEST(Upload, ABigUploadAtAFairRateIsNotCut) {
  Rig r;
  std::string d(64 * 1024, 'z');
  r.console.read_limit = 64;
  r.console.send("put big " + std::to_string(d.size()) + " " + crc_of(d) + "\n" + d);
  // 64 bytes every 20 ms: 3.2 KB/s, far above LINK_UPLOAD_MIN_BPS
  r.service(1200, 20);
  EXPECT_EQ(r.sink.committed.size(), d.size());
}

TEST(Upload, PeerClosingMidUploadAbandonsAtOnce) {
  Rig r;
  FakeStream& t = r.connect(0);
  ASSERT_EQ(r.auth(t), "ok authenticated");
  ASSERT_EQ(r.cmd(t, "put push 500 12345678").substr(0, 8), "ok ready");
  t.send(std::string(100, 'a'));
  t.eof = true;  // FIN after 100 bytes: the rest can never come
  r.service(3);
  EXPECT_FALSE(r.hub.uploading());
  EXPECT_EQ(r.sink.aborts, 1);
  EXPECT_TRUE(t.closed_by_device);
  EXPECT_TRUE(has_prefix(r.console.take_lines(),
                         "* upload 'push' from tcp1 abandoned: connection lost after 100 of 500 bytes; 'push' unchanged"));
}

// Every time-out above, with the 32-bit millisecond clock wrapping in the middle.
TEST(Sessions, QuietUploadAndGateTimersAreWrapSafe) {
  Rig r;
  r.now = 0xFFFFFFFFu - 10000;
  r.service();
  FakeStream& t = r.connect(0);
  for (int i = 0; i < 20; ++i) {  // 20 s of keep-alives across the wrap
    t.send("\n");
    r.service(1, 1000);
  }
  EXPECT_FALSE(t.closed_by_device);
  r.service(LINK_UNAUTH_LIFETIME_MS / 1000 + 3, 1000);
  EXPECT_TRUE(t.closed_by_device);
  // the gate closes in LINK_GATE_MS across the wrap too
  Rig g;
  g.now = 0xFFFFFFFFu - 1000;
  g.service();
  fill_sessions(g);
  g.gate.up = true;
  g.service(1, LINK_GATE_MS - 100);
  EXPECT_FALSE(g.gate.closed_by_device);
  g.service(3, 100);
  EXPECT_TRUE(g.gate.closed_by_device);
  // a dripped upload across the wrap is still cut at its bound
  Rig u;
  u.now = 0xFFFFFFFFu - 3000;
  u.console.send("put wrap 100 00000000\n");
  u.service(2);
  u.console.take_lines();
  std::vector<std::string> l;
  for (int i = 0; i < 10 && l.empty(); ++i) {
    u.console.send("w");
    u.service(1, 4000);
    l = u.console.take_lines();
  }
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0].substr(0, 24), "error upload: too slow: ");
}

// The newcomer waits the whole LINK_GATE_DEFER_MS for a close in flight
// before the gate (a shorter wait sends quick reconnects to the gate).
TEST(Sessions, GateDeferLastsItsWholeTime) {
  Rig r;
  fill_sessions(r);
  ASSERT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT);
  for (uint32_t ms = 1; ms < LINK_GATE_DEFER_MS; ++ms) {
    r.service(1, 1);
    ASSERT_EQ(r.hub.free_tcp_slot(), LinkHub::WAIT_SLOT) << ms << " ms";
  }
  r.service(2, 1);
  EXPECT_EQ(r.hub.free_tcp_slot(), LinkHub::GATE_SLOT);
}
