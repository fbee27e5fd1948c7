// Console stream over the core's UARTClass (`Serial`). Writes never exceed
// availableForWrite(), so UARTClass::write never spins on a full buffer.
// Bytes are taken in PendSV (pump()), below the control interrupt.
#include "due_console.h"

#include <string.h>

#include "due_control.h"

#include <Arduino.h>

namespace {
// One pump takes at most this many bytes: the core's receive ring holds 128.
const int kPumpMax = 256;
// A start-up line waits at most this long for room in the UART buffer.
const uint32_t kPrintWaitMs = 40;
}  // namespace

DueConsole::DueConsole() : scan_(0), scan_ctx_(0), pump_runs_(false), dropped_(0) {}

void DueConsole::begin(uint32_t baud) {
  Serial.begin(baud);
  // UARTClass::init enables its interrupt at priority 0; ours is deliberate.
  NVIC_SetPriority(UART_IRQn, DUE_PRIO_CONSOLE_UART);
}

void DueConsole::hand_over_to_pump() { pump_runs_ = true; }

void DueConsole::set_scanner(DueByteScan fn, void* ctx) {
  scan_ctx_ = ctx;
  scan_ = fn;
}

int DueConsole::take(int max) {
  int i = 0;
  for (; i < max; ++i) {
    int c = Serial.read();
    if (c < 0) break;
    uint8_t b = static_cast<uint8_t>(c);
    DueByteScan fn = scan_;
    if (fn) fn(b, scan_ctx_);  // stop is seen even when the queue is full
    if (!queue_.push(b)) dropped_ = dropped_ + 1;
  }
  return i;
}

void DueConsole::pump_from_loop() {
  // nothing waiting (the usual loop() pass)
  if (Serial.available() <= 0) return;
  if (pump_runs_) {
    request_pump();
    return;
  }
  take(kPumpMax);  // start-up: no interrupt takes bytes yet
}

void DueConsole::pump_from_interrupt() {
  if (Serial.available() > 0) request_pump();
}

void DueConsole::request_pump() {
  SCB->ICSR = SCB_ICSR_PENDSVSET_Msk;
  __DSB();  // taken before the next instruction when the caller is loop()
  __ISB();
}

void DueConsole::pump() { take(kPumpMax); }

size_t DueConsole::read(uint8_t* buf, size_t n) {
  pump_from_loop();
  size_t got = 0;
  while (got < n && queue_.pop(&buf[got])) ++got;
  return got;
}

bool DueConsole::has_input() const { return queue_.size() != 0 || Serial.available() > 0; }

size_t DueConsole::write(const uint8_t* buf, size_t n) {
  if (!buf || n == 0) return 0;
  int room = Serial.availableForWrite();
  if (room <= 0) return 0;
  size_t k = static_cast<size_t>(room) < n ? static_cast<size_t>(room) : n;
  return Serial.write(buf, k);
}

void DueConsole::print_line(const char* text) {
  size_t len = strlen(text);
  // Start-up only: wait (bounded) for the previous line to drain.
  uint32_t t0 = due_now_ms();
  while (static_cast<size_t>(Serial.availableForWrite()) < len + 1) {
    if (due_now_ms() - t0 > kPrintWaitMs) return;  // no room: the line is dropped
  }
  Serial.write(reinterpret_cast<const uint8_t*>(text), len);
  Serial.write(static_cast<uint8_t>('\n'));
}
