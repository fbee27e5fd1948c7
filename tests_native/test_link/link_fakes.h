// Fakes for the link tests: a scripted stream, fixed entropy, a handler that
// records what reached it, and an upload sink that records what it was given.
#ifndef LINK_FAKES_H
#define LINK_FAKES_H

#include <string.h>

#include <string>
#include <vector>

#include "link_hub.h"

using namespace hostlink;

// A connection whose far end is the test: `input` is what the peer sent,
// `output` what the device wrote. write_limit caps what one write accepts.
class FakeStream : public LinkStream {
 public:
  std::string input;
  size_t input_pos = 0;
  std::string output;
  bool up = true;
  size_t write_limit = (size_t)-1;  // bytes accepted per write call
  size_t read_limit = (size_t)-1;   // bytes returned per read call
  size_t reads = 0;
  bool eof = false;              // the peer shut down its sending side (FIN)
  bool closed_by_device = false; // the hub called close()
  uint32_t source = 0x7F000001;  // the peer's address (127.0.0.1)
  bool holds = false;            // keeps what is not read (TCP)
  bool holds_unread() override { return holds; }

  size_t read(uint8_t* buf, size_t n) override {
    ++reads;
    size_t left = input.size() - input_pos;
    if (n > left) n = left;
    if (n > read_limit) n = read_limit;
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
  bool input_ended() override { return eof && input_pos == input.size(); }
  void close() override {
    closed_by_device = true;
    up = false;
  }
  uint32_t peer() override { return source; }

  void send(const std::string& s) { input += s; }
  size_t unread() const { return input.size() - input_pos; }
  // Output lines so far (LF removed), and forget them.
  std::vector<std::string> take_lines() {
    std::vector<std::string> v;
    size_t start = 0;
    for (size_t i = 0; i < output.size(); ++i) {
      if (output[i] == '\n') {
        v.push_back(output.substr(start, i - start));
        start = i + 1;
      }
    }
    output.erase(0, start);
    return v;
  }
};

// The UDP stop port: datagrams the test queues, replies the device sent.
class FakeDatagram : public DatagramPort {
 public:
  std::vector<std::string> in;
  size_t next = 0;
  std::vector<std::string> replies;
  void queue(const std::string& d) { in.push_back(d); }
  size_t waiting() const { return in.size() - next; }
  size_t receive(uint8_t* buf, size_t cap) override {
    if (next == in.size()) return 0;
    const std::string& d = in[next++];
    size_t n = d.size() < cap ? d.size() : cap;
    memcpy(buf, d.data(), n);
    return n;
  }
  void reply(const uint8_t* buf, size_t n) override { replies.push_back(std::string(reinterpret_cast<const char*>(buf), n)); }
};

// Counting bytes: every challenge differs, and tests can predict them.
class FakeEntropy : public Entropy {
 public:
  uint8_t next = 1;
  bool broken = false;  // the random device failed: zeros, and good() says so
  void fill(uint8_t* buf, size_t n) override {
    for (size_t i = 0; i < n; ++i) buf[i] = broken ? 0 : next++;
  }
  bool good() override { return !broken; }
};

// Streams `lines` data lines then ok, one line at a time (stands in for `log NAME`).
class CountingPager : public Pager {
 public:
  uint32_t lines = 0;
  uint32_t sent = 0;
  uint32_t asked = 0;  // line() calls
  bool cancelled = false;
  Step line(Session&, TextBuf& t) override {
    ++asked;
    if (sent == lines) {
      t.add(("log " + std::to_string(lines) + " rows").c_str());
      return DONE;
    }
    t.add(("row " + std::to_string(sent) + " " + std::string(40, 'x')).c_str());
    return DATA;
  }
  void next() override { ++sent; }
  void cancel(Session&) override { cancelled = true; }
};

class FakeHandler : public CommandHandler {
 public:
  std::vector<Command> commands;
  std::vector<uint8_t> from;       // session id of each command
  int stops = 0;
  std::vector<uint8_t> ended;      // sessions whose peer went away
  bool answer = true;              // false: leave the reply open
  int data_lines = 0;              // data lines to write before ok
  CountingPager pager;
  bool use_pager = false;

  void on_command(Session& s, const Command& c) override {
    commands.push_back(c);
    from.push_back(s.id());
    if (use_pager) {
      s.pager(pager);
      return;
    }
    for (int i = 0; i < data_lines; ++i) s.data(("line " + std::to_string(i) + " " + std::string(60, 'd')).c_str());
    if (answer) s.ok(verb_word(c.verb));
  }
  void on_stop(Session&, TextBuf& note) override {
    ++stops;
    note.add("arm halted");
  }
  void on_session_end(Session& s) override { ended.push_back(s.id()); }
};

class FakeSink : public UploadSink {
 public:
  std::string name;
  uint32_t size = 0, crc = 0;
  std::string data;
  int begins = 0, commits = 0, aborts = 0;
  bool refuse_begin = false;
  size_t fail_write_after = (size_t)-1;  // fail the write that passes this many bytes
  bool refuse_commit = false;
  int again_left = 0;                     // upload_commit says COMMIT_AGAIN this many times first
  std::string committed;                  // data of the last committed upload
  size_t room = (size_t)-1;               // upload_room(): what the sink takes now
  size_t upload_room() override { return room; }

  bool upload_begin(const char* n, uint32_t sz, uint32_t c, char* err, size_t cap) override {
    ++begins;
    if (refuse_begin) {
      strncpy(err, "card not present", cap);
      return false;
    }
    name = n;
    size = sz;
    crc = c;
    data.clear();
    return true;
  }
  bool upload_write(const uint8_t* d, size_t n, char* err, size_t cap) override {
    if (data.size() + n > fail_write_after) {
      strncpy(err, "card full", cap);
      return false;
    }
    data.append(reinterpret_cast<const char*>(d), n);
    return true;
  }
  Commit upload_commit(char* msg, size_t cap) override {
    ++commits;
    if (again_left > 0) {  // a check in slices: not done yet
      --again_left;
      return COMMIT_AGAIN;
    }
    if (refuse_commit) {
      strncpy(msg, "line 3: waypoints 0 is outside 2..1024", cap);
      return COMMIT_REFUSED;
    }
    committed = data;
    strncpy(msg, "3 waypoints", cap);
    return COMMIT_STORED;
  }
  void upload_abort() override { ++aborts; }
};

#endif
