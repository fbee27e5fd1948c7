#include "settings.h"

#include <string.h>
#include "text_buf.h"

namespace {

enum Key {
  K_WIFI_SSID,
  K_WIFI_PASSWORD,
  K_TCP_PORT,
  K_LINK_KEY,
  K_BUS_BAUD,
  K_IDS,
  K_CONTROL_HZ,
  K_RETURN_DELAY_US,
  K_JOINT_LIMIT_DEG,
  K_GRIPPER_OFFSET,
  K_MAX_VELOCITY_CPS,
  K_MAX_ACCEL_CPS2,
  K_APPROACH_VELOCITY_CPS,
  K_TRACKING_LIMIT,
  K_MAX_MISSED_REPLIES,
  K_STEP_TOLERANCE,
  K_STEP_TIMEOUT_MS,
  K_LEGACY_INTERVAL_MS,
  K_BUS_WATCHDOG_MS,
  K_LOG_KEEP,
  K_ROOT_OFFSET_MM,
  K_LINK0_MM,
  K_LINK1_MM,
  K_LINK2_MM,
  K_LINK_CLEARANCE_MM,
  K_BODY_XMIN_MM,   // the four body-box keys are signed (whole mm, -2000..2000)
  K_BODY_XMAX_MM,
  K_BODY_YMIN_MM,
  K_BODY_YMAX_MM,
  K_ON_CONTROLLER_LOST,  // hold | continue
  K_COUNT
};

// Name and, for plain whole numbers, the accepted range (max 0: not a plain number).
struct KeyDef {
  const char* name;
  uint32_t min;
  uint32_t max;
};

// The longest legacy interval that keeps 1024 waypoints within the maximum duration.
const uint32_t kLegacyMax = PERSEUS_MAX_DURATION_MS / (PERSEUS_MAX_WAYPOINTS - 1);

const KeyDef kKeys[K_COUNT] = {
    {"wifi_ssid", 0, 0},
    {"wifi_password", 0, 0},
    {"tcp_port", 1, 65535},
    {"link_key", 0, 0},
    {"bus_baud", 0, 0},
    {"ids", 0, 0},
    {"control_hz", PERSEUS_MIN_CONTROL_HZ, PERSEUS_MAX_CONTROL_HZ},
    {"return_delay_us", 0, 508},
    {"joint_limit_deg", 1, 90},
    {"gripper_offset", 0, 4095 - PERSEUS_GRIPPER_MAX_COUNT},
    {"max_velocity_cps", 1, PERSEUS_MAX_VELOCITY_CPS},
    {"max_accel_cps2", 1, PERSEUS_MAX_ACCEL_CPS2},
    {"approach_velocity_cps", 1, PERSEUS_MAX_VELOCITY_CPS},
    {"tracking_limit", 1, 2048},
    {"max_missed_replies", 1, 100},
    {"step_tolerance", 1, 200},
    {"step_timeout_ms", 100, 600000},
    {"legacy_interval_ms", 1, kLegacyMax},
    {"bus_watchdog_ms", 0, 2540},
    {"log_keep", 0, SETTINGS_LOG_KEEP_MAX},
    {"root_offset_mm", 0, 500},
    {"link0_mm", 10, 1000},
    {"link1_mm", 10, 1000},
    {"link2_mm", 10, 1000},
    {"link_clearance_mm", 1, 500},
    {"body_xmin_mm", 0, 0},
    {"body_xmax_mm", 0, 0},
    {"body_ymin_mm", 0, 0},
    {"body_ymax_mm", 0, 0},
    {"on_controller_lost", 0, 0},
};

// The body-box keys: whole millimetres, either sign.
const int32_t kBodyMinMm = -2000;
const int32_t kBodyMaxMm = 2000;

// Dynamixel rates the Due's USART makes within 2 % (fractional divisor, 84 MHz).
const uint32_t kBauds[] = {9600, 57600, 115200, 1000000, 2000000, 3000000};
// Dynamixel rates it cannot: 84 MHz / 16 / 4 M = 1.3125 has no 1/8 step near it.
const uint32_t kBaudsNotOnDue[] = {4000000, 4500000};

bool blank(char c) {
  return c == ' ' || c == '\t';
}

// Length of the known key name text begins with (case-insensitive, longest),
// 0 if none; *which gets that key.
size_t known_prefix(const char* text, size_t len, int* which = 0) {
  size_t best = 0;
  for (int k = 0; k < K_COUNT; ++k) {
    size_t n = strlen(kKeys[k].name);
    if (n > len || n <= best) continue;
    size_t i = 0;
    while (i < n) {
      char c = text[i];
      if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
      if (c != kKeys[k].name[i]) break;
      ++i;
    }
    if (i < n) continue;
    best = n;
    if (which) *which = k;
  }
  return best;
}

// What of a report's key text may be shown: the report reaches `status`,
// which anyone on the network may read, so text that begins with a secret's
// key name is cut to that name ("link_key:0123..." -> "link_key").
size_t shown_key(const char* text, size_t len) {
  if (!text) return 0;
  int k = -1;
  size_t n = known_prefix(text, len, &k);
  return (k == K_LINK_KEY || k == K_WIFI_PASSWORD) ? n : len;
}

// Whole decimal number of 1..9 digits (no sign): false otherwise.
bool parse_uint(const char* s, size_t n, uint32_t* out) {
  if (n == 0 || n > 9) return false;
  uint32_t v = 0;
  for (size_t i = 0; i < n; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + static_cast<uint32_t>(s[i] - '0');
  }
  *out = v;
  return true;
}

// Whole decimal number with an optional '-' (1..9 digits): false otherwise.
bool parse_int(const char* s, size_t n, int32_t* out) {
  bool neg = n > 0 && s[0] == '-';
  uint32_t v = 0;
  if (!parse_uint(s + (neg ? 1 : 0), n - (neg ? 1 : 0), &v)) return false;
  *out = neg ? -static_cast<int32_t>(v) : static_cast<int32_t>(v);
  return true;
}

// Metres (perseus_config.h) to whole millimetres, rounded either way.
int32_t to_mm(float m) {
  return static_cast<int32_t>(m < 0.0f ? m * 1000.0f - 0.5f : m * 1000.0f + 0.5f);
}

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// "(expected 10..1000)"
void expected_range(TextBuf& t, const KeyDef& k) {
  t.add(" (expected ").add_u32(k.min).add("..").add_u32(k.max).add_char(')');
}

// Appends at most 24 characters of a value for a message, quoted and cleaned.
void echo(TextBuf& t, const char* v, size_t n) {
  char tmp[28];
  size_t m = n < 25 ? n : 25;  // one extra so quoted() can tell it was cut
  memcpy(tmp, v, m);
  tmp[m] = '\0';
  t.add_quoted_clean(tmp, 24);
}

// The smallest multiple of 20 ms that is at least 3 control periods.
uint32_t watchdog_floor_ms(uint32_t hz) {
  uint32_t need = (3000 + hz - 1) / hz;
  return (need + 19) / 20 * 20;
}

}  // namespace

