// WiFi and TCP through the WiFi library's driver layer. WiFi.begin() is not
// used: it waits 5 s per attempt, up to 10 attempts. Instead the network
// settings are handed to the shield once (WiFiDrv::wifiSetPassphrase) and
// the join is followed by asking its status every DUE_WIFI_POLL_MS. The
// server is the shield's listening socket (ServerDrv::startServer), and
// clients are looked at through WiFiClient(sock) and ServerDrv directly, so
// no WiFiClient::stop() (which waits up to 5 s) is ever called.
#include "due_net.h"

#include <string.h>

#include "due_control.h"

#include <Arduino.h>
#include <WiFi.h>
#include "utility/server_drv.h"
#include "utility/wifi_drv.h"

namespace {

// The shield's handshake line: low when it is ready for a command. Every
// WiFi library call begins by waiting for this with no time-out.
bool shield_ready() { return digitalRead(DUE_WIFI_READY_PIN) == LOW; }

bool reached(uint32_t now, uint32_t at) { return static_cast<int32_t>(now - at) >= 0; }

// The shield's connection status, in the policy's terms.
DueNetPolicy::Link link_of(uint8_t st) {
  switch (st) {
    case WL_CONNECTED: return DueNetPolicy::LINK_UP;
    case WL_CONNECT_FAILED:
    case WL_NO_SSID_AVAIL: return DueNetPolicy::LINK_FAILED;
    case WL_CONNECTION_LOST:
    case WL_DISCONNECTED: return DueNetPolicy::LINK_DOWN;
    case WL_IDLE_STATUS:
    case WL_SCAN_COMPLETED: return DueNetPolicy::LINK_PENDING;
    default: return DueNetPolicy::LINK_NO_SHIELD;  // WL_NO_SHIELD or garbage
  }
}

// Bounded text building for the state line (no printf, no heap).
class Line {
 public:
  Line(char* buf, size_t cap) : buf_(buf), cap_(cap), len_(0) { buf_[0] = '\0'; }
  Line& add(const char* s) {
    while (*s && len_ + 1 < cap_) buf_[len_++] = *s++;
    buf_[len_] = '\0';
    return *this;
  }
  Line& num(uint32_t v) {
    char tmp[11];
    int n = 0;
    do {
      tmp[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v && n < 10);
    while (n > 0 && len_ + 1 < cap_) buf_[len_++] = tmp[--n];
    buf_[len_] = '\0';
    return *this;
  }

 private:
  char* buf_;
  size_t cap_;
  size_t len_;
};

// How long a half-closed client is kept so the reply to its last command can go out.
const uint32_t kHalfCloseGraceMs = 10000;
// Server socket found not listening this many polls in a row: start it again
// (the library's WiFiServer::available() does the same after 50 calls).
const uint8_t kServerRestartPolls = 20;

}  // namespace

// --- one connection

void DueTcpSlot::attach(uint8_t sock, uint32_t peer) {
  sock_ = sock;
  open_ = true;
  half_closed_ = false;
  drained_ = false;
  peer_ = peer;
}

void DueTcpSlot::release() {
  sock_ = -1;
  open_ = false;
  half_closed_ = false;
}

bool DueTcpSlot::note_half_closed(uint32_t now_ms) {
  if (!half_closed_) {
    half_closed_ = true;
    half_closed_since_ = now_ms;
  }
  return now_ms - half_closed_since_ < kHalfCloseGraceMs;
}

// What the slots may still fetch in this loop() call (due_net_new_pass()).
static size_t g_read_left = DUE_TCP_READ_PER_LOOP;

void due_net_new_pass() { g_read_left = DUE_TCP_READ_PER_LOOP; }

size_t DueTcpSlot::read(uint8_t* buf, size_t n) {
  if (!connected() || !buf || n == 0 || !shield_ready()) return 0;
  if (g_read_left == 0) return 0;  // the rest next loop() call: the shield keeps it
  if (n > g_read_left) n = g_read_left;
  uint8_t sock = static_cast<uint8_t>(sock_);
  uint16_t avail = ServerDrv::availData(sock);
  if (avail == 0) {
    if (half_closed_) drained_ = true;  // nothing more will come
    return 0;
  }
  size_t k = n < avail ? n : avail;
  if (k > DUE_TCP_READ_BURST) k = DUE_TCP_READ_BURST;
  // One byte per SPI command: WiFiClient::read(buf, size) neither reports how
  // many bytes it got nor bounds what the shield sends into buf.
  size_t got = 0;
  while (got < k && ServerDrv::getData(sock, &buf[got], 0)) ++got;
  g_read_left -= got;
  return got;
}

size_t DueTcpSlot::write(const uint8_t* buf, size_t n) {
  if (!connected() || !buf || n == 0 || !shield_ready()) return 0;
  size_t k = n > DUE_TCP_WRITE_CHUNK ? DUE_TCP_WRITE_CHUNK : n;
  // A write may poll the shield for 2.5 s; give it the watchdog's whole
  // window. A shield that never answers still resets the board.
  due_watchdog_kick();
  WiFiClient c(static_cast<uint8_t>(sock_));
  size_t w = c.write(buf, k);
  if (w == 0) open_ = false;  // not sent in 2.5 s: the peer is gone or stuck
  return w;
}

// --- the network

DueNet::DueNet()
    : port_(0), server_sock_(-1), server_down_polls_(0), next_tcp_poll_(0), off_reason_("") {
  ssid_[0] = '\0';
  pass_[0] = '\0';
  memset(ip_, 0, sizeof ip_);
  memcpy(state_, "off", 4);
}

hostlink::LinkStream* DueNet::slot(uint8_t i) {
  return i < DUE_TCP_SLOTS ? &slots_[i] : nullptr;
}

void DueNet::start(const char* ssid, const char* password, uint16_t port) {
  size_t sl = ssid ? strlen(ssid) : 0;
  size_t pl = password ? strlen(password) : 0;
  if (policy_.state() != DueNetPolicy::OFF) drop_all();  // new settings: old clients go
  policy_.stop();
  if (sl == 0) {
    off_reason_ = "";  // no SSID configured: WiFi stays off
  } else if (sl > 32) {
    off_reason_ = "the SSID is longer than 32 characters";
  } else if (pl > 63 || (pl > 0 && pl < 8)) {
    off_reason_ = "a WPA passphrase has 8 to 63 characters";
  } else if (port == 0) {
    off_reason_ = "TCP port 0";
  } else {
    memcpy(ssid_, ssid, sl + 1);
    if (pl) memcpy(pass_, password, pl + 1);
    else pass_[0] = '\0';
    port_ = port;
    off_reason_ = "";
    // The handshake line floats without a shield: pulled up, it reads "busy"
    // and no library call is ever made. (SpiDrv::begin() takes the pin later.)
    pinMode(DUE_WIFI_READY_PIN, INPUT_PULLUP);
    policy_.start(due_now_ms());
  }
  update_state(due_now_ms());
}

void DueNet::service(hostlink::SlotChooser& slots) {
  uint32_t now = due_now_ms();
  switch (policy_.next(now)) {
    case DueNetPolicy::ACT_PROBE: policy_.on_probe(shield_ready(), now); break;
    case DueNetPolicy::ACT_JOIN: join(now); break;
    case DueNetPolicy::ACT_CHECK: check(now); break;
    case DueNetPolicy::ACT_LISTEN: listen(now); break;
    case DueNetPolicy::ACT_DROP:
      drop_all();
      policy_.on_dropped(now);
      break;
    default: break;
  }
  if (policy_.up()) tcp_service(now, slots);
  update_state(now);
}

// Hand the network settings to the shield (returns at once; it joins on its own).
void DueNet::join(uint32_t now) {
  if (!shield_ready()) return;  // busy: try again next time
  due_watchdog_kick();
  uint8_t sl = static_cast<uint8_t>(strlen(ssid_));
  int8_t r;
  if (pass_[0]) {
    r = WiFiDrv::wifiSetPassphrase(ssid_, sl, pass_, static_cast<uint8_t>(strlen(pass_)));
  } else {
    r = WiFiDrv::wifiSetNetwork(ssid_, sl);  // an open network
  }
  // WL_FAILURE is also what the library makes of no answer: ask the status to tell them apart
  if (r == WL_FAILURE && shield_ready() && link_of(WiFiDrv::getConnectionStatus()) == DueNetPolicy::LINK_NO_SHIELD) {
    policy_.on_join_no_answer(now);
    return;
  }
  policy_.on_join_sent(r != WL_FAILURE, now);
}

void DueNet::check(uint32_t now) {
  if (!shield_ready()) {
    // Busy now: while joining this counts towards the join time-out.
    if (policy_.state() == DueNetPolicy::JOINING) policy_.on_link(DueNetPolicy::LINK_PENDING, now);
    return;
  }
  policy_.on_link(link_of(WiFiDrv::getConnectionStatus()), now);
}

// Joined: start the server on one of the shield's sockets (kept across rejoins).
void DueNet::listen(uint32_t now) {
  if (!shield_ready()) return;
  if (server_sock_ < 0) {
    uint8_t s = WiFiClass::getSocket();
    if (s == NO_SOCKET_AVAIL || s >= MAX_SOCK_NUM) {
      policy_.on_listening(false, now);
      return;
    }
    server_sock_ = s;
    WiFiClass::_server_port[s] = port_;  // as WiFiServer::begin() books it
    WiFiClass::_state[s] = s;
  }
  ServerDrv::startServer(port_, static_cast<uint8_t>(server_sock_));
  udp_.open(port_);
  IPAddress ip = WiFi.localIP();
  for (int i = 0; i < 4; ++i) ip_[i] = ip[i];
  server_down_polls_ = 0;
  policy_.on_listening(true, now);
}

// --- UDP stop

void DueDatagram::open(uint16_t port) {
  if (open_ || !shield_ready()) return;
  open_ = udp_.begin(port) == 1;  // no socket left: tried again at the next listen
}

size_t DueDatagram::receive(uint8_t* buf, size_t cap) {
  if (!open_ || !buf || cap == 0 || !shield_ready()) return 0;
  int avail = udp_.parsePacket();
  if (avail <= 0) return 0;
  // one byte per SPI command, bounded (as DueTcpSlot::read); the rest of an
  // over-long datagram is dropped so the next one starts clean
  size_t got = 0;
  for (int k = 0; k < avail && shield_ready(); ++k) {
    int b = udp_.read();
    if (b < 0) break;
    if (got < cap) buf[got++] = static_cast<uint8_t>(b);
  }
  from_ = udp_.remoteIP();
  from_port_ = udp_.remotePort();
  return got;
}

void DueDatagram::reply(const uint8_t* buf, size_t n) {
  if (!open_ || !buf || n == 0 || from_port_ == 0 || !shield_ready()) return;
  due_watchdog_kick();
  if (!udp_.beginPacket(from_, from_port_)) return;
  udp_.write(buf, n);
  udp_.endPacket();
}

// The network went away: forget every client (their sessions end).
void DueNet::drop_all() {
  udp_.drop();
  for (uint8_t i = 0; i < DUE_TCP_SLOTS; ++i) {
    if (!slots_[i].attached()) continue;
    if (shield_ready()) ServerDrv::stopClient(slots_[i].sock());
    slots_[i].release();
  }
}

void DueNet::refuse(uint8_t sock, const char* busy_line) {
  due_watchdog_kick();
  WiFiClient c(sock);
  if (busy_line && busy_line[0])
    c.write(reinterpret_cast<const uint8_t*>(busy_line), strlen(busy_line));
  if (shield_ready()) ServerDrv::stopClient(sock);
}

// Connection states and the listening socket, every DUE_TCP_POLL_MS.
void DueNet::tcp_service(uint32_t now, hostlink::SlotChooser& slots) {
  if (!reached(now, next_tcp_poll_)) return;
  next_tcp_poll_ = now + DUE_TCP_POLL_MS;
  if (!shield_ready() || server_sock_ < 0) return;
  bool server_taken = false;
  bool released = false;
  for (uint8_t i = 0; i < DUE_TCP_SLOTS; ++i) {
    DueTcpSlot& s = slots_[i];
    if (!s.attached()) continue;
    if (s.connected()) {
      uint8_t st = ServerDrv::getClientState(s.sock());
      if (st == ESTABLISHED) s.note_established();
      else if (st != CLOSE_WAIT || !s.note_half_closed(now)) s.mark_closed();
    }
    if (!s.connected()) {
      // The session ends (the hub sees connected() false); free the socket.
      if (shield_ready()) ServerDrv::stopClient(s.sock());
      s.release();
      released = true;
      continue;
    }
    if (s.sock() == static_cast<uint8_t>(server_sock_)) server_taken = true;
  }
  if (server_taken || !shield_ready()) return;
  uint8_t sock = static_cast<uint8_t>(server_sock_);
  uint8_t st = ServerDrv::getClientState(sock);
  if (st == ESTABLISHED) {
    server_down_polls_ = 0;
    // asked only now that someone waits: the hub may close a keyless session for it
    int free_slot = slots.free_tcp_slot();
    const char* busy_line = slots.refuse_line();
    // A session slot freed by this very poll is not free in the hub yet
    // (free_slot was asked before): leave the peer waiting one poll rather
    // than send it to the gate or refuse it.
    bool session_slot = free_slot >= 0 && free_slot < LINK_MAX_TCP_SESSIONS;
    if (released && !session_slot) return;
    if (free_slot == -2) return;  // LinkHub::WAIT_SLOT: a session may be freed in a moment
    if (free_slot >= 0 && free_slot < DUE_TCP_SLOTS && !slots_[free_slot].attached()) {
      // WiFi 1.2.7 has no public call for a TCP peer's address (WiFiDrv's
      // getRemoteData is private, for UDP): peer 0 makes the authentication
      // back-off per session, under its global cap.
      slots_[free_slot].attach(sock, 0);
    } else {
      refuse(sock, busy_line);
    }
    return;
  }
  // Nobody connected: is the server still listening?
  if (ServerDrv::getServerState(sock) == LISTEN) {
    server_down_polls_ = 0;
  } else if (++server_down_polls_ >= kServerRestartPolls) {
    server_down_polls_ = 0;
    if (shield_ready()) ServerDrv::startServer(port_, sock);
  }
}

void DueNet::update_state(uint32_t now) {
  Line l(state_, sizeof state_);
  switch (policy_.state()) {
    case DueNetPolicy::OFF:
      l.add("off");
      if (off_reason_[0]) l.add(": ").add(off_reason_);
      break;
    case DueNetPolicy::WAIT_SHIELD: l.add("waiting for the WiFi shield"); break;
    case DueNetPolicy::NO_SHIELD: l.add(policy_.problem()); break;
    case DueNetPolicy::SEND_JOIN:
    case DueNetPolicy::JOINING: l.add("joining ").add(ssid_); break;
    case DueNetPolicy::LISTEN: l.add("joined ").add(ssid_).add(", starting the server"); break;
    case DueNetPolicy::UP:
      l.add("listening on ").num(ip_[0]).add(".").num(ip_[1]).add(".").num(ip_[2]).add(".")
          .num(ip_[3]).add(":").num(port_);
      break;
    case DueNetPolicy::DROPPING: l.add(policy_.problem()); break;
    case DueNetPolicy::BACKOFF:
      l.add("rejoining ").add(ssid_).add(" in ").num((policy_.wait_left_ms(now) + 999) / 1000).add(" s");
      if (policy_.problem()[0]) l.add(" (").add(policy_.problem()).add(")");
      break;
  }
}
