// The one place where the portable App meets the Due board. It includes no
// Arduino header (the core's min/max/round/true/false macros would break
// the portable headers); the hardware is behind due_board.h.
#include "due_main.h"

#include "app.h"
#include "due_board.h"

namespace {

DueBoard g_board;     // constructed first: the App takes references into it
App g_app(g_board);

// Console bytes seen by the control interrupt: `stop` acts at once.
void scan_console_byte(uint8_t b, void*) { g_app.scan_console_byte(b); }

// The control interrupt: the cycle, then PendSV is asked to take the
// console's bytes, in case loop() is stuck (a stop seen there counts from
// the next cycle).
void control_tick(void*) {
  g_app.control_cycle();
  g_board.serial_console().pump_from_interrupt();
}

}  // namespace

// PendSV: the core's PendSV_Handler calls this hook (hooks.c has a weak one that halts).
extern "C" void pendSVHook(void) { g_board.serial_console().pump(); }

void due_setup() {
  g_board.begin();
  g_board.serial_console().set_scanner(scan_console_byte, nullptr);
  g_board.set_cycle(control_tick, nullptr);
  due_watchdog_kick();
  g_app.setup();  // ends with start_control(): the control interrupt runs from here on
  due_watchdog_kick();
}

// loop() polls; when it has nothing waiting (no console input, no run being checked) the
// core sleeps until the next interrupt brings something: SysTick within a millisecond, the
// control timer, a console byte. Work that loop() spreads over calls waits at most that.
void due_loop() {
  due_net_new_pass();
  g_app.loop();
  due_watchdog_kick();
  if (!g_board.serial_console().has_input() && !g_app.checking()) due_sleep();
}
