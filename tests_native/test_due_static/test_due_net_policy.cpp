// The Due's WiFi join / rejoin schedule (firmware/src/due/due_net_policy.h)
// with a fake millisecond clock.
#include <gtest/gtest.h>

#include "../../firmware/src/due/due_net_policy.h"

namespace {

typedef DueNetPolicy P;

// Runs the policy to UP: shield ready, settings taken, joined, listening.
void bring_up(P& p, uint32_t& now) {
  p.start(now);
  ASSERT_EQ(p.next(now), P::ACT_PROBE);
  p.on_probe(true, now);
  ASSERT_EQ(p.next(now), P::ACT_JOIN);
  p.on_join_sent(true, now);
  now += DUE_WIFI_POLL_MS;
  ASSERT_EQ(p.next(now), P::ACT_CHECK);
  p.on_link(P::LINK_UP, now);
  ASSERT_EQ(p.next(now), P::ACT_LISTEN);
  p.on_listening(true, now);
  ASSERT_TRUE(p.up());
}

}  // namespace

TEST(DueNetPolicy, OffUntilStartedAndAfterStop) {
  P p;
  EXPECT_EQ(p.state(), P::OFF);
  EXPECT_EQ(p.next(0), P::ACT_NONE);
  EXPECT_EQ(p.next(123456), P::ACT_NONE);
  uint32_t now = 10;
  bring_up(p, now);
  p.stop();
  EXPECT_EQ(p.state(), P::OFF);
  EXPECT_EQ(p.next(now + 100000), P::ACT_NONE);
}

TEST(DueNetPolicy, JoinIsPolledNotWaitedFor) {
  P p;
  uint32_t now = 1000;
  p.start(now);
  p.on_probe(true, now);
  p.on_join_sent(true, now);
  EXPECT_EQ(p.state(), P::JOINING);
  // nothing to do until the poll interval has passed
  EXPECT_EQ(p.next(now), P::ACT_NONE);
  EXPECT_EQ(p.next(now + DUE_WIFI_POLL_MS - 1), P::ACT_NONE);
  EXPECT_EQ(p.next(now + DUE_WIFI_POLL_MS), P::ACT_CHECK);
  // still scanning: asked again one interval later
  now += DUE_WIFI_POLL_MS;
  p.on_link(P::LINK_PENDING, now);
  EXPECT_EQ(p.state(), P::JOINING);
  EXPECT_EQ(p.next(now + 1), P::ACT_NONE);
  EXPECT_EQ(p.next(now + DUE_WIFI_POLL_MS), P::ACT_CHECK);
  p.on_link(P::LINK_UP, now + DUE_WIFI_POLL_MS);
  EXPECT_EQ(p.state(), P::LISTEN);
  EXPECT_EQ(p.next(now), P::ACT_LISTEN);
}

TEST(DueNetPolicy, NoShieldIsNeverCalled) {
  P p;
  uint32_t now = 0;
  p.start(now);
  for (uint32_t t = 0; t < DUE_WIFI_SHIELD_WAIT_MS; t += 250) {
    ASSERT_EQ(p.next(t), P::ACT_PROBE);
    p.on_probe(false, t);
    ASSERT_EQ(p.state(), P::WAIT_SHIELD) << t;
  }
  now = DUE_WIFI_SHIELD_WAIT_MS;
  p.on_probe(false, now);
  EXPECT_EQ(p.state(), P::NO_SHIELD);
  EXPECT_NE(std::string(p.problem()).find("pin 7"), std::string::npos);
  // probed again only now and then, and never a join
  EXPECT_EQ(p.next(now + 1), P::ACT_NONE);
  EXPECT_EQ(p.next(now + 5000), P::ACT_PROBE);
  // a shield that comes up late is used after all
  p.on_probe(true, now + 5000);
  EXPECT_EQ(p.next(now + 5000), P::ACT_JOIN);
}

TEST(DueNetPolicy, FailedJoinsBackOffDoublingToTheCap) {
  P p;
  uint32_t now = 0;
  p.start(now);
  p.on_probe(true, now);
  uint32_t expected = DUE_WIFI_RETRY_MIN_MS;
  for (int attempt = 1; attempt <= 12; ++attempt) {
    ASSERT_EQ(p.next(now), P::ACT_JOIN) << attempt;
    p.on_join_sent(true, now);
    now += DUE_WIFI_POLL_MS;
    p.on_link(P::LINK_FAILED, now);
    ASSERT_EQ(p.state(), P::BACKOFF);
    EXPECT_EQ(p.failures(), attempt);
    EXPECT_EQ(p.wait_left_ms(now), expected) << attempt;
    EXPECT_EQ(p.next(now + expected - 1), P::ACT_NONE);
    now += expected;
    expected = expected * 2 > DUE_WIFI_RETRY_MAX_MS ? DUE_WIFI_RETRY_MAX_MS : expected * 2;
  }
  EXPECT_EQ(P::backoff_ms(12), static_cast<uint32_t>(DUE_WIFI_RETRY_MAX_MS));
  EXPECT_NE(std::string(p.problem()).find("join failed"), std::string::npos);
}

TEST(DueNetPolicy, RefusedSettingsCountAsAFailure) {
  P p;
  uint32_t now = 0;
  p.start(now);
  p.on_probe(true, now);
  p.on_join_sent(false, now);
  EXPECT_EQ(p.state(), P::BACKOFF);
  EXPECT_EQ(p.wait_left_ms(now), static_cast<uint32_t>(DUE_WIFI_RETRY_MIN_MS));
}

