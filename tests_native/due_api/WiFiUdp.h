// Stand-in for WiFi 1.2.7's WiFiUdp.h: the calls the board layer makes, with
// the library's signatures (type-checking only; see scripts/due_typecheck.sh).
#ifndef DUE_API_WIFIUDP_H
#define DUE_API_WIFIUDP_H

#include <Arduino.h>

class WiFiUDP {
 public:
  WiFiUDP();
  virtual uint8_t begin(uint16_t port);
  virtual int beginPacket(IPAddress ip, uint16_t port);
  virtual int endPacket();
  virtual size_t write(const uint8_t* buffer, size_t size);
  virtual int parsePacket();
  virtual int read();
  virtual IPAddress remoteIP();
  virtual uint16_t remotePort();
};

#endif
