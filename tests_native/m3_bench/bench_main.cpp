// The Cortex-M3 benchmark image: the whole App built with the Due image's
// flags (scripts/m3_image.sh) against a board of fakes, run under an ARM
// emulator by host_tools/perseus/m3emu.py, which counts the Thumb-2
// instructions of every App::control_cycle() and App::loop() call. Never
// flashed.
//
// The harness calls bench_mark() before and after each call; the emulator
// hooks that function, so the fakes' own work (the servos answering, between
// the calls) is never counted, while what the Due's port does inside a call
// (copy bytes in and out of its buffers) is. The host talks to the firmware
// through the console (bench_in / bench_out, the ordinary host-link text
// protocol) and reads the chain's counters; all of that lives in the
// "external RAM" region (0x60000000, not the SAM3X's 96 KB), as does the RAM
// card, which stands for the SD card.
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "dxl_crc.h"
#include "dxl_packet.h"
#include "dxl_protocol.h"
#include "dxl_table.h"

// .bss.*: no bytes in the object file; bench.ld sends it to the external region.
#define BENCH_EXT __attribute__((section(".bss.bench_ext")))

// What bench_mark() says happened (in r0).
enum BenchMark : uint32_t {
  MARK_SETUP_BEGIN = 1,
  MARK_SETUP_END = 2,
  MARK_CYCLE_BEGIN = 3,
  MARK_CYCLE_END = 4,
  MARK_LOOP_BEGIN = 5,
  MARK_LOOP_END = 6,
};

// Sizes of the host's mailbox and of the RAM card.
#define BENCH_IN_BYTES (512u * 1024u)
#define BENCH_OUT_BYTES (64u * 1024u)
#define BENCH_CARD_FILES 16u
#define BENCH_FILE_BYTES (2u * 1024u * 1024u)
#define BENCH_CARD_DIRS 8u
#define BENCH_CONSOLE_CHUNK 64u   // bytes per console read: one USB packet
#define BENCH_RX_BYTES 1024u      // the Due's PDC receive buffer is as large (due_config.h)
#define BENCH_TX_BYTES 512u

// Written by the host before the first instruction (this region is not
// cleared at reset), read and written by both afterwards.
extern "C" {
BENCH_EXT char bench_cfg[512];             // PERSEUS.CFG, NUL-terminated
BENCH_EXT uint32_t bench_servo_firmware;   // Firmware Version the servos report (45+: Fast Sync Read)
BENCH_EXT uint32_t bench_in_len;           // console bytes the host has put in bench_in
BENCH_EXT uint32_t bench_in_pos;           // ... and the firmware has read
BENCH_EXT uint8_t bench_in[BENCH_IN_BYTES];
BENCH_EXT uint32_t bench_out_len;          // console bytes written; the host empties it
BENCH_EXT uint8_t bench_out[BENCH_OUT_BYTES];
BENCH_EXT uint32_t bench_out_lost;         // bytes that did not fit (the host read too rarely)
// What the chain saw: instruction packets by kind, and how often the goals moved.
BENCH_EXT uint32_t bench_sync_writes;
BENCH_EXT uint32_t bench_sync_reads;
BENCH_EXT uint32_t bench_fast_sync_reads;
BENCH_EXT uint32_t bench_other_packets;
BENCH_EXT uint32_t bench_goal_changes;
BENCH_EXT uint32_t bench_now_lo;           // simulated time, us (for the host's log)
BENCH_EXT uint8_t bench_card[BENCH_CARD_FILES][BENCH_FILE_BYTES];

// The emulator hooks this function's first instruction.
__attribute__((noinline, used)) void bench_mark(uint32_t what) { __asm__ volatile("" : : "r"(what) : "memory"); }
}

namespace {

uint64_t g_now_us = 1000;

// --- the servo chain: four XH430-W210 on a port like the Due's ---------------
//
// write() copies bytes as the Due's DueBus does (into a transmit slot);
// peek() and consume() hand out the receive buffer in place, as DueBus's do;
// serve(), called between the measured calls, plays the servos: it takes the
// instruction packets written and puts their replies in the receive buffer,
// as if they had come over the wire during the period.
class BenchChain : public dxl::InPlacePort {
 public:
  static const uint8_t kCount = 4;

