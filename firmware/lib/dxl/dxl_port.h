// The half-duplex serial link the master talks over. The board implements
// it (Linux tty, Due USART with the RS-485 driver enable); the protocol code
// never touches hardware, as in Dynamixel2Arduino's DXLPortHandler.
#ifndef DXL_PORT_H
#define DXL_PORT_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

namespace dxl {

class Port {
 public:
  // Queue bytes for sending, never blocks; returns how many were accepted.
  // The board releases the RS-485 bus after the last stop bit.
  virtual size_t write(const uint8_t* data, size_t len) = 0;
  // Copy out what has arrived (at most cap bytes), never blocks.
  virtual size_t read(uint8_t* data, size_t cap) = 0;
  // What has arrived, in the port's own receive buffer (*n bytes there, 0 if
  // none), for a board that can hand it out without a copy; 0 (the default):
  // it cannot, and read() is used. The bytes stay put until consume() or
  // discard_input().
  virtual const uint8_t* peek(size_t* n) {
    *n = 0;
    return 0;
  }
  // The first n bytes peek() showed are taken.
  virtual void consume(size_t n) { (void)n; }
  // Monotonic microseconds; wraps at 2^32, all comparisons are wrap-safe.
  virtual uint32_t micros() = 0;
  // Change the line rate; false if the board cannot do it.
  virtual bool set_baud(uint32_t baud) = 0;
  // The current line rate in bit/s.
  virtual uint32_t baud() const = 0;
  // Drop whatever has been received and not read yet.
  virtual void discard_input() = 0;

 protected:
  // Never deleted through a Port*: no virtual destructor, so no operator
  // delete (and with it the heap) is linked into the firmware.
  ~Port() {}
};

// A port whose receive buffer is shown in place: read() is peek, copy, consume.
class InPlacePort : public Port {
 public:
  size_t read(uint8_t* data, size_t cap) override {
    if (!data || cap == 0) return 0;
    size_t n;
    const uint8_t* p = peek(&n);
    if (n > cap) n = cap;
    if (n > 0) memcpy(data, p, n);
    consume(n);
    return n;
  }
  const uint8_t* peek(size_t* n) override = 0;
  void consume(size_t n) override = 0;

 protected:
  ~InPlacePort() {}
};

}  // namespace dxl

#endif
