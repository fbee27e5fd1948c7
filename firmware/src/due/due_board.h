// The Arduino Due as the portable firmware's Board: the servo bus on USART0
// (RS-485, PDC), the SD card, the USB console, WiFi TCP slots, the TRNG,
// the core's clock and the TC5 control interrupt. Thin: it only wires the
// parts together. No Arduino include, so due_main.cpp can include both this
// and the portable App without the core's min/max/round macros.
#ifndef DUE_BOARD_H
#define DUE_BOARD_H

#include <stdint.h>

#include "app_board.h"
#include "due_bus.h"
#include "due_card.h"
#include "due_console.h"
#include "due_control.h"
#include "due_entropy.h"
#include "due_net.h"

class DueBoard : public Board {
 public:
  DueBoard() : cycle_fn_(0), cycle_ctx_(0) {}

  // Bring the hardware up before App::setup(): priorities, console, bus,
  // card, TRNG; reports on the console what did not come up. Moves nothing.
  void begin();
  // What the control interrupt runs once start_control() is called.
  void set_cycle(DueCycleFn fn, void* ctx) {
    cycle_ctx_ = ctx;
    cycle_fn_ = fn;
  }
  DueConsole& serial_console() { return console_; }
  DueBus& servo_bus() { return bus_; }

  dxl::Port& bus() override { return bus_; }
  FileSystem& storage() override { return card_; }
  hostlink::Entropy& entropy() override { return entropy_; }
  hostlink::LinkStream* console() override { return &console_; }
  hostlink::LinkStream* tcp_slot(uint8_t slot) override { return net_.slot(slot); }
  void network_start(const char* ssid, const char* password, uint16_t port) override {
    net_.start(ssid, password, port);
  }
  void network_service(hostlink::SlotChooser& slots) override { net_.service(slots); }
  hostlink::DatagramPort* datagram() override { return net_.datagram(); }
  const char* network_state() override { return net_.state(); }
  uint32_t millis() override { return due_now_ms(); }
  uint32_t micros() override { return due_now_us(); }
  void start_control(uint32_t period_us) override;
  uint32_t bus_timeout_margin_us() override { return DUE_BUS_MARGIN_US; }
  const char* name() override { return "due"; }
  const char* diagnostics() override;

 private:
  char diag_[96];
  DueBus bus_;
  DueCard card_;
  DueConsole console_;
  DueEntropy entropy_;
  DueNet net_;
  DueCycleFn cycle_fn_;
  void* cycle_ctx_;
};

#endif
