// Copies of a few bytes (a servo's feedback, the kept read request) in the
// control cycle: inline, a word at a time. The C library's memcpy is a call
// and a set-up that cost more than such a copy on the M3 (docs/performance.md).
#ifndef COPY_SMALL_H
#define COPY_SMALL_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

// n bytes from s to d (not overlapping). The 4-byte memcpy is one unaligned
// load and store (the M3 allows them for LDR/STR), not a call.
inline void copy_small(uint8_t* d, const uint8_t* s, size_t n) {
  size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    uint32_t w;
    memcpy(&w, s + k, 4);
    memcpy(d + k, &w, 4);
  }
  // the last 0..3 bytes without a loop (a byte loop becomes a memcpy call again)
  if (n - k >= 2) {
    uint16_t h;
    memcpy(&h, s + k, 2);
    memcpy(d + k, &h, 2);
    k += 2;
  }
  if (k < n) d[k] = s[k];
}

#endif
