// The firmware's set-up, the same on every board: the configuration file
// read and turned into the chain's, the executor's and the checks' settings,
// the link and the network opened, the bring-up posted to the control side,
// the control interrupt started.
// Context: the constructor and setup() run once, before the control
// interrupt starts (setup() starts it at its end); fitted_period_us() is
// also the control cycle's (with say = false it touches nothing but its result).
#include "app.h"

#include <string.h>

#include "link_text.h"
#include "settings_geometry.h"

using hostlink::LinkHub;
using hostlink::TextBuf;

App::App(Board& board)
    : board_(board),
      settings_errors_(0),
      settings_notes_(0),
      master_(board.bus()),
      chain_(master_, board.bus()),
      hub_(*this, *this, board.entropy()),
      period_us_(1000000u / PERSEUS_DEFAULT_CONTROL_HZ),
      period_fast_(false),
      pending_run_mode_(MODE_SMOOTH),
      pending_run_tag_(0),
      shelf_tag_(0),
      pending_run_(false),
      goal_written_(false),
      cycles_(0),
      max_cycle_us_(0),
      last_cycle_start_us_(0),
      stop_count_(0),
      stops_seen_(0),
      started_(false),
      waypoints_untold_(0),
      waypoints_untold_told_(0),
      telemetry_lost_seen_(0),
      run_active_(false),
      run_owner_(LinkHub::NO_SESSION),
      run_check_(false),
      upload_check_room_(false),
      run_check_mode_(MODE_SMOOTH),
      run_check_session_(LinkHub::NO_SESSION),
      run_log_number_(0),
      log_watch_(false),
      log_error_told_(false),
      job_session_(LinkHub::NO_SESSION),
      job_kind_(JOB_NONE),
      baud_target_(0),
      baud_override_(0),
      banner_due_(false) {
  memset(last_goal_, 0, sizeof last_goal_);
  memset(&unsent_, 0, sizeof unsent_);
  memset(run_name_, 0, sizeof run_name_);
  memset(run_check_name_, 0, sizeof run_check_name_);
  memset(upload_name_, 0, sizeof upload_name_);
  memset(setup_note_, 0, sizeof setup_note_);
  settings_defaults(&settings_);
  traj_default_limits(&limits_);
  executor_.attach_shelf(&shelf_);
}

bool App::chain_online() const { return chain_.online(); }

// --- set-up ---------------------------------------------------------------

void App::setup() {
  char err[96] = {0};
  TextBuf note(setup_note_, sizeof setup_note_);
  FileSystem& fs = board_.storage();
  if (!store_.begin(&fs, err, sizeof err)) note.add("store: ").add(err).add("; ");
  read_settings();
  if (!run_log_.begin(&fs, settings_.log_keep, err, sizeof err)) note.add("log: ").add(err).add("; ");
  apply_settings();

  hub_.attach_console(board_.console());
  for (uint8_t i = 0; i < LINK_MAX_TCP_SESSIONS; ++i) hub_.attach_tcp(i, board_.tcp_slot(i));
  hub_.attach_gate(board_.tcp_slot(LinkHub::GATE_SLOT));  // stop still works when every session is taken
  hub_.attach_datagram(board_.datagram());                 // and over UDP, where no client holds anything
  hub_.set_key(settings_.link_key, settings_.link_key_valid ? sizeof settings_.link_key : 0);
  board_.network_start(settings_.wifi_ssid, settings_.wifi_password, settings_.tcp_port);

  // The chain is brought up by the control cycle itself, once it runs.
  ControlRequest r;
  memset(&r, 0, sizeof r);
  r.kind = REQ_JOB;
  r.job = JOB_BRINGUP;
  post(r);
  job_kind_ = JOB_BRINGUP;
  started_.store(true, std::memory_order_release);
  board_.start_control(period_us_);

  banner_due_ = true;  // said on the first loop(), once the console session is up
}

// Reads PERSEUS.CFG through the settings parser; a missing file means defaults.
void App::read_settings() {
  FileSystem& fs = board_.storage();
  SettingsParser parser;
  parser.begin(&settings_);
  int h = fs.open_read(SETTINGS_FILE_NAME);
  if (h >= 0) {
    uint8_t buf[128];
    for (;;) {
      int32_t n = fs.read(h, buf, sizeof buf);
      if (n <= 0) break;
      parser.feed(reinterpret_cast<const char*>(buf), static_cast<size_t>(n));
    }
    fs.close(h);
    parser.finish();
  } else {
    parser.finish_missing();
  }
  if (baud_override_) settings_.bus_baud = baud_override_;
  settings_errors_ = static_cast<uint16_t>(parser.refused());
  settings_notes_ = parser.error_count();
  for (uint16_t i = 0; i < parser.error_count() && i < APP_SETTINGS_ERRORS_KEPT; ++i) {
    settings_error_text_[i][0] = 0;
    parser.describe(i, settings_error_text_[i], sizeof settings_error_text_[i]);
  }
}

