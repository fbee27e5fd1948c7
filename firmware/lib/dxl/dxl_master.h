// Transaction layer of the Dynamixel master: one start_*() call encodes and
// sends an instruction and arms the replies it will get; poll() advances it
// without ever blocking. It knows which replies the Status Return Level and
// broadcast rules promise, waits for them as long as their slots' wire times
// add up (a reply that is missing shows as the next one in its place), and
// reports a result per actuator (ok, time-out, CRC error, malformed, servo error).
#ifndef DXL_MASTER_H
#define DXL_MASTER_H

#include <stddef.h>
#include <stdint.h>

#include "dxl_fast.h"
#include "dxl_packet.h"
#include "dxl_port.h"
#include "dxl_protocol.h"
#include "dxl_status.h"
#include "dxl_table.h"

namespace dxl {

// Per-actuator outcome of a transaction
enum ReplyStatus : uint8_t {
  REPLY_PENDING,
  REPLY_OK,
  REPLY_TIMEOUT,      // nothing (complete) arrived before the deadline
  REPLY_CRC_ERROR,    // a packet arrived in its slot but its CRC was wrong
  REPLY_MALFORMED,    // bad length/stuffing/instruction byte, cut short, or wrong data length
  REPLY_SERVO_ERROR   // the actuator answered with result code != 0
};

struct Reply {
  uint8_t id;
  ReplyStatus status;
  uint8_t error;  // raw error byte, alert in bit 7 (set even when status is REPLY_OK)
  uint16_t len;   // parameter bytes received
  uint8_t data[MAX_REPLY_DATA];
  // Value of entry e read at the start of data; 0 if the reply is shorter.
  int32_t value(const Entry& e) const;
  // Value of entry e inside a block read starting at block_addr; 0 if outside.
  int32_t value_in_block(const Entry& e, uint16_t block_addr) const;
  // The actuator has latched a hardware error (read Hardware Error Status, Reboot clears it).
  bool alert() const { return (error & ERROR_ALERT_BIT) != 0; }
  // Result code of the error byte.
  uint8_t result() const { return (uint8_t)(error & ERROR_RESULT_MASK); }
};

// Why the last start_*() was refused (or the last transaction was abandoned).
enum MasterError : uint8_t {
  ERR_NONE,
  ERR_BUSY,               // a transaction is under way
  ERR_BAD_ID,             // above 252, or broadcast where it is not allowed
  ERR_DUPLICATE_ID,       // an ID listed twice in a sync/bulk list
  ERR_BAD_ARGUMENT,       // zero length or count, missing data
  ERR_TOO_MANY,           // more replies than MAX_REPLIES
  ERR_REPLY_TOO_LONG,     // a read longer than MAX_REPLY_DATA
  ERR_DOES_NOT_FIT,       // the packet exceeds DXL_MAX_TX_PACKET
  ERR_READ_ONLY,          // write to a read-only entry
  ERR_VALUE_RANGE,        // value does not fit the entry's size/sign
  ERR_BAD_OPTION,         // factory reset option not defined
  ERR_NO_REPLY_AT_LEVEL,  // a read at Status Return Level 0 would never be answered
  ERR_BAD_BAUD,           // the port reports 0 bit/s
  ERR_TX_STALLED,         // the port did not take the packet in time
  ERR_FAST_TOO_LONG       // a Fast Sync Read longer than MAX_FAST_DATA
};

// Human-readable names, for error messages and logs.
const char* master_error_name(MasterError e);
const char* reply_status_name(ReplyStatus s);

// Counters for the benchmark and the health report.
struct MasterStats {
  uint32_t transactions;
  uint32_t bytes_sent;
  uint32_t bytes_received;
  uint32_t replies_ok;
  uint32_t timeouts;
  uint32_t crc_errors;
  uint32_t malformed;
  uint32_t servo_errors;
  uint32_t stray_packets;  // valid packets nobody waited for (late, wrong ID)
  // Fast Sync Read replies settled at once, whole and in list order (corrupt
  // sections as CRC errors; take_fast_in_order): the steady control cycle's
  // budget rests on it, a corrupt reply's too.
  uint32_t fast_in_order;
};

class Master {
 public:
  explicit Master(Port& port);