void settings_defaults(Settings* s) {
  memset(s, 0, sizeof(*s));
  s->tcp_port = PERSEUS_DEFAULT_TCP_PORT;
  s->link_key_valid = false;
  s->bus_baud = PERSEUS_DEFAULT_BAUD;
  const uint8_t ids[PERSEUS_CHANNELS] = PERSEUS_DEFAULT_IDS;
  memcpy(s->ids, ids, sizeof(s->ids));
  s->control_hz = PERSEUS_DEFAULT_CONTROL_HZ;
  s->return_delay_us = 0;
  s->joint_limit_deg = 90;
  s->joint_min_count = PERSEUS_JOINT_MIN_COUNT;
  s->joint_max_count = PERSEUS_JOINT_MAX_COUNT;
  s->gripper_offset = PERSEUS_GRIPPER_ZERO_OFFSET;
  s->max_velocity_cps = PERSEUS_MAX_VELOCITY_CPS;
  s->max_accel_cps2 = PERSEUS_MAX_ACCEL_CPS2;
  s->approach_velocity_cps = PERSEUS_APPROACH_VELOCITY_CPS;
  s->tracking_limit = PERSEUS_TRACKING_LIMIT;
  s->max_missed_replies = PERSEUS_MAX_MISSED_REPLIES;
  s->step_tolerance = PERSEUS_STEP_TOLERANCE;
  s->step_timeout_ms = PERSEUS_STEP_TIMEOUT_MS;
  s->legacy_interval_ms = PERSEUS_LEGACY_INTERVAL_MS;
  s->bus_watchdog_ms = PERSEUS_BUS_WATCHDOG_20MS * 20;
  s->log_keep = PERSEUS_DEFAULT_LOG_KEEP;
  s->root_offset_mm = static_cast<uint16_t>(to_mm(PERSEUS_ROOT_OFFSET_M));
  s->link_mm[0] = static_cast<uint16_t>(to_mm(PERSEUS_L0_M));
  s->link_mm[1] = static_cast<uint16_t>(to_mm(PERSEUS_L1_M));
  s->link_mm[2] = static_cast<uint16_t>(to_mm(PERSEUS_L2_M));
  s->link_clearance_mm = static_cast<uint16_t>(to_mm(PERSEUS_LINK_CLEARANCE_M));
  s->body_xmin_mm = static_cast<int16_t>(to_mm(PERSEUS_BODY_XMIN_M));
  s->body_xmax_mm = static_cast<int16_t>(to_mm(PERSEUS_BODY_XMAX_M));
  s->body_ymin_mm = static_cast<int16_t>(to_mm(PERSEUS_BODY_YMIN_M));
  s->body_ymax_mm = static_cast<int16_t>(to_mm(PERSEUS_BODY_YMAX_M));
  s->hold_on_controller_lost = true;
  s->wifi_enabled = false;
  s->tcp_control = false;
}