// Turns the settings into the chain's, the executor's and the checks' configuration.
void App::apply_settings() {
  // limits: the file rules plus the configuration's tightening
  traj_default_limits(&limits_);
  memcpy(limits_.ids, settings_.ids, sizeof limits_.ids);
  for (uint8_t ch = 0; ch < PERSEUS_JOINTS; ++ch) {
    limits_.min_count[ch] = settings_.joint_min_count;
    limits_.max_count[ch] = settings_.joint_max_count;
  }
  limits_.max_velocity_cps = settings_.max_velocity_cps;
  limits_.max_accel_cps2 = settings_.max_accel_cps2;
  settings_apply_geometry(settings_, &limits_);   // arm, clearance and body box of PERSEUS.CFG

  // The control rate must fit the bus: at start-up with Sync Read, the read
  // every actuator has; fit_period_to_read() shortens it once bring-up has
  // found every firmware able to answer a Fast Sync Read.
  period_us_ = fitted_period_us(false, true);
  period_fast_ = false;

  ChainConfig cc;
  chain_default_config(&cc);
  memcpy(cc.ids, settings_.ids, sizeof cc.ids);
  cc.baud = settings_.bus_baud;
  cc.gripper_offset = settings_.gripper_offset;
  cc.return_delay_us = settings_.return_delay_us;
  cc.bus_watchdog_20ms = static_cast<uint8_t>(settings_.bus_watchdog_ms / 20);
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    cc.min_count[ch] = limits_.min_count[ch];
    cc.max_count[ch] = limits_.max_count[ch];
  }
  board_.bus().set_baud(settings_.bus_baud);
  master_.set_timeout_margin_us(board_.bus_timeout_margin_us());
  chain_.configure(cc);

  MotionSettings ms;
  motion_default_settings(&ms);
  ms.period_us = period_us_;   // the Sync Read period, the longest: a Fast Sync Read cycle is never late
  // The goals computed in one cycle go on the bus at the start of the next
  // (control_cycle), so the goal the servo trails is one cycle older.
  ms.tracking_lag_cycles = static_cast<uint8_t>(ms.tracking_lag_cycles + 1);
  ms.approach_velocity_cps = settings_.approach_velocity_cps;
  ms.step_tolerance = settings_.step_tolerance;
  ms.step_timeout_ms = settings_.step_timeout_ms;
  ms.tracking_limit = settings_.tracking_limit;
  ms.max_missed = settings_.max_missed_replies;
  // the stall threshold follows what the chain writes (a blocked servo draws
  // what its PWM and current limits and P gain let it)
  ms.drive_pwm_limit = cc.pwm_limit;
  ms.drive_current_limit = cc.current_limit;
  ms.drive_p_gain = cc.position_p_gain;
  const char* reason = nullptr;
  if (!executor_.configure(ms, &reason)) {
    TextBuf note(setup_note_ + strlen(setup_note_), sizeof setup_note_ - strlen(setup_note_));
    note.add("motion settings refused: ").add(reason ? reason : "?").add("; defaults used; ");
    motion_default_settings(&ms);
    ms.period_us = period_us_;
    ms.tracking_lag_cycles = static_cast<uint8_t>(ms.tracking_lag_cycles + 1);
    executor_.configure(ms, &reason);
  }
  hub_.set_upload_stall_ms(LINK_UPLOAD_STALL_MS);
}

// The period for control_hz on this bus with the given read; say: note a
// lowered rate for status.
uint32_t App::fitted_period_us(bool fast, bool say) {
  uint32_t hz = settings_.control_hz;
  uint32_t fits = Chain::max_rate_hz(settings_.bus_baud, settings_.return_delay_us, fast);
  if (hz > fits) {
    if (say) {
      TextBuf note(setup_note_ + strlen(setup_note_), sizeof setup_note_ - strlen(setup_note_));
      note.add("control_hz ").add_u32(hz).add(" does not fit ").add_u32(settings_.bus_baud).add(" baud; using ")
          .add_u32(fits).add(" Hz");
      uint32_t fits_fast = Chain::max_rate_hz(settings_.bus_baud, settings_.return_delay_us, true);
      if (!fast && fits_fast > fits) {
        note.add(" with Sync Read, ").add_u32(fits_fast < hz ? fits_fast : hz).add(" Hz with Fast Sync Read");
      }
      note.add("; ");
    }
    hz = fits;
  }
  if (hz < PERSEUS_MIN_CONTROL_HZ) hz = PERSEUS_MIN_CONTROL_HZ;
  return 1000000u / hz;
}
