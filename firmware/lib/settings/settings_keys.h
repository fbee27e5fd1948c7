// The configuration file's keys, shared by the parser (settings.cpp) and
// the values' checks (settings_apply.cpp); not part of the settings'
// interface. Context: boot (setup() reads PERSEUS.CFG once).
#ifndef SETTINGS_KEYS_H
#define SETTINGS_KEYS_H

#include <stddef.h>
#include <stdint.h>

namespace settings_keys {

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
  K_TORQUE_CHECK,        // require | warn
  K_COUNT
};

// Name and, for plain whole numbers, the accepted range (max 0: not a plain number).
struct KeyDef {
  const char* name;
  uint32_t min;
  uint32_t max;
};

// Every key, by Key (settings.cpp).
extern const KeyDef kKeys[K_COUNT];

inline bool blank(char c) {
  return c == ' ' || c == '\t';
}

}  // namespace settings_keys

#endif
