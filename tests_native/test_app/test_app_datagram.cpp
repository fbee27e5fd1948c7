// The UDP datagram port: setup() attaches the board's, so a `stop` sent as
// a datagram is done and answered, whatever holds the TCP sessions. Native
// host tests with the app rig's board and a datagram port of its own.
#include "app_rig.h"

#include <string.h>

namespace apptest {
namespace {

class Datagrams : public hostlink::DatagramPort {
 public:
  std::vector<std::string> in;
  size_t next = 0;
  std::vector<std::string> replies;
  size_t receive(uint8_t* buf, size_t cap) override {
    if (next == in.size()) return 0;
    const std::string& d = in[next++];
    const size_t n = d.size() < cap ? d.size() : cap;
    memcpy(buf, d.data(), n);
    return n;
  }
  void reply(const uint8_t* buf, size_t n) override { replies.push_back(std::string(reinterpret_cast<const char*>(buf), n)); }
};

class UdpBoard : public TestBoard {
 public:
  Datagrams udp;
  hostlink::DatagramPort* datagram() override { return &udp; }
};

TEST(AppDatagram, StopByDatagramIsAnswered) {
  std::unique_ptr<UdpBoard> board(new UdpBoard);
  std::unique_ptr<App> app(new App(*board));
  app->setup();
  board->udp.in.push_back("stop\n");
  for (int i = 0; i < 20 && board->udp.replies.empty(); ++i) {
    board->servo_bus.now += app->control_period_us();
    app->control_cycle();
    app->loop();
  }
  ASSERT_EQ(1u, board->udp.replies.size());
  EXPECT_EQ(0u, board->udp.replies[0].find("ok")) << board->udp.replies[0];
}

}  // namespace
}  // namespace apptest