  BenchChain() : baud_(1000000), tx_len_(0), rx_len_(0), rx_pos_(0) {
    for (uint8_t i = 0; i < kCount; ++i) {
      memset(mem_[i], 0, sizeof mem_[i]);
      mem_[i][dxl::xh430::ID.address] = static_cast<uint8_t>(i + 1);
      set32(i, dxl::xh430::MODEL_NUMBER.address, dxl::xh430::MODEL_XH430_W210, 2);
      mem_[i][dxl::xh430::STATUS_RETURN_LEVEL.address] = 2;
      // joints at 0 degrees; the gripper open (raw 1 + its Homing Offset)
      int32_t p = i == PERSEUS_GRIPPER_CHANNEL ? 1 + PERSEUS_GRIPPER_ZERO_OFFSET : PERSEUS_JOINT_ZERO_COUNT;
      set32(i, dxl::xh430::PRESENT_POSITION.address, p, 4);
      set32(i, dxl::xh430::GOAL_POSITION.address, p, 4);
      set32(i, dxl::xh430::PRESENT_CURRENT.address, 12, 2);
    }
  }

  void set_firmware(uint8_t v) {
    for (uint8_t i = 0; i < kCount; ++i) mem_[i][dxl::xh430::FIRMWARE_VERSION.address] = v;
  }

  size_t write(const uint8_t* data, size_t len) override {
    size_t room = BENCH_TX_BYTES - tx_len_;
    size_t n = len < room ? len : room;
    memcpy(tx_ + tx_len_, data, n);
    tx_len_ += n;
    return n;
  }
  const uint8_t* peek(size_t* n) override {
    *n = rx_len_ - rx_pos_;
    return rx_ + rx_pos_;
  }
  void consume(size_t n) override {
    rx_pos_ += n < rx_len_ - rx_pos_ ? n : rx_len_ - rx_pos_;
    if (rx_pos_ == rx_len_) rx_pos_ = rx_len_ = 0;
  }
  uint32_t micros() override { return static_cast<uint32_t>(g_now_us); }
  bool set_baud(uint32_t baud) override {
    baud_ = baud;
    return baud != 0;
  }
  uint32_t baud() const override { return baud_; }
  void discard_input() override { rx_pos_ = rx_len_ = 0; }

  // The servos answer everything written since the last call.
  void serve() {
    size_t pos = 0;
    while (pos + 10 <= tx_len_) {
      if (!(tx_[pos] == 0xFF && tx_[pos + 1] == 0xFF && tx_[pos + 2] == 0xFD && tx_[pos + 3] == 0x00)) {
        ++pos;
        continue;
      }
      size_t len = static_cast<size_t>(tx_[pos + 5] | (tx_[pos + 6] << 8));
      if (pos + 7 + len > tx_len_) break;
      uint16_t crc = static_cast<uint16_t>(tx_[pos + 5 + len] | (tx_[pos + 6 + len] << 8));
      if (dxl::crc16(0, tx_ + pos, 5 + len) == crc) packet(tx_ + pos, len);
      pos += 7 + len;
    }
    tx_len_ = 0;
  }

 private:
  void set32(uint8_t i, uint16_t addr, int32_t v, uint8_t size) {
    for (uint8_t k = 0; k < size; ++k) mem_[i][addr + k] = static_cast<uint8_t>(static_cast<uint32_t>(v) >> (8 * k));
  }
  int index_of(uint8_t id) const { return id >= 1 && id <= kCount ? id - 1 : -1; }

  void put_rx(const uint8_t* d, size_t n) {
    if (rx_len_ + n > BENCH_RX_BYTES) return;  // a full buffer loses the bytes, as the PDC would
    memcpy(rx_ + rx_len_, d, n);
    rx_len_ += n;
  }
  void status(uint8_t i, uint8_t err, const uint8_t* params, uint16_t n) {
    uint8_t buf[dxl::STATUS_OVERHEAD + dxl::MAX_REPLY_DATA + dxl::MAX_REPLY_DATA / 3 + 4];
    size_t len = dxl::encode_status(buf, sizeof buf, static_cast<uint8_t>(i + 1), err, params, n);
    put_rx(buf, len);
  }

