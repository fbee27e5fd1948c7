// Non-blocking console and TCP streams for the Linux board.
#include "native_net.h"

#include "native_serial.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

namespace {

void set_nonblocking(int fd) {
  int flags = fcntl(fd, F_GETFL, 0);
  if (flags >= 0) fcntl(fd, F_SETFL, flags | O_NONBLOCK);
}

}  // namespace

NativeConsole::NativeConsole() : in_fd_(0), eof_(false) {
  set_nonblocking(0);
  // The control cycle shares this thread on Linux: a slow reader of stdout
  // must cost output (the hub keeps it and counts drops), never a late cycle.
  set_nonblocking(1);
}

size_t NativeConsole::read(uint8_t* buf, size_t n) {
  if (eof_ || n == 0) return 0;
  ssize_t got = ::read(in_fd_, buf, n);
  if (got == 0) eof_ = true;  // stdin closed: keep writing, stop reading
  return got > 0 ? static_cast<size_t>(got) : 0;
}

size_t NativeConsole::write(const uint8_t* buf, size_t n) {
  size_t done = 0;
  while (done < n) {
    ssize_t w = ::write(1, buf + done, n - done);
    if (w > 0) {
      done += static_cast<size_t>(w);
    } else if (w < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  return done;
}

void NativeTcpClient::attach(int fd) {
  fd_ = fd;
  open_ = true;
  eof_ = false;
  peer_ = 0;
  struct sockaddr_in addr;
  socklen_t len = sizeof addr;
  if (getpeername(fd, reinterpret_cast<struct sockaddr*>(&addr), &len) == 0 && addr.sin_family == AF_INET) {
    peer_ = ntohl(addr.sin_addr.s_addr);
  }
}

void NativeTcpClient::release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  open_ = false;
  eof_ = false;
}

size_t NativeTcpClient::read(uint8_t* buf, size_t n) {
  if (!open_ || eof_ || n == 0) return 0;
  ssize_t got = ::recv(fd_, buf, n, MSG_DONTWAIT);
  if (got == 0) {
    // FIN: the peer sends nothing more, but may still read (nc -N). The hub
    // answers what came, then closes; the slot is freed then.
    eof_ = true;
    return 0;
  }
  if (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
    release();  // reset, or the keep-alive gave up: the peer is gone
    return 0;
  }
  return got > 0 ? static_cast<size_t>(got) : 0;
}

// A look without taking anything: end of file now, with nothing unread before it?
bool NativeTcpClient::input_ended() {
  if (!open_) return true;
  if (eof_) return true;
  uint8_t c;
  ssize_t got = ::recv(fd_, &c, 1, MSG_PEEK | MSG_DONTWAIT);
  if (got == 0) eof_ = true;
  return eof_;
}

size_t NativeTcpClient::write(const uint8_t* buf, size_t n) {
  if (!open_ || n == 0) return 0;
  ssize_t w = ::send(fd_, buf, n, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (w < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) release();
    return 0;
  }
  return static_cast<size_t>(w);
}

bool NativeTcpServer::listen(const char* host, uint16_t port, char* err, uint32_t cap) {
  struct addrinfo hints;
  memset(&hints, 0, sizeof hints);
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  char port_text[8];
  snprintf(port_text, sizeof port_text, "%u", port);
  struct addrinfo* res = nullptr;
  int rc = getaddrinfo(host, port_text, &hints, &res);
  if (rc != 0 || res == nullptr) {
    snprintf(err, cap, "--tcp: cannot resolve '%s': %s", host, gai_strerror(rc));
    return false;
  }
  int fd = socket(res->ai_family, res->ai_socktype | SOCK_CLOEXEC, 0);
  int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  // The queue holds every connection the hub leaves waiting its turn
  // (LINK_PREEMPT_MIN_AGE_MS): a short one drops SYNs, and a dropped
  // newcomer retries only after a second or more.
  if (fd < 0 || bind(fd, res->ai_addr, res->ai_addrlen) != 0 || ::listen(fd, NATIVE_LISTEN_QUEUE) != 0) {
    snprintf(err, cap, "--tcp: cannot listen on %s:%u: %s", host, port, strerror(errno));
    if (fd >= 0) ::close(fd);
    freeaddrinfo(res);
    return false;
  }
  freeaddrinfo(res);
  set_nonblocking(fd);
  struct sockaddr_in bound;
  socklen_t len = sizeof bound;
  getsockname(fd, reinterpret_cast<struct sockaddr*>(&bound), &len);
  port_ = ntohs(bound.sin_port);
  listen_fd_ = fd;
  spare_fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  return true;
}

int NativeTcpServer::poll_fd() const {
  if (listen_fd_ < 0) return -1;
  if (paused_until_us_ != 0 && native_monotonic_us() < paused_until_us_) return -1;
  return listen_fd_;
}

// Out of descriptors: give the spare one up for a moment to take the
// connection, say why, and close it; if even that fails, stop looking at
// the listener for a while rather than spin on it.
void NativeTcpServer::refuse_without_fd() {
  if (spare_fd_ >= 0) {
    ::close(spare_fd_);
    spare_fd_ = -1;
    int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd >= 0) {
      static const char kLine[] = "error busy: the device has no file descriptor left for a connection\n";
      ssize_t ignored = ::send(fd, kLine, sizeof kLine - 1, MSG_DONTWAIT | MSG_NOSIGNAL);
      (void)ignored;
      ::close(fd);
    }
    spare_fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (fd >= 0 && spare_fd_ >= 0) return;
  }
  paused_until_us_ = native_monotonic_us() + NATIVE_ACCEPT_PAUSE_MS * 1000u;
  static bool told = false;
  if (!told) {
    fprintf(stderr, "perseus-native: accept: %s; connections wait\n", strerror(errno));
    told = true;
  }
}

