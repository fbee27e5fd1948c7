// The simulated servo bus: wire timing, instruction parsing, four XH430s.
#include "fake_bus.h"

#include <stdio.h>
#include <string.h>

#include "dxl_packet.h"

namespace chaintest {

namespace {

// Wrap-safe "a is at or after b" on the microsecond clock.
bool at_or_after(uint32_t a, uint32_t b) { return static_cast<int32_t>(a - b) >= 0; }

uint32_t later_of(uint32_t a, uint32_t b) { return at_or_after(a, b) ? a : b; }

// The X series Baud Rate register, written out independently of dxl_table.
const uint32_t kBaudTable[8] = {9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000};

int baud_reg_of(uint32_t baud) {
  for (int i = 0; i < 8; ++i)
    if (kBaudTable[i] == baud) return i;
  return -1;
}

// Entries a Write may address: start address and size (read-only ones absent).
struct Writable {
  uint16_t addr;
  uint8_t size;
};
const Writable kWritable[] = {{7, 1},   {8, 1},   {9, 1},   {10, 1},  {11, 1},  {12, 1},
                              {13, 1},  {20, 4},  {24, 4},  {31, 1},  {32, 2},  {34, 2},
                              {36, 2},  {38, 2},  {44, 4},  {48, 4},  {52, 4},  {63, 1},
                              {64, 1},  {65, 1},  {68, 1},  {76, 2},  {78, 2},  {80, 2},
                              {82, 2},  {84, 2},  {88, 2},  {90, 2},  {98, 1},  {100, 2},
                              {102, 2}, {104, 4}, {108, 4}, {112, 4}, {116, 4}};

// RAM at power-on (XH430-W210 e-manual): the gains, Goal PWM = PWM Limit.
void ram_power_on(Servo& s) {
  memset(s.table + A_TORQUE, 0, TABLE_SIZE - A_TORQUE);
  s.table[A_SRL] = 2;
  s.put16(76, 1920);  // Velocity I Gain
  s.put16(78, 100);   // Velocity P Gain
  s.put16(A_POS_P_GAIN, 900);
  s.put16(A_GOAL_PWM, s.u16(A_PWM_LIMIT));
}

// Result codes of the status error byte (dynamixel-xh430.md).
const uint8_t R_INSTRUCTION = 2, R_RANGE = 4, R_LENGTH = 5, R_LIMIT = 6, R_ACCESS = 7;

int32_t le(const uint8_t* p, uint16_t n) {
  uint32_t v = 0;
  for (uint16_t i = 0; i < n && i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  return static_cast<int32_t>(v);  // 1- and 2-byte entries the chain writes are unsigned
}

}  // namespace

uint16_t ref_crc16(const uint8_t* d, size_t n) {
  uint16_t c = 0;
  for (size_t i = 0; i < n; ++i) {
    c = static_cast<uint16_t>(c ^ (d[i] << 8));
    for (int k = 0; k < 8; ++k)
      c = (c & 0x8000) ? static_cast<uint16_t>((c << 1) ^ 0x8005) : static_cast<uint16_t>(c << 1);
  }
  return c;
}

uint32_t wire_us(uint32_t bytes, uint32_t baud) {
  if (baud == 0) return 0;
  uint64_t bit_us = static_cast<uint64_t>(bytes) * 10u * 1000000u;
  return static_cast<uint32_t>((bit_us + baud - 1) / baud);
}

int32_t Servo::i32(uint16_t a) const { return le(table + a, 4); }

void Servo::put32(uint16_t a, int32_t v) {
  uint32_t u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) table[a + i] = static_cast<uint8_t>(u >> (8 * i));
}

FakeBus::FakeBus(uint32_t baud)
    : tx_capacity(SIZE_MAX), now(1000), boot_us(100000), bad_packets(0), garbage_bytes(0),
      last_reply_end(0), baud_(baud), line_busy_until_(0) {
  factory(baud, 250);
}

void FakeBus::factory(uint32_t baud, uint8_t rdt_reg) {
  for (uint8_t i = 0; i < 8; ++i) {
    Servo& s = servos_[i];
    memset(&s, 0, sizeof s);
    s.id = static_cast<uint8_t>(i + 1);
    s.present = i < 4;
    s.table[A_MODEL] = 1010 & 0xFF;
    s.table[A_MODEL + 1] = 1010 >> 8;
    s.table[A_FIRMWARE] = 46;
    s.table[A_ID] = s.id;
    s.table[A_BAUD] = static_cast<uint8_t>(baud_reg_of(baud) < 0 ? 1 : baud_reg_of(baud));
    s.table[A_RDT] = rdt_reg;
    s.table[A_OPERATING_MODE] = 3;
    s.table[A_SECONDARY_ID] = 255;
    s.table[A_PROTOCOL] = 2;
    s.table[A_TEMP_LIMIT] = 80;
    s.put16(A_PWM_LIMIT, 885);
    s.put16(A_CURRENT_LIMIT, 648);
    s.put32(A_VELOCITY_LIMIT, 360);
    s.put32(A_MAX_POS, 4095);
    s.put32(A_MIN_POS, 0);
    s.table[A_SHUTDOWN] = 52;
    ram_power_on(s);
    s.raw = i == 3 ? 500 : 2048;  // the gripper near its open end, the joints at 0 deg
    // A stale goal, far from where the horn is: torque on without writing
    // the goal first would jump to it.
    s.put32(A_GOAL, 100);
    s.listen_baud = baud;
  }
}

Servo& FakeBus::servo(uint8_t id) { return servos_[(id >= 1 && id <= 8 ? id : 1) - 1]; }

void FakeBus::plug(uint8_t id, uint32_t baud) {
  Servo& s = servo(id);
  s.present = true;
  s.listen_baud = baud;
  s.table[A_BAUD] = static_cast<uint8_t>(baud_reg_of(baud));
}

bool FakeBus::set_baud(uint32_t b) {
  for (size_t i = 0; i < forbidden_.size(); ++i)
    if (forbidden_[i] == b) return false;
  if (b == 0) return false;
  baud_ = b;
  port_bauds.push_back(std::make_pair(now, b));
  return true;
}

void FakeBus::check_collision(uint32_t start, uint32_t end, const char* what, uint8_t id) {
  const std::vector<Span>& other = id == 0 ? replies_ : sends_;
  for (size_t i = 0; i < other.size(); ++i) {
    const Span& o = other[i];
    if (static_cast<int32_t>(o.start - end) < 0 && static_cast<int32_t>(o.end - start) > 0) {
      char text[160];
      snprintf(text, sizeof text, "%s [%u, %u) us overlaps %s of ID %u [%u, %u)", what, start, end,
               id == 0 ? "the reply" : "our instruction", id == 0 ? o.id : id, o.start, o.end);
      collisions.push_back(text);
    }
  }
}

size_t FakeBus::write(const uint8_t* data, size_t len) {
  if (len == 0 || data == nullptr) return 0;
  uint32_t start = later_of(now, line_busy_until_);
  size_t k = len;
  if (tx_capacity != SIZE_MAX) {
    size_t queued = 0;
    if (static_cast<int32_t>(line_busy_until_ - now) > 0)
      queued = static_cast<size_t>(
          (static_cast<uint64_t>(line_busy_until_ - now) * baud_ + 9999999u) / 10000000u);
    size_t room = queued >= tx_capacity ? 0 : tx_capacity - queued;
    if (k > room) k = room;
    if (k == 0) return 0;
  }
  for (size_t i = 0; i < k; ++i) {
    tx_.push_back(data[i]);
    tx_end_.push_back(start + wire_us(static_cast<uint32_t>(i + 1), baud_));
  }
  uint32_t end = start + wire_us(static_cast<uint32_t>(k), baud_);
  check_collision(start, end, "our instruction", 0);
  // forget spans long past, so the lists stay short
  for (size_t i = replies_.size(); i-- > 0;)
    if (static_cast<int32_t>(start - replies_[i].end) > 1000000) replies_.erase(replies_.begin() + i);
  for (size_t i = sends_.size(); i-- > 0;)
    if (static_cast<int32_t>(start - sends_[i].end) > 1000000) sends_.erase(sends_.begin() + i);
  Span sp = {start, end, 0};
  sends_.push_back(sp);
  line_busy_until_ = end;
  parse(baud_);
  return k;
}

size_t FakeBus::read(uint8_t* data, size_t cap) {
  size_t n = 0;
  while (n < cap && !rx_.empty() && at_or_after(now, rx_.front().t)) {
    const RxByte& b = rx_.front();
    // a byte sent at another rate arrives as noise
    data[n++] = b.baud == baud_ ? b.b : static_cast<uint8_t>(b.b ^ 0xA5);
    rx_.pop_front();
  }
  return n;
}

void FakeBus::discard_input() {
  while (!rx_.empty() && at_or_after(now, rx_.front().t)) rx_.pop_front();
}

// Cut complete instruction packets off the transmit stream and act on them.
void FakeBus::parse(uint32_t baud) {
  static const uint8_t kHeader[4] = {0xFF, 0xFF, 0xFD, 0x00};
  for (;;) {
    size_t have = tx_.size() < 4 ? tx_.size() : 4;
    bool header = true;
    for (size_t i = 0; i < have; ++i) header = header && tx_[i] == kHeader[i];
    if (!header) {
      ++garbage_bytes;
      tx_.erase(tx_.begin());
      tx_end_.erase(tx_end_.begin());
      continue;
    }
    if (tx_.size() < 7) return;
    uint16_t len = static_cast<uint16_t>(tx_[5] | (tx_[6] << 8));
    if (len < 3 || len > 1000) {
      ++bad_packets;
      tx_.erase(tx_.begin());
      tx_end_.erase(tx_end_.begin());
      continue;
    }
    size_t total = 7u + len;
    if (tx_.size() < total) return;
    uint32_t t_end = tx_end_[total - 1];
    uint16_t crc = ref_crc16(tx_.data(), total - 2);
    uint16_t got = static_cast<uint16_t>(tx_[total - 2] | (tx_[total - 1] << 8));
    bool ok = crc == got;
    Bytes params;
    for (size_t j = 8; ok && j < total - 2; ++j) {
      params.push_back(tx_[j]);
      size_t n = params.size();
      if (n >= 3 && params[n - 3] == 0xFF && params[n - 2] == 0xFF && params[n - 1] == 0xFD) {
        // FF FF FD in the data must be followed by the stuffing FD
        if (j + 1 < total - 2 && tx_[j + 1] == 0xFD) ++j;
        else ok = false;
      }
    }
    uint8_t id = tx_[4];
    uint8_t inst = tx_[7];
    tx_.erase(tx_.begin(), tx_.begin() + static_cast<long>(total));
    tx_end_.erase(tx_end_.begin(), tx_end_.begin() + static_cast<long>(total));
    if (!ok) {
      ++bad_packets;
      continue;
    }
    PacketRec rec;
    rec.t_end = t_end;
    rec.baud = baud;
    rec.id = id;
    rec.inst = inst;
    rec.params = params;
    packets.push_back(rec);
    on_packet(t_end, baud, id, inst, params);
  }
}

// Whether s receives a packet that ended at t, sent at baud.
bool FakeBus::hears(Servo& s, uint32_t t, uint32_t baud) {
  if (!s.present) return false;
  if (s.booting) {
    if (!at_or_after(t, s.boot_until)) return false;
    s.booting = false;
  }
  if (s.switch_pending && at_or_after(t, s.switch_at)) {
    s.listen_baud = s.next_baud;
    s.switch_pending = false;
  }
  return s.listen_baud == baud;
}

// A packet for s arrived at t: the bus watchdog fires first if the gap was too long.
void FakeBus::feed_watchdog(Servo& s, uint32_t t) {
  int8_t wd = s.watchdog();
  if (wd > 0 && t - s.last_heard > static_cast<uint32_t>(wd) * 20000u) s.table[A_WATCHDOG] = 0xFF;
  s.last_heard = t;
}

bool FakeBus::replies_to(const Servo& s, uint8_t inst) const {
  uint8_t level = s.table[A_SRL];
  if (inst == I_PING) return true;
  if (inst == I_READ || inst == I_SYNC_READ || inst == I_FAST_SYNC_READ) return level >= 1;
  return level >= 2;
}

void FakeBus::reply(Servo& s, uint32_t* cursor, uint8_t error, const Bytes* params,
                    uint16_t slot_len) {
  uint32_t start = *cursor + 2u * s.table[A_RDT];
  if (params == nullptr || s.drop > 0) {
    if (params != nullptr) --s.drop;
    *cursor = start + wire_us(11u + slot_len, s.listen_baud);
    return;
  }
  if (s.table[A_HW_ERROR] != 0) error = static_cast<uint8_t>(error | 0x80);
  uint8_t pkt[400];
  uint16_t n_params = static_cast<uint16_t>(params->size());
  size_t n = dxl::encode_status(pkt, sizeof pkt, s.id, error, n_params ? params->data() : nullptr,
                                n_params);
  if (n == 0) return;
  if (s.corrupt > 0) {
    --s.corrupt;
    pkt[n - 1] ^= 0x5A;
  }
  for (size_t k = 0; k < n; ++k) {
    RxByte b = {start + wire_us(static_cast<uint32_t>(k + 1), s.listen_baud), pkt[k], s.listen_baud};
    rx_.push_back(b);
  }
  uint32_t end = start + wire_us(static_cast<uint32_t>(n), s.listen_baud);
  check_collision(start, end, "reply", s.id);
  Span sp = {start, end, s.id};
  replies_.push_back(sp);
  last_reply_end = end;
  *cursor = end;
}

uint8_t FakeBus::do_write(Servo& s, uint32_t t, uint16_t addr, const uint8_t* data, uint16_t len,
                          bool sync) {
  WriteRec rec = {t, s.id, addr, static_cast<uint8_t>(len), len <= 4 ? le(data, len) : 0, 0, sync};
  const Writable* w = nullptr;
  for (size_t i = 0; i < sizeof kWritable / sizeof kWritable[0]; ++i)
    if (kWritable[i].addr == addr) w = &kWritable[i];
  int32_t v = rec.value;
  uint8_t result = 0;
  if (w == nullptr) result = R_ACCESS;
  else if (w->size != len) result = R_LENGTH;
  else if (s.refuse_addr != 0 && s.refuse_addr == addr) result = s.refuse_addr_result;
  else if (addr < A_TORQUE && s.torque()) result = R_ACCESS;  // EEPROM is locked while torque is on
  else if (addr == A_BAUD && v > 7) result = R_RANGE;
  else if (addr == A_RDT && v > 254) result = R_RANGE;
  else if (addr == A_OPERATING_MODE && v != 0 && v != 1 && v != 3 && v != 4 && v != 5 && v != 16)
    result = R_RANGE;
  else if (addr == A_TORQUE && v > 1) result = R_RANGE;
  else if (addr == A_SRL && v > 2) result = R_RANGE;
  else if (addr == A_WATCHDOG && v > 127) result = R_RANGE;
  else if ((addr == A_MIN_POS || addr == A_MAX_POS) && (v < 0 || v > 4095)) result = R_RANGE;
  else if (addr == A_HOMING && (v < -1044479 || v > 1044479)) result = R_RANGE;
  else if (addr == A_SECONDARY_ID && v > 252 && v != 255) result = R_RANGE;
  else if (addr == A_PWM_LIMIT && v > 885) result = R_RANGE;
  else if (addr == A_GOAL_PWM && (int16_t)v > (int16_t)s.u16(A_PWM_LIMIT)) result = R_RANGE;
  else if (addr == A_GOAL && s.watchdog() < 0) result = R_RANGE;  // fired: goals refused until 0 is written
  else if (addr == A_GOAL && s.table[A_OPERATING_MODE] == 3 &&
           (v < s.i32(A_MIN_POS) || v > s.i32(A_MAX_POS)))
    result = R_LIMIT;
  rec.result = result;
  writes.push_back(rec);
  if (result != 0) return result;

  if (s.forget_addr != 0 && s.forget_addr == addr) return 0;  // "ok", and nothing stored
  memcpy(s.table + addr, data, len);
  if (addr == A_TORQUE && v == 1) {
    s.torque_jump = s.goal() - s.present_position();
    s.raw = s.goal() - s.i32(A_HOMING);  // the horn goes to its goal (instantly, here)
  } else if (addr == A_GOAL && s.torque()) {
    s.raw = v - s.i32(A_HOMING);
  } else if (addr == A_BAUD && !s.stuck_baud) {
    s.next_baud = kBaudTable[v];
    s.switch_at = t;  // moved to the end of the reply by the caller
    s.switch_pending = true;
  } else if (addr == A_WATCHDOG) {
    s.last_heard = t;
  }
  return 0;
}

void FakeBus::do_reboot(Servo& s, uint32_t t) {
  int32_t present = s.present_position();
  ram_power_on(s);  // RAM to power-on values
  s.put32(A_GOAL, present);
  s.booting = true;
  s.boot_until = t + boot_us;
}

void FakeBus::on_packet(uint32_t t, uint32_t baud, uint8_t id, uint8_t inst, const Bytes& params) {
  const Bytes none;
  uint32_t cursor = t;
  switch (inst) {
    case I_PING:
      for (uint8_t i = 0; i < 8; ++i) {
        Servo& s = servos_[i];
        if ((id != BROADCAST && s.id != id) || !hears(s, t, baud)) continue;
        feed_watchdog(s, t);
        if (s.refuse > 0) {
          --s.refuse;
          reply(s, &cursor, s.refuse_result, &none, 0);
          continue;
        }
        Bytes p;
        p.push_back(s.table[A_MODEL]);
        p.push_back(s.table[A_MODEL + 1]);
        p.push_back(s.table[A_FIRMWARE]);
        reply(s, &cursor, 0, &p, 3);
      }
      return;
    case I_READ: {
      if (id == BROADCAST || params.size() != 4) return;
      Servo& s = servo(id);
      if (id > 8 || !hears(s, t, baud)) return;
      feed_watchdog(s, t);
      uint16_t addr = static_cast<uint16_t>(params[0] | (params[1] << 8));
      uint16_t len = static_cast<uint16_t>(params[2] | (params[3] << 8));
      s.put32(A_PRESENT, s.present_position());
      s.table[A_CURRENT] = static_cast<uint8_t>(s.current & 0xFF);
      s.table[A_CURRENT + 1] = static_cast<uint8_t>((s.current >> 8) & 0xFF);
      if (s.refuse > 0) {
        --s.refuse;
        reply(s, &cursor, s.refuse_result, &none, 0);
      } else if (addr + len > TABLE_SIZE) {
        reply(s, &cursor, R_LENGTH, &none, 0);
      } else if (replies_to(s, I_READ)) {
        Bytes p(s.table + addr, s.table + addr + len);
        reply(s, &cursor, 0, &p, len);
      }
      return;
    }
    case I_WRITE:
    case I_REBOOT:
      for (uint8_t i = 0; i < 8; ++i) {
        Servo& s = servos_[i];
        if ((id != BROADCAST && s.id != id) || !hears(s, t, baud)) continue;
        feed_watchdog(s, t);
        bool answer = id != BROADCAST && replies_to(s, inst);
        uint8_t result = 0;
        if (s.refuse > 0) {
          --s.refuse;
          result = s.refuse_result;
        } else if (inst == I_WRITE) {
          if (params.size() < 3) result = R_LENGTH;
          else {
            uint16_t addr = static_cast<uint16_t>(params[0] | (params[1] << 8));
            result = do_write(s, t, addr, params.data() + 2, static_cast<uint16_t>(params.size() - 2), false);
            if (s.drop_reply_to != 0 && s.drop_reply_to == addr) {
              s.drop_reply_to = 0;
              ++s.drop;
            }
          }
        }
        if (answer) reply(s, &cursor, result, &none, 0);
        if (s.switch_pending) s.switch_at = cursor;  // a new rate only after the reply
        if (inst == I_REBOOT && result == 0) do_reboot(s, cursor);
      }
      return;
    case I_SYNC_READ: {
      if (id != BROADCAST || params.size() < 5) return;
      uint16_t addr = static_cast<uint16_t>(params[0] | (params[1] << 8));
      uint16_t len = static_cast<uint16_t>(params[2] | (params[3] << 8));
      for (size_t k = 4; k < params.size(); ++k) {
        uint8_t who = params[k];
        Servo* s = who >= 1 && who <= 8 ? &servo(who) : nullptr;
        if (s == nullptr || !hears(*s, t, baud)) {
          cursor += wire_us(11u + len, baud);  // its slot passes in silence
          continue;
        }
        feed_watchdog(*s, t);
        s->put32(A_PRESENT, s->present_position());
        s->table[A_CURRENT] = static_cast<uint8_t>(s->current & 0xFF);
        s->table[A_CURRENT + 1] = static_cast<uint8_t>((s->current >> 8) & 0xFF);
        if (s->refuse > 0) {
          --s->refuse;
          reply(*s, &cursor, s->refuse_result, &none, 0);
        } else if (addr + len > TABLE_SIZE) {
          reply(*s, &cursor, R_LENGTH, &none, 0);
        } else {
          Bytes p(s->table + addr, s->table + addr + len);
          reply(*s, &cursor, 0, &p, len);
        }
      }
      return;
    }
    case I_FAST_SYNC_READ:
      if (id == BROADCAST && params.size() >= 5) fast_sync_read(t, baud, params, cursor);
      return;
    case I_SYNC_WRITE: {
      if (id != BROADCAST || params.size() < 4) return;
      uint16_t addr = static_cast<uint16_t>(params[0] | (params[1] << 8));
      uint16_t len = static_cast<uint16_t>(params[2] | (params[3] << 8));
      if (len == 0) return;
      for (size_t k = 4; k + 1 + len <= params.size(); k += 1u + len) {
        uint8_t who = params[k];
        if (who < 1 || who > 8) continue;
        Servo& s = servo(who);
        if (!hears(s, t, baud)) continue;
        feed_watchdog(s, t);
        do_write(s, t, addr, params.data() + k + 1, len, true);
      }
      return;
    }
    default:
      if (id >= 1 && id <= 8 && hears(servo(id), t, baud)) reply(servo(id), &cursor, R_INSTRUCTION, &none, 0);
      return;
  }
}

size_t FakeBus::count(uint8_t inst, uint8_t id) const {
  size_t n = 0;
  for (size_t i = 0; i < packets.size(); ++i)
    if (packets[i].inst == inst && (id == 0 || packets[i].id == id)) ++n;
  return n;
}

std::vector<WriteRec> FakeBus::writes_to(uint16_t addr, uint8_t id) const {
  std::vector<WriteRec> out;
  for (size_t i = 0; i < writes.size(); ++i)
    if (writes[i].addr == addr && (id == 0 || writes[i].id == id)) out.push_back(writes[i]);
  return out;
}

int FakeBus::first_write(uint8_t id, uint16_t addr, int32_t value) const {
  for (size_t i = 0; i < writes.size(); ++i)
    if (writes[i].id == id && writes[i].addr == addr && writes[i].value == value) return static_cast<int>(i);
  return -1;
}

int FakeBus::last_write(uint8_t id, uint16_t addr) const {
  for (size_t i = writes.size(); i-- > 0;)
    if (writes[i].id == id && writes[i].addr == addr) return static_cast<int>(i);
  return -1;
}

}  // namespace chaintest

