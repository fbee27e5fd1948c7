// WiFi on the original Arduino WiFi Shield (HDG104 behind an AT32UC3 on
// SPI): joining without blocking the control loop, one TCP server, and the
// link's TCP slot streams. Every call into the WiFi library may block (a
// write polls the shield for up to 2.5 s, and the SPI handshake waits with
// no time-out), so everything here runs in loop() only, never from the
// control interrupt; each operation first checks the handshake line, so a
// shield that is busy or absent is skipped rather than waited for, and the
// hardware watchdog catches a shield that hangs mid-command.
#ifndef DUE_NET_H
#define DUE_NET_H

#include <stddef.h>
#include <stdint.h>

#include "due_config.h"
#include "due_net_policy.h"
#include "link_config.h"
#include "link_stream.h"

#include <WiFiUdp.h>

// One TCP connection, identified by its socket number on the shield.
class DueTcpSlot : public hostlink::LinkStream {
 public:
  DueTcpSlot()
      : sock_(-1), open_(false), half_closed_since_(0), half_closed_(false), drained_(false), peer_(0) {}
  size_t read(uint8_t* buf, size_t n) override;
  size_t write(const uint8_t* buf, size_t n) override;
  bool connected() override { return sock_ >= 0 && open_; }
  // Half-closed (CLOSE_WAIT) and a read since then found nothing left.
  bool input_ended() override { return half_closed_ && drained_; }
  // The hub is done: the next poll frees the shield's socket.
  void close() override { open_ = false; }
  uint32_t peer() override { return peer_; }
  // The shield and the peer's TCP keep what is not read yet.
  bool holds_unread() override { return true; }

  // Board side.
  void attach(uint8_t sock, uint32_t peer);
  void release();
  bool attached() const { return sock_ >= 0; }
  uint8_t sock() const { return static_cast<uint8_t>(sock_); }
  void mark_closed() { open_ = false; }
  // Half-closed by the peer (CLOSE_WAIT): kept a while so our reply can go out.
  bool note_half_closed(uint32_t now_ms);
  void note_established() { half_closed_ = false; }

 private:
  int16_t sock_;
  bool open_;
  uint32_t half_closed_since_;
  bool half_closed_;
  bool drained_;    // a read after the half-close found no data waiting
  uint32_t peer_;   // the peer's IPv4 address, 0 if the shield did not say
};

// UDP `stop` on the link port, through the shield's UDP socket. The shield
// keeps no datagram boundaries (WiFiUDP::parsePacket() is available()), so
// what is waiting is taken as one datagram of lines, cut to the caller's
// buffer; the reply goes to the sender the shield last reported.
class DueDatagram : public hostlink::DatagramPort {
 public:
  DueDatagram() : open_(false), from_port_(0) {}
  void open(uint16_t port);  // once the server is listening; no-op if open
  void drop() { open_ = false; }
  size_t receive(uint8_t* buf, size_t cap) override;
  void reply(const uint8_t* buf, size_t n) override;

 private:
  WiFiUDP udp_;
  bool open_;
  IPAddress from_;
  uint16_t from_port_;
};

// A new loop() call: the bytes the slots may fetch from the shield in it (DUE_TCP_READ_PER_LOOP).
void due_net_new_pass();

// The link's sessions and its stop gate (the last slot).
#define DUE_TCP_SLOTS (LINK_MAX_TCP_SESSIONS + 1)

class DueNet {
 public:
  DueNet();
  // Remember the settings; an empty SSID leaves WiFi off for good.
  void start(const char* ssid, const char* password, uint16_t port);
  // One bounded step: probe, join, check, listen, accept or refuse a client.
  void service(hostlink::SlotChooser& slots);
  hostlink::DatagramPort* datagram() { return &udp_; }
  const char* state() const { return state_; }
  hostlink::LinkStream* slot(uint8_t i);

 private:
  void join(uint32_t now);
  void check(uint32_t now);
  void listen(uint32_t now);
  void drop_all();
  void tcp_service(uint32_t now, hostlink::SlotChooser& slots);
  void refuse(uint8_t sock, const char* busy_line);
  void update_state(uint32_t now);

  DueNetPolicy policy_;
  DueTcpSlot slots_[DUE_TCP_SLOTS];
  DueDatagram udp_;
  char ssid_[33];
  char pass_[64];
  uint16_t port_;
  int16_t server_sock_;
  uint8_t server_down_polls_;
  uint32_t next_tcp_poll_;
  uint8_t ip_[4];
  const char* off_reason_;
  char state_[96];
};

#endif
