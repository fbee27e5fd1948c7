// The Dynamixel master's reply matching: each status packet the decoders
// (dxl_status.cpp, dxl_fast.cpp) deliver, or one taken whole from the
// port's bytes, is put in the slot it answers; a reply ahead of its turn is
// kept, a stale one dropped, a missing one blamed on its own slot, and the
// statistics counted.
// Context: inside Master::poll(), in the master's context (the control
// interrupt on the Due). Never blocks.
#include "dxl_master.h"

#include <string.h>

#include "copy_small.h"

namespace dxl {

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
// after another (the usual Sync Read cycle: all of them in one read), stuffed
// or not: each taken from buf as answered() would, without the decoder's
// copy or the search. The bytes taken; 0 (nothing done) if the first is not such a
// reply, and the decoder takes it.
size_t Master::take_in_turn(const uint8_t* buf, size_t n, uint32_t now) {
  // an early copy waits for answered() to judge it (stale, or the real one)
  if (!busy_ || any_id_ || any_early_ || !decoder_.idle()) return 0;
  size_t used = 0;
  while (cur_ < n_) {
    const ExpectedStatus& w = want_[cur_];
    size_t k = whole_expected_status(buf + used, n - used, w);
    if (__builtin_expect(k != 0, 1)) {
      fill_slot(cur_, buf[used + 4], buf[used + 8], buf + used + 9, w.params);
    } else {
      // feedback that spells FF FF FD comes stuffed: unstuffed here, not by the decoder
      uint8_t body[1 + MAX_REPLY_DATA];
      k = whole_expected_stuffed(buf + used, n - used, w, body);
      if (!k) break;
      fill_slot(cur_, buf[used + 4], body[0], body + 1, w.params);
    }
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

// The usual reply, taken whole: every awaited section in list order, before
// any slot was settled. Then on_fast() for each would settle each slot by
// its own section and finish; this does the same without the search: an
// intact section fills its slot, a corrupt one (its ID untrusted) is the
// CRC error of the slot whose turn it is. False (nothing done) for anything
// else: a section missing, an intact one out of order, a copy kept early.
bool Master::take_fast_in_order(uint32_t now) {
  if (!busy_ || !tx_complete_ || cur_ != 0 || fast_dec_.sections() != n_ || n_ == 0) return false;
  for (uint8_t i = 0; i < n_; ++i) {
    const uint8_t* sec = fast_dec_.whole_section(i);
    if (!sec || early_[i] || (fast_dec_.whole_intact(i) && replies_[i].id != sec[1])) return false;
  }
  const uint16_t len = fast_dec_.data_len();
  const uint8_t* sec = fast_dec_.whole_section(0);
  for (uint8_t i = 0; i < n_; ++i, sec += (size_t)len + 4u) {
    if (fast_dec_.whole_intact(i)) {
      fill_slot(i, sec[1], sec[0], sec + 2, len);
    } else {
      settle(i, REPLY_CRC_ERROR);  // its len is still the 0 every slot starts with
    }
  }
  ++stats_.fast_in_order;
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

}  // namespace dxl
