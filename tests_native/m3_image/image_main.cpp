// The size-check image: the whole portable firmware (App and every library it
// uses) linked for the Cortex-M3 against a board whose devices are idle, so
// the flash and RAM figures are those of the real firmware minus the Arduino
// core and the Due board layer. Never flashed.
#include "app.h"

namespace {

class IdlePort : public dxl::Port {
 public:
  size_t write(const uint8_t*, size_t len) override { return len; }
  size_t read(uint8_t*, size_t) override { return 0; }
  uint32_t micros() override { return ++t_; }
  bool set_baud(uint32_t baud) override {
    baud_ = baud;
    return true;
  }
  uint32_t baud() const override { return baud_; }
  void discard_input() override {}

 private:
  uint32_t t_ = 0;
  uint32_t baud_ = 1000000;
};

class NoCard : public FileSystem {
 public:
  int open_read(const char*) override { return -1; }
  int open_new(const char*) override { return -1; }
  int open_append(const char*) override { return -1; }
  int32_t read(int, uint8_t*, uint32_t) override { return -1; }
  int32_t write(int, const uint8_t*, uint32_t) override { return -1; }
  bool seek(int, uint32_t) override { return false; }
  int32_t size(int) override { return -1; }
  bool sync(int) override { return false; }
  bool close(int) override { return false; }
  bool remove(const char*) override { return false; }
  bool exists(const char*) override { return false; }
  bool make_dir(const char*) override { return false; }
  bool list(const char*, uint16_t, char*, uint32_t, uint32_t*) override { return false; }
};

class QuietStream : public hostlink::LinkStream {
 public:
  size_t read(uint8_t*, size_t) override { return 0; }
  size_t write(const uint8_t*, size_t n) override { return n; }
  bool connected() override { return true; }
};

class Counter : public hostlink::Entropy {
 public:
  void fill(uint8_t* buf, size_t n) override {
    for (size_t i = 0; i < n; ++i) buf[i] = static_cast<uint8_t>(++x_ * 131u);
  }

 private:
  uint32_t x_ = 0;
};

class IdleBoard : public Board {
 public:
  dxl::Port& bus() override { return port_; }
  FileSystem& storage() override { return card_; }
  hostlink::Entropy& entropy() override { return entropy_; }
  hostlink::LinkStream* console() override { return &console_; }
  // slot LINK_MAX_TCP_SESSIONS: the stop gate
  hostlink::LinkStream* tcp_slot(uint8_t slot) override { return &tcp_[slot % (LINK_MAX_TCP_SESSIONS + 1)]; }
  void network_start(const char*, const char*, uint16_t) override {}
  void network_service(hostlink::SlotChooser&) override {}
  const char* network_state() override { return "off"; }
  uint32_t millis() override { return port_.micros() / 1000u; }
  uint32_t micros() override { return port_.micros(); }
  void start_control(uint32_t) override {}
  uint32_t bus_timeout_margin_us() override { return 100; }
  const char* name() override { return "m3-size-image"; }

 private:
  IdlePort port_;
  NoCard card_;
  Counter entropy_;
  QuietStream console_;
  QuietStream tcp_[LINK_MAX_TCP_SESSIONS + 1];
};

IdleBoard g_board;
App g_app(g_board);

}  // namespace

int main(void) {
  g_app.setup();
  for (;;) {
    g_app.control_cycle();
    g_app.loop();
  }
}
