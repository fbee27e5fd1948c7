// A hub with a console and three TCP slots on fake streams, a fake clock,
// and helpers to talk to it as a client would.
#ifndef LINK_RIG_H
#define LINK_RIG_H

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "crypto_hmac.h"
#include "link_fakes.h"

struct Rig {
  FakeHandler handler;
  FakeSink sink;
  FakeEntropy entropy;
  LinkHub hub{handler, sink, entropy};
  FakeStream console;
  FakeStream tcp[LINK_MAX_TCP_SESSIONS];
  FakeStream gate;  // the stop gate's connection
  uint8_t key[32];
  uint32_t now = 1000;

  explicit Rig(bool with_key = true) {
    for (int i = 0; i < 32; ++i) key[i] = static_cast<uint8_t>(0xA0 + i);
    if (with_key) hub.set_key(key, sizeof key);
    hub.attach_console(&console);
    for (uint8_t i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) {
      tcp[i].up = false;
      hub.attach_tcp(i, &tcp[i]);
    }
    gate.up = false;
    hub.attach_gate(&gate);
    service();
    console.take_lines();
  }

  // n service calls, dt ms apart.
  void service(int n = 1, uint32_t dt = 1) {
    for (int i = 0; i < n; ++i) {
      hub.service(now);
      now += dt;
    }
  }

  // Peer arrives on TCP slot i; returns its stream with the banner consumed.
  FakeStream& connect(int i, std::string* banner = nullptr) {
    tcp[i].up = true;
    tcp[i].eof = false;
    tcp[i].closed_by_device = false;
    tcp[i].input.clear();
    tcp[i].input_pos = 0;
    tcp[i].output.clear();
    service();
    std::vector<std::string> l = tcp[i].take_lines();
    if (banner && !l.empty()) *banner = l[0];
    return tcp[i];
  }

  // The board lets go of a connection the hub closed, and the same client
  // connects to that slot again.
  int reconnects = 0;
  void reconnect(int i) {
    ++reconnects;
    service();
    ASSERT_EQ(hub.free_tcp_slot(), i);
    connect(i);
  }

  void disconnect(int i) {
    tcp[i].up = false;
    service();
  }

  static bool is_final(const std::string& l) { return l.compare(0, 3, "ok ") == 0 || l.compare(0, 6, "error ") == 0; }

  // Send one line; service until its closing line comes; return every line seen.
  std::vector<std::string> exchange(FakeStream& s, const std::string& line, int max_calls = 500) {
    // a client the device closed (a keyless session's lifetime) connects
    // again and sends its line once more
    int slot = -1;
    for (int i = 0; i < LINK_MAX_TCP_SESSIONS; ++i)
      if (&s == &tcp[i]) slot = i;
    if (slot >= 0 && s.closed_by_device && !s.up) reconnect(slot);
    s.send(line + "\n");
    std::vector<std::string> all;
    for (int i = 0; i < max_calls; ++i) {
      service();
      for (const std::string& l : s.take_lines()) {
        all.push_back(l);
        if (is_final(l)) return all;
      }
      if (slot >= 0 && s.closed_by_device && !s.up) {
        reconnect(slot);
        s.send(line + "\n");
      }
    }
    ADD_FAILURE() << "no reply to '" << line << "'";
    return all;
  }

  // The closing line of the reply to line.
  std::string cmd(FakeStream& s, const std::string& line) {
    std::vector<std::string> all = exchange(s, line);
    return all.empty() ? std::string() : all.back();
  }

  // The response a holder of k gives to an "ok challenge HEX" line.
  static std::string answer(const std::string& challenge_line, const uint8_t* k) {
    std::string hex = challenge_line.substr(std::string("ok challenge ").size());
    uint8_t nonce[32];
    EXPECT_TRUE(hex_decode(hex.c_str(), hex.size(), nonce, 32)) << challenge_line;
    uint8_t mac[32];
    crypto::hmac_sha256(k, 32, nonce, 32, mac);
    Text<80> t;
    t.add_hex(mac, 32);
    return t.c_str();
  }

  // Full challenge-response with key k; returns the closing line of the answer.
  std::string auth(FakeStream& s, const uint8_t* k = nullptr) {
    for (int attempt = 0;; ++attempt) {
      int before = reconnects;
      std::string ch = cmd(s, "auth");
      if (ch.compare(0, 13, "ok challenge ") != 0) return ch;
      std::string r = cmd(s, "auth " + answer(ch, k ? k : key));
      // the session reached its lifetime between challenge and answer: a new one
      if (reconnects == before || attempt > 0 || r.rfind("error auth: no challenge outstanding", 0) != 0) return r;
    }
  }
};

#endif