  // One instruction packet (raw, stuffing left in: none of the harness's
  // parameters ever carries FF FF FD except stuffed goal bytes, undone below).
  void packet(const uint8_t* pk, size_t len) {
    uint8_t p[BENCH_TX_BYTES];
    size_t n = 0;
    for (size_t k = 8; k < 5 + len; ++k) {
      p[n++] = pk[k];
      if (n >= 3 && p[n - 3] == 0xFF && p[n - 2] == 0xFF && p[n - 1] == 0xFD && k + 1 < 5 + len && pk[k + 1] == 0xFD)
        ++k;  // the stuffing byte
    }
    const uint8_t id = pk[4], inst = pk[7];
    const bool bcast = id == dxl::BROADCAST_ID;
    const uint16_t addr = n >= 2 ? static_cast<uint16_t>(p[0] | (p[1] << 8)) : 0;
    const uint16_t dlen = n >= 4 ? static_cast<uint16_t>(p[2] | (p[3] << 8)) : 0;
    switch (inst) {
      case dxl::SYNC_WRITE: {
        ++bench_sync_writes;
        bool moved = false;
        for (size_t k = 4; dlen && k + 1 + dlen <= n; k += 1 + dlen) {
          int i = index_of(p[k]);
          if (i < 0 || addr + dlen > sizeof mem_[0]) continue;
          if (addr == dxl::xh430::GOAL_POSITION.address) {
            moved = moved || memcmp(&mem_[i][addr], &p[k + 1], dlen) != 0;
            // a stiff servo: it is where it was told to be by the next read
            memcpy(&mem_[i][dxl::xh430::PRESENT_POSITION.address], &p[k + 1], 4);
          }
          memcpy(&mem_[i][addr], &p[k + 1], dlen);
        }
        if (moved) ++bench_goal_changes;
        return;
      }
      case dxl::SYNC_READ:
      case dxl::FAST_SYNC_READ: {
        const bool fast = inst == dxl::FAST_SYNC_READ;
        if (fast) ++bench_fast_sync_reads;
        else ++bench_sync_reads;
        if (n < 5 || addr + dlen > sizeof mem_[0]) return;
        if (fast) {
          if (mem_[0][dxl::xh430::FIRMWARE_VERSION.address] < dxl::xh430::FAST_SYNC_READ_MIN_FIRMWARE) return;
          uint8_t buf[8 + dxl::MAX_REPLIES * (dxl::MAX_FAST_DATA + 4)];
          dxl::FastStatusWriter w(buf, sizeof buf);
          w.begin(static_cast<uint8_t>(n - 4), dlen);
          for (size_t k = 4; k < n; ++k) {
            int i = index_of(p[k]);
            if (i >= 0) w.section(0, p[k], &mem_[i][addr]);
          }
          put_rx(buf, w.size());
          return;
        }
        for (size_t k = 4; k < n; ++k) {
          int i = index_of(p[k]);
          if (i >= 0) status(static_cast<uint8_t>(i), 0, &mem_[i][addr], dlen);
        }
        return;
      }
      default:
        break;
    }
    ++bench_other_packets;
    for (uint8_t i = 0; i < kCount; ++i) {
      if (!bcast && index_of(id) != i) continue;
      switch (inst) {
        case dxl::PING: {
          const uint8_t m[3] = {mem_[i][0], mem_[i][1], mem_[i][dxl::xh430::FIRMWARE_VERSION.address]};
          status(i, 0, m, 3);
          break;
        }
        case dxl::READ:
          if (!bcast && n >= 4 && addr + dlen <= sizeof mem_[0]) status(i, 0, &mem_[i][addr], dlen);
          break;
        case dxl::WRITE:
          if (n >= 3 && addr + (n - 2) <= sizeof mem_[0]) memcpy(&mem_[i][addr], &p[2], n - 2);
          if (!bcast) status(i, 0, nullptr, 0);
          break;
        case dxl::REBOOT:
          if (!bcast) status(i, 0, nullptr, 0);
          break;
        default:
          if (!bcast) status(i, dxl::INSTRUCTION_ERROR, nullptr, 0);
          break;
      }
    }
  }