bool NativeTcpServer::accept_into(int slot, const char* busy_line) {
  if (poll_fd() < 0 || slot == -2) return false;  // -2: the hub says wait (LinkHub::WAIT_SLOT)
  int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) {
    if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) refuse_without_fd();
    return false;
  }
  paused_until_us_ = 0;
  if (slot >= 0 && slot < NATIVE_TCP_CLIENTS && !clients_[slot].in_use()) {
    int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    int idle = NATIVE_KEEPIDLE_S, intvl = NATIVE_KEEPINTVL_S, cnt = NATIVE_KEEPCNT;
    unsigned int user_ms = NATIVE_USER_TIMEOUT_MS;
    setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &one, sizeof one);
    setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
    setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &intvl, sizeof intvl);
    setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &cnt, sizeof cnt);
    setsockopt(fd, IPPROTO_TCP, TCP_USER_TIMEOUT, &user_ms, sizeof user_ms);
    clients_[slot].attach(fd);
    return true;
  }
  ssize_t ignored = ::send(fd, busy_line, strlen(busy_line), MSG_DONTWAIT | MSG_NOSIGNAL);
  (void)ignored;
  ::close(fd);
  return true;
}

bool NativeTcpServer::waiting() const {
  if (poll_fd() < 0) return false;
  struct pollfd p;
  p.fd = listen_fd_;
  p.events = POLLIN;
  p.revents = 0;
  return ::poll(&p, 1, 0) > 0 && (p.revents & POLLIN);
}

bool NativeDatagram::open(const char* host, uint16_t port, char* err, uint32_t cap) {
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof addr);
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  struct addrinfo hints;
  memset(&hints, 0, sizeof hints);
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_PASSIVE;
  struct addrinfo* res = nullptr;
  if (getaddrinfo(host, nullptr, &hints, &res) != 0 || res == nullptr) {
    snprintf(err, cap, "--tcp: cannot resolve '%s' for UDP", host);
    return false;
  }
  addr.sin_addr = reinterpret_cast<struct sockaddr_in*>(res->ai_addr)->sin_addr;
  freeaddrinfo(res);
  int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0 || bind(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof addr) != 0) {
    snprintf(err, cap, "--tcp: cannot bind UDP %s:%u for stop: %s", host, port, strerror(errno));
    if (fd >= 0) ::close(fd);
    return false;
  }
  fd_ = fd;
  return true;
}

size_t NativeDatagram::receive(uint8_t* buf, size_t cap) {
  if (fd_ < 0 || cap == 0) return 0;
  socklen_t len = sizeof from_;
  ssize_t got = ::recvfrom(fd_, buf, cap, MSG_DONTWAIT, reinterpret_cast<struct sockaddr*>(from_), &len);
  if (got <= 0) return 0;  // an empty datagram is nothing to answer
  from_len_ = len;
  return static_cast<size_t>(got);
}

void NativeDatagram::reply(const uint8_t* buf, size_t n) {
  if (fd_ < 0 || from_len_ == 0) return;
  ssize_t ignored = ::sendto(fd_, buf, n, MSG_DONTWAIT | MSG_NOSIGNAL, reinterpret_cast<struct sockaddr*>(from_),
                             from_len_);
  (void)ignored;
}

// Opened once; a failed open is tried again on the next challenge.
void NativeEntropy::fill(uint8_t* buf, size_t n) {
  if (fd_ < 0) {
    const char* path = getenv("PERSEUS_NATIVE_URANDOM");
    fd_ = ::open(path && path[0] ? path : "/dev/urandom", O_RDONLY | O_CLOEXEC);
  }
  size_t done = 0;
  while (fd_ >= 0 && done < n) {
    ssize_t got = ::read(fd_, buf + done, n - done);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) break;
    done += static_cast<size_t>(got);
  }
  good_ = done == n;
  if (!good_) {
    // Never a predictable nonce that looks random: zeros, and good() says so.
    memset(buf, 0, n);
    static bool told = false;
    if (!told) {
      fprintf(stderr, "perseus-native: no random source (%s): authentication is refused\n", strerror(errno));
      told = true;
    }
  }
}
