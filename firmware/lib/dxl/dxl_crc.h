// CRC-16 of Protocol 2.0: polynomial 0x8005, initial value 0, MSB first,
// not reflected, no final XOR.
#ifndef DXL_CRC_H
#define DXL_CRC_H

#include <stddef.h>
#include <stdint.h>

#include "le_bytes.h"

namespace dxl {

// Continue a CRC over len more bytes (start with crc = 0).
uint16_t crc16(uint16_t crc, const uint8_t* data, size_t len);

// Continue a CRC over one byte (the decoder runs it as bytes arrive).
uint16_t crc16_byte(uint16_t crc, uint8_t byte);

// The table crc16() looks bytes up in (in RAM: see dxl_crc.cpp).
extern uint16_t crc_table[256];

// One byte into a CRC whose bits above 16 are junk (they never reach the index or the result).
inline uint32_t crc_step(uint32_t c, uint32_t b) { return (c << 8) ^ crc_table[((c >> 8) ^ b) & 0xFF]; }

// Continue a CRC over n zero bytes: what a difference between two CRCs
// becomes across n bytes both saw alike (CRC-16 is linear).
inline uint16_t crc16_zeros(uint16_t crc, size_t n) {
  uint32_t c = crc;
  for (size_t i = 0; i < n; ++i) c = crc_step(c, 0);
  return (uint16_t)c;
}

// crc16() inline, a word at a time, the last one to three bytes straight
// through (one jump, not a loop's three): for the control cycle's few short
// runs, where a call and its loop cost as much as the bytes.
__attribute__((always_inline)) inline uint16_t crc16_inline(uint16_t crc, const uint8_t* data, size_t len) {
  uint32_t c = crc;
  size_t i = 0;
  for (; i + 4 <= len; i += 4) {
    const uint32_t w = le_get_u32(data + i);
    c = crc_step(c, w & 0xFF);
    c = crc_step(c, (w >> 8) & 0xFF);
    c = crc_step(c, (w >> 16) & 0xFF);
    c = crc_step(c, w >> 24);
  }
  switch (len - i) {
    case 3: c = crc_step(c, data[i++]);  // fall through
    case 2: c = crc_step(c, data[i++]);  // fall through
    case 1: c = crc_step(c, data[i]); break;
    default: break;
  }
  return (uint16_t)c;
}

// FF FF FD ending at one of p[i..i+4): byte k of m is zero where p[i+k] is FD
// and the two before it FF (the zero-byte test is exact as to whether one is).
inline bool ends_ff_ff_fd(const uint8_t* p, size_t i) {
  const uint32_t m = (le_get_u32(p + i) ^ 0xFDFDFDFDu) | ~(le_get_u32(p + i - 1) & le_get_u32(p + i - 2));
  return ((m - 0x01010101u) & ~m & 0x80808080u) != 0;
}

// crc16() over the body of a status packet (error and parameters), which has
// no FF FF FD in it unless it is stuffed (or broken): false if it has, and
// *crc is then not to be used. One pass: the CRC loop reads every byte anyway.
// The two bytes before body are read too: the packet's length-high and
// instruction (0x55) bytes, never part of the pattern. A word at a time, the
// pattern test on every four places without a branch: FD bytes are common in
// feedback (-3 is FD FF FF FF), the pattern is not. Inline: the control
// cycle runs it on each of four replies.
__attribute__((always_inline)) inline bool crc16_body(uint16_t* crc, const uint8_t* body, size_t len) {
  uint32_t c = *crc;
  size_t i = 0;
  for (; i + 4 <= len; i += 4) {
    if (ends_ff_ff_fd(body, i)) return false;
    const uint32_t w = le_get_u32(body + i);
    c = crc_step(c, w & 0xFF);
    c = crc_step(c, (w >> 8) & 0xFF);
    c = crc_step(c, (w >> 16) & 0xFF);
    c = crc_step(c, w >> 24);
  }
  if (i < len) {
    if (len >= 4) {
      if (ends_ff_ff_fd(body, len - 4)) return false;  // the last places, in a window overlapping the one before
    } else {
      for (const uint8_t* p = body; p < body + len; ++p)
        if (p[0] == 0xFD && p[-1] == 0xFF && p[-2] == 0xFF) return false;
    }
    // the last one to three bytes straight through: one jump, not a loop's three
    switch (len - i) {
      case 3: c = crc_step(c, body[i++]);  // fall through
      case 2: c = crc_step(c, body[i++]);  // fall through
      default: c = crc_step(c, body[i]);
    }
  }
  *crc = (uint16_t)c;
  return true;
}

}  // namespace dxl

#endif
