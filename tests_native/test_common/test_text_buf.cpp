// The firmware's one bounded text builder (it replaced the three builders of
// the link, the store and the trajectory checks): every append
// gives the bytes the old builders gave, never overruns, always terminates.
#include <gtest/gtest.h>
#include <math.h>
#include <string.h>

#include <string>

#include "text_buf.h"

namespace {

TEST(TextBuf, NumbersAsEveryOldBuilderWroteThem) {
  Text<96> t;
  t.add_u32(0).add_char(' ').add_u32(4294967295u).add_char(' ').add_i32(-17).add_char(' ');
  t.add_i32(INT32_MIN).add_char(' ').add_i32(INT32_MAX).add_char(' ').add_hex32(0xCBF43926).add_char(' ');
  t.add_u32_padded(12, 5).add_char(' ').add_u32_padded(1234567, 5).add_char(' ').add_u32_padded(0, 0);
  EXPECT_STREQ("0 4294967295 -17 -2147483648 2147483647 cbf43926 00012 1234567 0", t.c_str());
  EXPECT_FALSE(t.overflow());
}

TEST(TextBuf, FixedPointAsTheTrajectoryMessagesWriteIt) {
  Text<96> t;
  t.add_fixed(90.0f, 0).add_char(' ').add_fixed(-12.34f, 1).add_char(' ').add_fixed(-0.04f, 1).add_char(' ');
  t.add_fixed(2.5f, 2).add_char(' ').add_fixed(NAN, 1).add_char(' ').add_fixed(2e9f, 0).add_char(' ');
  t.add_fixed(3.5f, 9);
  EXPECT_STREQ("90 -12.3 0.0 2.50 ? ? 3.500000", t.c_str());
}

TEST(TextBuf, QuotingCutsAndCleanQuotingHidesControlBytes) {
  Text<64> t;
  t.add_quoted("push", 8).add_char(' ').add_quoted("ABCDEFGHIJ", 8).add_char(' ').add_quoted(nullptr, 8);
  EXPECT_STREQ("'push' 'ABCDEFGH...' ''", t.c_str());
  Text<64> c;
  c.add_quoted_clean("a\x01" "b\x7f", 8).add_char(' ').add_quoted_clean("ABCDEFGHIJ", 8).add_char(' ');
  c.add_clean("x\0y\n", 4).add_char(' ').add("abc", 2);
  EXPECT_STREQ("'a?b?' 'ABCDEFGH...' x?y? ab", c.c_str());
}

TEST(TextBuf, NeverOverrunsAndRemembersTheCut) {
  char buf[8 + 4];
  memset(buf, 'Z', sizeof buf);
  TextBuf t(buf, 8);
  t.add("0123456789").add_u32(99).add_char('x');
  EXPECT_STREQ("0123456", buf);
  EXPECT_EQ(7u, t.length());
  EXPECT_TRUE(t.overflow());
  for (size_t i = 8; i < sizeof buf; ++i) EXPECT_EQ('Z', buf[i]) << "byte " << i << " past the buffer";
  t.clear();
  EXPECT_STREQ("", t.c_str());
  EXPECT_FALSE(t.overflow());
  Text<16> m;
  m.add_ms(4000).add(" ").add_ms(1);
  EXPECT_STREQ("4.0 s 0.1 s", m.c_str());
}

TEST(TextBuf, NoBufferMakesEveryAppendANoOp) {
  TextBuf none(nullptr, 16);
  none.add("abc").add_u32(5).add_fixed(1.5f, 1).add_quoted("x", 4);
  EXPECT_EQ(0u, none.length());
  EXPECT_STREQ("", none.c_str());
  char one[1] = {'Z'};
  TextBuf empty(one, 1);
  empty.add("abc");
  EXPECT_EQ('\0', one[0]);
  char z[1] = {'Z'};
  TextBuf zero(z, 0);
  zero.add("abc");
  EXPECT_EQ('Z', z[0]);
}

}  // namespace

// add(NULL) adds nothing (text_buf.h), and the text goes on after it.
TEST(TextBuf, AddOfANullStringAddsNothing) {
  char buf[16];
  TextBuf t(buf, sizeof buf);
  t.add("a").add(static_cast<const char*>(nullptr)).add("b");
  EXPECT_STREQ(buf, "ab");
  EXPECT_FALSE(t.overflow());
}

TEST(TextBuf, AddCleanOfANullStringAddsNothing) {
  char buf[16];
  TextBuf t(buf, sizeof buf);
  t.add("a").add_clean(nullptr, 5).add("b");
  EXPECT_STREQ(buf, "ab");
}
