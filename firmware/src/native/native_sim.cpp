// The simulated wire of perseus-native --sim-bus: clock, bus, lock-step link.
#include "native_sim.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

uint64_t sim_byte_end_ns(uint64_t start_ns, uint32_t baud, size_t k) {
  if (baud == 0) return start_ns;
  // rounded up: a byte is never readable before its stop bit has ended
  uint64_t bits_ns = static_cast<uint64_t>(k + 1) * 10u * 1000000000ull;
  return start_ns + (bits_ns + baud - 1) / baud;
}

SimBus::SimBus(SimClock& clock)
    : clock_(clock), responder_(0), baud_(0), turnaround_ns_(0), hold_ns_(0), line_free_ns_(0), head_(0),
      count_(0), shown_(0), garbled_(0), overflowed_(0), failed_(false) {}

bool SimBus::set_baud(uint32_t baud) {
  if (baud == 0) return false;
  baud_ = baud;
  return true;
}

size_t SimBus::write(const uint8_t* data, size_t len) {
  if (failed_ || !responder_ || baud_ == 0) return 0;
  if (len > NATIVE_SIM_MAX_PACKET) len = NATIVE_SIM_MAX_PACKET;  // the rest is taken on the next call
  // the CPU work before this write has taken its time
  clock_.advance_to(hold_ns_);
  uint64_t start = clock_.now_ns() + turnaround_ns_;
  if (start < line_free_ns_) start = line_free_ns_;
  line_free_ns_ = sim_byte_end_ns(start, baud_, len - 1);
  if (!responder_->transmit(start, baud_, data, len, this)) {
    failed_ = true;
    return 0;
  }
  return len;
}

void SimBus::deliver(uint64_t start_ns, uint32_t baud, const uint8_t* data, size_t len) {
  if (baud != baud_) {
    garbled_ += static_cast<uint32_t>(len);
    return;
  }
  for (size_t k = 0; k < len; ++k) {
    if (count_ == NATIVE_SIM_RX_BYTES) {
      ++overflowed_;
      continue;
    }
    RxByte& b = rx_[(head_ + count_) % NATIVE_SIM_RX_BYTES];
    b.at_ns = sim_byte_end_ns(start_ns, baud, k);
    b.value = data[k];
    ++count_;
  }
}

const uint8_t* SimBus::peek(size_t* n) {
  const uint64_t now = clock_.now_ns();
  while (shown_ < sizeof shown_bytes_ && count_ > 0 && rx_[head_].at_ns <= now) {
    shown_bytes_[shown_++] = rx_[head_].value;
    head_ = (head_ + 1) % NATIVE_SIM_RX_BYTES;
    --count_;
  }
  *n = shown_;
  return shown_bytes_;
}

void SimBus::consume(size_t n) {
  if (n > shown_) n = shown_;
  memmove(shown_bytes_, shown_bytes_ + n, shown_ - n);
  shown_ -= n;
}

void SimBus::discard_input() {
  shown_ = 0;
  const uint64_t now = clock_.now_ns();
  while (count_ > 0 && rx_[head_].at_ns <= now) {
    head_ = (head_ + 1) % NATIVE_SIM_RX_BYTES;
    --count_;
  }
}

// --- the lock-step link ----------------------------------------------------------

bool SimLink::fail(const char* why) {
  snprintf(error_, sizeof error_, "sim link: %s", why);
  return false;
}

bool SimLink::send_all(const char* p, size_t n) {
  while (n > 0) {
    ssize_t k = ::write(fd_, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return fail("the emulator closed the link (write)");
    p += k;
    n -= static_cast<size_t>(k);
  }
  return true;
}

// One line (without its newline) into out; waits at most NATIVE_SIM_LINK_TIMEOUT_MS.
bool SimLink::read_line(char* out, size_t cap) {
  for (;;) {
    char* nl = static_cast<char*>(memchr(buf_, '\n', len_));
    if (nl) {
      size_t n = static_cast<size_t>(nl - buf_);
      if (n + 1 > cap) return fail("answer line too long");
      memcpy(out, buf_, n);
      out[n] = 0;
      memmove(buf_, nl + 1, len_ - n - 1);
      len_ -= n + 1;
      return true;
    }
    if (len_ == sizeof buf_) return fail("answer line too long");
    struct pollfd p;
    p.fd = fd_;
    p.events = POLLIN;
    int r = poll(&p, 1, NATIVE_SIM_LINK_TIMEOUT_MS);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return fail("the emulator did not answer in time");
    ssize_t k = ::read(fd_, buf_ + len_, sizeof buf_ - len_);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return fail("the emulator closed the link (read)");
    len_ += static_cast<size_t>(k);
  }
}

namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool SimLink::transmit(uint64_t start_ns, uint32_t baud, const uint8_t* data, size_t len, SimBus* bus) {
  static const char kHex[] = "0123456789abcdef";
  char line[48 + 2 * NATIVE_SIM_MAX_PACKET];
  int n = snprintf(line, sizeof line, "T %llu %u ", static_cast<unsigned long long>(start_ns), baud);
  if (n < 0 || len > NATIVE_SIM_MAX_PACKET) return fail("transmission too long");
  size_t at = static_cast<size_t>(n);
  for (size_t i = 0; i < len; ++i) {
    line[at++] = kHex[data[i] >> 4];
    line[at++] = kHex[data[i] & 15];
  }
  line[at++] = '\n';
  if (!send_all(line, at)) return false;
  if (!read_line(line, sizeof line)) return false;
  unsigned count = 0;
  if (sscanf(line, "R %u", &count) != 1 || count > 64) return fail("expected 'R <n>'");
  for (unsigned i = 0; i < count; ++i) {
    if (!read_line(line, sizeof line)) return false;
    unsigned long long at_ns = 0;
    unsigned pbaud = 0;
    int off = 0;
    if (sscanf(line, "P %llu %u %n", &at_ns, &pbaud, &off) != 2 || off <= 0) return fail("expected 'P <ns> <baud> <hex>'");
    uint8_t pkt[NATIVE_SIM_MAX_PACKET];
    size_t k = 0;
    for (const char* h = line + off; h[0] && h[1]; h += 2) {
      int hi = hex_digit(h[0]), lo = hex_digit(h[1]);
      if (hi < 0 || lo < 0 || k == sizeof pkt) return fail("bad packet bytes");
      pkt[k++] = static_cast<uint8_t>(hi << 4 | lo);
    }
    bus->deliver(at_ns, pbaud, pkt, k);
  }
  return true;
}
