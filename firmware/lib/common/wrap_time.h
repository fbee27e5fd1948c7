// Time on a wrapping 32-bit clock (milliseconds or microseconds): the
// comparison every timeout uses, right across the wrap (49.7 days in ms,
// 71.6 minutes in us). Safe in any context.
#ifndef WRAP_TIME_H
#define WRAP_TIME_H

#include <stdint.h>

// True when now is at or after t (both on the same clock, less than half its range apart).
inline bool time_reached(uint32_t now, uint32_t t) { return (int32_t)(now - t) >= 0; }

#endif
