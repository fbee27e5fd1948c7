// The servo bus on the Due: USART0 (the Serial1 pins, TX 18 / RX 19) in the
// USART's hardware RS-485 mode, so RTS0 (PB25, pin 2) drives the
// transceiver's DE and /RE high for exactly the frame and drops after the
// last stop bit. Both directions go through the USART's PDC (DMA) channel:
// no interrupt per byte, nothing that waits for an interrupt, and the core's
// Serial1 (and its 128-byte buffer) is never started. Call it from one
// context at a time (the control cycle once it runs).
#ifndef DUE_BUS_H
#define DUE_BUS_H

#include <stddef.h>
#include <stdint.h>

#include "due_config.h"
#include "dxl_port.h"

class DueBus : public dxl::InPlacePort {
 public:
  DueBus();
  // Take USART0 and start it at baud; false if the divisor cannot make that rate.
  bool begin(uint32_t baud);
  bool started() const { return started_; }

  size_t write(const uint8_t* data, size_t len) override;
  const uint8_t* peek(size_t* n) override;
  void consume(size_t n) override;
  uint32_t micros() override;
  bool set_baud(uint32_t baud) override;
  uint32_t baud() const override { return baud_; }
  void discard_input() override;

  // Diagnostics: receive buffer ran full (bytes were lost), line errors
  // (overrun, framing, parity) seen by the USART.
  uint32_t rx_full_count() const { return rx_full_; }
  uint32_t line_errors() const { return line_errors_; }

 private:
  void rewind_if_drained();
  void note_line_errors();

  uint8_t rx_[DUE_BUS_RX_BYTES];
  uint8_t tx_[2][DUE_BUS_TX_SLOT];
  uint32_t rx_tail_;   // next byte of rx_ to hand out
  uint32_t rx_shown_;  // end of what the last peek() showed (rx_tail_ <= rx_shown_)
  uint32_t baud_;
  bool started_;
  uint32_t rx_full_;
  uint32_t line_errors_;
};

#endif
