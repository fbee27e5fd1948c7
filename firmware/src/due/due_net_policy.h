// When the Due's WiFi does what: wait for the shield, send the network
// settings, ask how the join goes, start the server, watch the link, and
// after a failure or a drop try again with a growing back-off. Pure logic
// over milliseconds and abstract link states (due_link.cpp maps the WiFi
// library's codes onto them), so the native tests can drive it with a fake
// clock. Every WiFi call the caller makes for an action may block inside
// the library; this class only makes sure it makes few of them.
#ifndef DUE_NET_POLICY_H
#define DUE_NET_POLICY_H

#include <stdint.h>

#include "due_config.h"

class DueNetPolicy {
 public:
  enum State : uint8_t {
    OFF,          // no SSID configured: WiFi never touched
    WAIT_SHIELD,  // waiting for the shield's handshake line to say ready
    NO_SHIELD,    // it never did: probed again now and then, never called
    SEND_JOIN,    // the network settings are to be sent
    JOINING,      // sent; asking the shield how the join goes
    LISTEN,       // joined: the TCP server is to be started
    UP,           // listening; the link is checked now and then
    DROPPING,     // the link went away: clients are to be dropped
    BACKOFF,      // waiting before the next join
  };
  enum Action : uint8_t { ACT_NONE, ACT_PROBE, ACT_JOIN, ACT_CHECK, ACT_LISTEN, ACT_DROP };
  enum Link : uint8_t {
    LINK_PENDING,   // idle / scanning: still trying
    LINK_UP,        // connected
    LINK_FAILED,    // the shield gave up (wrong password, no such network)
    LINK_DOWN,      // disconnected or connection lost
    LINK_NO_SHIELD  // garbage from the SPI: the shield is not answering
  };

  DueNetPolicy() : state_(OFF), failures_(0), since_(0), next_at_(0), problem_("") {}

  // Credentials are there: start waiting for the shield.
  void start(uint32_t now_ms) {
    state_ = WAIT_SHIELD;
    failures_ = 0;
    since_ = now_ms;
    next_at_ = now_ms;
    problem_ = "";
  }
  // Back to OFF (no SSID).
  void stop() { state_ = OFF; }

  // What network_service should do at now_ms.
  Action next(uint32_t now_ms) const {
    switch (state_) {
      case WAIT_SHIELD: return ACT_PROBE;
      case NO_SHIELD: return due(now_ms) ? ACT_PROBE : ACT_NONE;
      case SEND_JOIN: return ACT_JOIN;
      case JOINING: return due(now_ms) ? ACT_CHECK : ACT_NONE;
      case LISTEN: return ACT_LISTEN;
      case UP: return due(now_ms) ? ACT_CHECK : ACT_NONE;
      case DROPPING: return ACT_DROP;
      case BACKOFF: return due(now_ms) ? ACT_JOIN : ACT_NONE;
      default: return ACT_NONE;
    }
  }

  // Result of ACT_PROBE: is the handshake line low (shield ready)?
  void on_probe(bool ready, uint32_t now_ms) {
    if (state_ != WAIT_SHIELD && state_ != NO_SHIELD) return;
    if (ready) {
      state_ = SEND_JOIN;
      problem_ = "";
      return;
    }
    if (state_ == WAIT_SHIELD && elapsed(now_ms, since_) >= DUE_WIFI_SHIELD_WAIT_MS) {
      state_ = NO_SHIELD;
      problem_ = "no WiFi shield: its handshake line (pin 7) never went low";
    }
    if (state_ == NO_SHIELD) next_at_ = now_ms + 5000u;
  }

  // Result of ACT_JOIN: did the shield take the network settings?
  void on_join_sent(bool accepted, uint32_t now_ms) {
    if (state_ != SEND_JOIN && state_ != BACKOFF) return;
    if (!accepted) {
      fail("the shield refused the network settings", now_ms);
      return;
    }
    state_ = JOINING;
    since_ = now_ms;
    next_at_ = now_ms + DUE_WIFI_POLL_MS;
  }

