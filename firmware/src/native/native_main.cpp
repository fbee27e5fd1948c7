// perseus-native: the real firmware as a Linux process.
//   perseus-native --bus PATH [--baud N] --sd DIR [--tcp HOST:PORT]
//   perseus-native --sim-bus FD [--sim-cycle-us N] [--sim-pre-us N] [--sim-turnaround-ns N] ...
// The USB console is stdin/stdout; board messages go to stderr. With
// --sim-bus the board runs on simulated time (native_sim.h).
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "app.h"
#include "native_board.h"

namespace {

volatile sig_atomic_t g_quit = 0;

void on_signal(int) { g_quit = 1; }

const char kUsage[] =
    "usage: perseus-native --bus PATH [--baud N] --sd DIR [--tcp HOST:PORT]\n"
    "  --bus PATH      the servo bus: a tty (U2D2) or the emulator's pseudo-terminal\n"
    "  --baud N        bus baud rate, overriding bus_baud of the card's PERSEUS.CFG\n"
    "  --sd DIR        directory standing in for the SD card (must exist)\n"
    "  --tcp HOST:PORT listen for the host link (the WiFi shield); port 0 picks one\n"
    "  --sim-bus FD    instead of --bus: the simulated wire on socket FD, every clock simulated\n"
    "                  (tests_hil_sim/simclock_rig.py); the timing is the Due's, not the host's\n"
    "  --sim-cycle-us N      CPU time of one control cycle on the Due, in total (default 100:\n"
    "                        8 400 cycles at 84 MHz); the bus carries the exchange meanwhile\n"
    "  --sim-pre-us N        the part of it before the first byte goes out: collecting the\n"
    "                        replies, encoding the packets (default 15; at most --sim-cycle-us)\n"
    "  --sim-turnaround-ns N the RS-485 driver enable before each transmission (default 1000)\n"
    "  --sim-start-us N      the simulated clock at start (default 1000000; near 4294967295\n"
    "                        the 32-bit micros() wraps during the run)\n"
    "The USB console is stdin/stdout.\n";

int usage_error(const char* what, const char* detail) {
  fprintf(stderr, "perseus-native: %s%s%s\n%s", what, detail ? ": " : "", detail ? detail : "", kUsage);
  return 2;
}

bool parse_u32(const char* s, uint32_t* out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  errno = 0;
  unsigned long v = strtoul(s, &end, 10);
  if (errno || *end || s[0] == '-' || v > 0xFFFFFFFFul) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

struct Args {
  const char* bus;
  uint32_t baud;
  const char* sd;
  char tcp_host[64];
  uint32_t tcp_port;
  bool tcp;
  int sim_fd;  // -1: the real bus
  uint32_t sim_cycle_us;
  uint32_t sim_pre_us;
  uint32_t sim_turnaround_ns;
  uint32_t sim_start_us;
};

bool is_option(const char* k) {
  static const char* const kOptions[] = {"--bus", "--baud", "--sd", "--tcp", "--sim-bus", "--sim-cycle-us",
                                         "--sim-pre-us", "--sim-turnaround-ns", "--sim-start-us"};
  for (size_t i = 0; i < sizeof kOptions / sizeof kOptions[0]; ++i)
    if (!strcmp(k, kOptions[i])) return true;
  return false;
}

int parse_args(int argc, char** argv, Args* a) {
  memset(a, 0, sizeof *a);
  a->sim_fd = -1;
  a->sim_cycle_us = 100;
  a->sim_pre_us = 15;
  a->sim_turnaround_ns = 1000;
  a->sim_start_us = 1000000;
  for (int i = 1; i < argc; ++i) {
    const char* k = argv[i];
    if (!strcmp(k, "-h") || !strcmp(k, "--help")) {
      fputs(kUsage, stdout);
      exit(0);
    }
    if (!is_option(k)) return usage_error("unknown argument", k);
    if (i + 1 >= argc) return usage_error(k, "needs a value");
    const char* v = argv[++i];
    if (!strcmp(k, "--bus")) {
      a->bus = v;
    } else if (!strcmp(k, "--baud")) {
      if (!parse_u32(v, &a->baud) || a->baud == 0) return usage_error("--baud: not a baud rate", v);
    } else if (!strcmp(k, "--sd")) {
      a->sd = v;
    } else if (!strcmp(k, "--sim-bus")) {
      uint32_t fd = 0;
      if (!parse_u32(v, &fd) || fd > 65535) return usage_error("--sim-bus: not a file descriptor", v);
      a->sim_fd = static_cast<int>(fd);
    } else if (!strcmp(k, "--sim-cycle-us")) {
      if (!parse_u32(v, &a->sim_cycle_us) || a->sim_cycle_us > 100000) return usage_error("--sim-cycle-us: 0..100000", v);
    } else if (!strcmp(k, "--sim-pre-us")) {
      if (!parse_u32(v, &a->sim_pre_us) || a->sim_pre_us > 100000) return usage_error("--sim-pre-us: 0..100000", v);
    } else if (!strcmp(k, "--sim-turnaround-ns")) {
      if (!parse_u32(v, &a->sim_turnaround_ns) || a->sim_turnaround_ns > 1000000)
        return usage_error("--sim-turnaround-ns: 0..1000000", v);
    } else if (!strcmp(k, "--sim-start-us")) {
      if (!parse_u32(v, &a->sim_start_us)) return usage_error("--sim-start-us: not a number", v);
    } else {
      const char* colon = strrchr(v, ':');
      if (!colon || colon == v || static_cast<size_t>(colon - v) >= sizeof a->tcp_host) {
        return usage_error("--tcp: expected HOST:PORT", v);
      }
      memcpy(a->tcp_host, v, colon - v);
      a->tcp_host[colon - v] = 0;
      if (!parse_u32(colon + 1, &a->tcp_port) || a->tcp_port > 65535) return usage_error("--tcp: bad port", colon + 1);
      a->tcp = true;
    }
  }
  if (a->sim_pre_us > a->sim_cycle_us) return usage_error("--sim-pre-us is part of --sim-cycle-us: at most it", nullptr);
  if (a->bus && a->sim_fd >= 0) return usage_error("--bus and --sim-bus exclude each other", nullptr);
  if (!a->bus && a->sim_fd < 0) return usage_error("--bus is required (or --sim-bus)", nullptr);
  if (!a->sd) return usage_error("--sd is required", nullptr);
  struct stat st;
  if (stat(a->sd, &st) != 0 || !S_ISDIR(st.st_mode)) return usage_error("--sd: not a directory", a->sd);
  return 0;
}

NativeBoard g_board;
App g_app(g_board);
SimClock g_sim_clock(0);
SimBus g_sim_bus(g_sim_clock);

// --sim-bus: the control cycle every period of simulated time, loop() in
// between. On the Due the cycle is a timer interrupt and loop() the
// foreground it pre-empts, so loop() costs the cycle nothing here: the clock
// jumps from one cycle to the next, and the wire model alone moves it.
int run_simulated(const Args& args) {
  const uint64_t cycle_ns = static_cast<uint64_t>(args.sim_cycle_us) * 1000u;
  const uint64_t pre_ns = static_cast<uint64_t>(args.sim_pre_us) * 1000u;
  uint64_t period_ns = static_cast<uint64_t>(g_board.control_period_us()) * 1000u;
  uint64_t next = g_sim_clock.now_ns() + period_ns;
  while (!g_quit && !g_sim_bus.failed()) {
    g_sim_clock.advance_to(next);
    uint64_t start = g_sim_clock.now_ns();
    // control_cycle() sends first and computes after: only its first part
    // (collect, encode) comes before the first byte; the rest overlaps the
    // exchange, and the next cycle waits for all of it
    g_sim_bus.hold_until(start + pre_ns);
    g_app.control_cycle();
    g_sim_clock.advance_to(start + cycle_ns);
    period_ns = static_cast<uint64_t>(g_board.control_period_us()) * 1000u;
    next = start + period_ns;
    // a cycle longer than its period: the next one starts at once (the timer interrupt is pending)
    if (next < g_sim_clock.now_ns()) next = g_sim_clock.now_ns();
    g_app.loop();
  }
  return g_sim_bus.failed() ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  int rc = parse_args(argc, argv, &args);
  if (rc) return rc;

  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  // fsync on every close would stall the control cycle, which shares this
  // thread on Linux; the Due's card is durable on close, the directory need not be
  g_board.card().set_durable(false);
  if (!g_board.card().mount(args.sd)) {
    fprintf(stderr, "perseus-native: --sd: cannot use '%s' as the card\n", args.sd);
    return 2;
  }
  uint32_t open_baud = args.baud ? args.baud : PERSEUS_DEFAULT_BAUD;
  static SimLink sim_link(args.sim_fd);
  if (args.sim_fd >= 0) {
    g_sim_clock.advance_to(static_cast<uint64_t>(args.sim_start_us) * 1000u);
    g_sim_bus.attach(&sim_link);
    g_sim_bus.set_turnaround_ns(args.sim_turnaround_ns);
    g_sim_bus.set_baud(open_baud);
    g_board.use_sim(&g_sim_clock, &g_sim_bus);
  } else if (!g_board.serial().open(args.bus, open_baud)) {
    fprintf(stderr, "perseus-native: --bus: cannot open '%s': %s\n", args.bus, strerror(errno));
    return 2;
  }
  // a U2D2's FTDI latency timer: lowered to 1 ms, or said plainly what it costs
  if (g_board.serial().latency().note[0]) fprintf(stderr, "perseus-native: %s\n", g_board.serial().latency().note);
  if (args.tcp) {
    char err[128];
    if (!g_board.tcp().listen(args.tcp_host, static_cast<uint16_t>(args.tcp_port), err, sizeof err)) {
      fprintf(stderr, "perseus-native: %s\n", err);
      return 2;
    }
    if (!g_board.udp().open(args.tcp_host, g_board.tcp().port(), err, sizeof err)) {
      fprintf(stderr, "perseus-native: %s\n", err);
      return 2;
    }
    g_board.enable_tcp();
  }
  if (args.baud) g_app.override_bus_baud(args.baud);

  g_app.setup();
  char sim_name[64];
  snprintf(sim_name, sizeof sim_name, "sim:%d (cycle %u us, %u before the first byte)", args.sim_fd, args.sim_cycle_us,
           args.sim_pre_us);
  fprintf(stderr, "perseus-native: bus %s at %u baud, card %s, tcp %s:%u, control %u us\n",
          args.sim_fd >= 0 ? sim_name : args.bus, g_board.bus().baud(), args.sd, args.tcp ? args.tcp_host : "off", args.tcp ? g_board.tcp().port() : 0,
          g_board.control_period_us());
  fflush(stderr);

  if (args.sim_fd >= 0) {
    int rc = run_simulated(args);
    if (rc) fprintf(stderr, "perseus-native: %s\n", sim_link.error());
    fprintf(stderr, "perseus-native: stopping\n");
    return rc;
  }

  // The control cycle on schedule, the slow loop in between.
  uint64_t period = g_board.control_period_us();
  uint64_t next = native_monotonic_us() + period;
  while (!g_quit) {
    uint64_t now = native_monotonic_us();
    if (now >= next) {
      g_app.control_cycle();
      next += period;
      if (now > next + 20 * period) next = now + period;  // suspended: resynchronise, don't burst
      period = g_board.control_period_us();
    }
    g_app.loop();
    now = native_monotonic_us();
    // a sliced check (commit, run's load) goes on at once, as on the Due, whose
    // loop() never sleeps; otherwise sleep until the next cycle or input
    if (next > now && !g_app.checking()) {
      uint64_t wait = next - now;
      // Wait only for what the link can serve now: input a session will
      // take, room for output it has waiting (a peer that reads nothing
      // while its input waits would otherwise wake the loop at once, forever).
      struct pollfd fds[3 + NATIVE_TCP_CLIENTS];
      int n = 0;
      fds[n].fd = g_board.console_fd();
      fds[n++].events = POLLIN;
      if (g_board.tcp().poll_fd() >= 0) {
        fds[n].fd = g_board.tcp().poll_fd();
        fds[n++].events = POLLIN;
      }
      if (g_board.udp().fd() >= 0) {
        fds[n].fd = g_board.udp().fd();
        fds[n++].events = POLLIN;
      }
      for (int i = 0; i < NATIVE_TCP_CLIENTS; ++i) {
        short ev = 0;
        if (g_app.link().takes_input(static_cast<uint8_t>(i))) ev |= POLLIN;
        if (g_app.link().has_output(static_cast<uint8_t>(i))) ev |= POLLOUT;
        int fd = (ev & POLLIN) ? g_board.tcp().client(i)->poll_fd() : g_board.tcp().client(i)->fd();
        if (ev != 0 && fd >= 0) {
          fds[n].fd = fd;
          fds[n++].events = ev;
        }
      }
      struct timespec ts;
      ts.tv_sec = static_cast<time_t>(wait / 1000000u);
      ts.tv_nsec = static_cast<long>((wait % 1000000u) * 1000u);
      ppoll(fds, static_cast<nfds_t>(n), &ts, nullptr);
    }
  }
  fprintf(stderr, "perseus-native: stopping\n");
  return 0;
}