TEST(DueNetPolicy, AJoinWithNoAnswerSaysTheShieldDoesNotAnswerAndBacksOff) {
  P p;
  uint32_t now = 0;
  p.start(now);
  p.on_probe(true, now);
  p.on_join_no_answer(now);
  EXPECT_EQ(p.state(), P::BACKOFF);
  EXPECT_EQ(std::string(p.problem()), "the WiFi shield does not answer");
  EXPECT_EQ(p.wait_left_ms(now), static_cast<uint32_t>(DUE_WIFI_RETRY_MIN_MS));
  // and the next join that is taken goes on as usual
  now += DUE_WIFI_RETRY_MIN_MS;
  ASSERT_EQ(p.next(now), P::ACT_JOIN);
  p.on_join_sent(true, now);
  EXPECT_EQ(p.state(), P::JOINING);
}

TEST(DueNetPolicy, JoinThatNeverFinishesTimesOut) {
  P p;
  uint32_t now = 0;
  p.start(now);
  p.on_probe(true, now);
  p.on_join_sent(true, now);
  while (p.state() == P::JOINING) {
    now += DUE_WIFI_POLL_MS;
    ASSERT_EQ(p.next(now), P::ACT_CHECK);
    p.on_link(P::LINK_DOWN, now);  // "disconnected" while joining: keep asking, bounded
    ASSERT_LE(now, static_cast<uint32_t>(DUE_WIFI_JOIN_TIMEOUT_MS + DUE_WIFI_POLL_MS));
  }
  EXPECT_EQ(p.state(), P::BACKOFF);
  EXPECT_GE(now, static_cast<uint32_t>(DUE_WIFI_JOIN_TIMEOUT_MS));
  EXPECT_NE(std::string(p.problem()).find("time-out"), std::string::npos);
}

TEST(DueNetPolicy, LinkIsCheckedWhileUpAndADropRejoinsQuickly) {
  P p;
  uint32_t now = 5000;
  bring_up(p, now);
  EXPECT_EQ(p.next(now), P::ACT_NONE);
  EXPECT_EQ(p.next(now + DUE_WIFI_LINK_CHECK_MS), P::ACT_CHECK);
  now += DUE_WIFI_LINK_CHECK_MS;
  p.on_link(P::LINK_UP, now);
  EXPECT_TRUE(p.up());
  now += DUE_WIFI_LINK_CHECK_MS;
  p.on_link(P::LINK_DOWN, now);
  EXPECT_EQ(p.state(), P::DROPPING);
  EXPECT_EQ(p.next(now), P::ACT_DROP);
  EXPECT_NE(std::string(p.problem()).find("lost"), std::string::npos);
  p.on_dropped(now);
  EXPECT_EQ(p.state(), P::BACKOFF);
  EXPECT_EQ(p.wait_left_ms(now), static_cast<uint32_t>(DUE_WIFI_RETRY_MIN_MS));
  EXPECT_EQ(p.next(now + DUE_WIFI_RETRY_MIN_MS), P::ACT_JOIN);
  p.on_join_sent(true, now + DUE_WIFI_RETRY_MIN_MS);
  EXPECT_EQ(p.state(), P::JOINING);
}

TEST(DueNetPolicy, SuccessResetsTheBackOff) {
  P p;
  uint32_t now = 0;
  p.start(now);
  p.on_probe(true, now);
  for (int i = 0; i < 3; ++i) {
    p.on_join_sent(false, now);
    now += p.wait_left_ms(now);
  }
  EXPECT_EQ(p.failures(), 3);
  p.on_join_sent(true, now);
  p.on_link(P::LINK_UP, now);
  p.on_listening(true, now);
  EXPECT_EQ(p.failures(), 0);
  EXPECT_STREQ(p.problem(), "");
}

TEST(DueNetPolicy, ClockWrapIsHarmless) {
  P p;
  uint32_t now = 0xFFFFFF00u;  // 256 ms before the 32-bit millisecond clock wraps
  p.start(now);
  p.on_probe(true, now);
  p.on_join_sent(true, now);
  EXPECT_EQ(p.next(now + 10), P::ACT_NONE);
  uint32_t later = now + DUE_WIFI_POLL_MS;  // wrapped past 0
  EXPECT_LT(later, now);
  EXPECT_EQ(p.next(later), P::ACT_CHECK);
  p.on_link(P::LINK_PENDING, later);
  EXPECT_EQ(p.state(), P::JOINING);  // not mistaken for a 49-day-old join
}

TEST(DueNetPolicy, ListenWithoutASocketRetries) {
  P p;
  uint32_t now = 0;
  p.start(now);
  p.on_probe(true, now);
  p.on_join_sent(true, now);
  p.on_link(P::LINK_UP, now);
  p.on_listening(false, now);
  EXPECT_EQ(p.state(), P::BACKOFF);
  EXPECT_NE(std::string(p.problem()).find("socket"), std::string::npos);
}

TEST(DueNetPolicy, StaleResultsAreIgnored) {
  P p;
  uint32_t now = 0;
  bring_up(p, now);
  // results for steps that are not under way change nothing
  p.on_join_sent(false, now);
  p.on_probe(false, now);
  p.on_listening(false, now);
  p.on_dropped(now);
  EXPECT_TRUE(p.up());
}