SettingsParser::SettingsParser() : s_(0), done_(true), line_no_(0), len_(0), overlong_(false), bad_col_(0),
                                   bad_byte_(0), dup_mask_(0), key_refused_(false), kept_(0), total_(0), refused_(0) {
  line_[0] = '\0';
  memset(first_line_, 0, sizeof(first_line_));
}

void SettingsParser::begin(Settings* s) {
  s_ = s;
  settings_defaults(s_);
  done_ = false;
  line_no_ = 0;
  len_ = 0;
  overlong_ = false;
  bad_col_ = 0;
  bad_byte_ = 0;
  memset(first_line_, 0, sizeof(first_line_));
  dup_mask_ = 0;
  key_refused_ = false;
  kept_ = 0;
  total_ = 0;
  refused_ = 0;
}

void SettingsParser::report(uint32_t line, uint8_t severity, const char* key, size_t key_len, const char* message) {
  ++total_;
  if (severity == SETTINGS_ERROR) ++refused_;
  if (kept_ >= SETTINGS_MAX_ERRORS) return;
  SettingsError& e = errors_[kept_++];
  e.line = line;
  e.severity = severity;
  size_t n = 0;
  key_len = shown_key(key, key_len);
  for (; key && n < key_len && n + 1 < sizeof(e.key); ++n) {
    char c = key[n];
    e.key[n] = (c >= 0x20 && c <= 0x7E) ? c : '?';
  }
  e.key[n] = '\0';
  TextBuf(e.message, sizeof(e.message)).add(message);
}

const SettingsError& SettingsParser::error(uint16_t i) const {
  static SettingsError none;  // zero: line 0, empty key and message
  return i < kept_ ? errors_[i] : none;
}

void SettingsParser::describe(uint16_t i, char* out, size_t cap) const {
  TextBuf t(out, cap);
  if (i >= kept_) return;
  const SettingsError& e = errors_[i];
  if (e.severity == SETTINGS_NOTE) t.add("note: ");
  t.add(SETTINGS_FILE_NAME);
  if (e.line) t.add(" line ").add_u32(e.line);
  t.add(": ");
  if (e.key[0]) t.add(e.key).add(": ");
  t.add(e.message);
}

void SettingsParser::feed(const char* data, size_t len) {
  if (done_ || !s_ || !data) return;
  for (size_t i = 0; i < len; ++i) {
    char c = data[i];
    if (c == '\n') {
      end_line();
      continue;
    }
    if (overlong_) continue;
    // one byte beyond the limit is kept for a CR before the LF
    if (len_ >= SETTINGS_LINE_MAX + 1) {
      overlong_ = true;
      continue;
    }
    uint8_t u = static_cast<uint8_t>(c);
    if (!bad_col_ && !((u >= 0x20 && u <= 0x7E) || c == '\t' || c == '\r')) {
      bad_col_ = static_cast<int>(len_) + 1;
      bad_byte_ = u;
    }
    line_[len_++] = c;
  }
}

