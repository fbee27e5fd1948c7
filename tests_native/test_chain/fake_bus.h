// A fake RS-485 servo bus for the chain tests: a dxl::Port whose write()
// parses Protocol 2.0 instruction packets (header, ID, length, instruction,
// unstuffed parameters, CRC) and answers them as four simulated XH430-W210
// actuators would, on a fake microsecond clock. Every byte has a wire time
// (10 bit times at the port's rate): a packet reaches the actuators when its
// last byte is on the wire, and a reply's bytes become readable one by one
// after the actuator's Return Delay Time. Overlap of our transmission with an
// actuator's is recorded as a collision.
//
// Simulated per actuator: a 148-byte control table (the entries the chain
// touches), EEPROM locked while torque is on, Baud Rate taking effect after
// the reply, Homing Offset added to the encoder position, Min/Max Position
// Limits on goals, Status Return Level, Reboot (RAM reset, boot time), the
// bus watchdog, and the alert bit of a latched hardware error.
// Fast Sync Read (firmware 45 on): one packet, each actuator appends its
// section and a CRC over everything it heard on the line.
// Fault injection: drop or corrupt the next k replies of an ID, remove an ID,
// answer with a result code, refuse to change baud, a wrong model number,
// acknowledge a write without storing it; the Present Current it shows.
#ifndef CHAIN_FAKE_BUS_H
#define CHAIN_FAKE_BUS_H

#include <stddef.h>
#include <stdint.h>

#include <deque>
#include <string>
#include <vector>

#include "dxl_port.h"

namespace chaintest {

typedef std::vector<uint8_t> Bytes;

// Control table addresses used by the simulation (dynamixel-xh430.md).
enum Addr : uint16_t {
  A_MODEL = 0,
  A_FIRMWARE = 6,
  A_ID = 7,
  A_BAUD = 8,
  A_RDT = 9,
  A_DRIVE_MODE = 10,
  A_OPERATING_MODE = 11,
  A_SECONDARY_ID = 12,
  A_PROTOCOL = 13,
  A_HOMING = 20,
  A_TEMP_LIMIT = 31,
  A_PWM_LIMIT = 36,
  A_CURRENT_LIMIT = 38,
  A_VELOCITY_LIMIT = 44,
  A_MAX_POS = 48,
  A_MIN_POS = 52,
  A_SHUTDOWN = 63,
  A_TORQUE = 64,
  A_LED = 65,
  A_SRL = 68,
  A_HW_ERROR = 70,
  A_POS_D_GAIN = 80,
  A_POS_I_GAIN = 82,
  A_POS_P_GAIN = 84,
  A_FF2_GAIN = 88,
  A_FF1_GAIN = 90,
  A_WATCHDOG = 98,
  A_GOAL_PWM = 100,
  A_CURRENT = 126,
  A_PROFILE_ACC = 108,
  A_PROFILE_VEL = 112,
  A_GOAL = 116,
  A_PRESENT = 132,
  TABLE_SIZE = 148
};

// Protocol 2.0 instruction bytes, written out here so the fake shares nothing
// with the firmware's encoder.
enum Inst : uint8_t {
  I_PING = 0x01,
  I_READ = 0x02,
  I_WRITE = 0x03,
  I_REBOOT = 0x08,
  I_STATUS = 0x55,
  I_SYNC_READ = 0x82,
  I_SYNC_WRITE = 0x83,
  I_FAST_SYNC_READ = 0x8A
};

// Fast Sync Read exists from this Firmware Version on (X430, e-manual).
const uint8_t FAST_SYNC_FIRMWARE = 45;

const uint8_t BROADCAST = 0xFE;

// Reference CRC-16 (poly 0x8005, init 0, MSB first), one bit at a time.
uint16_t ref_crc16(const uint8_t* d, size_t n);

// Wire time of n bytes at baud, 10 bit times each, rounded up to whole microseconds.
uint32_t wire_us(uint32_t bytes, uint32_t baud);

// One simulated actuator.
struct Servo {
  uint8_t id;
  bool present;            // false: unplugged, hears and answers nothing
  uint8_t table[TABLE_SIZE];
  int32_t raw;             // encoder position before the Homing Offset
  uint32_t listen_baud;    // the rate it receives at now
  uint32_t next_baud;      // a Baud Rate write switches to this ...
  uint32_t switch_at;      // ... from this time on (after its reply)
  bool switch_pending;
  uint32_t boot_until;     // deaf while it restarts after a Reboot
  bool booting;
  uint32_t last_heard;     // last packet that concerned it (bus watchdog)
  int32_t torque_jump;     // goal - present when torque was last enabled

  // faults
  int drop;                // the next k replies are lost on the wire (instruction executed)
  int corrupt;             // the next k replies carry a wrong CRC (instruction executed);
                           // in a Fast Sync Read, a data byte hit on the wire instead
  int refuse;              // the next k instructions are refused with refuse_result
  uint8_t refuse_result;
  bool stuck_baud;         // acknowledges a Baud Rate write but keeps its rate
  uint16_t drop_reply_to;  // the reply to the next Write of this address is lost (0: none)
  uint16_t refuse_addr;    // Writes of this address are refused with refuse_addr_result (0: none)
  uint8_t refuse_addr_result;
  uint16_t forget_addr;    // Writes of this address are acknowledged but not stored (0: none)
  int16_t current;         // Present Current a read shows (2.69 mA units)

