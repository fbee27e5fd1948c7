// The output buffer against a stream that misbehaves: it claims to have taken
// more bytes than it was given. The claim is cut to what it was given: no
// byte skipped, none counted twice, and the buffer's count never wraps.
#include <gtest/gtest.h>

#include <string>
#include "link_config.h"
#include "link_outbuf.h"
#include "link_stream.h"

using namespace hostlink;

namespace {

// Takes all it is given and says it took `extra` bytes more.
class OverclaimingStream : public LinkStream {
 public:
  std::string output;
  size_t extra = 5;
  size_t read(uint8_t*, size_t) override { return 0; }
  size_t write(const uint8_t* buf, size_t n) override {
    output.append(reinterpret_cast<const char*>(buf), n);
    return n + extra;
  }
  bool connected() override { return true; }
};

}  // namespace

TEST(OutBuffer, AStreamClaimingMoreThanItWasGivenSkipsNothing) {
  uint8_t mem[LINK_OUT_CAPACITY];
  OutBuffer o(mem, sizeof mem);
  OverclaimingStream s;
  std::string expect;
  for (int i = 0; i < 5; ++i) {
    const std::string text = "line " + std::to_string(i) + std::string(20 + i, 'x');
    ASSERT_TRUE(o.put_line("| ", text.c_str(), 0));
    expect += "| " + text + "\n";
  }
  ASSERT_EQ(o.used(), expect.size());
  size_t total = 0;
  for (int polls = 0; o.used() > 0 && polls < 1000; ++polls) total += o.drain(s);
  EXPECT_EQ(o.used(), 0u);
  EXPECT_EQ(total, expect.size()) << "drain counts only what the buffer gave";
  EXPECT_EQ(s.output, expect);
  EXPECT_EQ(o.taken(), (uint32_t)expect.size());
}
