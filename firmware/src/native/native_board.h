// The Linux board: the firmware as a Linux process. The servo bus is a tty
// (the emulator's pseudo-terminal, or a U2D2), the card a directory, the
// USB console stdin/stdout and the WiFi shield a TCP listener.
#ifndef NATIVE_BOARD_H
#define NATIVE_BOARD_H

#include "app_board.h"
#include "native_fs.h"
#include "native_net.h"
#include "native_serial.h"
#include "native_sim.h"

// The bus reply margin on the simulated wire: the Due's (DUE_BUS_MARGIN_US),
// since the simulation stands for the Due's timing, not the host's.
#define NATIVE_SIM_BUS_MARGIN_US 300

// The port the firmware is given at construction (the App keeps the
// reference): the tty, or the simulated wire once --sim-bus chose it.
class NativeBusSwitch : public dxl::Port {
 public:
  explicit NativeBusSwitch(dxl::Port* target) : target_(target) {}
  void select(dxl::Port* target) { target_ = target; }
  size_t write(const uint8_t* data, size_t len) override { return target_->write(data, len); }
  size_t read(uint8_t* data, size_t cap) override { return target_->read(data, cap); }
  uint32_t micros() override { return target_->micros(); }
  bool set_baud(uint32_t baud) override { return target_->set_baud(baud); }
  uint32_t baud() const override { return target_->baud(); }
  void discard_input() override { target_->discard_input(); }

 private:
  dxl::Port* target_;
};

class NativeBoard : public Board {
 public:
  NativeBoard() : bus_switch_(&bus_), period_us_(0), tcp_enabled_(false), sim_clock_(0), sim_bus_(0) {
    state_[0] = 0;
  }

  NativeSerial& serial() { return bus_; }
  NativeFs& card() { return fs_; }
  NativeTcpServer& tcp() { return tcp_; }
  void enable_tcp() { tcp_enabled_ = true; }
  // --sim-bus: the bus and every clock of the board are simulated (native_sim.h).
  void use_sim(SimClock* clock, SimBus* bus) {
    sim_clock_ = clock;
    sim_bus_ = bus;
    bus_switch_.select(bus);
  }

  dxl::Port& bus() override { return bus_switch_; }
  FileSystem& storage() override { return fs_; }
  hostlink::Entropy& entropy() override { return entropy_; }
  hostlink::LinkStream* console() override { return &console_; }
  hostlink::LinkStream* tcp_slot(uint8_t slot) override;
  void network_start(const char* ssid, const char* password, uint16_t port) override;
  void network_service(hostlink::SlotChooser& slots) override;
  hostlink::DatagramPort* datagram() override { return udp_.fd() >= 0 ? &udp_ : nullptr; }
  NativeDatagram& udp() { return udp_; }
  const char* network_state() override { return state_; }
  uint32_t millis() override;
  uint32_t micros() override;
  void start_control(uint32_t period_us) override { period_us_ = period_us; }
  // A pseudo-terminal and a Python emulator answer later than a wire would;
  // a USB adapter's latency timer holds every reply that long on top.
  uint32_t bus_timeout_margin_us() override {
    if (sim_bus_) return NATIVE_SIM_BUS_MARGIN_US;
    int t = bus_.latency().timer_ms;
    return t > 1 ? 8000u + static_cast<uint32_t>(t) * 1000u : 8000u;
  }
  // `status`: what the bus adapter's latency allows, when it is high.
  const char* diagnostics() override { return sim_bus_ ? "" : bus_.latency().note; }
  const char* name() override { return "native"; }

  uint32_t control_period_us() const { return period_us_; }
  int console_fd() const { return console_.fd(); }

 private:
  NativeSerial bus_;
  NativeBusSwitch bus_switch_;
  NativeFs fs_;
  NativeEntropy entropy_;
  NativeDatagram udp_;
  NativeConsole console_;
  NativeTcpServer tcp_;
  uint32_t period_us_;
  bool tcp_enabled_;
  char state_[64];
  SimClock* sim_clock_;
  SimBus* sim_bus_;
};

#endif