  // Result of ACT_JOIN when the shield gave garbage, not a refusal (its
  // status is garbage too): it is not answering.
  void on_join_no_answer(uint32_t now_ms) {
    if (state_ != SEND_JOIN && state_ != BACKOFF) return;
    fail("the WiFi shield does not answer", now_ms);
  }

  // Result of ACT_CHECK: the link state the shield reports.
  void on_link(Link l, uint32_t now_ms) {
    if (state_ == JOINING) {
      switch (l) {
        case LINK_UP:
          state_ = LISTEN;
          return;
        case LINK_FAILED:
          fail("join failed (wrong password, or the network is not in range)", now_ms);
          return;
        case LINK_NO_SHIELD:
          fail("the WiFi shield does not answer", now_ms);
          return;
        default:
          if (elapsed(now_ms, since_) >= DUE_WIFI_JOIN_TIMEOUT_MS) {
            fail("no connection after the join time-out", now_ms);
          } else {
            next_at_ = now_ms + DUE_WIFI_POLL_MS;
          }
          return;
      }
    }
    if (state_ == UP) {
      if (l == LINK_UP) {
        next_at_ = now_ms + DUE_WIFI_LINK_CHECK_MS;
        return;
      }
      state_ = DROPPING;
      problem_ = l == LINK_NO_SHIELD ? "the WiFi shield stopped answering" : "the network was lost";
    }
  }

  // Result of ACT_LISTEN: is the server listening?
  void on_listening(bool ok, uint32_t now_ms) {
    if (state_ != LISTEN) return;
    if (!ok) {
      fail("the shield has no free socket for the server", now_ms);
      return;
    }
    state_ = UP;
    failures_ = 0;
    problem_ = "";
    next_at_ = now_ms + DUE_WIFI_LINK_CHECK_MS;
  }

  // ACT_DROP done: the clients are gone; rejoin after the shortest back-off.
  void on_dropped(uint32_t now_ms) {
    if (state_ != DROPPING) return;
    state_ = BACKOFF;
    failures_ = 0;
    next_at_ = now_ms + DUE_WIFI_RETRY_MIN_MS;
  }

  State state() const { return state_; }
  bool up() const { return state_ == UP; }
  uint8_t failures() const { return failures_; }
  // Milliseconds until the next attempt (BACKOFF), 0 if due or not waiting.
  uint32_t wait_left_ms(uint32_t now_ms) const {
    if (state_ != BACKOFF || due(now_ms)) return 0;
    return next_at_ - now_ms;
  }
  // Why the last attempt failed or the link went ("" if none): static text.
  const char* problem() const { return problem_; }
  // The back-off after the n-th consecutive failure (n >= 1).
  static uint32_t backoff_ms(uint8_t n) {
    uint32_t d = DUE_WIFI_RETRY_MIN_MS;
    for (uint8_t i = 1; i < n && d < DUE_WIFI_RETRY_MAX_MS; ++i) d *= 2;
    return d < DUE_WIFI_RETRY_MAX_MS ? d : DUE_WIFI_RETRY_MAX_MS;
  }

 private:
  // Wrap-safe: has now_ms reached next_at_?
  bool due(uint32_t now_ms) const { return static_cast<int32_t>(now_ms - next_at_) >= 0; }
  static uint32_t elapsed(uint32_t now_ms, uint32_t from) { return now_ms - from; }
  // A failed attempt: wait longer each time, up to the maximum.
  void fail(const char* why, uint32_t now_ms) {
    if (failures_ < 255) ++failures_;
    problem_ = why;
    state_ = BACKOFF;
    next_at_ = now_ms + backoff_ms(failures_);
  }

  State state_;
  uint8_t failures_;
  uint32_t since_;
  uint32_t next_at_;
  const char* problem_;
};

#endif
