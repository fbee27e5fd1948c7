// Wiring of the Due's parts; the start-up report goes out as "* due: ..."
// event lines, the link's format for unsolicited text.
#include "due_board.h"

#include "link_text.h"

#include "perseus_config.h"

void DueBoard::begin() {
  due_control_prepare();
  console_.begin(DUE_CONSOLE_BAUD);
  if (due_reset_by_watchdog())
    console_.print_line("* due: restarted by the watchdog: loop() hung (a WiFi call?)");
  if (!bus_.begin(PERSEUS_DEFAULT_BAUD))
    console_.print_line("* due: the servo bus cannot run at the default baud");
  due_watchdog_kick();
  if (card_.mount()) {
    console_.print_line("* due: SD card mounted");
  } else {
    console_.print_line("* due: no SD card answers on pin 4 (not inserted, or not FAT16/FAT32)");
  }
  due_watchdog_kick();
  entropy_.begin();
}

void DueBoard::start_control(uint32_t period_us) {
  // From the first tick on, only PendSV reads the UART (due_console.h).
  console_.hand_over_to_pump();
  due_control_start(period_us, cycle_fn_, cycle_ctx_);
}

// Health counters of the Due's own parts, one line for `status`.
const char* DueBoard::diagnostics() {
  DueControlStats cs;
  due_control_stats(&cs);
  hostlink::TextBuf t(diag_, sizeof diag_);
  t.add("isr_max_us=").add_u32(cs.max_us).add(" isr_overruns=").add_u32(cs.overruns)
      .add(" bus_line_errors=").add_u32(bus_.line_errors()).add(" bus_rx_full=").add_u32(bus_.rx_full_count())
      .add(" console_dropped=").add_u32(console_.dropped()).add(due_reset_by_watchdog() ? " last_reset=watchdog" : "");
  return diag_;
}