  void set_return_delay_us(uint32_t us);        // the chain's Return Delay Time (all actuators)
  void set_status_return_level(uint8_t level);  // 0, 1 or 2: which replies to expect
  void set_timeout_margin_us(uint32_t us);      // added to every computed deadline (OS jitter)
  uint32_t return_delay_us() const { return return_delay_us_; }
  uint8_t status_return_level() const { return level_; }
  uint32_t timeout_margin_us() const { return margin_us_; }

  bool busy() const { return busy_; }  // a transaction is under way

  // start_*: encode, send, and arm the expected replies; false if busy, or it
  // does not fit, or an argument is invalid (last_error() says which).
  bool start_ping(uint8_t id);  // broadcast: collects up to MAX_REPLIES answers from any ID
  bool start_read(uint8_t id, const Entry& e);
  bool start_read(uint8_t id, uint16_t addr, uint16_t len);
  bool start_write(uint8_t id, const Entry& e, int32_t value);
  bool start_write(uint8_t id, uint16_t addr, const uint8_t* data, uint16_t len);
  bool start_reg_write(uint8_t id, const Entry& e, int32_t value);
  bool start_reg_write(uint8_t id, uint16_t addr, const uint8_t* data, uint16_t len);
  bool start_action(uint8_t id);
  bool start_reboot(uint8_t id);
  bool start_factory_reset(uint8_t id, uint8_t option);
  bool start_clear_multi_turn(uint8_t id);
  bool start_sync_read(const Entry& e, const uint8_t* ids, uint8_t n);
  bool start_sync_read(uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n);
  // Fast Sync Read (0x8A): the same request, one combined reply (actuator
  // firmware 45 on); len at most MAX_FAST_DATA. Each actuator's result is
  // judged from its own section (dxl_fast.h).
  bool start_fast_sync_read(const Entry& e, const uint8_t* ids, uint8_t n);
  bool start_fast_sync_read(uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n);
  bool start_sync_write(const Entry& e, const uint8_t* ids, const int32_t* values, uint8_t n);
  bool start_sync_write(uint16_t addr, uint16_t len, const uint8_t* ids, const uint8_t* data,
                        uint8_t n);
  // The typed Sync Write and, right behind it in one transaction, a Sync
  // Read (read_inst SYNC_READ) or Fast Sync Read of addr/len from rids: the
  // periodic exchange of a control cycle. Its replies are the read's.
  bool start_sync_write_then_read(const Entry& e, const uint8_t* ids, const int32_t* values, uint8_t n,
                                  uint8_t read_inst, uint16_t addr, uint16_t len, const uint8_t* rids,
                                  uint8_t rn);
  bool start_bulk_read(const BulkReadItem* items, uint8_t n);
  bool start_bulk_write(const BulkWriteItem* items, uint8_t n);

  // Drain the port, decode, check deadlines; true once the transaction is complete.
  bool poll();
  // Give up the transaction now: pending replies become time-outs.
  void abort();

  uint8_t reply_count() const { return n_; }  // replies expected by the last transaction
  const Reply& reply(uint8_t i) const { return replies_[i < MAX_REPLIES ? i : 0]; }  // in the order requested
  // The reply from this ID in the last transaction, or null.
  const Reply* reply_from(uint8_t id) const;
  bool all_ok() const;  // every expected reply is REPLY_OK (true when none was expected)

  MasterError last_error() const { return last_error_; }
  const MasterStats& stats() const { return stats_; }
  void reset_stats();
  uint32_t last_duration_us() const { return last_duration_us_; }  // start to completion
  const StatusDecoder& decoder() const { return decoder_; }
  const FastReplyDecoder& fast_decoder() const { return fast_dec_; }

  // Wire time of n bytes at baud bit/s, 10 bit times per byte, rounded up.
  static uint32_t wire_time_us(uint32_t bytes, uint32_t baud);
  // Bytes of a status packet carrying n parameters with the worst-case stuffing.
  static uint32_t status_bytes(uint16_t n);
  // Bytes of the combined reply to a Fast Sync Read of len bytes from n actuators.
  static uint32_t fast_status_bytes(uint16_t len, uint8_t n);

