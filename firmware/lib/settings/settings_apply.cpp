// The configuration file's values: each key's value checked (its range,
// its form: number, name, hex key, baud rate, millimetres) and stored, a
// refused one reset to its default, and the checks across keys once the
// file is read (watchdog against the control rate, the body box, the
// clearance). Context: boot, from the parser (settings.cpp).
#include "settings.h"

#include <string.h>
#include "settings_keys.h"
#include "text_buf.h"

using namespace settings_keys;

namespace {

// The body-box keys: whole millimetres, either sign.
const int32_t kBodyMinMm = -2000;
const int32_t kBodyMaxMm = 2000;

// Dynamixel rates the Due's USART makes within 2 % (fractional divisor, 84 MHz).
const uint32_t kBauds[] = {9600, 57600, 115200, 1000000, 2000000, 3000000};
// Dynamixel rates it cannot: 84 MHz / 16 / 4 M = 1.3125 has no 1/8 step near it.
const uint32_t kBaudsNotOnDue[] = {4000000, 4500000};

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
    case K_TORQUE_CHECK: s_->torque_check_warn = d.torque_check_warn; break;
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
    case K_TORQUE_CHECK: {
      // whether a smooth run needs the host's torque verdict ok
      if (n == 7 && !strncmp(v, "require", 7)) {
        s_->torque_check_warn = false;
        return;
      }
      if (n == 4 && !strncmp(v, "warn", 4)) {
        s_->torque_check_warn = true;
        return;
      }
      echo(t, v, n);
      t.add(" is not require or warn");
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
