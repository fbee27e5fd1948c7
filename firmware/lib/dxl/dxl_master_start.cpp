// The Dynamixel master's instructions: each start_*() checks its
// arguments, encodes the instruction packet (the periodic read's and goal
// write's request kept and patched rather than rebuilt), arms the replies
// it is promised and launches it.
// Context: the master's (the control interrupt on the Due). Never blocks.
#include "dxl_master.h"

#include <string.h>

#include "copy_small.h"
#include "dxl_crc.h"
#include "le_bytes.h"

namespace dxl {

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

}  // namespace dxl
