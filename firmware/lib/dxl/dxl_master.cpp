// The Dynamixel master's transaction engine: its settings and wire timing,
// sending an instruction packet (launch, the port's transmit slots), the
// reply slots' deadlines, poll() that moves bytes between the port and the
// decoders, and the end of a transaction. Which reply belongs to which slot
// is dxl_master_replies.cpp; the start_*() instructions dxl_master_start.cpp.
// Context: whichever context owns the master: on the Due the control
// interrupt (the chain's cycle and jobs). Never blocks, allocates nothing.
#include "dxl_master.h"

#include <string.h>

#include "wrap_time.h"

namespace dxl {

// The later of two wrapping timestamps.
static uint32_t later(uint32_t a, uint32_t b) { return (int32_t)(a - b) > 0 ? a : b; }

int32_t Reply::value(const Entry& e) const {
  if (len < e.size) return 0;
  return get_value(e, data);
}

int32_t Reply::value_in_block(const Entry& e, uint16_t block_addr) const {
  if (e.address < block_addr) return 0;
  uint32_t off = (uint32_t)(e.address - block_addr);
  if (off + e.size > len || off + e.size > MAX_REPLY_DATA) return 0;
  return get_value(e, data + off);
}

Master::Master(Port& port)
    : port_(port), fast_(false), tx_src_(tx_), tx_len_(0), tx_done_(0), n_(0), cur_(0), busy_(false), tx_complete_(false),
      any_id_(false), any_early_(false), slot_fault_(REPLY_PENDING), return_delay_us_(500), margin_us_(0),
      level_(2), baud_(0), line_free_(0), line_known_(false), t_start_(0), ref_(0),
      tx_deadline_(0), window_end_(0), last_duration_us_(0), last_error_(ERR_NONE), req_inst_(0), req_n_(0),
      req_addr_(0), req_len_(0), req_size_(0), wr_n_(0), wr_addr_(0), wr_size_(0), wr_head_crc_(0) {
  reset_stats();
  for (uint8_t i = 0; i < MAX_REPLIES; ++i) {
    replies_[i].id = 0;
    replies_[i].status = REPLY_PENDING;
    replies_[i].error = 0;
    replies_[i].len = 0;
    early_[i] = false;
    want_[i].params = 0xFFFF;  // none: the first expect() sets it
  }
}

// Factory default is 250 x 2 us; the chain sets what it configured.
void Master::set_return_delay_us(uint32_t us) { return_delay_us_ = us; }

// Levels above 2 do not exist; treat them as 2 (the most replies).
void Master::set_status_return_level(uint8_t level) { level_ = level > 2 ? 2 : level; }

void Master::set_timeout_margin_us(uint32_t us) { margin_us_ = us; }

void Master::reset_stats() {
  stats_.transactions = stats_.bytes_sent = stats_.bytes_received = 0;
  stats_.replies_ok = stats_.timeouts = stats_.crc_errors = stats_.malformed = 0;
  stats_.servo_errors = stats_.stray_packets = stats_.fast_in_order = 0;
}

// 10 bit times per byte (start, 8 data, stop), rounded up so a deadline is never short.
uint32_t Master::wire_time_us(uint32_t bytes, uint32_t baud) {
  if (baud == 0) return 0;
  // the same sum in 32 bits while it fits (the M3 divides those in hardware)
  if (bytes <= 400u && baud <= 200000000u) return (bytes * 10000000u + baud - 1u) / baud;
  uint64_t bits_us = (uint64_t)bytes * 10u * 1000000u;
  return (uint32_t)((bits_us + baud - 1) / baud);
}

// 11 fixed bytes plus parameters; stuffing can add one byte per three in
// error + parameters (each FF FF FD gains an FD).
uint32_t Master::status_bytes(uint16_t n) {
  return (uint32_t)STATUS_OVERHEAD + n + ((uint32_t)n + 1) / 3;
}

// Header (8 with the instruction byte), then ERR ID DATA CRC per actuator; never stuffed.
uint32_t Master::fast_status_bytes(uint16_t len, uint8_t n) {
  return 8u + (uint32_t)n * ((uint32_t)len + 4u);
}

const Reply* Master::reply_from(uint8_t id) const {
  for (uint8_t i = 0; i < n_; ++i)
    if (replies_[i].id == id) return &replies_[i];
  return 0;
}

bool Master::all_ok() const {
  for (uint8_t i = 0; i < n_; ++i)
    if (replies_[i].status != REPLY_OK) return false;
  return true;
}

// Record why a start was refused; always false so callers can return it.
bool Master::refuse(MasterError e) {
  last_error_ = e;
  return false;
}

// Common refusals before anything is encoded.
bool Master::precheck() {
  if (busy_) return refuse(ERR_BUSY);
  baud_ = port_.baud();
  if (baud_ == 0) return refuse(ERR_BAD_BAUD);
  return true;
}

// Arguments are good: forget the last transaction's replies.
void Master::arm() {
  fast_ = false;
  n_ = 0;
  cur_ = 0;
  any_id_ = false;
  any_early_ = false;
}

// Status Return Level: 0 answers Ping only, 1 also reads, 2 everything.
bool Master::replies_to_unicast(uint8_t inst) const {
  if (inst == PING) return true;
  if (inst == READ) return level_ >= 1;
  return level_ >= 2;
}

// Hand the port what it takes; the bus is busy for each chunk's wire time
// from when it was queued (or from when the previous chunk ends).
void Master::push_tx(uint32_t now) {
  while (tx_done_ < tx_len_) {
    size_t k = port_.write(tx_src_ + tx_done_, tx_len_ - tx_done_);
    if (k == 0) break;
    if (k > tx_len_ - tx_done_) k = tx_len_ - tx_done_;  // a port claiming more is not trusted
    tx_done_ += k;
    stats_.bytes_sent += (uint32_t)k;
    line_free_ = later(now, line_free_) + wire_time_us((uint32_t)k, baud_);
  }
  if (tx_done_ == tx_len_ && !tx_complete_) {
    tx_complete_ = true;
    ref_ = line_free_;  // replies are timed from the end of our last byte
    if (any_id_) {
      uint32_t slot = wire_time_us(status_bytes(3), baud_) + DXL_BROADCAST_PING_SLOT_US;
      window_end_ = ref_ + return_delay_us_ + (uint32_t)(MAX_ID + 1) * slot + margin_us_;
    }
  }
}

// Send the packet in tx_[0..len) and start waiting for the armed replies.
bool Master::launch(size_t len) { return launch_from(tx_, len); }

// The same from another buffer that stays untouched until the packet is out
// (the kept read request: no copy into tx_ every cycle).
bool Master::launch_from(const uint8_t* packet, size_t len) {
  tx_src_ = packet;
  if (len == 0) {
    n_ = 0;
    return refuse(ERR_DOES_NOT_FIT);
  }
  uint32_t now = port_.micros();
  if (!line_known_) {
    line_free_ = now;
    line_known_ = true;
  }
  t_start_ = now;
  tx_len_ = len;
  tx_done_ = 0;
  tx_complete_ = false;
  slot_fault_ = REPLY_PENDING;
  busy_ = true;
  last_error_ = ERR_NONE;
  ++stats_.transactions;
  begin_tx(now);
  return true;
}

// Put the packet on the line, stale input dropped first.
void Master::begin_tx(uint32_t now) {
  // Stale bytes (a late reply to an abandoned transaction) must not be taken
  // for an answer to this one.
  port_.discard_input();
  decoder_.reset();
  fast_dec_.reset();
  tx_deadline_ = later(now, line_free_) + wire_time_us((uint32_t)tx_len_, baud_) + margin_us_ +
                 DXL_TX_STALL_US;
  push_tx(now);
  if (tx_complete_ && n_ == 0 && !any_id_) finish(now);  // nothing to wait for
}

// Time reply i is given in the wait: Return Delay Time, its own wire time
// and the margin. A Fast Sync Read's section i: each actuator may wait its
// own Return Delay Time (the e-manual does not say it does not), then its
// section, plus the header while that has not come.
uint32_t Master::slot_us(uint8_t i) const {
  uint32_t bytes = status_bytes(want_[i].params);
  if (fast_) bytes = (uint32_t)want_[i].params + 4u + (fast_dec_.header_seen() ? 0u : 8u);
  return return_delay_us_ + wire_time_us(bytes, baud_) + margin_us_;
}

// When the wait for the replies still missing ends: from our last byte or
// the last reply taken (ref_), the slots of every reply still awaited one
// after another. Replies come in list order, so a reply that is missing
// shows as the next one arriving in its place (answered() blames it then);
// a delay common to the whole exchange (a loaded host, a slow pty) only
// shifts them, and is absorbed by the slots behind. Judging each slot on
// its own clock instead expired the first one and blamed R0 for everyone's delay.
__attribute__((cold)) uint32_t Master::wait_end() const {
  uint32_t t = ref_;
  for (uint8_t i = cur_; i < n_; ++i)
    if (!early_[i]) t += slot_us(i);
  return t;
}

void Master::finish(uint32_t now) {
  busy_ = false;
  last_duration_us_ = now - t_start_;
}

bool Master::poll() {
  if (!busy_) return true;
  // The clock is read before draining: whatever had arrived by `now` is
  // decoded before any deadline is judged against it.
  uint32_t now = port_.micros();
  if (!tx_complete_) {
    push_tx(now);
    if (!tx_complete_) {
      if (time_reached(now, tx_deadline_)) {
        for (uint8_t i = 0; i < n_; ++i) settle(i, REPLY_TIMEOUT);
        cur_ = n_;
        last_error_ = ERR_TX_STALLED;
        finish(now);
      }
      return !busy_;
    }
    if (n_ == 0 && !any_id_) {
      finish(now);
      return true;
    }
  }
  uint8_t copy[DXL_RX_CHUNK];
  for (int rounds = 0; rounds < 8; ++rounds) {  // bounded: a babbling bus cannot hold us here
    // In the port's buffer where it allows (no copy of every reply), else copied out.
    size_t k;
    const uint8_t* chunk = port_.peek(&k);
    const bool in_place = chunk != 0;
    if (!in_place) {
      k = port_.read(copy, sizeof copy);
      chunk = copy;
    }
    if (k == 0) break;
    if (k > DXL_RX_CHUNK) k = DXL_RX_CHUNK;
    stats_.bytes_received += (uint32_t)k;
    // The expected reply, whole in the chunk, is taken at once; anything
    // else byte by byte (the decoders say which: take_whole() returns 0).
    for (size_t i = 0; i < k;) {
      if (fast_) {
        size_t used = chunk[i] == 0xFF ? fast_dec_.take_whole(chunk + i, k - i) : 0;
        if (used) {
          if (!take_fast_in_order(now)) {
            for (uint8_t s = 0; s < fast_dec_.sections(); ++s) {
              fast_dec_.select(s);
              on_fast(FastReplyDecoder::SECTION, now);
            }
          }
          i += used;
        } else {
          on_fast(fast_dec_.feed(chunk[i++]), now);
        }
      } else {
        size_t used = 0;
        if (chunk[i] == 0xFF) {
          used = take_in_turn(chunk + i, k - i, now);
          if (!used && (used = decoder_.take_whole(chunk + i, k - i)) != 0) on_event(StatusDecoder::PACKET, now);
        }
        if (used) i += used;
        else on_event(decoder_.feed(chunk[i++]), now);
      }
    }
    if (in_place) port_.consume(k);
  }
  if (!busy_) return true;
  if (any_id_) {
    if (time_reached(now, window_end_)) finish(now);
    return !busy_;
  }
  // the current slot's own time first: the whole wait cannot be over before it
  if (cur_ < n_ && time_reached(now, ref_ + slot_us(cur_)) && time_reached(now, wait_end())) expire(now);
  if (cur_ == n_) finish(now);
  return !busy_;
}

void Master::abort() {
  if (!busy_) return;
  for (uint8_t i = cur_; i < n_; ++i) {
    if (early_[i]) early_[i] = false;  // kept ahead of its turn: stands, as at the end of the wait
    else settle(i, REPLY_TIMEOUT);
  }
  cur_ = n_;
  any_early_ = false;
  decoder_.reset();
  fast_dec_.reset();
  finish(port_.micros());
}

// --- names

const char* master_error_name(MasterError e) {
  switch (e) {
    case ERR_NONE: return "no error";
    case ERR_BUSY: return "a transaction is under way";
    case ERR_BAD_ID: return "ID above 252, or broadcast where not allowed";
    case ERR_DUPLICATE_ID: return "ID listed twice";
    case ERR_BAD_ARGUMENT: return "zero length or count, or missing data";
    case ERR_TOO_MANY: return "more replies than the master holds";
    case ERR_REPLY_TOO_LONG: return "read longer than a reply buffer";
    case ERR_DOES_NOT_FIT: return "packet larger than the transmit buffer";
    case ERR_READ_ONLY: return "entry is read-only";
    case ERR_VALUE_RANGE: return "value does not fit the entry";
    case ERR_BAD_OPTION: return "factory reset option not defined";
    case ERR_NO_REPLY_AT_LEVEL: return "status return level 0: reads get no reply";
    case ERR_BAD_BAUD: return "port reports 0 bit/s";
    case ERR_TX_STALLED: return "port did not take the packet in time";
    case ERR_FAST_TOO_LONG: return "fast sync read longer than its section buffer";
  }
  return "unknown error";
}

const char* reply_status_name(ReplyStatus s) {
  switch (s) {
    case REPLY_PENDING: return "pending";
    case REPLY_OK: return "ok";
    case REPLY_TIMEOUT: return "time-out";
    case REPLY_CRC_ERROR: return "CRC error";
    case REPLY_MALFORMED: return "malformed";
    case REPLY_SERVO_ERROR: return "servo error";
  }
  return "unknown";
}

}  // namespace dxl
