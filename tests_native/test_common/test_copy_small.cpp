// copy_small: every length a reply's feedback can have, from any alignment.
#include <gtest/gtest.h>

#include <string.h>

#include "copy_small.h"

TEST(CopySmall, EveryLengthAndAlignmentCopiesExactlyTheBytes) {
  uint8_t src[64], dst[64], want[64];
  for (int i = 0; i < 64; ++i) src[i] = (uint8_t)(i * 37 + 11);
  for (size_t n = 0; n <= 40; ++n)
    for (size_t so = 0; so < 4; ++so)
      for (size_t d_o = 0; d_o < 4; ++d_o) {
        memset(dst, 0xEE, sizeof dst);
        memset(want, 0xEE, sizeof want);
        memcpy(want + d_o, src + so, n);
        copy_small(dst + d_o, src + so, n);
        ASSERT_EQ(0, memcmp(dst, want, sizeof dst)) << "n " << n << " from +" << so << " to +" << d_o;
      }
}
