// Helpers for the dxl tests: an independent bit-by-bit CRC, hand-built
// packets, and a scripted fake Port with a fake clock.
#ifndef DXL_TEST_UTIL_H
#define DXL_TEST_UTIL_H

#include <stdint.h>

#include <deque>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dxl_master.h"
#include "dxl_port.h"

namespace dxltest {

typedef std::vector<uint8_t> Bytes;

// Reference CRC-16/BUYPASS, one bit at a time (shares nothing with dxl_crc.cpp).
inline uint16_t ref_crc(const Bytes& d, size_t n) {
  uint16_t c = 0;
  for (size_t i = 0; i < n; ++i) {
    c ^= (uint16_t)(d[i] << 8);
    for (int k = 0; k < 8; ++k) c = (c & 0x8000) ? (uint16_t)((c << 1) ^ 0x8005) : (uint16_t)(c << 1);
  }
  return c;
}

// "FF FF FD 00" -> bytes
inline Bytes hex(const std::string& s) {
  Bytes out;
  unsigned v = 0;
  int digits = 0;
  for (size_t i = 0; i <= s.size(); ++i) {
    char c = i < s.size() ? s[i] : ' ';
    int d = -1;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
    if (d >= 0) {
      v = v * 16 + (unsigned)d;
      ++digits;
    } else if (digits) {
      out.push_back((uint8_t)v);
      v = 0;
      digits = 0;
    }
  }
  return out;
}

// Hand-built packet: stuffing applied naively on the unstuffed body, then LEN and CRC.
inline Bytes build(uint8_t id, uint8_t inst, const Bytes& body) {
  Bytes p = {0xFF, 0xFF, 0xFD, 0x00, id, 0, 0, inst};
  Bytes stuffed;
  for (size_t i = 0; i < body.size(); ++i) {
    stuffed.push_back(body[i]);
    if (i >= 2 && body[i] == 0xFD && body[i - 1] == 0xFF && body[i - 2] == 0xFF) stuffed.push_back(0xFD);
  }
  p.insert(p.end(), stuffed.begin(), stuffed.end());
  size_t len = stuffed.size() + 3;
  p[5] = (uint8_t)(len & 0xFF);
  p[6] = (uint8_t)(len >> 8);
  uint16_t c = ref_crc(p, p.size());
  p.push_back((uint8_t)(c & 0xFF));
  p.push_back((uint8_t)(c >> 8));
  return p;
}

inline Bytes status(uint8_t id, uint8_t err, const Bytes& params) {
  Bytes body = {err};
  body.insert(body.end(), params.begin(), params.end());
  return build(id, 0x55, body);
}

// One actuator's part of a Fast Sync Read reply.
struct FastSection {
  uint8_t err;
  uint8_t id;
  Bytes data;
};

// The combined Fast Sync Read reply built from the e-manual's layout with the
// reference CRC: header FF FF FD 00 FE LEN 55 declaring `declared` sections
// of `len` bytes, then ERR ID DATA CRC per section, each CRC over everything
// before it. declared < 0: as many as given.
inline Bytes fast_status(const std::vector<FastSection>& secs, size_t len, int declared = -1) {
  size_t n = declared < 0 ? secs.size() : (size_t)declared;
  size_t field = 1 + n * (len + 4);
  Bytes p = {0xFF, 0xFF, 0xFD, 0x00, 0xFE, (uint8_t)(field & 0xFF), (uint8_t)(field >> 8), 0x55};
  for (size_t i = 0; i < secs.size(); ++i) {
    p.push_back(secs[i].err);
    p.push_back(secs[i].id);
    p.insert(p.end(), secs[i].data.begin(), secs[i].data.end());
    uint16_t c = ref_crc(p, p.size());
    p.push_back((uint8_t)(c & 0xFF));
    p.push_back((uint8_t)(c >> 8));
  }
  return p;
}

inline Bytes le32(int32_t v) {
  uint32_t u = (uint32_t)v;
  return Bytes{(uint8_t)u, (uint8_t)(u >> 8), (uint8_t)(u >> 16), (uint8_t)(u >> 24)};
}

// Scripted port: bytes become readable at a scheduled time of the fake clock.
class FakePort : public dxl::Port {
 public:
  explicit FakePort(uint32_t baud = 1000000) : now(0), baud_(baud), tx_room(SIZE_MAX),
      discards(0), in_place(false) {
    shown.reserve(512);  // data() is never null, even before the first byte
  }
  size_t write(const uint8_t* data, size_t len) override {
    size_t k = len < tx_room ? len : tx_room;
    if (tx_room != SIZE_MAX) tx_room -= k;
    sent.insert(sent.end(), data, data + k);
    return k;
  }
  size_t read(uint8_t* data, size_t cap) override {
    size_t n = 0;
    while (n < cap && !rx.empty() && (int32_t)(now - rx.front().first) >= 0) {
      data[n++] = rx.front().second;
      rx.pop_front();
    }
    return n;
  }
  // With in_place set, the bytes that have arrived are shown where they lie
  // (a buffer of the port's, as the Due's DueBus does) until consume().
  const uint8_t* peek(size_t* n) override {
    *n = 0;
    if (!in_place) return nullptr;
    while (!rx.empty() && (int32_t)(now - rx.front().first) >= 0) {
      shown.push_back(rx.front().second);
      rx.pop_front();
    }
    *n = shown.size();
    ++peeks;
    return shown.data();
  }
  void consume(size_t n) override {
    if (n > shown.size()) n = shown.size();
    shown.erase(shown.begin(), shown.begin() + (long)n);
  }
  uint32_t micros() override { return now; }
  bool set_baud(uint32_t b) override {
    baud_ = b;
    return true;
  }
  uint32_t baud() const override { return baud_; }
  void discard_input() override {
    ++discards;
    shown.clear();
    while (!rx.empty() && (int32_t)(now - rx.front().first) >= 0) rx.pop_front();
  }
  // Make bytes readable from time t on.
  void arrive(uint32_t t, const Bytes& b) {
    for (size_t i = 0; i < b.size(); ++i) rx.push_back(std::make_pair(t, b[i]));
  }
  uint32_t now;
  uint32_t baud_;
  size_t tx_room;  // bytes the transmit queue still takes (SIZE_MAX: unlimited)
  int discards;
  bool in_place;  // peek() shows the received bytes (else: read() only)
  int peeks = 0;
  Bytes shown;    // arrived and shown by peek(), not consumed yet
  Bytes sent;
  std::deque<std::pair<uint32_t, uint8_t> > rx;
};

// A master on a 1 Mbps fake port, no return delay or margin, for exact deadlines.
class MasterFixture : public ::testing::Test {
 protected:
  MasterFixture() : port(1000000), m(port) {
    m.set_return_delay_us(0);
    m.set_timeout_margin_us(0);
  }
  // Advance the fake clock to t and poll once.
  bool poll_at(uint32_t t) {
    port.now = t;
    return m.poll();
  }
  FakePort port;
  dxl::Master m;
};

const uint8_t IDS4[4] = {1, 2, 3, 4};

}  // namespace dxltest

#endif
