// The USB console on the Due's programming port (UART, `Serial`, through the
// 16U2 bridge) as the link's console stream. Once the control interrupt runs
// it is the only reader of the UART: each byte goes through the App's stop
// scanner there (so `stop` works while loop() is stuck in a WiFi call), then
// into a single-producer single-consumer queue that read() drains in loop().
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
  // From now on only pump() from the control interrupt feeds the queue.
  void hand_over_to_interrupt() { isr_feeds_ = true; }
  // Move what the UART has into the queue (bounded); control interrupt only
  // once handed over, loop() before.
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
  volatile bool isr_feeds_;
  volatile uint32_t dropped_;
};

#endif
