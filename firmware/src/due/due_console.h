// The USB console on the Due's programming port (UART, `Serial`, through the
// 16U2 bridge) as the link's console stream. Each byte taken from the UART
// goes through the App's stop scanner, then into a queue that read() drains
// in loop(). Once the control interrupt runs, one context takes bytes: PendSV,
// below the control interrupt and above loop(). loop() asks for it when bytes
// wait, the control interrupt after each cycle too (loop() may be stuck in a
// WiFi or card call), so `stop` works then, and the bytes' cost (~125 cycles
// each) stays out of the control interrupt, which may pre-empt the pump.
// Context: read()/write()/pump_from_loop() loop(); pump_from_interrupt() the
// control interrupt; pump() PendSV.
#ifndef DUE_CONSOLE_H
#define DUE_CONSOLE_H

#include <stddef.h>
#include <stdint.h>

#include "due_config.h"
#include "link_stream.h"
#include "spsc_queue.h"

typedef void (*DueByteScan)(uint8_t b, void* ctx);

class DueConsole : public hostlink::LinkStream {
 public:
  DueConsole();
  // Open the UART at baud and give it its interrupt priority.
  void begin(uint32_t baud);
  // Every byte taken from the UART is shown to fn(b, ctx) first.
  void set_scanner(DueByteScan fn, void* ctx);
  // Interrupts run from now on: bytes are taken in PendSV only.
  void hand_over_to_pump();
  // loop(): move what the UART has into the queue (bounded), by PendSV once handed over.
  void pump_from_loop();
  // The control interrupt, after its cycle: PendSV takes what waits.
  void pump_from_interrupt();
  // PendSV (the core's pendSVHook): take what the UART has, bounded.
  void pump();

  size_t read(uint8_t* buf, size_t n) override;
  // What fits in the UART's transmit buffer now; never waits.
  size_t write(const uint8_t* buf, size_t n) override;
  bool connected() override { return true; }

  // Bytes waiting for read(): in the queue, or (before the hand-over) in the UART's ring.
  bool has_input() const;

  // Bytes lost because loop() did not drain the queue in time.
  uint32_t dropped() const { return dropped_; }
  // A whole line for start-up messages (waits at most 40 ms for room; lines
  // must be shorter than the core's 128-byte buffer).
  void print_line(const char* text);

 private:
  SpscQueue<uint8_t, DUE_CONSOLE_QUEUE> queue_;
  DueByteScan scan_;
  void* scan_ctx_;
  int take(int max);   // up to max bytes from the UART, scanned and queued; returns how many
  void request_pump();  // pend PendSV
  volatile bool pump_runs_;
  volatile uint32_t dropped_;
};

#endif
