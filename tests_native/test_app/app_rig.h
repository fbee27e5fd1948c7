// A fake Board for the whole firmware (App): console and TCP streams the test
// types into and reads from, the simulated XH430 bus of the chain tests, the
// in-memory card of the store tests, counting entropy, and time taken from the
// bus's fake clock. AppRig runs the app as the native board does: a control
// cycle every period (the clock moves on by one period first), loop() in
// between. No real time passes.
#ifndef APP_RIG_H
#define APP_RIG_H

#include <gtest/gtest.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <memory>
#include <string>
#include <vector>

#include "../test_chain/fake_bus.h"
#include "../test_store/fake_fs.h"
#include "app.h"

namespace apptest {

using chaintest::FakeBus;

// One connection whose far end is the test.
class TestStream : public hostlink::LinkStream {
 public:
  std::string input;        // what the peer sent (read by the device from input_pos on)
  size_t input_pos = 0;
  std::string output;       // everything the device wrote
  bool up = true;
  size_t write_limit = (size_t)-1;  // bytes one write accepts: a slow reader (0: it reads nothing)
  bool holds = false;               // keeps what is not read, as TCP does (the TCP slots)
  bool holds_unread() override { return holds; }

  size_t read(uint8_t* buf, size_t n) override {
    size_t left = input.size() - input_pos;
    if (n > left) n = left;
    memcpy(buf, input.data() + input_pos, n);
    input_pos += n;
    return n;
  }
  size_t write(const uint8_t* buf, size_t n) override {
    if (n > write_limit) n = write_limit;
    output.append(reinterpret_cast<const char*>(buf), n);
    return n;
  }
  bool connected() override { return up; }
};

// Counting bytes: deterministic challenges.
class CountingEntropy : public hostlink::Entropy {
 public:
  void fill(uint8_t* buf, size_t n) override {
    for (size_t i = 0; i < n; ++i) buf[i] = next_++;
  }

 private:
  uint8_t next_ = 1;
};

class TestBoard : public Board {
 public:
  FakeBus servo_bus;  // the RS-485 chain with four simulated XH430s
  FakeFs card;
  CountingEntropy rng;
  TestStream console_stream;
  TestStream tcp[LINK_MAX_TCP_SESSIONS];
  uint32_t control_period = 0;      // what start_control() was given
  int control_starts = 0;
  std::string ssid;
  uint16_t port = 0;
  int last_free_slot = -2;
  bool connection_waiting = true;  // the board has a client waiting to be accepted

  TestBoard() {
    card.dirs.insert("");
    for (uint8_t i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) {
      tcp[i].up = false;
      tcp[i].holds = true;
    }
  }

  dxl::Port& bus() override { return servo_bus; }
  FileSystem& storage() override { return card; }
  hostlink::Entropy& entropy() override { return rng; }
  hostlink::LinkStream* console() override { return &console_stream; }
  hostlink::LinkStream* tcp_slot(uint8_t slot) override {
    return slot < LINK_MAX_TCP_SESSIONS ? &tcp[slot] : nullptr;
  }
  void network_start(const char* s, const char*, uint16_t p) override {
    ssid = s ? s : "";
    port = p;
  }
  void network_service(hostlink::SlotChooser& slots) override {
    if (connection_waiting) last_free_slot = slots.free_tcp_slot();
  }
  const char* network_state() override { return "off"; }
  uint32_t millis() override { return servo_bus.now / 1000u; }
  uint32_t micros() override { return servo_bus.now; }
  void start_control(uint32_t period_us) override {
    control_period = period_us;
    ++control_starts;
  }
  uint32_t bus_timeout_margin_us() override { return 300; }
  const char* name() override { return "testboard"; }
};

// A reply: its `|` data lines and its closing line (empty if none came).
struct Reply {
  std::vector<std::string> data;
  std::string final_line;
  bool ok() const { return final_line.compare(0, 3, "ok ") == 0; }
  bool has(const std::string& part) const {
    if (final_line.find(part) != std::string::npos) return true;
    for (size_t i = 0; i < data.size(); ++i)
      if (data[i].find(part) != std::string::npos) return true;
    return false;
  }
  // The data line that contains part, or "".
  std::string line_with(const std::string& part) const {
    for (size_t i = 0; i < data.size(); ++i)
      if (data[i].find(part) != std::string::npos) return data[i];
    return std::string();
  }
  std::string all() const {
    std::string s;
    for (size_t i = 0; i < data.size(); ++i) s += data[i] + "\n";
    return s + final_line;
  }
};

// The lines a stream has seen, split as the device wrote them, with a read cursor.
class Transcript {
 public:
  explicit Transcript(TestStream* s) : s_(s), used_(0), cursor_(0) {}
  // Split any new output into lines.
  void update() {
    size_t start = used_;
    for (size_t i = used_; i < s_->output.size(); ++i) {
      if (s_->output[i] == '\n') {
        lines_.push_back(s_->output.substr(start, i - start));
        start = i + 1;
      }
    }
    used_ = start;
  }
  const std::vector<std::string>& lines() {
    update();
    return lines_;
  }
  size_t cursor() const { return cursor_; }
  void set_cursor(size_t c) { cursor_ = c; }
  void skip_all() { cursor_ = lines().size(); }