 private:
  bool refuse(MasterError e);
  bool precheck();
  void arm();
  bool launch(size_t len);
  bool launch_from(const uint8_t* packet, size_t len);
  void begin_tx(uint32_t now);
  void early(uint8_t j, const StatusPacket& p);
  void drop_early_after(uint8_t j);
  void expire(uint32_t now);
  void uncount(ReplyStatus s);
  void expect(uint8_t id, uint16_t len);
  bool replies_to_unicast(uint8_t inst) const;
  void push_tx(uint32_t now);
  void on_event(StatusDecoder::Event ev, uint32_t now);
  bool take_fast_in_order(uint32_t now);
  void on_fast(FastReplyDecoder::Event ev, uint32_t now);
  void answered(uint8_t j, const StatusPacket& p, uint32_t now);
  void fill(uint8_t i, const StatusPacket& p);
  void fill_slot(uint8_t i, uint8_t id, uint8_t error, const uint8_t* params, uint16_t param_len);
  size_t take_in_turn(const uint8_t* buf, size_t n, uint32_t now);
  void settle(uint8_t i, ReplyStatus s);
  uint32_t slot_us(uint8_t i) const;
  uint32_t wait_end() const;
  void finish(uint32_t now);
  bool start_write_like(uint8_t inst, uint8_t id, uint16_t addr, const uint8_t* data,
                        uint16_t len);
  bool cached_request(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n) const;
  bool start_group_read(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n);
  bool launch_read(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n, bool cached);
  MasterError check_read(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n,
                         bool* cached) const;
  void expect_read(uint8_t inst, uint16_t len, const uint8_t* ids, uint8_t n);
  void keep_request(uint8_t inst, uint16_t addr, uint16_t len, const uint8_t* ids, uint8_t n,
                    const uint8_t* packet, size_t size);
  bool encode_typed_sync_write(const Entry& e, const uint8_t* ids, const int32_t* values, uint8_t n,
                               size_t* size);
  bool start_bare(uint8_t inst, uint8_t id);

  Port& port_;
  StatusDecoder decoder_;
  FastReplyDecoder fast_dec_;
  bool fast_;  // the transaction under way is a Fast Sync Read
  uint8_t tx_[DXL_MAX_TX_PACKET];
  const uint8_t* tx_src_;  // the packet being sent: tx_, or the kept request req_
  size_t tx_len_, tx_done_;
  Reply replies_[MAX_REPLIES];
  bool early_[MAX_REPLIES];   // answered before the slots ahead of it (only while none has answered in turn)
  ExpectedStatus want_[MAX_REPLIES];  // each slot's reply: its length, and header for take_in_turn()
  uint8_t n_, cur_;
  bool busy_, tx_complete_, any_id_;
  bool any_early_;  // some early_[i] is set
  ReplyStatus slot_fault_;  // a broken packet seen while waiting for reply cur_
  uint32_t return_delay_us_, margin_us_;
  uint8_t level_;
  uint32_t baud_;
  uint32_t line_free_;  // when the bus is expected to be idle again (end of our last byte)
  bool line_known_;
  uint32_t t_start_, ref_, tx_deadline_, window_end_;
  uint32_t last_duration_us_;
  MasterError last_error_;
  MasterStats stats_;
  // The last Sync Read / Fast Sync Read request encoded (the periodic read
  // is the same packet every control cycle): its arguments and bytes.
  uint8_t req_inst_, req_n_;
  uint16_t req_addr_, req_len_;
  uint8_t req_ids_[MAX_REPLIES];
  uint8_t req_[32];
  uint8_t req_size_;  // 0: none kept
  // The typed Sync Write of the last cycle: its ID list (checked then) and
  // the CRC of its header, which stays the same while the list and entry do
  uint8_t wr_ids_[MAX_REPLIES];
  uint8_t wr_n_;       // 0: none kept
  uint16_t wr_addr_;
  uint8_t wr_size_;
  uint16_t wr_head_crc_;
};

}  // namespace dxl

#endif
