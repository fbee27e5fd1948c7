// Decoder of the combined status packet that answers a Fast Sync Read
// (0x8A). The listed actuators build one packet between them:
//   FF FF FD 00 FE LEN_L LEN_H 55 | ERR ID DATA(len) CRC | ERR ID DATA CRC | ...
// with no byte stuffing; each section's CRC covers every byte from the header
// up to it (the previous CRCs included), and the last one is the packet's CRC.
//
// The decoder reports every section as it completes, so one corrupt section
// costs one actuator its reading, not the whole chain: it tracks the
// difference between its own running CRC and each received one. That
// difference is what the corruption adds. Each actuator computes its CRC
// over what it heard: if the later actuators heard the corrupt byte as we
// did, their CRCs include it and the difference is zero again after the
// corrupt section; if they heard it right, CRC-16 being linear, the
// difference only shifts (as over zero bytes) across each clean section. A
// section is intact when its difference is either. (A corrupt CRC field
// heard by us alone also fails the next section's check: both are reported;
// see docs/performance.md.)
#ifndef DXL_FAST_H
#define DXL_FAST_H

#include <stddef.h>
#include <stdint.h>

#include "dxl_protocol.h"

namespace dxl {

// Largest data block per actuator a Fast Sync Read may ask for: Present
// Current to Present Position (126..135, 10 bytes) fits.
#ifndef DXL_MAX_FAST_DATA
#define DXL_MAX_FAST_DATA 16
#endif
const uint16_t MAX_FAST_DATA = DXL_MAX_FAST_DATA;

class FastReplyDecoder {
 public:
  enum Event { NONE, SECTION, MALFORMED };

  FastReplyDecoder();
  // Expect a reply of up to `count` sections of `len` data bytes each.
  void arm(uint16_t len, uint8_t count);
  // Take one received byte. SECTION: id(), error(), data(), intact() describe it.
  Event feed(uint8_t byte);
  // Fast path for the expected case: buf[0..n) starts with a reply's header
  // and one or more whole sections (all of them, usually). Takes those at
  // once and returns how many bytes; then select(i) for i < sections()
  // describes section i as feed() would have at its SECTION event, intact
  // or not; clean() says whether every one is. feed() takes the sections
  // still to come. 0 if anything else (noise before it, no whole section
  // yet, a bad header): nothing was taken, feed() the bytes instead, which
  // attributes the fault.
  size_t take_whole(const uint8_t* buf, size_t n);
  void select(uint8_t i);
  // After take_whole(): section i as received (ERR, ID, data), without
  // selecting it; null if there is none.
  const uint8_t* whole_section(uint8_t i) const {
    return whole_ && i < whole_done_ ? whole_ + (size_t)i * (len_ + 4u) : 0;
  }
  // After take_whole(): every section taken is intact; section i (< sections()) is.
  bool clean() const { return whole_bad_ == 0; }
  bool whole_intact(uint8_t i) const { return !((whole_bad_ >> i) & 1u); }
  // Forget any partial packet.
  void reset();
  // A header has been taken and its packet is not complete.
  bool in_packet() const { return state_ >= S_ID; }
  // Bytes of a section (or the header) have arrived and it is not complete.
  bool in_section() const { return state_ >= S_ID && (state_ != S_SECTION || pos_ > 0); }
  // The header of the current reply has been seen.
  bool header_seen() const { return header_seen_; }

  uint8_t id() const { return cur_[1]; }          // as received: untrusted unless intact()
  uint8_t error() const { return cur_[0]; }
  const uint8_t* data() const { return cur_ + 2; }
  uint16_t data_len() const { return len_; }
  bool intact() const { return intact_; }
  uint8_t sections() const { return done_; }       // sections completed in this packet

  // Counters since construction.
  uint32_t garbage_bytes() const { return garbage_; }
  uint32_t bad_sections() const { return bad_sections_; }
  uint32_t malformed() const { return malformed_; }

 private:
  enum State { S_HUNT, S_ID, S_LEN_L, S_LEN_H, S_INST, S_SECTION };
  Event fail();

  State state_;
  uint8_t window_[4];     // the last four bytes while hunting
  uint16_t len_;          // data bytes per section
  uint8_t count_;         // most sections a reply may declare
  uint8_t declared_;      // sections this packet's LEN declares
  uint8_t done_;
  uint16_t len_field_;
  uint16_t pos_;          // bytes of the current section taken
  uint16_t crc_;          // running CRC of every byte since the header
  uint16_t crc_at_end_;   // running CRC before the current section's CRC field
  uint16_t expected_diff_;  // what the difference must be at this section's end if it is clean
  uint16_t head_field_;   // LEN of the last header take_whole() took (0: none), and that header's CRC
  uint16_t head_crc_;
  bool header_seen_;
  bool intact_;
  uint8_t section_[2 + MAX_FAST_DATA + 2];
  const uint8_t* whole_;  // the sections take_whole() took (valid until the caller's buffer changes)
  uint32_t whole_bad_;    // bit i: whole_'s section i is corrupt
  uint8_t whole_done_;    // sections of whole_
  const uint8_t* cur_;    // the section described: section_, or one of whole_'s
  uint32_t garbage_, bad_sections_, malformed_;
};

}  // namespace dxl

#endif
