#include "dxl_status.h"

#include <string.h>

#include "copy_small.h"
#include "dxl_crc.h"
#include "le_bytes.h"

namespace dxl {

static const uint8_t HEADER[4] = {0xFF, 0xFF, 0xFD, 0x00};

StatusDecoder::StatusDecoder()
    : state_(S_HUNT0), len_field_(0), body_left_(0), param_len_(0), error_seen_(false),
      stuff_pending_(false), prev1_(0), prev2_(0), crc_(0), crc_rx_(0), error_(0),
      last_fault_(FAULT_NONE), fault_id_(0), garbage_(0), crc_mismatches_(0), malformed_(0),
      packets_(0) {
  packet_.id = 0;
  packet_.error = 0;
  packet_.params = params_;
  packet_.param_len = 0;
  for (int i = 0; i < 4; ++i) last4_[i] = 0;
  for (int i = 0; i < 8; ++i) head_[i] = 0;
}

// Back to hunting for a header; counters are kept.
void StatusDecoder::reset() {
  state_ = S_HUNT0;
  stuff_pending_ = false;
}

// Zero the statistics.
void StatusDecoder::reset_counters() {
  garbage_ = crc_mismatches_ = malformed_ = packets_ = 0;
}

// Header matcher: S_HUNTn means n bytes of FF FF FD 00 are matched. Overlaps
// (FF FF FF FD, FF FF FD FF FF FD 00) keep the longest possible prefix.
bool StatusDecoder::hunt(uint8_t b) {
  switch (state_) {
    case S_HUNT0:
      if (b == 0xFF) state_ = S_HUNT1;
      else ++garbage_;
      return false;
    case S_HUNT1:
      if (b == 0xFF) {
        state_ = S_HUNT2;
      } else {
        garbage_ += 2;
        state_ = S_HUNT0;
      }
      return false;
    case S_HUNT2:
      if (b == 0xFD) {
        state_ = S_HUNT3;
      } else if (b == 0xFF) {
        ++garbage_;  // FF FF FF: the first FF is noise, still two matched
      } else {
        garbage_ += 3;
        state_ = S_HUNT0;
      }
      return false;
    case S_HUNT3:
      if (b == 0x00) return true;
      // FF FF FD FD is stuffed data of someone else's packet, not a header
      if (b == 0xFF) {
        garbage_ += 3;
        state_ = S_HUNT1;
      } else {
        garbage_ += 4;
        state_ = S_HUNT0;
      }
      return false;
    default:
      return false;
  }
}

// A full header was matched: the CRC starts over it.
void StatusDecoder::start_packet() {
  for (int i = 0; i < 4; ++i) head_[i] = HEADER[i];
  crc_ = crc16(0, HEADER, 4);
  stuff_pending_ = false;
  state_ = S_ID;
}

// Every raw byte of the packet goes into the CRC and the resync window.
void StatusDecoder::track(uint8_t b) {
  crc_ = crc16_byte(crc_, b);
  last4_[0] = last4_[1];
  last4_[1] = last4_[2];
  last4_[2] = last4_[3];
  last4_[3] = b;
}

// Throw the packet away and look for a header in its last bytes, so a
// packet that starts inside a broken one is not lost.
StatusDecoder::Event StatusDecoder::fail(Event ev, Fault why, const uint8_t* tail, size_t n) {
  if (ev == CRC_MISMATCH) ++crc_mismatches_;
  else ++malformed_;
  last_fault_ = why;
  fault_id_ = head_[4];
  stuff_pending_ = false;
  state_ = S_HUNT0;
  uint8_t copy[8];
  if (n > sizeof copy) n = sizeof copy;
  for (size_t i = 0; i < n; ++i) copy[i] = tail[i];  // tail may point into our own buffers
  for (size_t i = 0; i < n; ++i) {
    if (state_ <= S_HUNT3) {
      if (hunt(copy[i])) start_packet();
    } else {
      ++garbage_;  // cannot happen: no full header fits before the tail's end
    }
  }
  return ev;
}

// Error byte and parameters, with stuffing removed and the in-packet header check.
StatusDecoder::Event StatusDecoder::body(uint8_t b) {
  if (stuff_pending_) {
    if (b != 0xFD) {
      // FF FF FD followed by anything else is a header: this packet was cut short
      const uint8_t tail[4] = {0xFF, 0xFF, 0xFD, b};
      return fail(MALFORMED, b == 0x00 ? FAULT_TRUNCATED : FAULT_BAD_STUFFING, tail, 4);
    }
    track(b);
    stuff_pending_ = false;
    prev1_ = prev2_ = 0;  // the stuffing byte starts no new pattern
    if (--body_left_ == 0) state_ = S_CRC_L;
    return NONE;
  }
  track(b);
  if (!error_seen_) {
    error_ = b;
    error_seen_ = true;
  } else {
    if (param_len_ >= MAX_REPLY_DATA) return fail(MALFORMED, FAULT_PARAMS_OVERFLOW, last4_, 4);
    params_[param_len_++] = b;
  }
  if (b == 0xFD && prev1_ == 0xFF && prev2_ == 0xFF) stuff_pending_ = true;
  prev2_ = prev1_;
  prev1_ = b;
  if (--body_left_ == 0) state_ = S_CRC_L;
  return NONE;
}

// One byte through the state machine.
StatusDecoder::Event StatusDecoder::feed(uint8_t b) {
  switch (state_) {
    case S_HUNT0:
    case S_HUNT1:
    case S_HUNT2:
    case S_HUNT3:
      if (hunt(b)) start_packet();
      return NONE;
    case S_ID:
      head_[4] = b;
      track(b);
      if (!is_unicast_id(b)) return fail(MALFORMED, FAULT_BAD_ID, head_ + 1, 4);
      state_ = S_LEN_L;
      return NONE;
    case S_LEN_L:
      head_[5] = b;
      track(b);
      state_ = S_LEN_H;
      return NONE;
    case S_LEN_H:
      head_[6] = b;
      track(b);
      len_field_ = (uint16_t)(head_[5] | (b << 8));
      if (len_field_ < 4) return fail(MALFORMED, FAULT_LENGTH_SHORT, head_ + 1, 6);
      if (len_field_ > MAX_LEN_FIELD) return fail(MALFORMED, FAULT_LENGTH_LONG, head_ + 1, 6);
      state_ = S_INST;
      return NONE;
    case S_INST:
      head_[7] = b;
      track(b);
      if (b != STATUS) return fail(MALFORMED, FAULT_NOT_STATUS, head_ + 1, 7);
      body_left_ = (uint16_t)(len_field_ - 3);  // error + stuffed parameters
      param_len_ = 0;
      error_seen_ = false;
      stuff_pending_ = false;
      prev1_ = prev2_ = 0;
      state_ = S_BODY;
      return NONE;
    case S_BODY:
      return body(b);
    case S_CRC_L:
      if (stuff_pending_) {
        // the region ended on FF FF FD without its stuffing byte
        const uint8_t tail[4] = {0xFF, 0xFF, 0xFD, b};
        return fail(MALFORMED, b == 0x00 ? FAULT_TRUNCATED : FAULT_BAD_STUFFING, tail, 4);
      }
      crc_rx_ = b;
      last4_[0] = last4_[1];
      last4_[1] = last4_[2];
      last4_[2] = last4_[3];
      last4_[3] = b;
      state_ = S_CRC_H;
      return NONE;
    case S_CRC_H: {
      crc_rx_ = (uint16_t)(crc_rx_ | (b << 8));
      last4_[0] = last4_[1];
      last4_[1] = last4_[2];
      last4_[2] = last4_[3];
      last4_[3] = b;
      if (crc_rx_ != crc_) return fail(CRC_MISMATCH, FAULT_CRC, last4_, 4);
      packet_.id = head_[4];
      packet_.error = error_;
      packet_.params = params_;
      packet_.param_len = param_len_;
      ++packets_;
      state_ = S_HUNT0;
      return PACKET;
    }
  }
  return NONE;
}

size_t StatusDecoder::take_whole(const uint8_t* buf, size_t n) {
  // From hunting with nothing matched, a packet at buf[0] is found at
  // buf[3] by feed() too; anything feed() would treat differently is left to it.
  if (state_ != S_HUNT0 || n < STATUS_OVERHEAD || buf[0] != 0xFF || buf[1] != 0xFF || buf[2] != 0xFD ||
      buf[3] != 0x00)
    return 0;
  const uint8_t id = buf[4];
  const uint16_t len = (uint16_t)(buf[5] | (buf[6] << 8));
  if (!is_unicast_id(id) || len < 4 || len > MAX_LEN_FIELD || buf[7] != STATUS) return 0;
  const size_t total = 7u + len;
  if (total > n) return 0;
  const uint16_t region = (uint16_t)(len - 3);  // error byte and (stuffed) parameters
  const uint8_t* body = buf + 8;
  const uint16_t rx = (uint16_t)(buf[total - 2] | (buf[total - 1] << 8));
  uint16_t crc = crc16(0, buf, 8);
  if (region - 1u <= MAX_REPLY_DATA && crc16_body(&crc, body, region)) {
    if (crc != rx) return 0;
    copy_small(params_, body + 1, region - 1u);  // the feedback of every cycle: no memcpy call
    error_ = body[0];
    param_len_ = (uint16_t)(region - 1u);
  } else {
    // FF FF FD inside: stuffing (the CRC covers the bytes as sent), or a fault feed() names
    if (crc16(crc, body, region) != rx || !take_stuffed(body, region)) return 0;
  }
  for (int i = 0; i < 4; ++i) head_[i + 4] = buf[i + 4];
  packet_.id = id;
  packet_.error = error_;
  packet_.params = params_;
  packet_.param_len = param_len_;
  ++packets_;
  return total;
}

// The error byte and parameters of a stuffed region, as body() takes them
// byte by byte: after FF FF FD the next byte is the stuffing FD, dropped, and
// starts no new pattern. False where body() would fail (bad stuffing, a
// header inside, too many parameters): feed() then names the fault.
bool StatusDecoder::take_stuffed(const uint8_t* region, uint16_t n) {
  uint8_t p1 = 0, p2 = 0;
  bool pending = false;
  uint16_t k = 0;
  for (uint16_t i = 0; i < n; ++i) {
    const uint8_t b = region[i];
    if (pending) {
      if (b != 0xFD) return false;
      pending = false;
      p1 = p2 = 0;
      continue;
    }
    if (i == 0) error_ = b;
    else if (k >= MAX_REPLY_DATA) return false;
    else params_[k++] = b;
    if (b == 0xFD && p1 == 0xFF && p2 == 0xFF) pending = true;
    p2 = p1;
    p1 = b;
  }
  if (pending) return false;  // the region ends on FF FF FD without its stuffing byte
  param_len_ = k;
  return true;
}

void set_expected_status(ExpectedStatus* e, uint8_t id, uint16_t params) {
  const uint16_t len = (uint16_t)(params + 4);  // instruction, error, parameters, CRC
  const uint8_t head[8] = {0xFF, 0xFF, 0xFD, 0x00, id, (uint8_t)(len & 0xFF), (uint8_t)(len >> 8), STATUS};
  e->head_hi = le_get_u32(head + 4);
  e->head_crc = crc16(0, head, sizeof head);
  e->params = params;
}

size_t whole_expected_status(const uint8_t* buf, size_t n, const ExpectedStatus& e) {
  const size_t total = STATUS_OVERHEAD + e.params;
  if (e.params > MAX_REPLY_DATA || n < total || le_get_u32(buf) != 0x00FDFFFFu || le_get_u32(buf + 4) != e.head_hi) return 0;
  uint16_t crc = e.head_crc;  // then error and parameters
  if (!crc16_body(&crc, buf + 8, 1u + e.params)) return 0;
  return crc == (uint16_t)(buf[total - 2] | (buf[total - 1] << 8)) ? total : 0;
}

size_t whole_expected_stuffed(const uint8_t* buf, size_t n, const ExpectedStatus& e, uint8_t* out) {
  const uint16_t want_len = (uint16_t)(e.head_hi >> 8);  // the length field without stuffing
  if (e.params > MAX_REPLY_DATA || n < 8) return 0;
  const uint16_t len = (uint16_t)(buf[5] | (buf[6] << 8));
  // Longer than unstuffed, and whole in buf: the walk below stays inside it,
  // and a length too long for the stuffing it can hold fails there (more
  // bytes than 1 + params once the stuffing is dropped).
  if (le_get_u32(buf) != 0x00FDFFFFu || buf[4] != (uint8_t)e.head_hi || buf[7] != STATUS || len <= want_len)
    return 0;
  const size_t total = 7u + len;
  if (total > n) return 0;
  uint32_t c = crc16_inline(0, buf, 8);
  const uint8_t* p = buf + 8;
  const uint8_t* const end = buf + total - 2;
  const size_t cap = 1u + e.params;
  size_t k = 0;
  uint32_t last3 = 0;  // the last three bytes kept, oldest highest
  while (p < end) {
    const uint8_t b = *p++;
    c = crc_step(c, b);
    if (last3 == 0xFFFFFDu) {  // the stuffing byte: dropped, and starts no pattern
      if (b != 0xFD) return 0;
      last3 = 0;
      continue;
    }
    if (k == cap) return 0;
    out[k++] = b;
    last3 = ((last3 << 8) | b) & 0xFFFFFFu;
  }
  // the region ends on FF FF FD without its stuffing byte, or holds other than asked
  if (last3 == 0xFFFFFDu || k != cap) return 0;
  return (uint16_t)c == (uint16_t)(end[0] | (end[1] << 8)) ? total : 0;
}

// Fault names for logs and error messages.
const char* fault_name(StatusDecoder::Fault f) {
  switch (f) {
    case StatusDecoder::FAULT_NONE: return "none";
    case StatusDecoder::FAULT_BAD_ID: return "status ID above 252";
    case StatusDecoder::FAULT_LENGTH_SHORT: return "length field below 4";
    case StatusDecoder::FAULT_LENGTH_LONG: return "length field beyond decoder capacity";
    case StatusDecoder::FAULT_NOT_STATUS: return "instruction byte is not 0x55";
    case StatusDecoder::FAULT_BAD_STUFFING: return "FF FF FD without stuffing byte";
    case StatusDecoder::FAULT_TRUNCATED: return "packet cut short by a new header";
    case StatusDecoder::FAULT_PARAMS_OVERFLOW: return "more parameters than the buffer holds";
    case StatusDecoder::FAULT_CRC: return "CRC mismatch";
  }
  return "unknown fault";
}

}  // namespace dxl

namespace dxl {
const uint16_t StatusDecoder::MAX_LEN_FIELD;
}