namespace chaintest {

// The first actuator that answers sends the header after its Return Delay
// Time; each next one follows the section before it. A missing or silent
// actuator's section is simply not on the line; a later one's CRC covers
// only what was.
void FakeBus::fast_sync_read(uint32_t t, uint32_t baud, const Bytes& params, uint32_t cursor) {
  uint16_t addr = static_cast<uint16_t>(params[0] | (params[1] << 8));
  uint16_t len = static_cast<uint16_t>(params[2] | (params[3] << 8));
  size_t count = params.size() - 4;
  Bytes line;  // every byte on the line so far, as the actuators heard it
  for (size_t k = 4; k < params.size(); ++k) {
    uint8_t who = params[k];
    Servo* s = who >= 1 && who <= 8 ? &servo(who) : nullptr;
    uint32_t own = static_cast<uint32_t>(len) + 4u + (line.empty() ? 8u : 0u);
    if (s == nullptr || !hears(*s, t, baud) || s->table[A_FIRMWARE] < FAST_SYNC_FIRMWARE ||
        !replies_to(*s, I_FAST_SYNC_READ)) {
      cursor += wire_us(own, baud);  // its slot passes in silence
      continue;
    }
    feed_watchdog(*s, t);
    s->put32(A_PRESENT, s->present_position());
    s->table[A_CURRENT] = static_cast<uint8_t>(s->current & 0xFF);
    s->table[A_CURRENT + 1] = static_cast<uint8_t>((s->current >> 8) & 0xFF);
    uint32_t start = cursor + (line.empty() ? 2u * s->table[A_RDT] : 0u);
    Bytes sec;
    if (line.empty()) {
      uint32_t field = 1u + static_cast<uint32_t>(count) * (len + 4u);
      sec = Bytes{0xFF, 0xFF, 0xFD, 0x00, BROADCAST, static_cast<uint8_t>(field & 0xFF),
                  static_cast<uint8_t>(field >> 8), I_STATUS};
    }
    uint8_t err = 0;
    if (s->refuse > 0) {
      --s->refuse;
      err = s->refuse_result;
    } else if (addr + len > TABLE_SIZE) {
      err = R_LENGTH;
    }
    if (s->table[A_HW_ERROR] != 0) err = static_cast<uint8_t>(err | 0x80);
    sec.push_back(err);
    sec.push_back(s->id);
    for (uint16_t i = 0; i < len; ++i)
      sec.push_back((err & 0x7F) == 0 ? s->table[addr + i] : 0);
    Bytes mine = line;  // its CRC covers what it heard and what it sends
    mine.insert(mine.end(), sec.begin(), sec.end());
    uint16_t c = ref_crc16(mine.data(), mine.size());
    sec.push_back(static_cast<uint8_t>(c & 0xFF));
    sec.push_back(static_cast<uint8_t>(c >> 8));
    uint32_t end = start + wire_us(static_cast<uint32_t>(sec.size()), s->listen_baud);
    if (s->drop > 0) {  // lost on the line: nobody hears it
      --s->drop;
      cursor = end;
      continue;
    }
    if (s->corrupt > 0) {  // hit on the line: everyone after hears it wrong too
      --s->corrupt;
      sec[sec.size() - 3] ^= 0x5A;
    }
    for (size_t i = 0; i < sec.size(); ++i) {
      RxByte b = {start + wire_us(static_cast<uint32_t>(i + 1), s->listen_baud), sec[i], s->listen_baud};
      rx_.push_back(b);
    }
    line.insert(line.end(), sec.begin(), sec.end());
    check_collision(start, end, "reply", s->id);
    Span sp = {start, end, s->id};
    replies_.push_back(sp);
    last_reply_end = end;
    cursor = end;
  }
}

}  // namespace chaintest