void SettingsParser::end_line() {
  if (line_no_ < 0xFFFFFFFFu) ++line_no_;
  size_t n = len_;
  if (n > 0 && line_[n - 1] == '\r') --n;
  size_t start = 0;
  // a UTF-8 byte-order mark some editors put at the start of the file
  if (line_no_ == 1 && n >= 3 && static_cast<uint8_t>(line_[0]) == 0xEF &&
      static_cast<uint8_t>(line_[1]) == 0xBB && static_cast<uint8_t>(line_[2]) == 0xBF) {
    start = 3;
    if (bad_col_ >= 1 && bad_col_ <= 3) {
      bad_col_ = 0;
      for (size_t i = 3; i < n; ++i) {
        uint8_t u = static_cast<uint8_t>(line_[i]);
        if (!((u >= 0x20 && u <= 0x7E) || u == '\t')) {
          bad_col_ = static_cast<int>(i) + 1;
          bad_byte_ = u;
          break;
        }
      }
    }
  }
  // the key as far as it can be told, for the report
  size_t ks = start;
  while (ks < n && blank(line_[ks])) ++ks;
  size_t ke = ks;
  while (ke < n && ke < ks + 23 && line_[ke] != '=' && !blank(line_[ke])) ++ke;
  // the line may be a pasted secret: name only a known key it begins with
  ke = ks + known_prefix(line_ + ks, ke - ks);
  if (overlong_ || n > SETTINGS_LINE_MAX) {
    char m[64];
    TextBuf(m, sizeof(m)).add("line is longer than ").add_u32(SETTINGS_LINE_MAX).add(" bytes (ignored)");
    report(line_no_, SETTINGS_ERROR, line_ + ks, ke - ks, m);
  } else {
    // a CR other than the one before the LF is a bad byte too
    for (size_t i = start; i < n && !bad_col_; ++i) {
      if (line_[i] == '\r') {
        bad_col_ = static_cast<int>(i) + 1;
        bad_byte_ = '\r';
      }
    }
    if (bad_col_) {
      char m[80];
      static const char kHex[] = "0123456789abcdef";
      char hx[5] = {'0', 'x', kHex[bad_byte_ >> 4], kHex[bad_byte_ & 15], '\0'};
      TextBuf(m, sizeof(m)).add("byte ").add(hx).add(" at column ").add_u32(static_cast<uint32_t>(bad_col_))
          .add(" is not printable ASCII (line ignored)");
      report(line_no_, SETTINGS_ERROR, line_ + ks, ke - ks, m);
    } else {
      parse_line(line_ + start, n - start);
    }
  }
  len_ = 0;
  overlong_ = false;
  bad_col_ = 0;
}

