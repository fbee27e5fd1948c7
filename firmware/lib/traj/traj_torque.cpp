// The torque-check line and the CRC of the rows it is for (traj_torque.h).
#include "traj_torque.h"

#include <string.h>
#include "crypto_crc32.h"
#include "text_buf.h"

namespace {

const char kTag[] = "torque-check";
const size_t kTagLen = sizeof(kTag) - 1;
const char* const kChannel[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "gripper"};
const uint8_t kRow = 1, kPtrj = 2, kLegacy = 4;
const uint8_t kFields = 7;   // torque-check ok worst R2 40% crc 1a2b3c4d

bool blank(char c) { return c == ' ' || c == '\t'; }
bool digit(char c) { return c >= '0' && c <= '9'; }

bool same(const char* p, size_t n, const char* w) { return strlen(w) == n && memcmp(p, w, n) == 0; }

int hex(char c) {
  if (digit(c)) return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

struct Span {
  const char* p;
  size_t n;
};

// Splits [p, p+n) at blanks into at most max fields; returns how many there are (may exceed max).
size_t split(const char* p, size_t n, Span* f, size_t max) {
  size_t nf = 0, i = 0;
  while (i < n) {
    while (i < n && blank(p[i])) ++i;
    if (i >= n) break;
    const size_t start = i;
    while (i < n && !blank(p[i])) ++i;
    if (nf < max) {
      f[nf].p = p + start;
      f[nf].n = i - start;
    }
    ++nf;
  }
  return nf;
}

}  // namespace

void TorqueStamp::begin() {
  crc_ = 0;
  claimed_ = 0;
  memset(&v_, 0, sizeof v_);
  flags_ = 0;
}

bool TorqueStamp::comment(const char* line, size_t n) {
  size_t i = 0;
  while (i < n && blank(line[i])) ++i;
  if (i >= n || line[i] != '#') return false;
  ++i;
  while (i < n && blank(line[i])) ++i;
  if (n - i < kTagLen || memcmp(line + i, kTag, kTagLen) != 0) return false;
  TorqueVerdict v;
  memset(&v, 0, sizeof v);
  v.kind = TORQUE_MALFORMED;
  if (v_.kind != TORQUE_NONE) {
    v.detail = TORQUE_FAULT_TWICE;   // which one would count? neither
    v_ = v;
    return true;
  }
  Span f[kFields];
  const size_t nf = split(line + i, n - i, f, kFields);
  uint32_t crc = 0;
  uint32_t pct = 0;
  if (f[0].n != kTagLen) {
    v.detail = TORQUE_FAULT_TAG;
  } else if (nf != kFields) {
    v.detail = TORQUE_FAULT_FIELDS;
  } else if (!same(f[1].p, f[1].n, "ok") && !same(f[1].p, f[1].n, "FAIL")) {
    v.detail = TORQUE_FAULT_VERDICT;
  } else if (!same(f[2].p, f[2].n, "worst")) {
    v.detail = TORQUE_FAULT_WORST;
  } else {
    uint8_t joint = PERSEUS_CHANNELS;
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
      if (same(f[3].p, f[3].n, kChannel[ch])) joint = ch;
    }
    bool pct_ok = f[4].n >= 2 && f[4].n <= 6 && f[4].p[f[4].n - 1] == '%';
    for (size_t k = 0; pct_ok && k + 1 < f[4].n; ++k) {
      if (!digit(f[4].p[k])) pct_ok = false;
      else pct = pct * 10u + (uint32_t)(f[4].p[k] - '0');
    }
    bool crc_ok = same(f[5].p, f[5].n, "crc") && f[6].n == 8;
    for (size_t k = 0; crc_ok && k < 8; ++k) {
      const int h = hex(f[6].p[k]);
      if (h < 0) crc_ok = false;
      else crc = (crc << 4) | (uint32_t)h;
    }
    if (joint >= PERSEUS_CHANNELS) v.detail = TORQUE_FAULT_JOINT;
    else if (!pct_ok || pct > 0xFFFFu) v.detail = TORQUE_FAULT_PERCENT;
    else if (!crc_ok) v.detail = TORQUE_FAULT_CRC;
    else {
      v.kind = f[1].n == 2 ? TORQUE_OK : TORQUE_FAIL;
      v.detail = joint;
      v.percent = (uint16_t)pct;
    }
  }
  v_ = v;
  claimed_ = crc;
  return true;
}

