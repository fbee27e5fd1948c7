// Time and the control interrupt on the Due: NVIC priorities, the TC1
// channel 2 (TC5) timer that calls the control cycle, the DWT cycle counter
// that times it, the hardware watchdog and the reset cause. No Arduino
// include here: due_main.cpp (which includes the portable App) uses it.
#ifndef DUE_CONTROL_H
#define DUE_CONTROL_H

#include <stdint.h>

typedef void (*DueCycleFn)(void* ctx);

// Priorities, cycle counter, optional scope pin. Call first in setup().
void due_control_prepare();
// Call fn(ctx) from the timer interrupt every period_us (clamped to
// DUE_CONTROL_MIN/MAX_PERIOD_US) from now on; again to change the period.
void due_control_start(uint32_t period_us, DueCycleFn fn, void* ctx);
bool due_control_running();
uint32_t due_control_period_us();

// What the control interrupt has cost so far (DWT cycles, whole handler).
struct DueControlStats {
  uint32_t ticks;        // interrupts served
  uint32_t last_us;      // running time of the last one
  uint32_t max_us;       // longest one
  uint32_t overruns;     // ones that ran longer than the period
};
void due_control_stats(DueControlStats* out);

// Restart the hardware watchdog (loop context only: that is what it guards).
void due_watchdog_kick();

// Sleep until the next interrupt (WFI): SysTick's millisecond at the latest, or the control
// timer, or a console byte. The watchdog does not count the sleep (WDIDLEHLT).
void due_sleep();
// True if the last reset came from the watchdog (a hung loop).
bool due_reset_by_watchdog();

// Microseconds: the cycle counter's, carried by SysTick (the core's micros()
// before due_control_prepare()); right in any context. Milliseconds: the
// core's millis(), SysTick's count.
uint32_t due_now_us();
uint32_t due_now_ms();

#endif
