// What a board provides to the link: byte streams (USB serial, a TCP
// connection) and a source of unpredictable bytes for nonces.
#ifndef LINK_STREAM_H
#define LINK_STREAM_H

#include <stddef.h>
#include <stdint.h>

namespace hostlink {

// One connection. Neither call may block: read returns what is there (0 if
// nothing), write returns how much it accepted (possibly 0).
class LinkStream {
 public:
  virtual size_t read(uint8_t* buf, size_t n) = 0;
  virtual size_t write(const uint8_t* buf, size_t n) = 0;
  // False once the peer has gone (or before one came); the hub then ends the session.
  virtual bool connected() = 0;
  // True once the peer will send nothing more (it shut down its sending
  // side, as `nc -N` does, or closed): the hub answers what it sent, writes
  // the reply out, then closes. Cheap to call; never blocks.
  virtual bool input_ended() { return false; }
  // True when bytes not read yet wait at the peer's side without loss (TCP's
  // flow control): the hub may then take an upload no faster than the
  // store's check keeps up with it. The console's bytes are dropped when
  // its queue is full, so it says false and is read as fast as it comes.
  virtual bool holds_unread() { return false; }
  // The hub is done with this connection (quiet too long, the stop gate has
  // answered, the peer half-closed): close it. Afterwards connected() is false
  // and the slot may take the next peer. The console never gets this.
  virtual void close() {}
  // The peer's address (IPv4, any fixed encoding) for the per-source
  // authentication back-off; 0 if unknown (the back-off is then per session).
  virtual uint32_t peer() { return 0; }

 protected:
  ~LinkStream() {}
};

// A connectionless port for `stop` (UDP on the link port: the WiFi shield's
// WiFiUDP, a datagram socket on Linux). No peer holds anything here, so no
// client can keep another's stop out. Neither call may block.
class DatagramPort {
 public:
  // The next waiting datagram into buf (cut to cap); its length, 0 if none.
  // Its sender becomes the one reply() answers.
  virtual size_t receive(uint8_t* buf, size_t cap) = 0;
  // One datagram to the sender of the last one received (best effort).
  virtual void reply(const uint8_t* buf, size_t n) = 0;

 protected:
  ~DatagramPort() {}
};

// What the board asks when a connection is waiting to be accepted (the hub
// answers; asking may make room, so ask only when someone waits).
class SlotChooser {
 public:
  // The TCP slot for the waiting connection, the stop gate's slot, -2 to
  // leave it waiting for now, or -1 to refuse it with busy_line().
  virtual int free_tcp_slot() = 0;
  virtual const char* refuse_line() = 0;

 protected:
  ~SlotChooser() {}
};

// Board entropy (the SAM3X TRNG, /dev/urandom on Linux): fills buf with
// unpredictable bytes, never blocks.
class Entropy {
 public:
  virtual void fill(uint8_t* buf, size_t n) = 0;
  // False when the last fill() could not give unpredictable bytes (no
  // random device, a TRNG that did not deliver or repeated itself). The hub
  // then refuses to authenticate: a predictable challenge lets a recorded
  // answer replay.
  virtual bool good() { return true; }

 protected:
  ~Entropy() {}
};

}  // namespace hostlink

#endif
