// Simulated time for the native board (perseus-native --sim-bus FD): the
// firmware runs on a clock that only the wire model moves, so the rate it
// achieves is what the Due would achieve, whatever the host's load. The
// servo bus is a lock-step exchange with the emulator's protocol logic
// (host_tools/xh430emu/simtime.py): each transmission goes out with the
// simulated time its first bit is on the line, and comes back with the
// packets the chain puts on the wire and when; a received byte can be read
// once the clock has passed the end of its stop bit.
#ifndef NATIVE_SIM_H
#define NATIVE_SIM_H

#include <stddef.h>
#include <stdint.h>

#include "dxl_port.h"

// Received bytes the bus holds (several cycles' replies; the Due's DMA buffer is 1 KB).
#define NATIVE_SIM_RX_BYTES 2048
// Largest packet either way on the lock-step link (a Dynamixel packet is far shorter).
#define NATIVE_SIM_MAX_PACKET 1024
// Wall-clock time the emulator may take to answer one transmission before
// the link is taken for dead (it runs on a loaded host; nothing real waits on it).
#define NATIVE_SIM_LINK_TIMEOUT_MS 20000

// The simulated clock, in nanoseconds (a byte at 3 Mbps is 3 333 ns).
class SimClock {
 public:
  explicit SimClock(uint64_t start_ns) : now_ns_(start_ns) {}
  uint64_t now_ns() const { return now_ns_; }
  // Move forward to t (never back).
  void advance_to(uint64_t t) {
    if (t > now_ns_) now_ns_ = t;
  }
  uint32_t micros() const { return static_cast<uint32_t>(now_ns_ / 1000u); }
  uint32_t millis() const { return static_cast<uint32_t>(now_ns_ / 1000000u); }

 private:
  uint64_t now_ns_;
};

class SimBus;

// Whoever answers on the simulated wire: given a transmission, it hands the
// bus every packet the chain puts on the line in answer (SimBus::deliver).
class SimResponder {
 public:
  virtual bool transmit(uint64_t start_ns, uint32_t baud, const uint8_t* data, size_t len, SimBus* bus) = 0;

 protected:
  ~SimResponder() {}
};

// End of byte k (0-based) of a packet starting at start_ns: 10 bit times each.
uint64_t sim_byte_end_ns(uint64_t start_ns, uint32_t baud, size_t k);

// The servo bus on the simulated wire. write() charges the cycle's CPU time
// (no byte goes out before hold_until), the master's RS-485 driver enable
// (turnaround) and the line's occupancy, then asks the responder.
class SimBus : public dxl::InPlacePort {
 public:
  explicit SimBus(SimClock& clock);
  void attach(SimResponder* r) { responder_ = r; }
  void set_turnaround_ns(uint32_t ns) { turnaround_ns_ = ns; }
  // No transmission starts before t (the control cycle's CPU time before its first write).
  void hold_until(uint64_t t) { hold_ns_ = t; }

  // From the responder: a packet at baud whose first bit is at start_ns.
  // Bytes at another baud than the port's are framing garbage: dropped, counted.
  void deliver(uint64_t start_ns, uint32_t baud, const uint8_t* data, size_t len);

  size_t write(const uint8_t* data, size_t len) override;
  // What has arrived by now, in place as the Due's DueBus shows it (moved
  // out of the timed queue into a plain buffer the master decodes in).
  const uint8_t* peek(size_t* n) override;
  void consume(size_t n) override;
  uint32_t micros() override { return clock_.micros(); }
  bool set_baud(uint32_t baud) override;
  uint32_t baud() const override { return baud_; }
  void discard_input() override;

  bool failed() const { return failed_; }       // the responder is gone
  uint64_t line_free_ns() const { return line_free_ns_; }
  uint32_t garbled() const { return garbled_; }  // bytes dropped for a baud mismatch
  uint32_t overflowed() const { return overflowed_; }
  size_t pending() const { return count_ + shown_; }  // received, not taken (arrived or not)

 private:
  struct RxByte {
    uint64_t at_ns;
    uint8_t value;
  };
  SimClock& clock_;
  SimResponder* responder_;
  uint32_t baud_;
  uint32_t turnaround_ns_;
  uint64_t hold_ns_;
  uint64_t line_free_ns_;
  RxByte rx_[NATIVE_SIM_RX_BYTES];
  size_t head_, count_;
  uint8_t shown_bytes_[NATIVE_SIM_RX_BYTES];  // arrived, shown by peek(), not consumed
  size_t shown_;
  uint32_t garbled_, overflowed_;
  bool failed_;
};

// The lock-step link to the emulator on a socket: one text line per
// transmission, "T <start_ns> <baud> <hex>", answered with "R <n>" and n
// lines "P <start_ns> <baud> <hex>" (host_tools/xh430emu/simtime.py).
class SimLink : public SimResponder {
 public:
  explicit SimLink(int fd) : fd_(fd), len_(0) {}
  bool transmit(uint64_t start_ns, uint32_t baud, const uint8_t* data, size_t len, SimBus* bus) override;
  const char* error() const { return error_; }

 private:
  bool send_all(const char* p, size_t n);
  bool read_line(char* out, size_t cap);
  bool fail(const char* why);

  int fd_;
  char buf_[4 * NATIVE_SIM_MAX_PACKET];
  size_t len_;
  char error_[96] = {0};
};

#endif
