// The host link on Linux: the console on stdin/stdout and a TCP listener
// standing in for the Due's WiFiServer. Everything is non-blocking.
#ifndef NATIVE_NET_H
#define NATIVE_NET_H

#include <stdint.h>

#include "link_stream.h"

// stdin/stdout as one link stream (the USB console of the Due).
class NativeConsole : public hostlink::LinkStream {
 public:
  NativeConsole();
  size_t read(uint8_t* buf, size_t n) override;
  size_t write(const uint8_t* buf, size_t n) override;
  bool connected() override { return true; }
  int fd() const { return in_fd_; }

 private:
  int in_fd_;
  bool eof_;
};

// TCP keep-alive on every connection, so a peer that vanished without
// closing (its WiFi dropped) is noticed even while the session is silent:
// first probe after NATIVE_KEEPIDLE_S idle seconds, then every
// NATIVE_KEEPINTVL_S, given up after NATIVE_KEEPCNT unanswered (about 16 s).
// NATIVE_USER_TIMEOUT_MS does the same for data we sent that is never
// acknowledged (telemetry to a dead watcher).
#define NATIVE_KEEPIDLE_S 10
#define NATIVE_KEEPINTVL_S 2
#define NATIVE_KEEPCNT 3
#define NATIVE_USER_TIMEOUT_MS 16000
// After an accept that failed for want of a file descriptor (or memory),
// the listener is not polled for this long, so the pending connection
// cannot make the loop spin.
#define NATIVE_ACCEPT_PAUSE_MS 200
// The listener's queue: more than the strangers a test or a lab network
// throws at it (issue: 16 reconnecting clients and the operator).
#define NATIVE_LISTEN_QUEUE 64

// One accepted TCP connection.
class NativeTcpClient : public hostlink::LinkStream {
 public:
  NativeTcpClient() : fd_(-1), open_(false), eof_(false), peer_(0) {}
  void attach(int fd);
  void release();
  // Holds a connection (the slot is taken).
  bool in_use() const { return fd_ >= 0; }
  size_t read(uint8_t* buf, size_t n) override;
  size_t write(const uint8_t* buf, size_t n) override;
  bool connected() override { return open_; }
  bool input_ended() override;
  void close() override { release(); }
  uint32_t peer() override { return peer_; }
  // The kernel and the peer's TCP keep what is not read yet.
  bool holds_unread() override { return true; }
  int fd() const { return fd_; }
  // The descriptor to poll for input, -1 when there is none to wait for (a
  // peer that half-closed stays readable at end of file: polling it would spin).
  int poll_fd() const { return eof_ ? -1 : fd_; }

 private:
  int fd_;
  bool open_;
  bool eof_;       // the peer sent FIN: nothing more will come, writing still works
  uint32_t peer_;  // IPv4 address, host order
};

// UDP `stop` on the --tcp port: a non-blocking datagram socket.
class NativeDatagram : public hostlink::DatagramPort {
 public:
  NativeDatagram() : fd_(-1), from_len_(0) {}
  bool open(const char* host, uint16_t port, char* err, uint32_t cap);
  size_t receive(uint8_t* buf, size_t cap) override;
  void reply(const uint8_t* buf, size_t n) override;
  int fd() const { return fd_; }

 private:
  int fd_;
  unsigned char from_[16];  // struct sockaddr_in of the last sender
  unsigned int from_len_;
};

// Four slots: the hub's LINK_MAX_TCP_SESSIONS sessions and its stop gate.
#define NATIVE_TCP_CLIENTS 4

// Listening socket plus a fixed pool of clients.
class NativeTcpServer {
 public:
  NativeTcpServer() : listen_fd_(-1), spare_fd_(-1), port_(0), paused_until_us_(0) {}
  // Listen on host:port (port 0 picks a free one); false with a message.
  bool listen(const char* host, uint16_t port, char* err, uint32_t cap);
  // Accept one waiting connection into client slot `slot`, or refuse it
  // with busy_line when slot is -1, or leave it waiting when slot is -2;
  // false if nobody was taken.
  bool accept_into(int slot, const char* busy_line);
  // A connection waits in the listener's queue (looked at, not taken).
  bool waiting() const;
  uint16_t port() const { return port_; }
  int fd() const { return listen_fd_; }
  // The listener to poll, -1 while accepting is paused (see NATIVE_ACCEPT_PAUSE_MS).
  int poll_fd() const;
  NativeTcpClient* client(int i) { return &clients_[i]; }

 private:
  void refuse_without_fd();

  int listen_fd_;
  int spare_fd_;  // kept open so a connection can still be told why when the descriptors run out
  uint16_t port_;
  uint64_t paused_until_us_;
  NativeTcpClient clients_[NATIVE_TCP_CLIENTS];
};

// /dev/urandom behind the link's entropy interface. good() is false when it
// cannot be opened or read (PERSEUS_NATIVE_URANDOM names another device, for
// the tests that prove the link then refuses to authenticate).
class NativeEntropy : public hostlink::Entropy {
 public:
  NativeEntropy() : fd_(-1), good_(false) {}
  void fill(uint8_t* buf, size_t n) override;
  bool good() override { return good_; }

 private:
  int fd_;
  bool good_;
};

#endif
