// The USB console on the Due's programming port (UART, `Serial`, through the
// 16U2 bridge) as the link's console stream. Each byte taken from the UART
// goes through the App's stop scanner, then into a queue that read() drains
// in loop(). loop() takes the bytes itself, with the control interrupt held
// off meanwhile; the control interrupt takes them only while loop() is stuck
// (a WiFi or card call), so `stop` still works then, within its own budget.
// Context: read()/write()/pump_from_loop() loop(); pump_from_interrupt() the
// control interrupt.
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
  // The control interrupt runs from now on: loop() holds it off while it takes bytes.
  void hand_over_to_interrupt() { isr_feeds_ = true; }
  // loop(): move what the UART has into the queue (bounded).
  void pump_from_loop();
  // The control interrupt, after its cycle: the same, only if loop() took
  // nothing since the last call (it is stuck in a WiFi or card call).
  void pump_from_interrupt();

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
  volatile bool isr_feeds_;
  volatile uint32_t dropped_;
  volatile uint32_t loop_takes_;   // pump_from_loop() calls
  uint32_t loop_takes_seen_;       // the interrupt's copy of it at its last call
};

#endif
