// SHA-256 against FIPS 180-2 / NIST examples, HMAC-SHA256 against RFC 4231,
// CRC-32 against the catalogue check value and zlib, and the constant-time
// compare.
#include <gtest/gtest.h>

#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "crypto_crc32.h"
#include "crypto_ct.h"
#include "crypto_hmac.h"
#include "crypto_sha256.h"
#include "crypto_wipe.h"

using namespace crypto;

namespace {

std::string hex(const uint8_t* p, size_t n) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    s += digits[p[i] >> 4];
    s += digits[p[i] & 15];
  }
  return s;
}

std::string sha_hex(const std::string& m) {
  uint8_t out[32];
  sha256(reinterpret_cast<const uint8_t*>(m.data()), m.size(), out);
  return hex(out, 32);
}

std::string hmac_hex(const std::vector<uint8_t>& key, const std::string& msg) {
  uint8_t out[32];
  hmac_sha256(key.data(), key.size(), reinterpret_cast<const uint8_t*>(msg.data()), msg.size(), out);
  return hex(out, 32);
}

std::vector<uint8_t> bytes(size_t n, uint8_t v) { return std::vector<uint8_t>(n, v); }

uint32_t crc_of(const std::string& s) {
  return crc32_update(0, reinterpret_cast<const uint8_t*>(s.data()), s.size());
}

}  // namespace

// --- SHA-256