  uint32_t baud_;
  uint8_t mem_[kCount][256];
  uint8_t tx_[BENCH_TX_BYTES];
  size_t tx_len_;
  uint8_t rx_[BENCH_RX_BYTES];
  size_t rx_len_, rx_pos_;
};

// --- the card: a few files in the external region ----------------------------

bool starts_with(const char* s, const char* prefix, size_t n) { return strncmp(s, prefix, n) == 0; }

class RamCard : public FileSystem {
 public:
  RamCard() {
    memset(files_, 0, sizeof files_);
    memset(handles_, 0, sizeof handles_);
    memset(dirs_, 0, sizeof dirs_);
  }
  int open_read(const char* path) override {
    int f = find(path);
    return f < 0 ? -1 : open(f, false, 0);
  }
  int open_new(const char* path) override {
    if (writer_open()) return -1;
    int f = find(path);
    if (f < 0) f = create(path);
    if (f < 0) return -1;
    files_[f].size = 0;
    return open(f, true, 0);
  }
  int open_append(const char* path) override {
    if (writer_open()) return -1;
    int f = find(path);
    if (f < 0) f = create(path);
    if (f < 0) return -1;
    return open(f, true, files_[f].size);
  }
  int32_t read(int h, uint8_t* buf, uint32_t len) override {
    Handle* hd = handle(h);
    if (!hd) return -1;
    uint32_t size = files_[hd->file].size;
    uint32_t n = hd->pos < size ? size - hd->pos : 0;
    if (n > len) n = len;
    memcpy(buf, bench_card[hd->file] + hd->pos, n);
    hd->pos += n;
    return static_cast<int32_t>(n);
  }
  int32_t write(int h, const uint8_t* buf, uint32_t len) override {
    Handle* hd = handle(h);
    if (!hd || !hd->writable) return -1;
    uint32_t room = BENCH_FILE_BYTES - hd->pos;
    uint32_t n = len < room ? len : room;  // fewer than asked: the card is full
    memcpy(bench_card[hd->file] + hd->pos, buf, n);
    hd->pos += n;
    if (hd->pos > files_[hd->file].size) files_[hd->file].size = hd->pos;
    return static_cast<int32_t>(n);
  }
  bool seek(int h, uint32_t pos) override {
    Handle* hd = handle(h);
    if (!hd || pos > files_[hd->file].size) return false;
    hd->pos = pos;
    return true;
  }
  int32_t size(int h) override {
    Handle* hd = handle(h);
    return hd ? static_cast<int32_t>(files_[hd->file].size) : -1;
  }
  bool sync(int h) override { return handle(h) != nullptr; }
  bool close(int h) override {
    Handle* hd = handle(h);
    if (!hd) return false;
    hd->used = false;
    return true;
  }
  bool remove(const char* path) override {
    int f = find(path);
    if (f < 0) return false;
    for (size_t i = 0; i < kHandles; ++i)
      if (handles_[i].used && handles_[i].file == static_cast<uint32_t>(f)) return false;
    files_[f].used = false;
    return true;
  }
  bool exists(const char* path) override {
    if (find(path) >= 0) return true;
    for (size_t i = 0; i < BENCH_CARD_DIRS; ++i)
      if (dirs_[i][0] && strcmp(dirs_[i], path) == 0) return true;
    return false;
  }
  bool make_dir(const char* path) override {
    if (exists(path) || strlen(path) >= STORE_PATH_MAX) return false;
    for (size_t i = 0; i < BENCH_CARD_DIRS; ++i) {
      if (dirs_[i][0]) continue;
      strcpy(dirs_[i], path);
      return true;
    }
    return false;
  }
  bool list(const char* dir, uint16_t index, char* name, uint32_t cap, uint32_t* size) override {
    size_t plen = strlen(dir);
    uint16_t k = 0;
    for (size_t i = 0; i < BENCH_CARD_FILES; ++i) {
      const File& f = files_[i];
      if (!f.used) continue;
      const char* rest = f.path;
      if (plen) {
        if (!starts_with(f.path, dir, plen) || f.path[plen] != '/') continue;
        rest = f.path + plen + 1;
      }
      if (strchr(rest, '/')) continue;
      if (k++ != index) continue;
      if (strlen(rest) + 1 > cap) return false;
      strcpy(name, rest);
      *size = f.size;
      return true;
    }
    return false;
  }

  // For the harness: a file on the card before start-up.
  void put(const char* path, const char* text) {
    int f = find(path);
    if (f < 0) f = create(path);
    if (f < 0) return;
    uint32_t n = static_cast<uint32_t>(strlen(text));
    memcpy(bench_card[f], text, n);
    files_[f].size = n;
  }

 private:
  static const size_t kHandles = 4;
  struct File {
    bool used;
    char path[STORE_PATH_MAX];
    uint32_t size;
  };
  struct Handle {
    bool used;
    bool writable;
    uint32_t file;
    uint32_t pos;
  };

