// What a board gives the portable firmware: the servo bus, the card, the
// host-link streams, entropy and time. firmware/src/due and
// firmware/src/native implement it; everything else is portable.
#ifndef APP_BOARD_H
#define APP_BOARD_H

#include <stdint.h>

#include "dxl_port.h"
#include "link_stream.h"
#include "store_fs.h"

class Board {
 public:
  virtual dxl::Port& bus() = 0;
  virtual FileSystem& storage() = 0;
  virtual hostlink::Entropy& entropy() = 0;
  virtual hostlink::LinkStream* console() = 0;
  // The stream object of TCP slot i (0 .. LINK_MAX_TCP_SESSIONS-1), kept for
  // life; slot LINK_MAX_TCP_SESSIONS is the link's stop gate (nullptr: none).
  virtual hostlink::LinkStream* tcp_slot(uint8_t slot) = 0;
  // Join the network and listen (Due: WiFi; Linux: the --tcp address). Never blocks.
  virtual void network_start(const char* ssid, const char* password, uint16_t port) = 0;
  // Bounded network housekeeping: when a client waits, ask slots for its
  // slot and accept it there (refuse it with slots.refuse_line() on -1,
  // leave it waiting on -2, LinkHub::WAIT_SLOT); rejoin after a drop.
  virtual void network_service(hostlink::SlotChooser& slots) = 0;
  // The connectionless stop port (UDP on the link port), nullptr if none.
  virtual hostlink::DatagramPort* datagram() { return nullptr; }
  // One line for `status`: "off", "joining NET", "listening on 10.0.0.5:7777".
  virtual const char* network_state() = 0;
  virtual uint32_t millis() = 0;
  virtual uint32_t micros() = 0;
  // Call App::control_cycle() every period_us from now on (a timer interrupt
  // on the Due, the main loop's schedule on Linux).
  virtual void start_control(uint32_t period_us) = 0;
  // Extra time a bus reply may take beyond its wire time on this board.
  virtual uint32_t bus_timeout_margin_us() = 0;
  virtual const char* name() = 0;
  // One line of board health for `status` (bus line errors, dropped console
  // bytes, interrupt time...); empty if the board has none.
  virtual const char* diagnostics() { return ""; }

 protected:
  ~Board() {}
};

#endif
