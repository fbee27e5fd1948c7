// Small helpers the app's own files share (app*.cpp); not part of App's
// interface. Pure functions of their arguments and constant text: safe in
// any context, the control interrupt included.
#ifndef APP_INTERNAL_H
#define APP_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "link_text.h"
#include "motion_types.h"
#include "perseus_config.h"

namespace app_detail {

const char* const kChannelNames[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "GRIP"};

// Why nothing may move: the recovery the hardware guide describes.
const char* const kNotOnline =
    "the chain is not online (bring-up failed, or an actuator failed since): fix it, then reboot "
    "(configures and reads back every actuator)";
// The same for a job's message and a refusal event (shorter buffers).
const char* const kNotOnlineShort = "the chain is not online: fix it, then reboot (it configures and reads back all)";

inline const char* mode_name(uint8_t m) { return m == MODE_STEP ? "step" : "smooth"; }

// A run log's name as `log NAME` takes it: R and five digits (LOGS/R00012.CSV).
inline void add_log_name(hostlink::TextBuf& t, uint32_t number) {
  char digits[7] = {'R', 0, 0, 0, 0, 0, 0};
  for (int i = 5; i >= 1; --i) {
    digits[i] = static_cast<char>('0' + number % 10);
    number /= 10;
  }
  t.add(digits);
}

// Copies a NUL-terminated name into dst (cap bytes), always terminated.
inline void copy_name(char* dst, size_t cap, const char* src) {
  size_t i = 0;
  for (; i + 1 < cap && src[i]; ++i) dst[i] = src[i];
  dst[i] = 0;
}

// Names compare without regard to case (the store's rule).
inline bool same_name(const char* a, const char* b) {
  for (;; ++a, ++b) {
    char x = (*a >= 'a' && *a <= 'z') ? static_cast<char>(*a - 32) : *a;
    char y = (*b >= 'a' && *b <= 'z') ? static_cast<char>(*b - 32) : *b;
    if (x != y) return false;
    if (x == 0) return true;
  }
}

}  // namespace app_detail

#endif