void SettingsParser::parse_line(char* text, size_t len) {
  size_t i = 0;
  while (i < len && blank(text[i])) ++i;
  if (i == len || text[i] == '#') return;  // blank or comment
  size_t ks = i;
  while (i < len && text[i] != '=' && text[i] != '#' && !blank(text[i])) ++i;
  size_t ke = i;
  while (i < len && blank(text[i])) ++i;
  if (ke == ks) {
    report(line_no_, SETTINGS_ERROR, 0, 0, "expected 'key = value', got no key before '='");
    return;
  }
  if (i == len || text[i] != '=') {
    // no '=': the word may be a value pasted alone, so only a known key name is shown
    report(line_no_, SETTINGS_ERROR, text + ks, known_prefix(text + ks, ke - ks),
           "expected 'key = value' (no '=' after the key)");
    return;
  }
  ++i;  // '='
  // which key (case-insensitive)
  char name[24];
  size_t kn = ke - ks;
  int key = -1;
  if (kn < sizeof(name)) {
    for (size_t k = 0; k < kn; ++k) {
      char c = text[ks + k];
      name[k] = (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
    }
    name[kn] = '\0';
    for (int k = 0; k < K_COUNT; ++k) {
      if (strcmp(name, kKeys[k].name) == 0) key = k;
    }
  }
  if (key < 0) {
    report(line_no_, SETTINGS_ERROR, text + ks, kn, "unknown key (the keys are listed in docs/configuration.md)");
    return;
  }
  // the value: quoted (may hold '#' and edge blanks) or up to a comment
  while (i < len && blank(text[i])) ++i;
  char value[SETTINGS_LINE_MAX + 1];
  size_t vn = 0;
  bool quoted = i < len && text[i] == '"';
  if (quoted) {
    size_t j = i + 1;
    bool closed = false;
    while (j < len) {
      char c = text[j];
      if (c == '\\' && j + 1 < len && (text[j + 1] == '"' || text[j + 1] == '\\')) {
        value[vn++] = text[j + 1];
        j += 2;
        continue;
      }
      if (c == '"') {
        closed = true;
        break;
      }
      value[vn++] = c;
      ++j;
    }
    if (!closed) {
      report(line_no_, SETTINGS_ERROR, text + ks, kn, "missing closing '\"' (entry ignored)");
      return;
    }
    ++j;
    while (j < len && blank(text[j])) ++j;
    if (j < len && text[j] != '#') {
      report(line_no_, SETTINGS_ERROR, text + ks, kn, "unexpected text after the closing '\"' (entry ignored)");
      return;
    }
  } else {
    size_t j = i;
    while (j < len && text[j] != '#') value[vn++] = text[j++];
    while (vn > 0 && blank(value[vn - 1])) --vn;
  }
  value[vn] = '\0';
  // a key given twice: which one was meant is unknown, so neither counts
  if (first_line_[key]) {
    char m[96];
    TextBuf(m, sizeof(m)).add("given twice (first on line ").add_u32(first_line_[key])
        .add("): neither is used, the default stays");
    report(line_no_, SETTINGS_ERROR, text + ks, kn, m);
    reset_key(key);
    if (key == K_LINK_KEY) key_refused_ = true;
    dup_mask_ |= 1u << key;
    return;
  }
  first_line_[key] = line_no_;
  apply(key, value, vn, quoted);
}

void SettingsParser::reset_key(int key) {
  Settings d;
  settings_defaults(&d);
  switch (key) {
    case K_WIFI_SSID: memcpy(s_->wifi_ssid, d.wifi_ssid, sizeof(d.wifi_ssid)); break;
    case K_WIFI_PASSWORD: memcpy(s_->wifi_password, d.wifi_password, sizeof(d.wifi_password)); break;
    case K_TCP_PORT: s_->tcp_port = d.tcp_port; break;
    case K_LINK_KEY:
      memcpy(s_->link_key, d.link_key, sizeof(d.link_key));
      s_->link_key_valid = false;
      break;
    case K_BUS_BAUD: s_->bus_baud = d.bus_baud; break;
    case K_IDS: memcpy(s_->ids, d.ids, sizeof(d.ids)); break;
    case K_CONTROL_HZ: s_->control_hz = d.control_hz; break;
    case K_RETURN_DELAY_US: s_->return_delay_us = d.return_delay_us; break;
    case K_JOINT_LIMIT_DEG: s_->joint_limit_deg = d.joint_limit_deg; break;
    case K_GRIPPER_OFFSET: s_->gripper_offset = d.gripper_offset; break;
    case K_MAX_VELOCITY_CPS: s_->max_velocity_cps = d.max_velocity_cps; break;
    case K_MAX_ACCEL_CPS2: s_->max_accel_cps2 = d.max_accel_cps2; break;
    case K_APPROACH_VELOCITY_CPS: s_->approach_velocity_cps = d.approach_velocity_cps; break;
    case K_TRACKING_LIMIT: s_->tracking_limit = d.tracking_limit; break;
    case K_MAX_MISSED_REPLIES: s_->max_missed_replies = d.max_missed_replies; break;
    case K_STEP_TOLERANCE: s_->step_tolerance = d.step_tolerance; break;
    case K_STEP_TIMEOUT_MS: s_->step_timeout_ms = d.step_timeout_ms; break;
    case K_LEGACY_INTERVAL_MS: s_->legacy_interval_ms = d.legacy_interval_ms; break;
    case K_BUS_WATCHDOG_MS: s_->bus_watchdog_ms = d.bus_watchdog_ms; break;
    case K_LOG_KEEP: s_->log_keep = d.log_keep; break;
    case K_ROOT_OFFSET_MM: s_->root_offset_mm = d.root_offset_mm; break;
    case K_LINK0_MM: s_->link_mm[0] = d.link_mm[0]; break;
    case K_LINK1_MM: s_->link_mm[1] = d.link_mm[1]; break;
    case K_LINK2_MM: s_->link_mm[2] = d.link_mm[2]; break;
    case K_LINK_CLEARANCE_MM: s_->link_clearance_mm = d.link_clearance_mm; break;
    case K_BODY_XMIN_MM: s_->body_xmin_mm = d.body_xmin_mm; break;
    case K_BODY_XMAX_MM: s_->body_xmax_mm = d.body_xmax_mm; break;
    case K_BODY_YMIN_MM: s_->body_ymin_mm = d.body_ymin_mm; break;
    case K_BODY_YMAX_MM: s_->body_ymax_mm = d.body_ymax_mm; break;
    case K_ON_CONTROLLER_LOST: s_->hold_on_controller_lost = d.hold_on_controller_lost; break;
    default: break;
  }
}

void SettingsParser::apply(int key, const char* v, size_t n, bool quoted) {
  (void)quoted;
  const KeyDef& k = kKeys[key];
  const char* kname = k.name;
  size_t kl = strlen(kname);
  char m[96];
  TextBuf t(m, sizeof(m));
  switch (key) {
    case K_WIFI_SSID:
      if (n > SETTINGS_SSID_MAX) {
        t.add("is ").add_u32(static_cast<uint32_t>(n)).add(" characters long (expected at most 32)");
        break;
      }
      memcpy(s_->wifi_ssid, v, n);
      s_->wifi_ssid[n] = '\0';
      return;
    case K_WIFI_PASSWORD:
      // never echoed: the report may be shown over the network
      if (n != 0 && (n < 8 || n > SETTINGS_PASSWORD_MAX)) {
        t.add("is ").add_u32(static_cast<uint32_t>(n))
            .add(" characters long (expected 8..63, or empty for an open network)");
        break;
      }
      memcpy(s_->wifi_password, v, n);
      s_->wifi_password[n] = '\0';
      return;
    case K_LINK_KEY: {
      // never echoed either
      if (n == 0) return;  // not set: finish() notes that TCP control is refused
      if (n != 2 * SETTINGS_KEY_BYTES) {
        t.add("expected 64 hex digits (32 bytes), got ").add_u32(static_cast<uint32_t>(n)).add(" characters");
        break;
      }
      uint8_t bytes[SETTINGS_KEY_BYTES];
      uint8_t any = 0;
      size_t bad = 0;
      for (size_t i = 0; i < n && !bad; ++i) {
        if (hex_digit(v[i]) < 0) bad = i + 1;
      }
      if (bad) {
        t.add("character ").add_u32(static_cast<uint32_t>(bad)).add(" is not a hex digit (expected 64 hex digits)");
        break;
      }
      for (size_t i = 0; i < SETTINGS_KEY_BYTES; ++i) {
        bytes[i] = static_cast<uint8_t>(hex_digit(v[2 * i]) << 4 | hex_digit(v[2 * i + 1]));
        any |= bytes[i];
      }
      if (!any) {
        t.add("all zeros is not a key (expected 64 random hex digits)");
        break;
      }
      memcpy(s_->link_key, bytes, sizeof(bytes));
      s_->link_key_valid = true;
      return;
    }
    case K_BUS_BAUD: {
      uint32_t b = 0;
      bool num = parse_uint(v, n, &b);
      for (size_t i = 0; num && i < sizeof(kBauds) / sizeof(kBauds[0]); ++i) {
        if (b == kBauds[i]) {
          s_->bus_baud = b;
          return;
        }
      }
      bool dxl_only = false;
      for (size_t i = 0; num && i < sizeof(kBaudsNotOnDue) / sizeof(kBaudsNotOnDue[0]); ++i) {
        dxl_only = dxl_only || b == kBaudsNotOnDue[i];
      }
      echo(t, v, n);
      t.add(dxl_only ? " is beyond the Due's USART" : " is not a Dynamixel rate");
      t.add(" (expected 9600, 57600, 115200, 1000000, 2000000, 3000000)");
      break;
    }
    case K_IDS: {
      uint8_t ids[PERSEUS_CHANNELS];
      size_t count = 0;
      size_t i = 0;
      bool ok = true;
      while (ok && i < n) {
        while (i < n && blank(v[i])) ++i;
        size_t s = i;
        while (i < n && v[i] != ',' && !blank(v[i])) ++i;
        uint32_t id = 0;
        if (!parse_uint(v + s, i - s, &id)) {
          ok = false;
          echo(t, v + s, i - s);
          t.add(" is not an ID (expected four different IDs 0..252, e.g. 1,2,3,4)");
          break;
        }
        if (id > 252) {
          ok = false;
          t.add("ID ").add_u32(id).add(" is out of range (expected 0..252)");
          break;
        }
        for (size_t c = 0; c < count && c < PERSEUS_CHANNELS; ++c) {
          if (ids[c] == id) {
            ok = false;
            t.add("ID ").add_u32(id).add(" is given twice (expected four different IDs)");
          }
        }
        if (!ok) break;
        if (count < PERSEUS_CHANNELS) ids[count] = static_cast<uint8_t>(id);
        ++count;
        while (i < n && blank(v[i])) ++i;
        if (i < n && v[i] == ',') {
          ++i;
          if (i >= n) {  // a trailing comma: one ID missing
            ok = false;
            t.add("expected 4 IDs (R0 R1 R2 gripper), got a trailing ','");
          }
        }
      }
      if (ok && count != PERSEUS_CHANNELS) {
        ok = false;
        t.add("expected 4 IDs (R0 R1 R2 gripper), got ").add_u32(static_cast<uint32_t>(count));
      }
      if (!ok) break;
      memcpy(s_->ids, ids, sizeof(ids));
      return;
    }
    case K_ON_CONTROLLER_LOST: {
      // what a run does when the session that started it is lost
      if (n == 4 && !strncmp(v, "hold", 4)) {
        s_->hold_on_controller_lost = true;
        return;
      }
      if (n == 8 && !strncmp(v, "continue", 8)) {
        s_->hold_on_controller_lost = false;
        return;
      }
      echo(t, v, n);
      t.add(" is not hold or continue");
      break;
    }
    case K_BODY_XMIN_MM:
    case K_BODY_XMAX_MM:
    case K_BODY_YMIN_MM:
    case K_BODY_YMAX_MM: {
      int32_t x = 0;
      if (!parse_int(v, n, &x)) {
        echo(t, v, n);
        t.add(" is not a whole number of mm (expected -2000..2000)");
        break;
      }
      if (x < kBodyMinMm || x > kBodyMaxMm) {
        t.add_i32(x).add(" is out of range (expected -2000..2000)");
        break;
      }
      const int16_t mm = static_cast<int16_t>(x);
      if (key == K_BODY_XMIN_MM) s_->body_xmin_mm = mm;
      else if (key == K_BODY_XMAX_MM) s_->body_xmax_mm = mm;
      else if (key == K_BODY_YMIN_MM) s_->body_ymin_mm = mm;
      else s_->body_ymax_mm = mm;
      return;
    }
    default: {
      uint32_t x = 0;
      if (!parse_uint(v, n, &x)) {
        echo(t, v, n);
        t.add(" is not a whole number");
        expected_range(t, k);
        break;
      }
      if (x < k.min || x > k.max) {
        t.add_u32(x).add(" is out of range");
        expected_range(t, k);
        if (key == K_JOINT_LIMIT_DEG && x > k.max) t.add(": the file can only tighten the limit");
        break;
      }
      if (key == K_RETURN_DELAY_US && (x & 1)) {
        t.add_u32(x).add(" is odd (the servo counts in 2 us steps; expected an even 0..508)");
        break;
      }
      if (key == K_BUS_WATCHDOG_MS && (x % 20 || (x != 0 && x < 20))) {
        t.add_u32(x).add(" is not a multiple of 20 (expected 0 = off, or 20..2540 in steps of 20)");
        break;
      }
      switch (key) {
        case K_TCP_PORT: s_->tcp_port = static_cast<uint16_t>(x); break;
        case K_CONTROL_HZ: s_->control_hz = static_cast<uint16_t>(x); break;
        case K_RETURN_DELAY_US: s_->return_delay_us = static_cast<uint16_t>(x); break;
        case K_JOINT_LIMIT_DEG: s_->joint_limit_deg = static_cast<uint16_t>(x); break;
        case K_GRIPPER_OFFSET: s_->gripper_offset = static_cast<uint16_t>(x); break;
        case K_MAX_VELOCITY_CPS: s_->max_velocity_cps = static_cast<uint16_t>(x); break;
        case K_MAX_ACCEL_CPS2: s_->max_accel_cps2 = x; break;
        case K_APPROACH_VELOCITY_CPS: s_->approach_velocity_cps = static_cast<uint16_t>(x); break;
        case K_TRACKING_LIMIT: s_->tracking_limit = static_cast<uint16_t>(x); break;
        case K_MAX_MISSED_REPLIES: s_->max_missed_replies = static_cast<uint8_t>(x); break;
        case K_STEP_TOLERANCE: s_->step_tolerance = static_cast<uint16_t>(x); break;
        case K_STEP_TIMEOUT_MS: s_->step_timeout_ms = x; break;
        case K_LEGACY_INTERVAL_MS: s_->legacy_interval_ms = x; break;
        case K_BUS_WATCHDOG_MS: s_->bus_watchdog_ms = static_cast<uint16_t>(x); break;
        case K_LOG_KEEP: s_->log_keep = static_cast<uint16_t>(x); break;
        case K_ROOT_OFFSET_MM: s_->root_offset_mm = static_cast<uint16_t>(x); break;
        case K_LINK0_MM: s_->link_mm[0] = static_cast<uint16_t>(x); break;
        case K_LINK1_MM: s_->link_mm[1] = static_cast<uint16_t>(x); break;
        case K_LINK2_MM: s_->link_mm[2] = static_cast<uint16_t>(x); break;
        case K_LINK_CLEARANCE_MM: s_->link_clearance_mm = static_cast<uint16_t>(x); break;
        default: break;
      }
      return;
    }
  }
  if (key == K_LINK_KEY) key_refused_ = true;
  report(line_no_, SETTINGS_ERROR, kname, kl, m);
}

void SettingsParser::cross_check() {
  char m[96];
  // the approach may not be faster than the limit the file set
  if (s_->approach_velocity_cps > s_->max_velocity_cps) {
    TextBuf(m, sizeof(m)).add_u32(s_->approach_velocity_cps).add(" is above max_velocity_cps ")
        .add_u32(s_->max_velocity_cps).add(": using ").add_u32(s_->max_velocity_cps);
    uint32_t line = first_line_[K_APPROACH_VELOCITY_CPS];
    report(line, SETTINGS_NOTE, "approach_velocity_cps", 21, m);
    s_->approach_velocity_cps = s_->max_velocity_cps;
  }
  // the servos' watchdog must not fire between two healthy control cycles
  uint32_t floor_ms = watchdog_floor_ms(s_->control_hz);
  if (s_->bus_watchdog_ms != 0 && s_->bus_watchdog_ms < floor_ms) {
    TextBuf(m, sizeof(m)).add_u32(s_->bus_watchdog_ms).add(" is shorter than 3 control periods at ")
        .add_u32(s_->control_hz).add(" Hz: using ").add_u32(floor_ms);
    report(first_line_[K_BUS_WATCHDOG_MS], SETTINGS_NOTE, "bus_watchdog_ms", 15, m);
    s_->bus_watchdog_ms = static_cast<uint16_t>(floor_ms);
  }
  check_body_box();
  // joint limit in counts, with the spec's conversion (truncation after +2048)
  uint32_t scaled = static_cast<uint32_t>(s_->joint_limit_deg) * PERSEUS_COUNTS_PER_REV;  // deg * 4096, / 360 below
  s_->joint_max_count = static_cast<uint16_t>(PERSEUS_JOINT_ZERO_COUNT + scaled / 360);
  s_->joint_min_count = static_cast<uint16_t>(PERSEUS_JOINT_ZERO_COUNT - (scaled + 359) / 360);
  s_->wifi_enabled = s_->wifi_ssid[0] != '\0';
  s_->tcp_control = s_->link_key_valid;
  if (!s_->wifi_enabled) {
    report(0, SETTINGS_NOTE, "wifi_ssid", 9,
           s_->wifi_password[0] ? "not set but wifi_password is: WiFi off" : "not set: WiFi off");
  }
  if (!s_->link_key_valid) {
    report(first_line_[K_LINK_KEY], SETTINGS_NOTE, "link_key", 8,
           key_refused_ ? "invalid: TCP control refused (changing commands need a valid key)"
                        : "not set: TCP control refused (changing commands need a 64-hex-digit key)");
  }
}

// An empty or inside-out body box is refused (that axis keeps its default);
// a box around the R0 axis is allowed but noted: every pose then collides.
void SettingsParser::check_body_box() {
  Settings d;
  settings_defaults(&d);
  char m[96];
  if (s_->body_xmin_mm >= s_->body_xmax_mm) {
    TextBuf(m, sizeof(m)).add_i32(s_->body_xmin_mm).add(" is not below body_xmax_mm ")
        .add_i32(s_->body_xmax_mm).add(": both keep their defaults");
    uint32_t a = first_line_[K_BODY_XMIN_MM], b = first_line_[K_BODY_XMAX_MM];
    report(a > b ? a : b, SETTINGS_ERROR, "body_xmin_mm", 12, m);
    s_->body_xmin_mm = d.body_xmin_mm;
    s_->body_xmax_mm = d.body_xmax_mm;
  }
  if (s_->body_ymin_mm >= s_->body_ymax_mm) {
    TextBuf(m, sizeof(m)).add_i32(s_->body_ymin_mm).add(" is not below body_ymax_mm ")
        .add_i32(s_->body_ymax_mm).add(": both keep their defaults");
    uint32_t a = first_line_[K_BODY_YMIN_MM], b = first_line_[K_BODY_YMAX_MM];
    report(a > b ? a : b, SETTINGS_ERROR, "body_ymin_mm", 12, m);
    s_->body_ymin_mm = d.body_ymin_mm;
    s_->body_ymax_mm = d.body_ymax_mm;
  }
  const int32_t root = s_->root_offset_mm;
  if (s_->body_xmin_mm <= 0 && s_->body_xmax_mm >= 0 && s_->body_ymin_mm <= root && s_->body_ymax_mm >= root) {
    TextBuf(m, sizeof(m)).add("the R0 axis (0, ").add_i32(root).add(") is inside the body box: every trajectory is refused");
    report(first_line_[K_ROOT_OFFSET_MM], SETTINGS_NOTE, "root_offset_mm", 14, m);
  }
  // Inside the joint limits (at most 90 deg) the L0-L2 gap is exactly L1 in
  // every pose (docs/configuration.md), so a larger clearance refuses all.
  if (s_->link_clearance_mm > s_->link_mm[1]) {
    TextBuf(m, sizeof(m)).add_u32(s_->link_clearance_mm).add(" is above link1_mm ").add_u32(s_->link_mm[1])
        .add(", the L0-L2 gap in every pose: every trajectory is refused");
    uint32_t a = first_line_[K_LINK_CLEARANCE_MM], b = first_line_[K_LINK1_MM];
    report(a > b ? a : b, SETTINGS_NOTE, "link_clearance_mm", 17, m);
  }
}

void SettingsParser::finish() {
  if (done_ || !s_) return;
  if (len_ > 0 || overlong_) end_line();
  cross_check();
  done_ = true;
}

void SettingsParser::finish_missing() {
  if (done_ || !s_) return;
  settings_defaults(s_);
  report(0, SETTINGS_NOTE, 0, 0, "not found: all defaults, WiFi off");
  len_ = 0;
  overlong_ = false;
  cross_check();
  done_ = true;
}
