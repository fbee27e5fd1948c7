// CRC-16 of Protocol 2.0: polynomial 0x8005, initial value 0, MSB first,
// not reflected, no final XOR.
#ifndef DXL_CRC_H
#define DXL_CRC_H

#include <stddef.h>
#include <stdint.h>

namespace dxl {

// Continue a CRC over len more bytes (start with crc = 0).
uint16_t crc16(uint16_t crc, const uint8_t* data, size_t len);

// crc16() over the body of a status packet (error and parameters), which has
// no FF FF FD in it unless it is stuffed (or broken): false if it has, and
// *crc is then not to be used. One pass: the CRC loop reads every byte anyway.
// The two bytes before body are read too: the packet's length-high and
// instruction (0x55) bytes, never part of the pattern.
bool crc16_body(uint16_t* crc, const uint8_t* body, size_t len);

// Continue a CRC over one byte (the decoder runs it as bytes arrive).
uint16_t crc16_byte(uint16_t crc, uint8_t byte);

}  // namespace dxl

#endif
