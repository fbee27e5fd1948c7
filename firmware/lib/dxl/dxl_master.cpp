#include "dxl_master.h"

#include <string.h>

#include "copy_small.h"
#include "dxl_crc.h"
#include "le_bytes.h"

namespace dxl {

// Wrap-safe "t has come" for a microsecond clock that wraps at 2^32.
static bool reached(uint32_t now, uint32_t t) { return (int32_t)(now - t) >= 0; }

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
  stats_.servo_errors = stats_.stray_packets = 0;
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

// Arm one expected reply (in the order the actuators will answer).
inline void Master::expect(uint8_t id, uint16_t len) {
  Reply& r = replies_[n_];
  r.id = id;
  r.status = REPLY_PENDING;
  r.error = 0;
  r.len = 0;
  early_[n_] = false;
  // the periodic read waits for the same packets every cycle: its header CRC is kept
  if (want_[n_].params != len || (uint8_t)want_[n_].head_hi != id) set_expected_status(&want_[n_], id, len);
  ++n_;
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

// Take back the count of a judgement that a newer packet replaces.
void Master::uncount(ReplyStatus s) {
  switch (s) {
    case REPLY_OK: --stats_.replies_ok; break;
    case REPLY_TIMEOUT: --stats_.timeouts; break;
    case REPLY_CRC_ERROR: --stats_.crc_errors; break;
    case REPLY_MALFORMED: --stats_.malformed; break;
    case REPLY_SERVO_ERROR: --stats_.servo_errors; break;
    case REPLY_PENDING: break;
  }
}

// Close reply i with status s and count it.
void Master::settle(uint8_t i, ReplyStatus s) {
  replies_[i].status = s;
  switch (s) {
    case REPLY_OK: ++stats_.replies_ok; break;
    case REPLY_TIMEOUT: ++stats_.timeouts; break;
    case REPLY_CRC_ERROR: ++stats_.crc_errors; break;
    case REPLY_MALFORMED: ++stats_.malformed; break;
    case REPLY_SERVO_ERROR: ++stats_.servo_errors; break;
    case REPLY_PENDING: break;
  }
}

// Copy a reply into slot i and judge it: a servo error, a length not asked
// for, or OK (the usual case, counted without settle()'s switch).
inline void Master::fill_slot(uint8_t i, uint8_t id, uint8_t error, const uint8_t* params, uint16_t param_len) {
  Reply& r = replies_[i];
  r.id = id;
  r.error = error;
  const uint16_t n = param_len <= MAX_REPLY_DATA ? param_len : MAX_REPLY_DATA;
  copy_small(r.data, params, n);
  r.len = n;
  if ((error & ERROR_RESULT_MASK) != RESULT_OK) {
    settle(i, REPLY_SERVO_ERROR);
  } else if (param_len != want_[i].params) {
    settle(i, REPLY_MALFORMED);
  } else {
    r.status = REPLY_OK;
    ++stats_.replies_ok;
  }
}

// Copy a decoded packet into reply i and judge it.
void Master::fill(uint8_t i, const StatusPacket& p) { fill_slot(i, p.id, p.error, p.params, p.param_len); }

// buf[0..n) starts with the whole, intact replies whose turn it is, one
// after another (the usual Sync Read cycle: all of them in one read): each
// taken from buf as answered() would, without the decoder's copy or the
// search. The bytes taken; 0 (nothing done) if the first is not such a
// reply, and the decoder takes it.
size_t Master::take_in_turn(const uint8_t* buf, size_t n, uint32_t now) {
  // an early copy waits for answered() to judge it (stale, or the real one)
  if (!busy_ || any_id_ || any_early_ || !decoder_.idle()) return 0;
  size_t used = 0;
  while (cur_ < n_) {
    const ExpectedStatus& w = want_[cur_];
    const size_t k = whole_expected_status(buf + used, n - used, w);
    if (!k) break;
    fill_slot(cur_, buf[used + 4], buf[used + 8], buf + used + 9, w.params);
    ++cur_;
    used += k;
  }
  if (!used) return 0;
  ref_ = now;
  slot_fault_ = REPLY_PENDING;
  if (cur_ == n_) finish(now);
  return used;
}

// React to one decoder event while a transaction is under way.
void Master::on_event(StatusDecoder::Event ev, uint32_t now) {
  if (ev == StatusDecoder::NONE) return;
  bool waiting = busy_ && tx_complete_ && (any_id_ || cur_ < n_);
  if (ev != StatusDecoder::PACKET) {
    // Keep waiting: the real reply may still come; if not, its slot reports this.
    if (waiting && slot_fault_ != REPLY_CRC_ERROR)
      slot_fault_ = ev == StatusDecoder::CRC_MISMATCH ? REPLY_CRC_ERROR : REPLY_MALFORMED;
    return;
  }
  const StatusPacket& p = decoder_.packet();
  if (!waiting) {
    ++stats_.stray_packets;
    return;
  }
  if (any_id_) {
    for (uint8_t i = 0; i < n_; ++i)
      if (replies_[i].id == p.id) {
        ++stats_.stray_packets;  // the same ID twice: keep the first
        return;
      }
    replies_[n_].id = p.id;
    set_expected_status(&want_[n_], p.id, 3);  // model number (2), firmware version (1)
    ++n_;
    fill((uint8_t)(n_ - 1), p);
    if (n_ == MAX_REPLIES) finish(now);
    return;
  }
  uint8_t j = cur_;
  while (j < n_ && replies_[j].id != p.id) ++j;
  if (j == n_) {
    ++stats_.stray_packets;  // an ID we do not wait for (or one already settled)
    return;
  }
  if (j > cur_ && cur_ == 0) {
    // Ahead of its turn before anyone has answered: a late packet of the last
    // transaction, or the first actuators are missing. Kept in its own slot,
    // the earlier slots still awaited, so a slow actuator is never blamed on
    // the ones listed before it.
    early(j, p);
    return;
  }
  answered(j, p, now);
}

// Reply j ahead of its turn: kept in its slot until the slots before it are
// judged. Real replies come in list order, so a copy kept for a later slot
// than j is older than this packet: stale, dropped (its slot is awaited again).
__attribute__((cold)) void Master::early(uint8_t j, const StatusPacket& p) {
  if (replies_[j].status != REPLY_PENDING) {
    ++stats_.stray_packets;  // the newer copy wins; the older is not counted twice
    uncount(replies_[j].status);
  }
  drop_early_after(j);
  early_[j] = true;
  any_early_ = true;
  fill(j, p);
}

// The copies kept ahead of their turn for slots after j came before j's
// reply: left over from the last transaction. Counted as stray, awaited again.
__attribute__((cold)) void Master::drop_early_after(uint8_t j) {
  for (uint8_t k = (uint8_t)(j + 1); k < n_; ++k) {
    if (!early_[k]) continue;
    early_[k] = false;
    uncount(replies_[k].status);
    replies_[k].status = REPLY_PENDING;
    replies_[k].len = 0;
    ++stats_.stray_packets;
  }
}

// Reply j arrived in turn: actuators answer in list order, so everyone
// between missed theirs. A copy kept ahead of its turn for a later slot is
// older than this reply: stale (the fresh in-turn reply is the one kept).
void Master::answered(uint8_t j, const StatusPacket& p, uint32_t now) {
  for (uint8_t k = cur_; k < j; ++k)
    settle(k, k == cur_ && slot_fault_ != REPLY_PENDING ? slot_fault_ : REPLY_TIMEOUT);
  if (any_early_) {
    drop_early_after(j);
    any_early_ = false;  // cur_ moves past every slot up to j; none is left ahead
    if (early_[j]) {
      early_[j] = false;
      uncount(replies_[j].status);
      ++stats_.stray_packets;
    }
  }
  fill(j, p);
  cur_ = (uint8_t)(j + 1);
  ref_ = now;
  slot_fault_ = REPLY_PENDING;
  if (cur_ == n_) finish(now);
}

// One section of a Fast Sync Read reply. Sections come in list order and
// have a fixed length, so a section whose CRC check fails is the reply of
// the actuator whose turn it is, whatever its (untrusted) ID byte says; an
// intact section names its actuator, and those listed before it that have
// not answered are missing.
void Master::on_fast(FastReplyDecoder::Event ev, uint32_t now) {
  if (ev == FastReplyDecoder::NONE) return;
  bool waiting = busy_ && tx_complete_ && cur_ < n_;
  if (ev == FastReplyDecoder::MALFORMED) {
    if (waiting && slot_fault_ != REPLY_CRC_ERROR) slot_fault_ = REPLY_MALFORMED;
    return;
  }
  if (!waiting) {
    ++stats_.stray_packets;
    return;
  }
  if (!fast_dec_.intact()) {
    settle(cur_, REPLY_CRC_ERROR);
    replies_[cur_].len = 0;
    ++cur_;
    ref_ = now;
    slot_fault_ = REPLY_PENDING;
    if (cur_ == n_) finish(now);
    return;
  }
  uint8_t j = cur_;
  while (j < n_ && replies_[j].id != fast_dec_.id()) ++j;
  if (j == n_) {
    ++stats_.stray_packets;  // intact, but from an ID not (or no longer) awaited
    return;
  }
  StatusPacket p;
  p.id = fast_dec_.id();
  p.error = fast_dec_.error();
  p.params = fast_dec_.data();
  p.param_len = fast_dec_.data_len();
  answered(j, p, now);
}

// The usual reply, taken whole: every awaited section, intact, in list order,
// before any slot was settled. Then on_fast() for each would settle each slot
// by its own section and finish; this does the same without the search.
// False (nothing done) for anything else.
bool Master::take_fast_in_order(uint32_t now) {
  if (!busy_ || !tx_complete_ || cur_ != 0 || fast_dec_.sections() != n_ || n_ == 0) return false;
  for (uint8_t i = 0; i < n_; ++i) {
    const uint8_t* sec = fast_dec_.whole_section(i);
    if (!sec || early_[i] || replies_[i].id != sec[1]) return false;
  }
  const uint16_t len = fast_dec_.data_len();
  const uint8_t* sec = fast_dec_.whole_section(0);
  for (uint8_t i = 0; i < n_; ++i, sec += (size_t)len + 4u) fill_slot(i, sec[1], sec[0], sec + 2, len);
  cur_ = n_;
  ref_ = now;
  slot_fault_ = REPLY_PENDING;
  finish(now);
  return true;
}

// The wait is over: the slot whose turn it is failed (a broken packet seen
// in its turn, one cut short, or nothing), every later one still awaited
// timed out, and the copies kept ahead of their turn stand (every slot
// before them missing, they were the real replies).
__attribute__((cold)) void Master::expire(uint32_t now) {
  const bool cut = fast_ ? fast_dec_.in_section() : decoder_.in_packet();
  for (uint8_t i = cur_; i < n_; ++i) {
    if (early_[i]) {
      early_[i] = false;
      continue;
    }
    ReplyStatus s = REPLY_TIMEOUT;
    if (i == cur_) s = slot_fault_ != REPLY_PENDING ? slot_fault_ : cut ? REPLY_MALFORMED : REPLY_TIMEOUT;
    settle(i, s);
  }
  cur_ = n_;
  any_early_ = false;
  slot_fault_ = REPLY_PENDING;
  // late bytes of a reply cut short must not be taken by the next transaction
  decoder_.reset();
  fast_dec_.reset();
  finish(now);
}

// Transaction over; the port is free for the next one.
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
      if (reached(now, tx_deadline_)) {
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
    if (reached(now, window_end_)) finish(now);
    return !busy_;
  }
  // the current slot's own time first: the whole wait cannot be over before it
  if (cur_ < n_ && reached(now, ref_ + slot_us(cur_)) && reached(now, wait_end())) expire(now);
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

// --- starting transactions

bool Master::start_ping(uint8_t id) {
  if (!precheck()) return false;
  if (!is_target_id(id)) return refuse(ERR_BAD_ID);
  arm();
  if (id == BROADCAST_ID) any_id_ = true;
  else expect(id, 3);  // model number (2), firmware version (1)
  return launch(encode_ping(tx_, sizeof tx_, id));
}

bool Master::start_read(uint8_t id, const Entry& e) { return start_read(id, e.address, e.size); }

bool Master::start_read(uint8_t id, uint16_t addr, uint16_t len) {
  if (!precheck()) return false;
  if (!is_unicast_id(id)) return refuse(ERR_BAD_ID);  // broadcast read is not allowed
  if (len == 0) return refuse(ERR_BAD_ARGUMENT);
  if (len > MAX_REPLY_DATA) return refuse(ERR_REPLY_TOO_LONG);
  if (!replies_to_unicast(READ)) return refuse(ERR_NO_REPLY_AT_LEVEL);
  arm();
  expect(id, len);
  return launch(encode_read(tx_, sizeof tx_, id, addr, len));
}

// Write and Reg Write: a reply only to a unicast at level 2.
bool Master::start_write_like(uint8_t inst, uint8_t id, uint16_t addr, const uint8_t* data,
                              uint16_t len) {
  if (!precheck()) return false;
  if (!is_target_id(id)) return refuse(ERR_BAD_ID);
  if (len == 0 || !data) return refuse(ERR_BAD_ARGUMENT);
  arm();
  if (id != BROADCAST_ID && replies_to_unicast(inst)) expect(id, 0);
  size_t n = inst == WRITE ? encode_write(tx_, sizeof tx_, id, addr, data, len)
                           : encode_reg_write(tx_, sizeof tx_, id, addr, data, len);
  return launch(n);
}

bool Master::start_write(uint8_t id, uint16_t addr, const uint8_t* data, uint16_t len) {
  return start_write_like(WRITE, id, addr, data, len);
}

bool Master::start_reg_write(uint8_t id, uint16_t addr, const uint8_t* data, uint16_t len) {
  return start_write_like(REG_WRITE, id, addr, data, len);
}

bool Master::start_write(uint8_t id, const Entry& e, int32_t value) {
  if (busy_) return refuse(ERR_BUSY);
  if (!e.writable) return refuse(ERR_READ_ONLY);
  if (!value_fits(e, value)) return refuse(ERR_VALUE_RANGE);
  uint8_t bytes[4];
  put_value(e, value, bytes);
  return start_write_like(WRITE, id, e.address, bytes, e.size);
}

bool Master::start_reg_write(uint8_t id, const Entry& e, int32_t value) {
  if (busy_) return refuse(ERR_BUSY);
  if (!e.writable) return refuse(ERR_READ_ONLY);
  if (!value_fits(e, value)) return refuse(ERR_VALUE_RANGE);
  uint8_t bytes[4];
  put_value(e, value, bytes);
  return start_write_like(REG_WRITE, id, e.address, bytes, e.size);
}

// Action, Reboot, Clear: no parameters that could be wrong, the ID rules only.
bool Master::start_bare(uint8_t inst, uint8_t id) {
  if (!precheck()) return false;
  if (!is_target_id(id)) return refuse(ERR_BAD_ID);
  arm();
  if (id != BROADCAST_ID && replies_to_unicast(inst)) expect(id, 0);
  size_t n = 0;
  if (inst == ACTION) n = encode_action(tx_, sizeof tx_, id);
  else if (inst == REBOOT) n = encode_reboot(tx_, sizeof tx_, id);
  else n = encode_clear_multi_turn(tx_, sizeof tx_, id);
  return launch(n);
}

bool Master::start_action(uint8_t id) { return start_bare(ACTION, id); }

bool Master::start_reboot(uint8_t id) { return start_bare(REBOOT, id); }

bool Master::start_clear_multi_turn(uint8_t id) { return start_bare(CLEAR, id); }

bool Master::start_factory_reset(uint8_t id, uint8_t option) {
  if (!precheck()) return false;
  if (!is_unicast_id(id)) return refuse(ERR_BAD_ID);  // never to the whole chain at once
  if (option != RESET_ALL && option != RESET_EXCEPT_ID && option != RESET_EXCEPT_ID_BAUD)
    return refuse(ERR_BAD_OPTION);
  arm();
  if (replies_to_unicast(FACTORY_RESET)) expect(id, 0);
  return launch(encode_factory_reset(tx_, sizeof tx_, id, option));
}

// FF FF FD among the bytes a value puts on the wire (little-endian, `size`
// of them): only a 4-byte value can hold the whole pattern.
static bool spells_ff_ff_fd(uint32_t v, uint8_t size) {
  return size == 4 && ((v & 0xFFFFFFu) == 0xFDFFFFu || (v >> 8) == 0xFDFFFFu);
}

// ID list checks shared by sync and bulk: valid, distinct, not too many.
static MasterError check_id_list(const uint8_t* ids, uint8_t n, uint8_t max) {
  if (!ids || n == 0) return ERR_BAD_ARGUMENT;
  if (n > max) return ERR_TOO_MANY;
  for (uint8_t i = 0; i < n; ++i) {
    if (!is_unicast_id(ids[i])) return ERR_BAD_ID;
    for (uint8_t j = 0; j < i; ++j)
      if (ids[j] == ids[i]) return ERR_DUPLICATE_ID;
  }
  return ERR_NONE;
}

bool Master::start_sync_read(const Entry& e, const uint8_t* ids, uint8_t n) {
  return start_sync_read(e.address, e.size, ids, n);
}

// The first n IDs of a and b are the same (four at a time: twice a cycle).
static bool same_ids(const uint8_t* a, const uint8_t* b, uint8_t n) {
  uint8_t i = 0;
  for (; i + 4 <= n; i += 4)
    if (le_get_u32(a + i) != le_get_u32(b + i)) return false;
  for (; i < n; ++i)
    if (a[i] != b[i]) return false;
  return true;
}

// The request kept from the last read has these arguments (its ID list was checked then).
bool Master::cached_request(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n) const {
  if (req_size_ == 0 || !ids || req_inst_ != inst || req_addr_ != addr || req_len_ != len || req_n_ != n) return false;
  return same_ids(req_ids_, ids, n);
}

// Send a (Fast) Sync Read request: the kept bytes, or encoded and kept.
bool Master::launch_read(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n, bool cached) {
  if (cached) return launch_from(req_, req_size_);
  size_t size = inst == FAST_SYNC_READ ? encode_fast_sync_read(tx_, sizeof tx_, addr, len, ids, n)
                                       : encode_sync_read(tx_, sizeof tx_, addr, len, ids, n);
  keep_request(inst, addr, len, ids, n, tx_, size);
  return launch(size);
}

// Keep a (Fast) Sync Read request just encoded, for the next cycles.
void Master::keep_request(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n,
                          const uint8_t* packet, size_t size) {
  req_size_ = 0;
  if (size > 0 && size <= sizeof req_ && n <= MAX_REPLIES) {
    req_inst_ = inst;
    req_addr_ = addr;
    req_len_ = len;
    req_n_ = n;
    memcpy(req_ids_, ids, n);
    memcpy(req_, packet, size);
    req_size_ = (uint8_t)size;
  }
}

// The checks of a (Fast) Sync Read (ERR_NONE: it may go out); *cached: the
// request kept from the last read has these arguments (its ID list was
// checked then).
MasterError Master::check_read(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n,
                               bool* cached) const {
  *cached = cached_request(inst, addr, len, ids, n);
  MasterError err = *cached ? ERR_NONE : check_id_list(ids, n, MAX_REPLIES);
  if (err != ERR_NONE) return err;
  if (len == 0) return ERR_BAD_ARGUMENT;
  if (len > (inst == FAST_SYNC_READ ? MAX_FAST_DATA : MAX_REPLY_DATA))
    return inst == FAST_SYNC_READ ? ERR_FAST_TOO_LONG : ERR_REPLY_TOO_LONG;
  if (level_ < 1) return ERR_NO_REPLY_AT_LEVEL;
  return ERR_NONE;
}

// Arm the replies of a checked (Fast) Sync Read, after arm().
void Master::expect_read(uint8_t inst, uint16_t len, const uint8_t* ids, uint8_t n) {
  if (inst == FAST_SYNC_READ) {
    fast_ = true;
    fast_dec_.arm(len, n);
  }
  for (uint8_t i = 0; i < n; ++i) expect(ids[i], len);
}

bool Master::start_sync_read(uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n) {
  return start_group_read(SYNC_READ, addr, len, ids, n);
}

// A Sync Read or Fast Sync Read (inst): checked, its replies armed, sent.
bool Master::start_group_read(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n) {
  if (!precheck()) return false;
  bool cached;
  MasterError err = check_read(inst, addr, len, ids, n, &cached);
  if (err != ERR_NONE) return refuse(err);
  arm();
  expect_read(inst, len, ids, n);
  return launch_read(inst, addr, len, ids, n, cached);
}

bool Master::start_fast_sync_read(const Entry& e, const uint8_t* ids, uint8_t n) {
  return start_fast_sync_read(e.address, e.size, ids, n);
}

bool Master::start_fast_sync_read(uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n) {
  return start_group_read(FAST_SYNC_READ, addr, len, ids, n);
}

bool Master::start_sync_write(uint16_t addr, uint16_t len, const uint8_t* ids,
                              const uint8_t* data, uint8_t n) {
  if (!precheck()) return false;
  MasterError err = check_id_list(ids, n, 0xFF);
  if (err != ERR_NONE) return refuse(err);
  if (len == 0 || !data) return refuse(ERR_BAD_ARGUMENT);
  arm();
  return launch(encode_sync_write(tx_, sizeof tx_, addr, len, ids, data, n));
}

// Typed sync write: values packed straight into the packet, no staging buffer.
bool Master::start_sync_write(const Entry& e, const uint8_t* ids, const int32_t* values,
                              uint8_t n) {
  if (!precheck()) return false;
  size_t size;
  if (!encode_typed_sync_write(e, ids, values, n, &size)) return false;
  arm();
  return launch(size);
}

// The goals and the periodic read in one go: the typed Sync Write, and the
// (Fast) Sync Read right behind it on the line (a broadcast write has no
// reply, so the read's replies are the transaction's). One launch, one
// port write, one poll a cycle instead of two of each.
bool Master::start_sync_write_then_read(const Entry& e, const uint8_t* ids, const int32_t* values, uint8_t n,
                                        uint8_t read_inst, uint16_t addr, uint16_t len, const uint8_t* rids,
                                        uint8_t rn) {
  if (!precheck()) return false;
  if (read_inst != SYNC_READ && read_inst != FAST_SYNC_READ) return refuse(ERR_BAD_ARGUMENT);
  bool cached;
  MasterError err = check_read(read_inst, addr, len, rids, rn, &cached);
  if (err != ERR_NONE) return refuse(err);
  size_t size;
  if (!encode_typed_sync_write(e, ids, values, n, &size)) return false;
  size_t rsize = 0;
  if (cached && size + req_size_ <= sizeof tx_) {
    copy_small(tx_ + size, req_, req_size_);
    rsize = req_size_;
  } else {
    rsize = read_inst == FAST_SYNC_READ ? encode_fast_sync_read(tx_ + size, sizeof tx_ - size, addr, len, rids, rn)
                                        : encode_sync_read(tx_ + size, sizeof tx_ - size, addr, len, rids, rn);
    if (rsize == 0) return refuse(ERR_DOES_NOT_FIT);
    keep_request(read_inst, addr, len, rids, rn, tx_ + size, rsize);
  }
  arm();
  expect_read(read_inst, len, rids, rn);
  return launch(size + rsize);
}

// The typed Sync Write's packet into tx_ (*size bytes); false: refused (last_error()).
bool Master::encode_typed_sync_write(const Entry& e, const uint8_t* ids, const int32_t* values, uint8_t n,
                                     size_t* size) {
  *size = 0;
  if (!e.writable) return refuse(ERR_READ_ONLY);
  const bool same =
      ids && wr_n_ != 0 && n == wr_n_ && e.address == wr_addr_ && e.size == wr_size_ && same_ids(wr_ids_, ids, n);
  MasterError err = same ? ERR_NONE : check_id_list(ids, n, 0xFF);
  if (err != ERR_NONE) return refuse(err);
  if (!values) return refuse(ERR_BAD_ARGUMENT);
  for (uint8_t i = 0; i < n; ++i)
    if (!value_fits(e, values[i])) return refuse(ERR_VALUE_RANGE);
  // The goals of every control cycle: built in place, unless FF FF FD turns
  // up in the parameters (then the writer below inserts the stuffing).
  const size_t plen = 4u + (size_t)n * (1u + e.size);
  if (8u + plen + 2u <= sizeof tx_) {
    uint8_t* p = tx_ + 8;
    p[0] = (uint8_t)(e.address & 0xFF);
    p[1] = (uint8_t)(e.address >> 8);
    p[2] = e.size;
    p[3] = 0;
    uint8_t* q = p + 4;
    // FF FF FD cannot reach across an ID (at most 252: never FF nor FD) nor
    // start before the address (the instruction byte is 0x83): it lies
    // inside one value, or is an address of FFFF with a size of FD
    bool pattern = p[0] == 0xFF && p[1] == 0xFF && p[2] == 0xFD;
    for (uint8_t i = 0; i < n; ++i) {
      *q++ = ids[i];
      put_value(e, values[i], q);
      q += e.size;
      pattern = pattern || spells_ff_ff_fd((uint32_t)values[i], e.size);
    }
    if (!pattern) {
      const uint8_t head[8] = {0xFF, 0xFF, 0xFD, 0x00, BROADCAST_ID, (uint8_t)((plen + 3) & 0xFF),
                               (uint8_t)((plen + 3) >> 8), SYNC_WRITE};
      memcpy(tx_, head, sizeof head);
      if (!same) {
        wr_n_ = 0;
        wr_head_crc_ = crc16(0, tx_, 12);  // header, address and length: fixed while the list is
        if (n <= MAX_REPLIES) {
          memcpy(wr_ids_, ids, n);
          wr_addr_ = e.address;
          wr_size_ = e.size;
          wr_n_ = n;
        }
      }
      const uint16_t crc = crc16(wr_head_crc_, tx_ + 12, plen - 4);
      tx_[8 + plen] = (uint8_t)(crc & 0xFF);
      tx_[9 + plen] = (uint8_t)(crc >> 8);
      *size = 10 + plen;
      return true;
    }
  }
  PacketWriter w(tx_, sizeof tx_);
  w.begin(BROADCAST_ID, SYNC_WRITE);
  w.put16(e.address);
  w.put16(e.size);
  for (uint8_t i = 0; i < n && !w.overflowed(); ++i) {
    uint8_t bytes[4];
    put_value(e, values[i], bytes);
    w.put(ids[i]);
    w.put_block(bytes, e.size);
  }
  *size = w.finish();
  if (*size == 0) {
    n_ = 0;  // as launch() of nothing: no replies left from before
    return refuse(ERR_DOES_NOT_FIT);
  }
  return true;
}

bool Master::start_bulk_read(const BulkReadItem* items, uint8_t n) {
  if (!precheck()) return false;
  if (!items || n == 0) return refuse(ERR_BAD_ARGUMENT);
  if (n > MAX_REPLIES) return refuse(ERR_TOO_MANY);
  for (uint8_t i = 0; i < n; ++i) {
    if (!is_unicast_id(items[i].id)) return refuse(ERR_BAD_ID);
    for (uint8_t j = 0; j < i; ++j)
      if (items[j].id == items[i].id) return refuse(ERR_DUPLICATE_ID);
    if (items[i].len == 0) return refuse(ERR_BAD_ARGUMENT);
    if (items[i].len > MAX_REPLY_DATA) return refuse(ERR_REPLY_TOO_LONG);
  }
  if (level_ < 1) return refuse(ERR_NO_REPLY_AT_LEVEL);
  arm();
  for (uint8_t i = 0; i < n; ++i) expect(items[i].id, items[i].len);
  return launch(encode_bulk_read(tx_, sizeof tx_, items, n));
}

bool Master::start_bulk_write(const BulkWriteItem* items, uint8_t n) {
  if (!precheck()) return false;
  if (!items || n == 0) return refuse(ERR_BAD_ARGUMENT);
  for (uint8_t i = 0; i < n; ++i) {
    if (!is_unicast_id(items[i].id)) return refuse(ERR_BAD_ID);
    for (uint8_t j = 0; j < i; ++j)
      if (items[j].id == items[i].id) return refuse(ERR_DUPLICATE_ID);
    if (items[i].len == 0 || !items[i].data) return refuse(ERR_BAD_ARGUMENT);
  }
  arm();
  return launch(encode_bulk_write(tx_, sizeof tx_, items, n));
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