 private:
  TestStream* s_;
  size_t used_;
  size_t cursor_;
  std::vector<std::string> lines_;
};

inline bool starts(const std::string& s, const char* p) { return s.compare(0, strlen(p), p) == 0; }
inline bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Reference CRC-32 (IEEE, reflected, zlib's crc32), bit by bit.
inline uint32_t ref_crc32(const std::string& d) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < d.size(); ++i) {
    c ^= static_cast<uint8_t>(d[i]);
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
  }
  return ~c;
}

inline std::string hex8(uint32_t v) {
  char b[9];
  snprintf(b, sizeof b, "%08x", v);
  return b;
}

// The host's torque-check line for these rows (docs/trajectory-format.md):
// the CRC-32 of "t c0 c1 c2 c3" per row, joined by LF.
inline std::string torque_line(const std::vector<std::vector<int> >& rows, const char* verdict = "ok") {
  std::string text;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (i) text += "\n";
    for (size_t k = 0; k < rows[i].size(); ++k) text += (k ? " " : "") + std::to_string(rows[i][k]);
  }
  return std::string("# torque-check ") + verdict + " worst R1 10% crc " + hex8(ref_crc32(text)) + "\n";
}

// A PTRJ file: rows of "t c0 c1 c2 c3". stamped: with the host's torque-check
// line ok for them, as gen_traj.py writes it (a smooth run needs one).
inline std::string ptrj(const std::vector<std::vector<int> >& rows, const char* ids = "1 2 3 4", bool stamped = true) {
  std::string s = "PTRJ 1\n";
  if (stamped) s += torque_line(rows);
  s += "actuators ";
  s += ids;
  s += "\nunits ms count\nwaypoints " + std::to_string(rows.size()) + "\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    for (size_t k = 0; k < rows[i].size(); ++k) s += (k ? " " : "") + std::to_string(rows[i][k]);
    s += "\n";
  }
  return s + "end\n";
}

// The default test trajectory: from 100 counts beside the fake's rest pose
// (so there is an approach), a 2 s swing of R0 and back.
inline std::string wave_file() {
  return ptrj({{0, 2148, 2048, 2048, 500}, {1000, 2348, 2048, 2048, 500}, {2000, 2148, 2048, 2048, 500}});
}

class AppRig {
 public:
  TestBoard board;
  std::unique_ptr<App> app;   // big (two trajectories): on the heap
  Transcript con;             // the console's lines
  std::vector<std::unique_ptr<Transcript> > tcp;
  uint32_t cycles = 0;

  AppRig() : con(&board.console_stream) {
    for (uint8_t i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) tcp.emplace_back(new Transcript(&board.tcp[i]));
  }

  void config(const std::string& text) { board.card.put("PERSEUS.CFG", text); }

  // Construct the app and run setup() (no cycle yet).
  void boot_only() {
    app.reset(new App(board));
    app->setup();
  }

  // Boot and wait for the bring-up's event; true when it said ok.
  bool boot(int max_cycles = 3000) {
    boot_only();
    std::string ev = wait_line(con, "* chain ", max_cycles);
    return starts(ev, "* chain ok bring-up");
  }

  // The control side: the clock moves one period on, then one control cycle.
  void control() {
    board.servo_bus.now += app->control_period_us();
    app->control_cycle();
    ++cycles;
  }
  // One period: control cycle, then the slow loop twice.
  void cycle() {
    control();
    app->loop();
    app->loop();
  }
  void run(int n) {
    for (int i = 0; i < n; ++i) cycle();
  }