  int find(const char* path) const {
    for (size_t i = 0; i < BENCH_CARD_FILES; ++i)
      if (files_[i].used && strcmp(files_[i].path, path) == 0) return static_cast<int>(i);
    return -1;
  }
  int create(const char* path) {
    if (strlen(path) >= STORE_PATH_MAX) return -1;
    for (size_t i = 0; i < BENCH_CARD_FILES; ++i) {
      if (files_[i].used) continue;
      files_[i].used = true;
      strcpy(files_[i].path, path);
      files_[i].size = 0;
      return static_cast<int>(i);
    }
    return -1;
  }
  bool writer_open() const {
    for (size_t i = 0; i < kHandles; ++i)
      if (handles_[i].used && handles_[i].writable) return true;
    return false;
  }
  int open(int f, bool writable, uint32_t pos) {
    for (size_t i = 0; i < kHandles; ++i) {
      if (handles_[i].used) continue;
      handles_[i].used = true;
      handles_[i].writable = writable;
      handles_[i].file = static_cast<uint32_t>(f);
      handles_[i].pos = pos;
      return static_cast<int>(i);
    }
    return -1;
  }
  Handle* handle(int h) {
    if (h < 0 || static_cast<size_t>(h) >= kHandles || !handles_[h].used) return nullptr;
    return &handles_[h];
  }

  File files_[BENCH_CARD_FILES];
  Handle handles_[kHandles];
  char dirs_[BENCH_CARD_DIRS][STORE_PATH_MAX];
};

// --- the console: the host's mailbox ------------------------------------------

class MailboxConsole : public hostlink::LinkStream {
 public:
  size_t read(uint8_t* buf, size_t n) override {
    uint32_t k = bench_in_len - bench_in_pos;
    if (k > n) k = static_cast<uint32_t>(n);
    if (k > BENCH_CONSOLE_CHUNK) k = BENCH_CONSOLE_CHUNK;
    memcpy(buf, bench_in + bench_in_pos, k);
    bench_in_pos += k;
    return k;
  }
  size_t write(const uint8_t* buf, size_t n) override {
    uint32_t room = BENCH_OUT_BYTES - bench_out_len;
    uint32_t k = n < room ? static_cast<uint32_t>(n) : room;
    memcpy(bench_out + bench_out_len, buf, k);
    bench_out_len += k;
    bench_out_lost += static_cast<uint32_t>(n - k);
    return n;
  }
  bool connected() override { return true; }
};

class QuietStream : public hostlink::LinkStream {
 public:
  size_t read(uint8_t*, size_t) override { return 0; }
  size_t write(const uint8_t*, size_t n) override { return n; }
  bool connected() override { return false; }
};

class Counter : public hostlink::Entropy {
 public:
  void fill(uint8_t* buf, size_t n) override {
    for (size_t i = 0; i < n; ++i) buf[i] = static_cast<uint8_t>(++x_ * 131u + 7u);
  }

 private:
  uint32_t x_ = 0;
};

class BenchBoard : public Board {
 public:
  dxl::Port& bus() override { return chain_; }
  FileSystem& storage() override { return card_; }
  hostlink::Entropy& entropy() override { return entropy_; }
  hostlink::LinkStream* console() override { return &console_; }
  // slot LINK_MAX_TCP_SESSIONS: the stop gate
  hostlink::LinkStream* tcp_slot(uint8_t slot) override { return &tcp_[slot % (LINK_MAX_TCP_SESSIONS + 1)]; }
  void network_start(const char*, const char*, uint16_t) override {}
  void network_service(hostlink::SlotChooser&) override {}
  const char* network_state() override { return "off"; }
  uint32_t millis() override { return static_cast<uint32_t>(g_now_us / 1000u); }
  uint32_t micros() override { return static_cast<uint32_t>(g_now_us); }
  void start_control(uint32_t) override {}
  uint32_t bus_timeout_margin_us() override { return 100; }
  const char* name() override { return "m3-bench"; }

  BenchChain chain_;
  RamCard card_;
  Counter entropy_;
  MailboxConsole console_;
  QuietStream tcp_[LINK_MAX_TCP_SESSIONS + 1];
};

BenchBoard g_board;
App g_app(g_board);

}  // namespace

int main(void) {
  g_board.chain_.set_firmware(static_cast<uint8_t>(bench_servo_firmware));
  g_board.card_.put("PERSEUS.CFG", bench_cfg);
  bench_mark(MARK_SETUP_BEGIN);
  g_app.setup();
  bench_mark(MARK_SETUP_END);
  const uint32_t period = g_app.control_period_us();
  for (;;) {
    // One control period: the interrupt's cycle, the servos answer during the
    // period, then loop() (on the Due it runs many times a period; once is
    // enough to give it every byte the console has).
    g_now_us += period;
    bench_now_lo = static_cast<uint32_t>(g_now_us);
    bench_mark(MARK_CYCLE_BEGIN);
    g_app.control_cycle();
    bench_mark(MARK_CYCLE_END);
    g_board.chain_.serve();
    bench_mark(MARK_LOOP_BEGIN);
    g_app.loop();
    bench_mark(MARK_LOOP_END);
  }
}