void TorqueStamp::row(const Waypoint& w) {
  // "t c0 c1 c2 c3", rows joined by LF (no LF after the last)
  char buf[48];
  TextBuf t(buf, sizeof buf);
  if (flags_ & kRow) t.add_char('\n');
  t.add_u32(w.t_ms);
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) t.add_char(' ').add_u32(w.goal[ch]);
  crc_ = crypto::crc32_update(crc_, reinterpret_cast<const uint8_t*>(buf), strlen(buf));
  flags_ |= kRow;
}

void TorqueStamp::scan(const char* line, size_t n) {
  if (flags_ & kLegacy) return;
  size_t i = 0;
  while (i < n && blank(line[i])) ++i;
  if (i >= n) return;
  if (!(flags_ & kPtrj)) {
    // the first non-blank character tells the format, as the parser does
    flags_ |= digit(line[i]) ? kLegacy : kPtrj;
    if (flags_ & kLegacy) return;
  }
  if (line[i] == '#') {
    comment(line, n);
    return;
  }
  if (!digit(line[i])) return;   // magic, header, end
  size_t cut = n;
  for (size_t k = 0; k < n; ++k) {
    if (line[k] == '#') {
      cut = k;
      break;
    }
  }
  Span f[1 + PERSEUS_CHANNELS];
  if (split(line, cut, f, 1 + PERSEUS_CHANNELS) != 1 + PERSEUS_CHANNELS) return;
  uint32_t v[1 + PERSEUS_CHANNELS];
  for (uint8_t k = 0; k < 1 + PERSEUS_CHANNELS; ++k) {
    if (f[k].n == 0 || f[k].n > 7) return;
    uint32_t x = 0;
    for (size_t j = 0; j < f[k].n; ++j) {
      if (!digit(f[k].p[j])) return;
      x = x * 10u + (uint32_t)(f[k].p[j] - '0');
    }
    v[k] = x;
  }
  Waypoint w;
  w.t_ms = v[0];
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) w.goal[ch] = (uint16_t)v[1 + ch];
  row(w);
}

TorqueVerdict TorqueStamp::verdict() const {
  TorqueVerdict v = v_;
  if ((v.kind == TORQUE_OK || v.kind == TORQUE_FAIL) && claimed_ != crc_) v.kind = TORQUE_STALE;
  return v;
}

const char* torque_verdict_text(const TorqueVerdict& v, char* out, size_t cap) {
  static const char* const kFault[] = {
      "not 7 fields",           "'torque-check' runs on",  "verdict not ok or FAIL",
      "no 'worst'",             "joint not R0 R1 R2",      "share not N%",
      "crc not 8 hex digits",   "two torque-check lines"};
  TextBuf t(out, cap);
  switch (v.kind) {
    case TORQUE_OK:
    case TORQUE_FAIL:
      t.add(v.kind == TORQUE_OK ? "ok" : "fail").add(" (worst ").add(kChannel[v.detail & 3]).add_char(' ')
          .add_u32(v.percent).add("%)");
      break;
    case TORQUE_STALE:
      t.add("stale (rows edited after the check)");
      break;
    case TORQUE_MALFORMED:
      t.add("malformed (").add(v.detail < sizeof kFault / sizeof kFault[0] ? kFault[v.detail] : "?").add_char(')');
      break;
    default:
      t.add("none");
      break;
  }
  return out;
}

bool torque_refusal(const TorqueVerdict& v, const char* name, char* out, size_t cap) {
  TextBuf t(out, cap);
  if (v.kind == TORQUE_OK) return false;
  char why[48];
  torque_verdict_text(v, why, sizeof why);
  t.add(name);
  switch (v.kind) {
    case TORQUE_FAIL:
      // why: "fail (worst R2 225%)"
      t.add(" failed the host's torque check ").add(why + 5).add(": retime it (perseus gen --fit-torque) or run it step");
      return true;
    case TORQUE_STALE:
      t.add("'s torque check is stale (its rows were edited after it): generate it again with perseus gen");
      break;
    case TORQUE_MALFORMED:
      t.add("'s torque-check line is ").add(why).add(": generate it again with perseus gen");
      break;
    default:
      t.add(" has no torque check (no '# torque-check' line): generate it with perseus gen");
      break;
  }
  t.add(", or run it step, or set torque_check = warn");
  return true;
}
