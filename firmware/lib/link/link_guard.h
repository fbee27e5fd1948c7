// The authentication back-off: per source (the peer's address, or the
// session when the board cannot tell), with a global cap on failures that
// holds back only sources that have failed themselves. A source with no
// failure remembered is always heard, so no pattern of failures elsewhere
// (many addresses in turn, more than the table holds) keeps a right answer
// out. The table forgets the source whose last failure is oldest first. All times are elapsed intervals on
// the 32-bit millisecond clock, and age() forgets old entries long before
// an interval could wrap (it runs on every hub service).
#ifndef LINK_GUARD_H
#define LINK_GUARD_H

#include <stdint.h>

#include "link_config.h"

namespace hostlink {

class AuthGuard {
 public:
  AuthGuard();

  // Who is asking: the peer's address (0 if unknown) and the session id.
  struct Source {
    uint32_t peer;
    uint8_t session;
  };

  // Milliseconds this source must still wait before an answer is checked (0:
  // go ahead). Its own back-off, and the global cap if it has failed too.
  uint32_t wait_left(Source src, uint32_t now) const;
  // True when the wait comes from the global cap rather than this source's own failures.
  bool global_lock(uint32_t now) const;
  // Failures of this source still remembered (for the messages).
  uint16_t failures(Source src) const;
  // A wrong answer: returns how long this source is now refused.
  uint32_t failed(Source src, uint32_t now);
  // A right answer: this source starts afresh.
  void succeeded(Source src);
  // Forget what is older than LINK_BACKOFF_FORGET_MS; call often (every service).
  void age(uint32_t now);
  // Failed answers since start-up, every source together.
  uint32_t total_failures() const { return total_; }
  // Failures still remembered, every source together.
  uint32_t remembered() const;

 private:
  struct Entry {
    bool used;
    Source src;
    uint16_t fails;
    uint32_t last_ms;  // time of the last failure
    uint32_t wait_ms;  // refused for this long after it
  };
  static bool same(const Source& a, const Source& b);
  int find(Source src) const;

  Entry entries_[LINK_AUTH_SOURCES];
  uint32_t window_start_ms_;  // global cap: the window's first failure
  uint16_t window_fails_;
  uint32_t total_;
};

}  // namespace hostlink

#endif
