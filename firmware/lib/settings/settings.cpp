// The configuration file's parser: PERSEUS.CFG fed in pieces, split into
// lines and `key = value`, each key found in the table (kKeys) and handed to
// SettingsParser::apply (settings_apply.cpp); the reports it keeps; the defaults.
// Context: boot (App::setup reads the file once, before the control cycle starts).
#include "settings.h"

#include <string.h>
#include "settings_keys.h"
#include "text_buf.h"

namespace settings_keys {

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
    {"torque_check", 0, 0},
};
// first_line_ and dup_mask_ hold a bit / an entry per key
static_assert(K_COUNT <= 32, "more than 32 configuration keys");

}  // namespace settings_keys

using namespace settings_keys;

namespace {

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

// Metres (perseus_config.h) to whole millimetres, rounded either way.
int32_t to_mm(float m) {
  return static_cast<int32_t>(m < 0.0f ? m * 1000.0f - 0.5f : m * 1000.0f + 0.5f);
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
  s->torque_check_warn = false;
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
