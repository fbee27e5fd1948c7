// Incremental decoder of Protocol 2.0 status packets, fed byte by byte as the
// UART delivers them. It hunts for the header in noise, removes stuffing,
// bounds the length, checks the CRC, and resynchronises after any fault
// without reading or writing outside its fixed buffer.
#ifndef DXL_STATUS_H
#define DXL_STATUS_H

#include <stddef.h>
#include <stdint.h>

#include "dxl_protocol.h"

namespace dxl {

struct StatusPacket {
  uint8_t id;
  uint8_t error;  // raw error byte: result in bits 0..6, alert in bit 7
  const uint8_t* params;
  uint16_t param_len;
  // Result code of the error byte (ResultCode).
  uint8_t result() const { return (uint8_t)(error & ERROR_RESULT_MASK); }
  // Alert flag: the actuator has latched a hardware error.
  bool alert() const { return (error & ERROR_ALERT_BIT) != 0; }
};

class StatusDecoder {
 public:
  enum Event { NONE, PACKET, CRC_MISMATCH, MALFORMED };
  // Why the last packet was thrown away.
  enum Fault {
    FAULT_NONE,
    FAULT_BAD_ID,           // ID byte above 252 (a status never comes from broadcast)
    FAULT_LENGTH_SHORT,     // LEN < 4: no room for instruction, error and CRC
    FAULT_LENGTH_LONG,      // LEN beyond the decoder's capacity
    FAULT_NOT_STATUS,       // instruction byte is not 0x55
    FAULT_BAD_STUFFING,     // FF FF FD inside the packet not followed by the stuffing FD
    FAULT_TRUNCATED,        // a new header began inside the packet
    FAULT_PARAMS_OVERFLOW,  // more parameters than the buffer holds
    FAULT_CRC               // CRC mismatch
  };

  // Largest LEN field accepted: instruction, error, CRC and MAX_REPLY_DATA
  // parameters with the worst-case stuffing.
  static const uint16_t MAX_LEN_FIELD = 4 + MAX_REPLY_DATA + (MAX_REPLY_DATA + 1) / 3;

  StatusDecoder();
  // Take one received byte; PACKET: packet() is valid until the next feed().
  Event feed(uint8_t byte);
  // Fast path for the expected case: buf[0..n) starts with one whole,
  // intact status packet (stuffed or not) and nothing partial is pending.
  // Takes it at once (as feed() would byte by byte, ending in PACKET) and
  // returns its length; 0 if anything differs (noise, a partial packet, bad
  // stuffing, a bad field or CRC), and then nothing was taken: feed() the
  // bytes instead.
  size_t take_whole(const uint8_t* buf, size_t n);
  // The last complete packet.
  const StatusPacket& packet() const { return packet_; }
  // Forget any partial packet (after a time-out, so late bytes start afresh).
  void reset();
  // True while a header has been seen and its packet is not complete.
  bool in_packet() const { return state_ >= S_ID; }
  // True while hunting with nothing of a header matched: a packet starting
  // at the next byte is found by feed() at its fourth byte, as by take_whole().
  bool idle() const { return state_ == S_HUNT0; }

  Fault last_fault() const { return last_fault_; }
  // ID byte of the last packet thrown away (untrusted: it may be noise).
  uint8_t last_fault_id() const { return fault_id_; }

  // Counters since construction or reset_counters().
  uint32_t garbage_bytes() const { return garbage_; }
  uint32_t crc_mismatches() const { return crc_mismatches_; }
  uint32_t malformed() const { return malformed_; }
  uint32_t packets() const { return packets_; }
  void reset_counters();

 private:
  enum State { S_HUNT0, S_HUNT1, S_HUNT2, S_HUNT3, S_ID, S_LEN_L, S_LEN_H, S_INST, S_BODY,
               S_CRC_L, S_CRC_H };
  bool hunt(uint8_t b);
  void start_packet();
  void track(uint8_t b);
  Event fail(Event ev, Fault why, const uint8_t* tail, size_t n);
  Event body(uint8_t b);
  bool take_stuffed(const uint8_t* region, uint16_t n);

  State state_;
  uint8_t head_[8];      // FF FF FD 00 ID LEN_L LEN_H INST as received
  uint8_t last4_[4];     // the last four raw bytes of the packet, for resynchronising
  uint16_t len_field_;
  uint16_t body_left_;   // stuffed bytes of error + parameters still to come
  uint16_t param_len_;
  bool error_seen_;
  bool stuff_pending_;   // FF FF FD just arrived: the next byte must be the stuffing FD
  uint8_t prev1_, prev2_;
  uint16_t crc_;
  uint16_t crc_rx_;
  uint8_t error_;
  uint8_t params_[MAX_REPLY_DATA];
  StatusPacket packet_;
  Fault last_fault_;
  uint8_t fault_id_;
  uint32_t garbage_, crc_mismatches_, malformed_, packets_;
};

// The status packet a reply slot waits for: from one ID, with a known number
// of parameters. Its 8 header bytes are then known in advance, and so is
// their CRC, which whole_expected_status() starts from.
struct ExpectedStatus {
  uint32_t head_hi;   // header bytes 4..7 (ID, LEN_L, LEN_H, 0x55), little-endian
  uint16_t head_crc;  // CRC of the 8 header bytes
  uint16_t params;    // parameters, unstuffed; 0xFFFF: nothing set yet
};

// Set *e for a reply from id with `params` parameters (at most MAX_REPLY_DATA).
// Cold: the periodic read expects the same packets every cycle, so this runs
// when they change, and inlined it would cost every cycle its stack frame.
__attribute__((cold)) void set_expected_status(ExpectedStatus* e, uint8_t id, uint16_t params);

// buf[0..n) starts with that very packet, whole, without stuffing and intact:
// its length; 0 otherwise (nothing is implied: the decoder takes it then).
// Its error byte is buf[8], its parameters buf + 9.
size_t whole_expected_status(const uint8_t* buf, size_t n, const ExpectedStatus& e);

// The same packet as the servo sends it when its parameters spell FF FF FD
// (stuffed: a longer length field, an FD after each pattern), whole, well
// stuffed and intact: its length, and its error byte then parameters
// unstuffed into out[0..1 + e.params); 0 otherwise (the decoder takes it
// and names any fault). One pass: CRC and unstuffing read each byte once.
// Out of line: feedback spells the pattern in a few cycles a second.
__attribute__((noinline)) size_t whole_expected_stuffed(const uint8_t* buf, size_t n, const ExpectedStatus& e,
                                                        uint8_t* out);

// Human-readable name of a decoder fault.
const char* fault_name(StatusDecoder::Fault f);

}  // namespace dxl

#endif
