#include "link_guard.h"

#include <string.h>

namespace hostlink {

AuthGuard::AuthGuard() : window_start_ms_(0), window_fails_(0), total_(0) {
  memset(entries_, 0, sizeof entries_);
}

// A known peer address is the source; without one each session is its own.
bool AuthGuard::same(const Source& a, const Source& b) {
  if (a.peer != 0 || b.peer != 0) return a.peer == b.peer;
  return a.session == b.session;
}

int AuthGuard::find(Source src) const {
  for (int i = 0; i < LINK_AUTH_SOURCES; ++i) {
    if (entries_[i].used && same(entries_[i].src, src)) return i;
  }
  return -1;
}

bool AuthGuard::global_lock(uint32_t now) const {
  return window_fails_ >= LINK_AUTH_GLOBAL_FAILS && now - window_start_ms_ < LINK_AUTH_GLOBAL_WINDOW_MS;
}

uint32_t AuthGuard::wait_left(Source src, uint32_t now) const {
  uint32_t left = 0;
  int i = find(src);
  if (i < 0) return 0;  // a source with no failure remembered is always heard: no stranger can lock it out
  uint32_t since = now - entries_[i].last_ms;  // an interval: wrap-safe
  if (since < entries_[i].wait_ms) left = entries_[i].wait_ms - since;
  if (global_lock(now)) {
    uint32_t g = LINK_AUTH_GLOBAL_WINDOW_MS - (now - window_start_ms_);
    if (g > left) left = g;
  }
  return left;
}

uint16_t AuthGuard::failures(Source src) const {
  int i = find(src);
  return i >= 0 ? entries_[i].fails : 0;
}

uint32_t AuthGuard::failed(Source src, uint32_t now) {
  ++total_;
  if (window_fails_ == 0 || now - window_start_ms_ >= LINK_AUTH_GLOBAL_WINDOW_MS) {
    window_start_ms_ = now;
    window_fails_ = 0;
  }
  if (window_fails_ < 0xFFFF) ++window_fails_;
  int i = find(src);
  if (i < 0) {
    // A free entry, else the one whose last failure is oldest.
    i = 0;
    for (int k = 0; k < LINK_AUTH_SOURCES; ++k) {
      if (!entries_[k].used) {
        i = k;
        break;
      }
      if (now - entries_[k].last_ms > now - entries_[i].last_ms) i = k;
    }
    entries_[i].used = true;
    entries_[i].src = src;
    entries_[i].fails = 0;
  }
  Entry& e = entries_[i];
  if (e.fails < 0xFFFF) ++e.fails;
  uint32_t wait = LINK_BACKOFF_BASE_MS;
  for (uint32_t k = 1; k < e.fails && wait < LINK_BACKOFF_MAX_MS; ++k) wait *= 2;
  if (wait > LINK_BACKOFF_MAX_MS) wait = LINK_BACKOFF_MAX_MS;
  e.last_ms = now;
  e.wait_ms = wait;
  return wait;
}

uint32_t AuthGuard::remembered() const {
  uint32_t n = 0;
  for (int i = 0; i < LINK_AUTH_SOURCES; ++i) {
    if (entries_[i].used) n += entries_[i].fails;
  }
  return n;
}

void AuthGuard::succeeded(Source src) {
  int i = find(src);
  if (i >= 0) entries_[i].used = false;
}

void AuthGuard::age(uint32_t now) {
  for (int i = 0; i < LINK_AUTH_SOURCES; ++i) {
    if (entries_[i].used && now - entries_[i].last_ms >= LINK_BACKOFF_FORGET_MS) entries_[i].used = false;
  }
  if (window_fails_ > 0 && now - window_start_ms_ >= LINK_AUTH_GLOBAL_WINDOW_MS) window_fails_ = 0;
}

}  // namespace hostlink