TEST(Sha256, FipsOneBlockAbc) {
  EXPECT_EQ(sha_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, EmptyMessage) {
  EXPECT_EQ(sha_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, FipsTwoBlock448Bits) {
  // 56 bytes: the length no longer fits after the 0x80, so padding needs a second block.
  EXPECT_EQ(sha_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, Nist896Bits) {
  EXPECT_EQ(sha_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnop"
                    "qrlmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

TEST(Sha256, MillionAsInOddChunks) {
  // The FIPS long message, fed in pieces that straddle block boundaries.
  Sha256 s;
  std::string chunk(997, 'a');
  size_t left = 1000000;
  while (left > 0) {
    size_t n = left < chunk.size() ? left : chunk.size();
    s.update(reinterpret_cast<const uint8_t*>(chunk.data()), n);
    left -= n;
  }
  uint8_t out[32];
  s.final(out);
  EXPECT_EQ(hex(out, 32), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, ByteAtATimeEqualsOneShot) {
  std::string m = "The quick brown fox jumps over the lazy dog, then 64+ more bytes ..................";
  Sha256 s;
  for (char c : m) {
    uint8_t b = static_cast<uint8_t>(c);
    s.update(&b, 1);
  }
  uint8_t out[32];
  s.final(out);
  EXPECT_EQ(hex(out, 32), sha_hex(m));
}

TEST(Sha256, EveryLengthAroundTheBlockEdgeDiffers) {
  // Lengths 50..130 cross the one- and two-block padding cases; all digests distinct.
  std::vector<std::string> seen;
  for (size_t n = 50; n <= 130; ++n) {
    std::string d = sha_hex(std::string(n, 'x'));
    for (const std::string& p : seen) ASSERT_NE(p, d) << "length " << n;
    seen.push_back(d);
  }
}

TEST(Sha256, ReusableAfterInit) {
  Sha256 s;
  uint8_t out[32];
  s.update(reinterpret_cast<const uint8_t*>("junk"), 4);
  s.final(out);
  s.init();
  s.update(reinterpret_cast<const uint8_t*>("abc"), 3);
  s.final(out);
  EXPECT_EQ(hex(out, 32), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

// --- HMAC-SHA256, RFC 4231 section 4

TEST(HmacSha256, Rfc4231Case1) {
  EXPECT_EQ(hmac_hex(bytes(20, 0x0b), "Hi There"),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
}

TEST(HmacSha256, Rfc4231Case2ShortKey) {
  std::vector<uint8_t> key = {'J', 'e', 'f', 'e'};
  EXPECT_EQ(hmac_hex(key, "what do ya want for nothing?"),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

TEST(HmacSha256, Rfc4231Case3) {
  EXPECT_EQ(hmac_hex(bytes(20, 0xaa), std::string(50, '\xdd')),
            "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe");
}

TEST(HmacSha256, Rfc4231Case4) {
  std::vector<uint8_t> key;
  for (int i = 1; i <= 25; ++i) key.push_back(static_cast<uint8_t>(i));
  EXPECT_EQ(hmac_hex(key, std::string(50, '\xcd')),
            "82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b");
}

TEST(HmacSha256, Rfc4231Case5Truncated) {
  EXPECT_EQ(hmac_hex(bytes(20, 0x0c), "Test With Truncation").substr(0, 32),
            "a3b6167473100ee06e0c796c2955552b");
}

TEST(HmacSha256, Rfc4231Case6LongKey) {
  EXPECT_EQ(hmac_hex(bytes(131, 0xaa), "Test Using Larger Than Block-Size Key - Hash Key First"),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
}

TEST(HmacSha256, Rfc4231Case7LongKeyLongData) {
  EXPECT_EQ(hmac_hex(bytes(131, 0xaa),
                     "This is a test using a larger than block-size key and a larger than block-size "
                     "data. The key needs to be hashed before being used by the HMAC algorithm."),
            "9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2");
}

TEST(HmacSha256, KeyOfOneBlockUsedAsIsLongerHashed) {
  // The edge between the two key paths (values from Python's hmac module).
  EXPECT_EQ(hmac_hex(bytes(64, 0x11), "m"),
            "503f65da0110db059eafff8a7e343f6b48f9539f487f766307d464da91095fad");
  EXPECT_EQ(hmac_hex(bytes(65, 0x11), "m"),
            "840da9ed68d104b7815d5a19751e49cbdf9cee56493e3731be178fe69fb281b1");
}

// --- CRC-32

TEST(Crc32, CheckValue) { EXPECT_EQ(crc_of("123456789"), 0xCBF43926u); }

TEST(Crc32, EmptyIsZero) { EXPECT_EQ(crc32_update(0, nullptr, 0), 0u); }

TEST(Crc32, KnownZlibValues) {
  // zlib.crc32(b"a") and zlib.crc32(b"The quick brown fox jumps over the lazy dog")
  EXPECT_EQ(crc_of("a"), 0xe8b7be43u);
  EXPECT_EQ(crc_of("The quick brown fox jumps over the lazy dog"), 0x414fa339u);
}

TEST(Crc32, ContinuesAcrossCalls) {
  const std::string m = "PTRJ 1\nname push\nwaypoints 3\n";
  uint32_t c = 0;
  for (size_t i = 0; i < m.size(); i += 5) {
    size_t n = m.size() - i < 5 ? m.size() - i : 5;
    c = crc32_update(c, reinterpret_cast<const uint8_t*>(m.data()) + i, n);
  }
  EXPECT_EQ(c, crc_of(m));
}

TEST(Crc32, AllByteValues) {
  // zlib.crc32(bytes(range(256)))
  uint8_t b[256];
  for (int i = 0; i < 256; ++i) b[i] = static_cast<uint8_t>(i);
  EXPECT_EQ(crc32_update(0, b, sizeof b), 0x29058c73u);
}

// --- constant-time compare

TEST(CtEqual, EqualAndUnequal) {
  uint8_t a[32], b[32];
  for (int i = 0; i < 32; ++i) a[i] = b[i] = static_cast<uint8_t>(i * 7);
  EXPECT_TRUE(ct_equal(a, b, 32));
  for (int i = 0; i < 32; ++i) {
    b[i] ^= 0x80;
    EXPECT_FALSE(ct_equal(a, b, 32)) << "difference at byte " << i;
    b[i] ^= 0x80;
  }
  b[31] ^= 1;
  EXPECT_FALSE(ct_equal(a, b, 32));
  EXPECT_TRUE(ct_equal(a, b, 31));  // only the first n bytes count
  EXPECT_TRUE(ct_equal(a, b, 0));
}

// Issue 10 §5: the key clearing at the end of hmac_sha256 must survive the
// optimiser. A memset of a dead buffer is a dead store GCC removes (the old
// code had no memset left in the function). This looks at the machine code
// of this very program, as built: hmac_sha256 must call crypto::wipe for
// its three secret buffers (k, pad, inner).
TEST(HmacSha256, KeyClearingIsInTheMachineCode) {
  char exe[4096];
  ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  ASSERT_GT(n, 0);
  exe[n] = '\0';
  std::string cmd = std::string("sym=$(nm '") + exe + "' | awk '$2 == \"T\" && $3 ~ /^_ZN6crypto11hmac_sha256/ {print $3; exit}'); " +
                    "objdump -d --no-show-raw-insn --disassemble=\"$sym\" '" + exe + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string dis;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) dis += buf;
  pclose(p);
  ASSERT_NE(dis.find("<_ZN6crypto11hmac_sha256"), std::string::npos) << dis.substr(0, 2000);
  int wipes = 0;  // calls (or a tail jump) to crypto::wipe(void*, size_t)
  for (size_t at = dis.find("<_ZN6crypto4wipeEPv"); at != std::string::npos; at = dis.find("<_ZN6crypto4wipeEPv", at + 1))
    ++wipes;
  EXPECT_GE(wipes, 3) << "hmac_sha256 no longer clears k, pad and inner:\n" << dis;
}

// wipe() zeroes every byte it is given and nothing beyond (make mutants: a
// loop that never ran left key material in place and no test saw it).
TEST(Wipe, ZeroesExactlyTheBytesGiven) {
  uint8_t b[40];
  memset(b, 0xA5, sizeof b);
  crypto::wipe(b + 4, 32);
  for (size_t i = 0; i < sizeof b; ++i) EXPECT_EQ(b[i], (i >= 4 && i < 36) ? 0 : 0xA5) << i;
  crypto::wipe(b, 0);  // nothing to do
  EXPECT_EQ(b[0], 0xA5);
}
