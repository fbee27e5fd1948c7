// A TCP session of the app rig authenticated with the test key (the
// configuration's link_key = kKeyHex), for the tests that need control.
#ifndef APP_AUTH_H
#define APP_AUTH_H

#include <string>

#include "app_rig.h"
#include "crypto_hmac.h"
#include "link_text.h"

namespace apptest {

const char* const kKeyHex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

inline Reply tcp_command(AppRig& rig, uint8_t slot, const std::string& line, int max_cycles = 3000) {
  return rig.command_on(rig.board.tcp[slot], *rig.tcp[slot], line, max_cycles);
}

// Connect TCP slot and authenticate with kKeyHex.
inline void tcp_auth(AppRig& rig, uint8_t slot) {
  rig.connect(slot);
  Reply ch = tcp_command(rig, slot, "auth");
  ASSERT_TRUE(starts(ch.final_line, "ok challenge ")) << ch.final_line;
  std::string hex = ch.final_line.substr(13);
  uint8_t key[32], nonce[32], mac[32];
  ASSERT_TRUE(hostlink::hex_decode(kKeyHex, 64, key, 32));
  ASSERT_TRUE(hostlink::hex_decode(hex.c_str(), hex.size(), nonce, 32));
  crypto::hmac_sha256(key, 32, nonce, 32, mac);
  hostlink::Text<80> t;
  t.add_hex(mac, 32);
  ASSERT_EQ("ok authenticated", tcp_command(rig, slot, std::string("auth ") + t.c_str()).final_line);
}

}  // namespace apptest

#endif
