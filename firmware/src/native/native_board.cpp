// Linux board: time, network bookkeeping.
#include "native_board.h"

#include <stdio.h>

#include "link_config.h"

hostlink::LinkStream* NativeBoard::tcp_slot(uint8_t slot) {
  return slot < NATIVE_TCP_CLIENTS ? tcp_.client(slot) : nullptr;
}

void NativeBoard::network_start(const char* ssid, const char* password, uint16_t port) {
  // The WiFi network is the Due's business; here the listener was opened
  // from --tcp before set-up (so a test knows the port at once).
  (void)ssid;
  (void)password;
  (void)port;
  if (tcp_enabled_ && tcp_.fd() >= 0) {
    snprintf(state_, sizeof state_, "listening on port %u", tcp_.port());
  } else {
    snprintf(state_, sizeof state_, "off (no --tcp)");
  }
}

void NativeBoard::network_service(hostlink::SlotChooser& slots) {
  if (!tcp_enabled_ || !tcp_.waiting()) return;
  // One accept per call: the hub names the next free slot on the next loop,
  // so a second waiting client is not refused while a slot is free.
  tcp_.accept_into(slots.free_tcp_slot(), slots.refuse_line());
}

uint32_t NativeBoard::millis() {
  return sim_clock_ ? sim_clock_->millis() : static_cast<uint32_t>(native_monotonic_us() / 1000u);
}

uint32_t NativeBoard::micros() { return sim_clock_ ? sim_clock_->micros() : static_cast<uint32_t>(native_monotonic_us()); }
