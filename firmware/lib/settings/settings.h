// The device configuration: PERSEUS.CFG at the card root, read at boot.
// Format (docs/configuration.md): one `key = value` per line, `#` comments,
// values optionally in double quotes. A streaming parser with fixed buffers
// fills a Settings struct; every bad, unknown or duplicate entry is reported
// (line, key, what was expected) and that key keeps its safe default.
#ifndef SETTINGS_H
#define SETTINGS_H

#include <stddef.h>
#include <stdint.h>
#include "perseus_config.h"

#define SETTINGS_FILE_NAME "PERSEUS.CFG"
#define SETTINGS_LINE_MAX 128        // bytes per line, without the line end
#define SETTINGS_MAX_ERRORS 16       // reports kept (all are counted)
#define SETTINGS_SSID_MAX 32
#define SETTINGS_PASSWORD_MAX 63     // WPA2 passphrase: 8..63 characters
#define SETTINGS_KEY_BYTES 32        // link_key: 64 hex digits
#ifndef PERSEUS_DEFAULT_TCP_PORT
#define PERSEUS_DEFAULT_TCP_PORT 7777
#endif
#ifndef PERSEUS_DEFAULT_LOG_KEEP
#define PERSEUS_DEFAULT_LOG_KEEP 20
#endif
#define SETTINGS_LOG_KEEP_MAX 100    // = PERSEUS_LOG_MAX_KEEP of the run log

struct Settings {
  char wifi_ssid[SETTINGS_SSID_MAX + 1];          // empty: WiFi off
  char wifi_password[SETTINGS_PASSWORD_MAX + 1];  // empty: open network
  uint16_t tcp_port;
  uint8_t link_key[SETTINGS_KEY_BYTES];
  bool link_key_valid;                             // false: TCP control refused
  uint32_t bus_baud;
  uint8_t ids[PERSEUS_CHANNELS];
  uint16_t control_hz;
  uint16_t return_delay_us;
  uint16_t joint_limit_deg;                        // symmetric: -limit..+limit
  uint16_t joint_min_count;                        // from joint_limit_deg (spec's count formula)
  uint16_t joint_max_count;
  uint16_t gripper_offset;
  uint16_t max_velocity_cps;
  uint32_t max_accel_cps2;
  uint16_t approach_velocity_cps;
  uint16_t tracking_limit;
  uint8_t max_missed_replies;
  uint16_t step_tolerance;
  uint32_t step_timeout_ms;
  uint32_t legacy_interval_ms;
  uint16_t bus_watchdog_ms;                        // 0 = off, else a multiple of 20
  uint16_t log_keep;                               // 0 = no run logs
  // arm geometry for the collision and clearance checks, in mm (a lab that
  // remounts the arm or adds a payload changes them; settings_geometry.h)
  uint16_t root_offset_mm;                         // R0 axis above the mounting face
  uint16_t link_mm[PERSEUS_JOINTS];                // L0, L1, L2 (to the gripper tip)
  uint16_t link_clearance_mm;                      // L0 and L2 keep at least this apart
  int16_t body_xmin_mm, body_xmax_mm;              // the body box the links keep out of
  int16_t body_ymin_mm, body_ymax_mm;
  // a run started over TCP whose session is lost (closed, quiet, peer dead):
  // true holds the arm (the default), false lets the run go on (on_controller_lost)
  bool hold_on_controller_lost;
  // a smooth run of a file without the host's torque verdict ok (its
  // '# torque-check' line, docs/trajectory-format.md): false refuses it (the
  // default), true runs it and says so in the reply (torque_check = warn)
  bool torque_check_warn;
  // derived by finish()
  bool wifi_enabled;                               // an SSID is configured
  bool tcp_control;                                // a valid link_key is configured
};

enum SettingsSeverity : uint8_t {
  SETTINGS_ERROR = 0,  // an entry was refused (its key keeps the default)
  SETTINGS_NOTE = 1    // a consequence worth knowing (WiFi off, TCP control refused, ...)
};

struct SettingsError {
  uint32_t line;       // 0: about the file as a whole
  uint8_t severity;
  char key[24];        // the key as written (cleaned), may be empty
  char message[96];    // what was wrong and what was expected
};

// Every value from perseus_config.h; WiFi off, no link key.
void settings_defaults(Settings* s);

class SettingsParser {
 public:
  SettingsParser();
  // Starts parsing into s, which is set to the defaults first.
  void begin(Settings* s);
  // The next bytes of the file, any chunking.
  void feed(const char* data, size_t len);
  // End of the file: the last line, cross-checks, derived fields and notes.
  void finish();
  // There is no file: all defaults, WiFi off, and a note saying so.
  void finish_missing();

  // Reports kept (at most SETTINGS_MAX_ERRORS) and all reports counted.
  uint16_t error_count() const { return kept_; }
  uint32_t error_total() const { return total_; }
  // Entries refused (severity SETTINGS_ERROR), counted.
  uint32_t refused() const { return refused_; }
  const SettingsError& error(uint16_t i) const;
  // Report i as one line: "PERSEUS.CFG line 7: control_hz: ..." (or "note: ...").
  void describe(uint16_t i, char* out, size_t cap) const;
  // Lines read so far.
  uint32_t lines() const { return line_no_; }

 private:
  void end_line();
  void parse_line(char* text, size_t len);
  void apply(int key, const char* value, size_t vlen, bool quoted);
  void report(uint32_t line, uint8_t severity, const char* key, size_t key_len, const char* message);
  void reset_key(int key);
  void cross_check();
  void check_body_box();

  Settings* s_;
  bool done_;
  uint32_t line_no_;
  size_t len_;
  bool overlong_;
  int bad_col_;        // first non-printable byte's column (1-based), 0 = none
  uint8_t bad_byte_;
  char line_[SETTINGS_LINE_MAX + 1];
  uint32_t first_line_[32];  // per key: line it was set on (0 = not yet); dup_mask_ has 32 bits too
  uint32_t dup_mask_;        // keys reset because they were given twice
  bool key_refused_;         // a link_key entry was there but unusable
  uint16_t kept_;
  uint32_t total_;
  uint32_t refused_;
  SettingsError errors_[SETTINGS_MAX_ERRORS];
};

#endif