  uint8_t u8(uint16_t a) const { return table[a]; }
  int32_t i32(uint16_t a) const;
  uint16_t u16(uint16_t a) const { return static_cast<uint16_t>(table[a] | (table[a + 1] << 8)); }
  void put16(uint16_t a, uint16_t v) {
    table[a] = static_cast<uint8_t>(v);
    table[a + 1] = static_cast<uint8_t>(v >> 8);
  }
  void put32(uint16_t a, int32_t v);
  int32_t present_position() const { return raw + i32(A_HOMING); }
  int32_t goal() const { return i32(A_GOAL); }
  bool torque() const { return table[A_TORQUE] != 0; }
  int8_t watchdog() const { return static_cast<int8_t>(table[A_WATCHDOG]); }
};

// One register write an actuator accepted or refused.
struct WriteRec {
  uint32_t t;
  uint8_t id;
  uint16_t addr;
  uint8_t len;
  int32_t value;     // little-endian value of the written bytes
  uint8_t result;    // 0 accepted, else the result code of the refusal
  bool sync;         // part of a Sync Write
};

// One instruction packet as the bus carried it.
struct PacketRec {
  uint32_t t_end;    // its last byte on the wire
  uint32_t baud;     // the port's rate when it was sent
  uint8_t id;
  uint8_t inst;
  Bytes params;      // unstuffed
};

class FakeBus : public dxl::Port {
 public:
  explicit FakeBus(uint32_t baud = 1000000);

  // dxl::Port
  size_t write(const uint8_t* data, size_t len) override;
  size_t read(uint8_t* data, size_t cap) override;
  uint32_t micros() override { return now; }
  bool set_baud(uint32_t baud) override;
  uint32_t baud() const override { return baud_; }
  void discard_input() override;

  // The actuator with this ID (IDs 1..8 exist as slots; 5..8 start unplugged).
  Servo& servo(uint8_t id);
  // Put an actuator on the bus at this baud (table at factory values otherwise).
  void plug(uint8_t id, uint32_t baud);
  void unplug(uint8_t id) { servo(id).present = false; }
  // Every actuator's table to factory values at this baud, Return Delay Time rdt_reg.
  void factory(uint32_t baud, uint8_t rdt_reg);
  // Latch a hardware error: every reply carries the alert bit until a Reboot.
  void set_alert(uint8_t id, uint8_t hw_bits) { servo(id).table[A_HW_ERROR] = hw_bits; }

  // A port rate the board cannot make (set_baud() refuses it).
  void forbid_baud(uint32_t b) { forbidden_.push_back(b); }
  // Bytes the transmit buffer holds (SIZE_MAX: unlimited); it drains at the wire rate.
  size_t tx_capacity;

  uint32_t now;            // the fake clock, microseconds
  uint32_t boot_us;        // time an actuator needs after a Reboot

  // What happened
  std::vector<PacketRec> packets;
  std::vector<WriteRec> writes;
  std::vector<std::string> collisions;
  std::vector<std::pair<uint32_t, uint32_t> > port_bauds;  // (time, rate) of each set_baud()
  uint32_t bad_packets;    // instruction packets with a bad CRC, length or stuffing
  uint32_t garbage_bytes;  // bytes outside any packet
  uint32_t last_reply_end; // when the last byte of the last reply arrives

  // Packets of instruction inst (any ID when id == 0).
  size_t count(uint8_t inst, uint8_t id = 0) const;
  // Writes to addr by this ID (all IDs when id == 0), in order.
  std::vector<WriteRec> writes_to(uint16_t addr, uint8_t id = 0) const;
  // Index in writes of the first write of addr := value by id, or -1.
  int first_write(uint8_t id, uint16_t addr, int32_t value) const;
  // Index in writes of the last write of addr by id, or -1.
  int last_write(uint8_t id, uint16_t addr) const;

 private:
  struct RxByte {
    uint32_t t;
    uint8_t b;
    uint32_t baud;
  };
  struct Span {
    uint32_t start, end;
    uint8_t id;
  };
  void parse(uint32_t baud);
  void on_packet(uint32_t t, uint32_t baud, uint8_t id, uint8_t inst, const Bytes& params);
  bool hears(Servo& s, uint32_t t, uint32_t baud);
  void feed_watchdog(Servo& s, uint32_t t);
  uint8_t do_write(Servo& s, uint32_t t, uint16_t addr, const uint8_t* data, uint16_t len,
                   bool sync);
  void do_reboot(Servo& s, uint32_t t);
  // Queue s's reply from time *cursor on (after its Return Delay Time); moves
  // *cursor to the end of its slot. params null: send nothing, keep the slot.
  void reply(Servo& s, uint32_t* cursor, uint8_t error, const Bytes* params, uint16_t slot_len);
  // The combined reply to a Fast Sync Read, section by section.
  void fast_sync_read(uint32_t t, uint32_t baud, const Bytes& params, uint32_t cursor);
  bool replies_to(const Servo& s, uint8_t inst) const;
  void check_collision(uint32_t start, uint32_t end, const char* what, uint8_t id);

  uint32_t baud_;
  std::vector<uint32_t> forbidden_;
  Servo servos_[8];
  std::deque<RxByte> rx_;
  Bytes tx_;                      // bytes of the packet being sent
  std::vector<uint32_t> tx_end_;  // wire end time of each byte in tx_
  uint32_t line_busy_until_;      // our last byte leaves the wire
  std::vector<Span> replies_;     // actuators' transmissions
  std::vector<Span> sends_;       // ours
};

}  // namespace chaintest

#endif