  // Cycle until a line of t starting with prefix (after t's cursor) appears;
  // the line, or "" after max_cycles. The cursor moves past it.
  std::string wait_line(Transcript& t, const std::string& prefix, int max_cycles = 3000) {
    for (int i = 0; i <= max_cycles; ++i) {
      const std::vector<std::string>& v = t.lines();
      for (size_t k = t.cursor(); k < v.size(); ++k) {
        // the figures line before a run's end line is skipped unless asked for
        bool report = starts(v[k], "* run report") && prefix.compare(0, 12, "* run report") != 0;
        if (starts(v[k], prefix.c_str()) && !report) {
          t.set_cursor(k + 1);
          return v[k];
        }
      }
      if (i < max_cycles) cycle();
    }
    return std::string();
  }
  std::string wait_event(const std::string& prefix, int max_cycles = 3000) {
    return wait_line(con, "* " + prefix, max_cycles);
  }

  // Send a line on a stream and collect the reply that follows (events set aside).
  Reply command_on(TestStream& s, Transcript& t, const std::string& line, int max_cycles = 3000) {
    t.skip_all();
    s.input += line + "\n";
    Reply r;
    size_t k = t.cursor();
    for (int i = 0; i <= max_cycles; ++i) {
      const std::vector<std::string>& v = t.lines();
      for (; k < v.size(); ++k) {
        const std::string& l = v[k];
        if (starts(l, "| ")) {
          r.data.push_back(l.substr(2));
        } else if (starts(l, "ok ") || starts(l, "error ")) {
          r.final_line = l;
          t.set_cursor(k + 1);
          return r;
        }
      }
      if (i < max_cycles) cycle();
    }
    return r;
  }
  Reply command(const std::string& line, int max_cycles = 3000) {
    return command_on(board.console_stream, con, line, max_cycles);
  }

  // put NAME over the console: the closing line of the upload (or of a refused put).
  std::string put(const std::string& name, const std::string& data) {
    return put_crc(name, data, ref_crc32(data));
  }
  // put NAME ... replace: NAME may hold a different trajectory now
  std::string put_replace(const std::string& name, const std::string& data) {
    return put_crc(name, data, ref_crc32(data), true);
  }
  std::string put_crc(const std::string& name, const std::string& data, uint32_t crc, bool replace = false) {
    Reply r = command("put " + name + " " + std::to_string(data.size()) + " " + hex8(crc) + (replace ? " replace" : ""));
    if (!starts(r.final_line, "ok ready")) return r.final_line;
    board.console_stream.input += data;
    return wait_reply_end();
  }

  // The next ok/error line on the console (after the cursor).
  std::string wait_reply_end(int max_cycles = 3000) {
    for (int i = 0; i <= max_cycles; ++i) {
      const std::vector<std::string>& v = con.lines();
      for (size_t k = con.cursor(); k < v.size(); ++k) {
        if (starts(v[k], "ok ") || starts(v[k], "error ")) {
          con.set_cursor(k + 1);
          return v[k];
        }
      }
      if (i < max_cycles) cycle();
    }
    return std::string();
  }

  // Every console line since index from that starts with prefix.
  std::vector<std::string> lines_since(size_t from, const char* prefix) {
    std::vector<std::string> out;
    const std::vector<std::string>& v = con.lines();
    for (size_t k = from; k < v.size(); ++k)
      if (starts(v[k], prefix)) out.push_back(v[k]);
    return out;
  }

  // Connect a TCP peer on slot i; its banner is waited for.
  std::string connect(uint8_t slot) {
    board.tcp[slot].up = true;
    return wait_line(*tcp[slot], "* perseus link", 10);
  }
};

// Every test checks the bus afterwards: the firmware never sent over a reply
// or sent a malformed packet.
class AppTest : public ::testing::Test {
 protected:
  void TearDown() override {
    // APP_DUMP=1: show the console's transcript (events and replies; no telemetry)
    if (getenv("APP_DUMP")) {
      const std::vector<std::string>& v = rig.con.lines();
      for (size_t i = 0; i < v.size(); ++i)
        if (!starts(v[i], "~ ")) printf("  console| %s\n", v[i].c_str());
    }
    const FakeBus& b = rig.board.servo_bus;
    EXPECT_TRUE(b.collisions.empty()) << b.collisions.size() << " collisions, first: " << b.collisions.front();
    EXPECT_EQ(0u, b.bad_packets) << "malformed instruction packets";
    EXPECT_EQ(0u, b.garbage_bytes) << "bytes outside any packet";
  }
  // Boot with the default card (no configuration unless the test wrote one)
  // and store the wave trajectory as WAVE.
  void boot_with_wave() {
    ASSERT_TRUE(rig.boot()) << rig.con.lines().back();
    std::string r = rig.put("WAVE", wave_file());
    ASSERT_TRUE(starts(r, "ok stored")) << r;
  }
  AppRig rig;
};

}  // namespace apptest

#endif
