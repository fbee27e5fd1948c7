// The portable firmware: set-up, the control cycle and the slow loop.
#include "app.h"

#include <string.h>

#include "crypto_crc32.h"
#include "link_text.h"
#include "perseus_version.h"
#include "settings_geometry.h"
#include "traj_interp.h"

using hostlink::Command;
using hostlink::LinkHub;
using hostlink::Session;
using hostlink::TextBuf;
using hostlink::Verb;

namespace {

const char* const kChannelNames[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "GRIP"};

const char* mode_name(uint8_t m) { return m == MODE_STEP ? "step" : "smooth"; }

// Why nothing may move: the recovery the hardware guide describes.
const char* const kNotOnline =
    "the chain is not online (bring-up failed, or an actuator failed since): fix it, then reboot "
    "(configures and reads back every actuator)";
// The same for a job's message and a refusal event (shorter buffers).
const char* const kNotOnlineShort = "the chain is not online: fix it, then reboot (it configures and reads back all)";

// A run log's name as `log NAME` takes it: R and five digits (LOGS/R00012.CSV).
void add_log_name(TextBuf& t, uint32_t number) {
  char digits[7] = {'R', 0, 0, 0, 0, 0, 0};
  for (int i = 5; i >= 1; --i) {
    digits[i] = static_cast<char>('0' + number % 10);
    number /= 10;
  }
  t.add(digits);
}

// Copies a NUL-terminated name into dst (cap bytes), always terminated.
void copy_name(char* dst, size_t cap, const char* src) {
  size_t i = 0;
  for (; i + 1 < cap && src[i]; ++i) dst[i] = src[i];
  dst[i] = 0;
}

bool same_name(const char* a, const char* b) {
  for (;; ++a, ++b) {
    char x = (*a >= 'a' && *a <= 'z') ? static_cast<char>(*a - 32) : *a;
    char y = (*b >= 'a' && *b <= 'z') ? static_cast<char>(*b - 32) : *b;
    if (x != y) return false;
    if (x == 0) return true;
  }
}

}  // namespace

// The firmware's long replies (show, log NAME, list, log, status), one line
// at a time through the link's paging path, which writes each line once and
// never drops one. A session has one reply at a time, so each session has one
// ReplyPager and the kinds share its storage.
class ReplyPager : public hostlink::Pager {
 public:
  ReplyPager() : app_(nullptr), kind_(App::REPLY_LIST), next_(0) {}

  // A stored trajectory, pinned to the version e: if another session
  // replaces it meanwhile, the reply ends in an error instead of mixing two.
  void start_show(App* app, TrajStore* store, const char* name, const StoreEntry& e) {
    start_file(app, App::REPLY_SHOW, name);
    file_.store = store;
    file_.seq = e.seq;
    file_.crc32 = e.crc32;
  }
  // A run log (append-only: a log still being written is shown as far as it is).
  void start_log(App* app, RunLog* log, const char* name) {
    start_file(app, App::REPLY_LOG_FILE, name);
    file_.log = log;
  }
  // list or log: lines from App::reply_line.
  void start_lines(App* app, App::ReplyKind kind) {
    app_ = app;
    kind_ = kind;
    next_ = 0;
  }
  // status: its snapshot, filled by the caller.
  App::StatusSnapshot& start_status(App* app) {
    start_lines(app, App::REPLY_STATUS);
    return status_;
  }

  Step line(Session& s, TextBuf& t) override {
    (void)s;
    if (kind_ == App::REPLY_SHOW || kind_ == App::REPLY_LOG_FILE) return file_line(t);
    for (;;) {  // entries that vanished are skipped; the count bounds this
      int more = app_->reply_line(kind_, next_, kind_ == App::REPLY_STATUS ? &status_ : nullptr, t);
      if (more < 0) return DONE;
      if (more > 0) return DATA;
      t.clear();
      ++next_;
    }
  }

  void next() override {
    if (kind_ == App::REPLY_SHOW || kind_ == App::REPLY_LOG_FILE) {
      file_.have_line = false;
      file_.line_len = 0;
      ++file_.lines;
    } else {
      ++next_;
    }
  }

 private:
  // Longest data line taken from a file; a longer file line goes on in the next.
  static const size_t kFileLine = LINK_MAX_OUT_LINE - 9;

  struct FileState {
    TrajStore* store;    // show
    RunLog* log;         // log NAME
    char name[PERSEUS_NAME_MAX + 1];
    uint32_t seq;        // show: the version the reply began with
    uint32_t crc32;      // and its content's CRC, checked at the end
    uint32_t crc_read;   // CRC of what was read so far
    uint32_t offset;     // next byte of the file to read
    uint8_t buf[128];
    uint16_t len;
    uint16_t pos;
    char line[kFileLine + 1];
    uint16_t line_len;
    bool have_line;      // line[] is complete and not yet written
    bool at_end;         // the file has no more bytes
    uint32_t lines;      // data lines written
  };

  void start_file(App* app, App::ReplyKind kind, const char* name) {
    app_ = app;
    kind_ = kind;
    memset(&file_, 0, sizeof file_);
    copy_name(file_.name, sizeof file_.name, name);
  }

  // The file's current line (read from the card as needed), or its end.
  Step file_line(TextBuf& t) {
    FileState& f = file_;
    while (!f.have_line) {
      if (f.pos >= f.len) {
        if (!f.at_end) {
          if (!refill(t)) return FAIL;
          continue;
        }
        if (f.line_len == 0) return file_end(t);
        f.have_line = true;  // the last line had no line end
        break;
      }
      char c = static_cast<char>(f.buf[f.pos]);
      if (c == '\n') {
        ++f.pos;
        f.have_line = true;
      } else if (c == '\r') {
        ++f.pos;
      } else if (f.line_len >= kFileLine) {
        f.have_line = true;  // cut: the rest of the file line is the next data line
      } else {
        f.line[f.line_len++] = c;
        ++f.pos;
      }
    }
    f.line[f.line_len] = '\0';
    t.add(f.line);
    return DATA;
  }

  // The next chunk of the file into buf; false with t the closing error.
  bool refill(TextBuf& t) {
    FileState& f = file_;
    char err[LINK_MAX_OUT_LINE - 16];
    err[0] = '\0';
    size_t got = 0;
    bool ok;
    if (kind_ == App::REPLY_SHOW) {
      if (!version_holds(t)) return false;
      ok = f.store->read_chunk(f.name, f.offset, f.buf, sizeof f.buf, &got, err, sizeof err);
    } else {
      ok = f.log->read_chunk(f.name, f.offset, f.buf, sizeof f.buf, &got, err, sizeof err);
    }
    if (!ok) {
      t.add("store: ").add(err);
      return false;
    }
    if (kind_ == App::REPLY_SHOW) f.crc_read = crypto::crc32_update(f.crc_read, f.buf, got);
    f.offset += static_cast<uint32_t>(got);
    f.len = static_cast<uint16_t>(got);
    f.pos = 0;
    if (got == 0) f.at_end = true;
    return true;
  }

  // show: the version being shown is still the stored one; else t says what happened.
  bool version_holds(TextBuf& t) {
    FileState& f = file_;
    StoreEntry e;
    if (!f.store->find(f.name, &e)) {
      t.add("changed: ").add(f.name).add(" was deleted after ").add_u32(f.lines).add(" lines of version ")
          .add_u32(f.seq);
      return false;
    }
    if (e.seq != f.seq || e.crc32 != f.crc32) {
      t.add("changed: ").add(f.name).add(" was replaced by version ").add_u32(e.seq).add(" after ")
          .add_u32(f.lines).add(" lines of version ").add_u32(f.seq).add("; show it again");
      return false;
    }
    return true;
  }

  // The closing line of a file: "NAME: N lines", or why the content is not one version, whole.
  Step file_end(TextBuf& t) {
    FileState& f = file_;
    if (kind_ == App::REPLY_SHOW && f.crc_read != f.crc32) {
      t.add("store: ").add(f.name).add(" read back with crc32 ").add_hex32(f.crc_read).add(", stored as ")
          .add_hex32(f.crc32).add(" (card fault?)");
      return FAIL;
    }
    t.add(f.name).add(": ").add_u32(f.lines).add(" lines");
    return DONE;
  }

  App* app_;
  App::ReplyKind kind_;
  uint16_t next_;  // list, log, status: the next line's index
  union {
    FileState file_;
    App::StatusSnapshot status_;
  };
};

const size_t ReplyPager::kFileLine;

namespace {
ReplyPager g_pagers[LinkHub::SESSIONS];
}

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

// The ready line and any set-up warning, to every session there is.
void App::say_banner() {
  hostlink::Text<LINK_MAX_OUT_LINE> hello;
  hello.add("perseus ready board=").add(board_.name()).add(" baud=").add_u32(settings_.bus_baud)
      .add(" rate_hz=").add_u32(1000000u / period_us_).add(" config_errors=").add_u32(settings_errors_)
      .add(" version=").add(perseus_fw_version());
  hub_.event(hello.c_str());
  if (setup_note_[0]) {
    hostlink::Text<LINK_MAX_OUT_LINE> warn;
    warn.add("setup warning: ").add(setup_note_);
    hub_.event(warn.c_str());
  }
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

// --- the control side -----------------------------------------------------

// Once bring-up knows the read (every firmware >= 45: Fast Sync Read), the
// period fits that read; a later bring-up or recovery that finds an older
// firmware (Sync Read) lengthens it again before the longer read goes out.
void App::fit_period_to_read() {
  bool fast = chain_.fast_read();   // the read start_periodic_read() sends
  if (fast == period_fast_) return;
  period_fast_ = fast;
  uint32_t p = fitted_period_us(fast, false);
  if (p == period_us_) return;
  period_us_ = p;
  board_.start_control(p);
}

void App::control_cycle() {
  if (!started_.load(std::memory_order_acquire)) return;
  uint32_t t0 = board_.micros();
  ChainFeedback fb;
  bool bus_free = chain_.cycle_collect(t0, &fb);

  // Stops first, then the requests in the order they came: a run posted
  // after a stop is not cancelled by it (it carries the newer count).
  const uint32_t stops = stop_count_.load(std::memory_order_acquire);
  bool stop_now = stops != stops_seen_;
  stops_seen_ = stops;
  if (stop_now && pending_run_) {
    pending_run_ = false;
    ControlNotice n;
    memset(&n, 0, sizeof n);
    n.kind = NOTE_REFUSED;
    n.reason = "stopped before it started";
    notify(n);
  }
  ControlRequest r;
  while (requests_.pop(&r)) {
    if (r.kind == REQ_RUN && (int32_t)(r.stops - stops) < 0) {  // posted before a stop now acted on
      ControlNotice n;
      memset(&n, 0, sizeof n);
      n.kind = NOTE_REFUSED;
      n.reason = "stopped before it started";
      notify(n);
      continue;
    }
    control_request(r);
  }

  // A hold due this cycle is computed before the send (control_cycle's
  // send-first order below): a stop, or a link fault the fresh feedback shows.
  // (the executor is handed the verdict: it would judge the same feedback again)
  MotionLinkVerdict link;
  const bool judged = executor_.cycle_running() && fb.fresh;
  if (judged) link.cause = motion_link_fault(fb, executor_.settings().max_missed, &link.channel, &link.detail);
  bool stopping = executor_.cycle_running() && (stop_now || (judged && link.cause != CAUSE_NONE));
  if (stop_now) executor_.stop(t0);

  ChainJobResult jr;
  if (chain_.take_result(&jr)) {
    job_results_.push(jr);
    if (pending_run_ && jr.kind == JOB_TORQUE_ON) {
      pending_run_ = false;
      const char* reason = "torque on failed";
      if (jr.ok && executor_.start(run_traj_, static_cast<MotionMode>(pending_run_mode_), fb, t0, &reason)) {
        reason = nullptr;
      }
      if (reason) {
        ControlNotice refused;
        memset(&refused, 0, sizeof refused);
        refused.kind = NOTE_REFUSED;
        refused.reason = reason;
        notify(refused);
      }
    }
  }

  // Send first, compute after: the goals computed last cycle and the
  // periodic read go out at once, and the executor works on the fresh
  // feedback while the bus carries the exchange (the next cycle sends its
  // goals). A stop is not delayed: its hold is computed before the send.
  fit_period_to_read();
  MotionOutput out;
  TelemetrySample sample;
  uint8_t before = executor_.cycle_phase();
  bool computed = false;
  if (stopping) {
    executor_.cycle(t0, fb, &out, &sample, judged ? &link : nullptr);
    if (out.write_goals) unsent_ = out;
    computed = true;
  }
  bool sent = false;
  if (bus_free) {
    sent = chain_.cycle_send(t0, unsent_);
    if (sent) {
      executor_.goals_written();
      memcpy(last_goal_, unsent_.goal, sizeof last_goal_);
      goal_written_ = true;
      unsent_.write_goals = false;
    }
  }
  if (!computed) {
    executor_.cycle(t0, fb, &out, &sample, judged ? &link : nullptr);
    // A busy cycle keeps its goal; a newer one replaces it, so the next free
    // slot writes the newest goal (a hold is computed once and kept until sent).
    if (out.write_goals) unsent_ = out;
  }
  // The log and the stream say what the servos were sent this cycle, not
  // what was computed for the next.
  memcpy(sample.goal, last_goal_, sizeof sample.goal);
  sample.sent = sent ? 1 : 0;
  // a full queue counts the sample (dropped()): the run log then says it lost this cycle
  if (executor_.cycle_running() || executor_.cycle_phase() != before) telemetry_.push(sample);

  MotionEvent e;
  while (executor_.poll_event(&e)) {
    ControlNotice n;
    memset(&n, 0, sizeof n);
    n.kind = NOTE_MOTION;
    n.event = e;
    notify(n);
  }
  ++cycles_;
  uint32_t took = board_.micros() - t0;
  if (took > max_cycle_us_) max_cycle_us_ = took;
  control_publish(t0);
}

void App::control_request(const ControlRequest& r) {
  ControlNotice n;
  memset(&n, 0, sizeof n);
  if (r.kind == REQ_RUN) {
    const char* reason = nullptr;
    if (executor_.cycle_running()) {
      reason = "a run is in progress";
    } else if (chain_.job_running()) {
      reason = "the chain is busy with a job";
    } else if (!chain_.online()) {
      reason = kNotOnlineShort;
    } else if (chain_.start_job(JOB_TORQUE_ON, 0, 0)) {
      // Every run begins with the torque-on sequence, even with torque already
      // on: it clears a tripped Bus Watchdog (goal writes would be refused),
      // holds the present pose and arms the watchdog again. The run starts
      // when it is done.
      pending_run_ = true;
      pending_run_mode_ = r.mode;
      unsent_.write_goals = false;  // the job owns the bus and holds the present pose
      return;
    } else {
      reason = "could not switch torque on";
    }
    n.kind = NOTE_REFUSED;
    n.reason = reason ? reason : "refused";
    notify(n);
    return;
  }
  if (r.kind == REQ_JOB) {
    const char* why = nullptr;
    if (executor_.cycle_running() || pending_run_) {
      why = "the arm is moving; stop it first";
    } else if (r.job == JOB_TORQUE_ON && !chain_.online()) {
      why = kNotOnlineShort;  // torque on an actuator nobody configured could move it anywhere
    } else if (!chain_.start_job(static_cast<ChainJobKind>(r.job), r.arg, r.id)) {
      why = "another chain job is running";
    } else {
      unsent_.write_goals = false;  // a goal left from before the job must not follow it
    }
    if (why) {
      ChainJobResult jr;
      memset(&jr, 0, sizeof jr);
      jr.kind = r.job;
      jr.ok = false;
      TextBuf(jr.message, sizeof jr.message).add(why);
      job_results_.push(jr);
    }
  }
}

// A waypoint notice never takes the last APP_NOTICE_RESERVE slots: while loop()
// is held up a long run's waypoints would fill the queue, and a lost end of
// run left the run "in progress" for good (every later `run` busy).
void App::notify(const ControlNotice& n) {
  if (n.kind == NOTE_MOTION && n.event.type == EV_WAYPOINT &&
      notices_.size() + APP_NOTICE_RESERVE >= notices_.capacity()) {
    waypoints_untold_.store(waypoints_untold_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    return;
  }
  notices_.push(n);
}

void App::control_publish(uint32_t now_us) {
  (void)now_us;
  ControlStatus& st = *status_.begin_write();
  st.phase = executor_.cycle_phase();
  st.online = chain_.online();
  st.torque = chain_.torque_on();
  st.job_running = chain_.job_running() || pending_run_;
  st.baud = chain_.baud();
  st.cycles = cycles_;
  st.exchanges = chain_.exchanges();
  st.busy_cycles = chain_.busy_cycles();
  st.max_cycle_us = max_cycle_us_;
  st.fast_read = chain_.fast_read();
  st.slow_channel = chain_.slow_channel();
  st.slow_firmware = chain_.firmware(st.slow_channel);
  chain_.last_feedback(&st.feedback);
  memcpy(st.goal, last_goal_, sizeof st.goal);
  st.goal_written = goal_written_;
  st.summary = executor_.summary();
  status_.end_write();
}

// --- the loop side --------------------------------------------------------

bool App::post(const ControlRequest& r) {
  ControlRequest stamped = r;
  stamped.stops = stop_count_.load(std::memory_order_acquire);
  return requests_.push(stamped);
}

void App::loop() {
  uint32_t now = board_.millis();
  drain_notices();
  drain_telemetry();
  run_log_.service(APP_LOG_WRITE_BUDGET);
  watch_run_log();
  service_run_check();
  hub_.service(now);
  if (banner_due_) {
    banner_due_ = false;
    say_banner();
  }
  board_.network_service(hub_);
}

void App::drain_notices() {
  ChainJobResult jr;
  while (job_results_.pop(&jr)) on_job_result(jr);  // first: a run's torque-on comes before its start
  uint32_t untold = waypoints_untold_.load(std::memory_order_relaxed);
  if (untold != waypoints_untold_told_) {
    hostlink::Text<LINK_MAX_OUT_LINE> t;
    t.add("run waypoint events not told=").add_u32(untold - waypoints_untold_told_)
        .add(" (loop() was held up; the run log has every cycle)");
    hub_.event(t.c_str());
    waypoints_untold_told_ = untold;
  }
  ControlNotice n;
  while (notices_.pop(&n)) {
    switch (n.kind) {
      case NOTE_MOTION: on_motion_event(n.event); break;
      case NOTE_REFUSED: {
        hostlink::Text<LINK_MAX_OUT_LINE> t;
        t.add("run refused name=").add(run_name_).add(" reason=\"").add(n.reason).add("\"");
        hub_.event(t.c_str());
        run_ended();
        break;
      }
      default: break;
    }
  }
}

void App::drain_telemetry(bool hold_back) {
  TelemetrySample s;
  bool watch = hub_.watchers() > 0;
  // While the log's ring is full but the card takes it, samples wait in the
  // queue (binary, half the bytes of their text) rather than being dropped.
  // At the run's end every sample goes now (what the ring cannot take is counted).
  while (!(hold_back && run_log_.backed_up()) && telemetry_.pop(&s)) {
    if (run_log_.running()) run_log_.append(s);
    if (watch) {
      hostlink::Text<LINK_MAX_OUT_LINE> t;
      t.add_u32(s.cycle).add_char(',').add_u32(s.t_ms).add_char(',').add(motion_phase_name(s.phase));
      for (uint8_t i = 0; i < PERSEUS_CHANNELS; ++i) t.add_char(',').add_u32(s.goal[i]);
      for (uint8_t i = 0; i < PERSEUS_CHANNELS; ++i) t.add_char(',').add_i32(s.present[i]);
      t.add_char(',').add_u32(s.health);
      hub_.telemetry(t.c_str());
    }
  }
  uint32_t lost = telemetry_.dropped();
  if (lost != telemetry_lost_seen_) {
    run_log_.count_dropped(lost - telemetry_lost_seen_);  // cycles the queue had no room for
    telemetry_lost_seen_ = lost;
  }
}

void App::on_motion_event(const MotionEvent& e) {
  hostlink::Text<LINK_MAX_OUT_LINE> t;
  ControlStatus st;
  status_.read(&st);
  const RunSummary& sum = st.summary;
  switch (e.type) {
    case EV_STARTED:
      t.add("run started name=").add(run_name_).add(" mode=").add(mode_name(static_cast<uint8_t>(e.detail)))
          .add(" waypoints=").add_u32(run_traj_.count).add(" planned_ms=").add_u32(traj_duration_ms(run_traj_));
      break;
    case EV_APPROACHED:
      t.add("run approached name=").add(run_name_).add(" approach_ms=").add_i32(e.detail);
      break;
    case EV_WAYPOINT:
      if (run_traj_.count > 50) return;  // long trajectories: telemetry tells the progress
      t.add("run waypoint name=").add(run_name_).add(" index=").add_u32(e.waypoint).add(" t_ms=").add_u32(e.t_ms);
      break;
    case EV_FINISHED:
    case EV_STOPPED:
    case EV_FAILED: {
      // the figures first, then the end line (which clients wait for)
      hostlink::Text<LINK_MAX_OUT_LINE> r;
      r.add("run report name=").add(run_name_).add(" planned_ms=").add_u32(sum.planned_ms).add(" approach_ms=")
          .add_u32(sum.approach_ms).add(" max_error=").add_u32(sum.max_tracking_error).add(" max_error_channel=")
          .add(sum.max_tracking_channel < PERSEUS_CHANNELS ? kChannelNames[sum.max_tracking_channel] : "-")
          .add(" late_cycles=").add_u32(sum.late_cycles).add(" max_gap_us=").add_u32(sum.max_gap_us);
      if (e.type == EV_FAILED) r.add(" detail=").add_i32(e.detail);
      hub_.event(r.c_str());
      t.add("run ")
          .add(e.type == EV_FINISHED ? "finished" : e.type == EV_STOPPED ? "stopped" : "failed")
          .add(" name=").add(run_name_);
      if (e.type == EV_FAILED) {
        uint8_t ch = e.channel;
        t.add(" channel=").add(ch < PERSEUS_CHANNELS ? kChannelNames[ch] : "chain");
        if (ch < PERSEUS_CHANNELS) t.add(" id=").add_u32(settings_.ids[ch]);
        t.add(" cause=\"").add(Executor::cause_name(e.cause)).add("\" at_ms=").add_u32(e.t_ms);
      } else {
        t.add(" planned_ms=").add_u32(sum.planned_ms).add(" max_error=").add_u32(sum.max_tracking_error);
      }
      t.add(" actual_ms=").add_u32(sum.actual_ms).add(" waypoints=").add_u32(sum.waypoints_passed).add_char('/')
          .add_u32(sum.waypoints).add(" log=");
      if (run_log_number_ != 0) {
        add_log_name(t, run_log_number_);
      } else {
        t.add("none");  // the run reply said why
      }
      hub_.event(t.c_str());
      run_ended();
      return;
    }
    default:
      return;
  }
  hub_.event(t.c_str());
}

void App::run_ended() {
  if (!run_active_) return;
  drain_telemetry(false);
  run_log_.close_run();
  run_active_ = false;
}

// Tells the operator when the run's log fails on the card: at its first
// failed write, and once the log is closed if anything did not reach it.
void App::watch_run_log() {
  if (!log_watch_) return;
  uint32_t errors = run_log_.write_errors();
  bool done = run_log_.idle();
  if (!done && (errors == 0 || log_error_told_)) return;
  hostlink::Text<LINK_MAX_OUT_LINE> t;
  t.add("log ");
  add_log_name(t, run_log_number_);
  if (!done) {
    t.add(" write failed: ").add(run_log_.last_error()).add(" (the run goes on)");
    log_error_told_ = true;
    hub_.event(t.c_str());
    return;
  }
  log_watch_ = false;
  if (errors == 0 && run_log_.dropped() == 0) return;
  if (run_log_.dropped() == 0 && run_log_.lost() == 0) {
    t.add(" complete");
  } else {
    t.add(" incomplete: ").add_u32(run_log_.dropped()).add(" samples dropped, ").add_u32(run_log_.lost())
        .add(" bytes lost");
  }
  if (errors > 0) {
    t.add(" after ").add_u32(errors).add(errors == 1 ? " failed write; last: " : " failed writes; last: ")
        .add(run_log_.last_error());
  }
  hub_.event(t.c_str());
}

void App::on_job_result(const ChainJobResult& r) {
  hostlink::Text<LINK_MAX_OUT_LINE> t;
  t.add(r.message);
  if (!r.ok && r.offline) t.add("; chain offline: fix it, then reboot");
  if (r.kind == JOB_BAUD && r.ok) {
    settings_.bus_baud = baud_target_;
    t.add(" (now ").add_u32(baud_target_).add(" baud; set bus_baud in PERSEUS.CFG to keep it after a reset)");
  }
  Session* waiting = nullptr;
  if (job_session_ != LinkHub::NO_SESSION) {
    Session& s = hub_.session(job_session_);
    if (s.active() && s.reply_open()) waiting = &s;
  }
  if (waiting && r.kind == JOB_SCAN) {
    const ChainScanHit* hits = nullptr;
    uint8_t n = chain_.scan_hits(&hits);
    for (uint8_t i = 0; i < n; ++i) {
      hostlink::Text<80> line;
      line.add("id=").add_u32(hits[i].id).add(" baud=").add_u32(hits[i].baud).add(" model=").add_u32(hits[i].model)
          .add(" firmware=").add_u32(hits[i].firmware);
      waiting->data(line.c_str());
    }
    hostlink::Text<48> sum;
    sum.add("scan found ").add_u32(n).add(n == 1 ? " actuator" : " actuators");
    waiting->ok(sum.c_str());
  } else if (waiting) {
    if (r.ok) {
      waiting->ok(t.c_str());
    } else {
      waiting->error("chain", t.c_str());
    }
  }
  if (!waiting || r.kind == JOB_BRINGUP) {
    hostlink::Text<LINK_MAX_OUT_LINE> ev;
    ev.add(r.ok ? "chain ok " : "chain failed ").add(t.c_str());
    hub_.event(ev.c_str());
  }
  job_session_ = LinkHub::NO_SESSION;
  job_kind_ = JOB_NONE;
}

// --- commands ---------------------------------------------------------------

// The app's commands of the table (link_command_table.h, owner APP); the
// hub has checked the words and who may run them.
void App::on_command(Session& s, const Command& c) {
  typedef void (App::*Handler)(Session&, const Command&);
#define APP_HANDLER_APP(handler) &App::handler
#define APP_HANDLER_HUB(handler) nullptr
#define APP_HANDLER(verb, word, args, access, run, owner, handler, help, help2) APP_HANDLER_##owner(handler),
  static const Handler handlers[] = {LINK_COMMANDS(APP_HANDLER)};
#undef APP_HANDLER
#undef APP_HANDLER_HUB
#undef APP_HANDLER_APP
  const hostlink::CommandSpec* spec = hostlink::command_spec(c.verb);
  Handler h = spec != nullptr ? handlers[static_cast<size_t>(c.verb) - 1] : nullptr;
  if (h == nullptr) {
    s.error("command", "not handled by the firmware");
    return;
  }
  if (run_active_ && !spec->during_run) {
    hostlink::Text<80> t;
    t.add("a run is in progress (").add(run_name_).add("); stop it first");
    s.error("busy", t.c_str());
    return;
  }
  (this->*h)(s, c);
}

void App::on_stop(Session& s, TextBuf& note) {
  (void)s;
  request_stop();
  if (run_check_) {
    // a run still being checked never starts after a stop
    store_.load_abort();
    run_check_ = false;
    Session& w = hub_.session(run_check_session_);
    if (w.active() && w.reply_open()) {
      hostlink::Text<80> t;
      t.add("stop came while ").add(run_check_name_).add(" was being checked; not started");
      w.error("stopped", t.c_str());
    }
  }
  // short: the hub may add " (words after stop ignored)" (27 characters) and
  // the session keeps 47 of the whole note
  note.add(run_active_ ? "the arm holds here" : "idle; the arm holds");
}

// The session that started the run lost control without giving it up: on
// the air table nobody could then stop the arm from that laptop, so the safe
// default holds it (on_controller_lost = hold | continue).
void App::on_control_lost(Session& s, const char* why) {
  if (!run_active_ || run_owner_ != s.id()) return;
  hostlink::Text<LINK_MAX_OUT_LINE> t;
  if (settings_.hold_on_controller_lost) {
    request_stop();
    t.add("run holding: ").add(s.label()).add(", which started it, lost control (").add(why);
    t.add("); on_controller_lost=hold");
  } else {
    t.add("run continues: ").add(s.label()).add(", which started it, lost control (").add(why);
    t.add("); on_controller_lost=continue");
  }
  hub_.event(t.c_str());
}

void App::on_session_end(Session& s) {
  if (job_session_ == s.id()) job_session_ = LinkHub::NO_SESSION;
  if (run_check_ && run_check_session_ == s.id()) {
    store_.load_abort();  // nobody waits for it: the run does not start
    run_check_ = false;
  }
}

void App::cmd_status(Session& s, const Command& c) {
  (void)c;
  // one snapshot for the whole reply, however long it takes to send, and
  // one per session: another session's status never changes this one's
  StatusSnapshot& snap = g_pagers[s.id()].start_status(this);
  if (!status_.read(&snap.st)) {
    s.error("busy", "status is being updated; try again");
    return;
  }
  copy_name(snap.run_name, sizeof snap.run_name, run_name_);
  snap.store_count = store_.count();
  snap.log_count = run_log_.count();
  const char* net = board_.network_state();
  copy_name(snap.network, sizeof snap.network, net ? net : "");
  const char* diag = board_.diagnostics();
  copy_name(snap.diagnostics, sizeof snap.diagnostics, diag ? diag : "");
  s.pager(g_pagers[s.id()]);
}

void App::cmd_list(Session& s, const Command& c) {
  (void)c;
  g_pagers[s.id()].start_lines(this, REPLY_LIST);
  s.pager(g_pagers[s.id()]);
}

// Line i of a long reply into t: 1 = a data line, 0 = nothing for this
// index (skip it), -1 = t is the closing ok text.
int App::reply_line(uint8_t kind, uint16_t i, const StatusSnapshot* snap, hostlink::TextBuf& t) {
  if (kind == REPLY_LIST) {
    uint16_t n = store_.count();
    if (i >= n) {
      t.add_u32(n).add(n == 1 ? " trajectory" : " trajectories");
      return -1;
    }
    StoreEntry e;
    if (!store_.entry(i, &e)) return 0;
    t.add(e.name).add(" size=").add_u32(e.size).add(" version=").add_u32(e.seq).add(" crc32=").add_hex32(e.crc32);
    return 1;
  }
  if (kind == REPLY_LOGS) {
    uint16_t n = run_log_.count();
    if (i >= n) {
      t.add_u32(n).add(n == 1 ? " log" : " logs");
      return -1;
    }
    LogEntry e;
    if (!run_log_.entry(i, &e)) return 0;
    t.add(e.name).add(" size=").add_u32(e.size);
    return 1;
  }
  if (kind == REPLY_STATUS && snap != nullptr) return status_line(*snap, i, t);
  t.add("reply");
  return -1;
}

// Line i of `status`, from the snapshot taken when it was asked for.
int App::status_line(const StatusSnapshot& snap, uint16_t i, hostlink::TextBuf& t) {
  const ControlStatus& st = snap.st;
  if (i == 0) {
    t.add("board=").add(board_.name()).add(" chain=").add(st.online ? "online" : "offline").add(" baud=")
        .add_u32(st.baud).add(" torque=").add(st.torque ? "on" : "off").add(" job=").add(st.job_running ? "yes" : "no")
        .add(" version=").add(perseus_fw_version());
    // which read the exchange uses, and what keeps it from the faster one
    t.add(" bus_read=").add(st.fast_read ? "fast_sync" : "sync");
    if (!st.fast_read && st.slow_channel < PERSEUS_CHANNELS) {
      t.add(" (").add(kChannelNames[st.slow_channel]).add(" firmware ");
      if (st.slow_firmware) {
        t.add_u32(st.slow_firmware).add(" < ").add_u32(dxl::xh430::FAST_SYNC_READ_MIN_FIRMWARE);
      } else {
        t.add("unknown");
      }
      t.add_char(')');
    }
    return 1;
  }
  if (i == 1) {
    t.add("phase=").add(motion_phase_name(st.phase)).add(" rate_hz=").add_u32(1000000u / period_us_).add(" cycles=")
        .add_u32(st.cycles).add(" exchanges=").add_u32(st.exchanges).add(" busy_cycles=").add_u32(st.busy_cycles)
        .add(" max_cycle_us=").add_u32(st.max_cycle_us);
    return 1;
  }
  if (i < 2 + PERSEUS_CHANNELS) {
    uint8_t ch = static_cast<uint8_t>(i - 2);
    t.add(kChannelNames[ch]).add(" id=").add_u32(settings_.ids[ch]).add(" present=").add_i32(st.feedback.present[ch])
        .add(" goal=");
    if (st.goal_written) {
      t.add_u32(st.goal[ch]);
    } else {
      t.add("none");
    }
    t.add(" reply=").add(st.feedback.read_ok[ch] ? "ok" : "bad").add(" misses=").add_u32(st.feedback.misses[ch])
        .add(" error=").add_u32(st.feedback.error[ch]);
    return 1;
  }
  i = static_cast<uint16_t>(i - 2 - PERSEUS_CHANNELS);
  if (i == 0) {
    const RunSummary& sum = st.summary;
    if (sum.result == RESULT_NONE) return 0;
    t.add("last_run=").add(snap.run_name).add(" result=")
        .add(sum.result == RESULT_RUNNING    ? "running"
             : sum.result == RESULT_FINISHED ? "finished"
             : sum.result == RESULT_STOPPED  ? "stopped"
                                             : "failed")
        .add(" planned_ms=").add_u32(sum.planned_ms).add(" actual_ms=").add_u32(sum.actual_ms).add(" waypoints=")
        .add_u32(sum.waypoints_passed).add_char('/').add_u32(sum.waypoints).add(" max_error=")
        .add_u32(sum.max_tracking_error);
    if (sum.result == RESULT_FAILED) t.add(" cause=\"").add(Executor::cause_name(sum.fail_cause)).add("\"");
    return 1;
  }
  if (i == 1) {
    t.add("store=").add_u32(snap.store_count).add(" logs=").add_u32(snap.log_count).add(" config_errors=")
        .add_u32(settings_errors_).add(" network=").add(snap.network).add(" tcp_control=")
        .add(hub_.key_valid() ? "enabled" : "disabled (no link_key)");
    return 1;
  }
  i = static_cast<uint16_t>(i - 2);
  uint16_t kept = settings_notes_ < APP_SETTINGS_ERRORS_KEPT ? settings_notes_ : APP_SETTINGS_ERRORS_KEPT;
  if (i < kept) {
    t.add("config: ").add(settings_error_text_[i]);
    return 1;
  }
  i = static_cast<uint16_t>(i - kept);
  if (i == 0) {
    if (!setup_note_[0]) return 0;
    t.add("setup: ").add(setup_note_);
    return 1;
  }
  if (i == 1) {
    if (!snap.diagnostics[0]) return 0;
    t.add("board: ").add(snap.diagnostics);
    return 1;
  }
  t.add("status");
  return -1;
}

void App::cmd_show(Session& s, const Command& c) {
  StoreEntry e;  // the version this reply shows
  if (!store_.find(c.name, &e)) {
    hostlink::Text<64> t;
    t.add("no trajectory named ").add(c.name);
    s.error("name", t.c_str());
    return;
  }
  g_pagers[s.id()].start_show(this, &store_, c.name, e);
  s.pager(g_pagers[s.id()]);
}

void App::cmd_run(Session& s, const Command& c) {
  if (run_check_) {
    hostlink::Text<80> t;
    t.add(run_check_name_).add(" is being checked for a run; wait for its reply");
    s.error("busy", t.c_str());
    return;
  }
  if (!run_preconditions(s)) return;
  if (store_.committing()) {
    // the sink and the card's reader are the upload's until its check ends
    s.error("busy", "an upload is being checked; try again when it is stored");
    return;
  }
  char err[160];
  uint8_t mode = c.mode == hostlink::RunMode::STEP ? MODE_STEP : MODE_SMOOTH;
  traj_sink_.setup(&run_traj_, &limits_, settings_.legacy_interval_ms, mode == MODE_SMOOTH);
  if (!store_.load_begin(c.name, traj_sink_, err, sizeof err)) {
    if (!store_.exists(c.name)) {
      s.error("name", err);  // as show and delete say it
      return;
    }
    run_refused(s, mode, err);
    return;
  }
  // The load and check go on in slices from loop(); the reply comes at the end.
  run_check_ = true;
  run_check_session_ = s.id();
  run_check_mode_ = mode;
  copy_name(run_check_name_, sizeof run_check_name_, c.name);
  for (char* p = run_check_name_; *p; ++p)
    if (*p >= 'a' && *p <= 'z') *p = static_cast<char>(*p - 32);
}

bool App::run_preconditions(Session& s) {
  ControlStatus st;
  status_.read(&st);
  if (!st.online) {
    s.error("chain", kNotOnline);
    return false;
  }
  if (st.job_running) {
    s.error("busy", "the chain is busy with a job");
    return false;
  }
  return true;
}

void App::run_refused(Session& s, uint8_t mode, const char* err) {
  if (traj_sink_.parsed() && run_traj_.legacy && mode == MODE_SMOOTH) {
    hostlink::Text<LINK_MAX_OUT_LINE> t;
    t.add(err).add(" (a legacy file at ").add_u32(settings_.legacy_interval_ms).add(" ms spacing; run it step)");
    s.error("unsafe", t.c_str());
    return;
  }
  s.error(traj_sink_.parsed() ? "unsafe" : "trajectory", err);
}

// One slice of a `run`'s load and check; at its end, the run starts (or is refused).
void App::service_run_check() {
  if (!run_check_) return;
  char err[160];
  err[0] = '\0';
  TrajStore::Step r = store_.load_step(err, sizeof err);
  Session& s = hub_.session(run_check_session_);
  if (r == TrajStore::STEP_MORE) {
    s.reply_progress();  // a long check is no silent handler: no reply time-out
    return;
  }
  run_check_ = false;
  if (!s.active() || !s.reply_open()) return;  // nobody waits (on_session_end drops the load first)
  if (r == TrajStore::STEP_FAILED) {
    run_refused(s, run_check_mode_, err);
    return;
  }
  if (!run_preconditions(s)) return;  // the chain may have changed while the file was checked
  if (const char* why = Executor::trajectory_problem(run_traj_)) {
    run_refused(s, run_check_mode_, why);  // here, not in the control cycle that starts the run
    return;
  }
  start_run(s, run_check_mode_, run_check_name_);
}

void App::start_run(Session& s, uint8_t mode, const char* name) {
  copy_name(run_name_, sizeof run_name_, name);
  char log_err[64] = {0};
  bool logging = run_log_.open_run(run_name_, mode_name(mode), log_err, sizeof log_err);
  run_log_number_ = logging ? run_log_.current_number() : 0;
  log_watch_ = logging;
  log_error_told_ = false;
  ControlRequest r;
  memset(&r, 0, sizeof r);
  r.kind = REQ_RUN;
  r.mode = mode;
  if (!post(r)) {
    if (logging) run_log_.close_run();
    s.error("busy", "the control queue is full; try again");
    return;
  }
  run_active_ = true;
  run_owner_ = s.id();
  hostlink::Text<LINK_MAX_OUT_LINE> t;
  t.add("run ").add(run_name_).add(" mode=").add(mode_name(mode)).add(" waypoints=").add_u32(run_traj_.count)
      .add(" planned_ms=").add_u32(traj_duration_ms(run_traj_));
  if (logging) {
    t.add(" log=");
    add_log_name(t, run_log_number_);
  } else {
    t.add(" log=none (").add(log_err).add(")");
  }
  s.ok(t.c_str());
}

void App::cmd_delete(Session& s, const Command& c) {
  if (run_active_ && same_name(c.name, run_name_)) {
    s.error("busy", "that trajectory is running; stop it first");
    return;
  }
  char err[160];
  // the kind says whose fault: a bad or unknown name, an upload, or the card
  const char* kind = !store_.ready() ? "store"
                     : store_.uploading() && same_name(c.name, upload_name_) ? "busy"
                     : store_.loading() && same_name(c.name, store_.loading_name()) ? "busy"
                     : !store_.exists(c.name) ? "name"
                                               : "store";
  if (!store_.remove(c.name, err, sizeof err)) {
    s.error(kind, err);
    return;
  }
  hostlink::Text<48> t;
  t.add("deleted ").add(c.name);
  s.ok(t.c_str());
}

void App::cmd_log(Session& s, const Command& c) {
  ReplyPager& p = g_pagers[s.id()];
  if (c.has_name) {
    p.start_log(this, &run_log_, c.name);
  } else {
    p.start_lines(this, REPLY_LOGS);
  }
  s.pager(p);
}

void App::cmd_torque(Session& s, const Command& c) { cmd_job(s, c.on ? JOB_TORQUE_ON : JOB_TORQUE_OFF, 0); }

void App::cmd_scan(Session& s, const Command& c) {
  (void)c;
  cmd_job(s, JOB_SCAN, 0);
}

void App::cmd_reboot(Session& s, const Command& c) {
  (void)c;
  cmd_job(s, JOB_REBOOT, 0);
}

// A chain job for the control side; its reply comes when it ends (on_job_result).
void App::cmd_job(Session& s, uint8_t job, uint32_t arg) {
  if (job_kind_ != JOB_NONE) {
    s.error("busy", "the chain is busy with another job");
    return;
  }
  ControlRequest r;
  memset(&r, 0, sizeof r);
  r.kind = REQ_JOB;
  r.job = job;
  r.arg = arg;
  if (!post(r)) {
    s.error("busy", "the control queue is full; try again");
    return;
  }
  job_kind_ = job;
  job_session_ = s.id();
  // the reply comes when the chain job ends (on_job_result)
}

void App::cmd_baud(Session& s, const Command& c) {
  uint32_t fits = Chain::max_rate_hz(c.number, settings_.return_delay_us);
  uint32_t rate = 1000000u / period_us_;
  if (fits < rate) {
    hostlink::Text<LINK_MAX_OUT_LINE> t;
    t.add_u32(c.number).add(" baud carries at most ").add_u32(fits).add(" Hz; the control rate is ").add_u32(rate)
        .add(" Hz");
    s.error("baud", t.c_str());
    return;
  }
  baud_target_ = c.number;
  cmd_job(s, JOB_BAUD, c.number);
}

// --- uploads: the store behind the device's own checks ----------------------

static_assert(LINK_MAX_UPLOAD_BYTES == PERSEUS_STORE_MAX_BYTES, "put takes exactly what the store keeps");

// Issue 21 §4: a shortened name once silently replaced another maneuver.
bool App::upload_may_store(const char* name, uint32_t size, uint32_t crc, bool replace, char* err, size_t cap) {
  StoreEntry e;
  if (replace || !store_.find(name, &e) || (e.size == size && e.crc32 == crc)) return true;
  TextBuf t(err, cap);
  t.add(e.name).add(" already holds a different trajectory (").add_u32(e.size).add(" bytes, crc ");
  t.add_hex32(e.crc32).add(", version ").add_u32(e.seq).add("); put ").add(e.name).add(" SIZE CRC32 replace replaces it");
  return false;
}

bool App::upload_begin(const char* name, uint32_t size, uint32_t crc, char* err, size_t cap) {
  copy_name(upload_name_, sizeof upload_name_, name);
  return store_.upload_begin(name, size, crc, err, cap);
}

bool App::upload_write(const uint8_t* d, size_t n, char* err, size_t cap) {
  return store_.upload_write(d, n, err, cap);
}

hostlink::UploadSink::Commit App::upload_commit(char* msg, size_t cap) {
  if (!store_.committing()) {
    // The sink and the card's reader may be a run's for a few more slices.
    if (run_check_) return COMMIT_AGAIN;
    // Streamed: no second Trajectory. A legacy file needs one to be
    // rearranged in: the run buffer, while no run holds it.
    traj_sink_.setup_stream(run_active_ ? nullptr : &run_traj_, &limits_, settings_.legacy_interval_ms);
  }
  char note[160];
  note[0] = '\0';
  TrajStore::Step r = store_.upload_commit_step(traj_sink_, note, sizeof note);
  if (r == TrajStore::STEP_MORE) return COMMIT_AGAIN;
  if (r != TrajStore::STEP_DONE) {
    TextBuf(msg, cap).add(note);
    return COMMIT_REFUSED;
  }
  StoreEntry e;
  memset(&e, 0, sizeof e);
  store_.find(upload_name_, &e);
  TextBuf t(msg, cap);
  t.add("version=").add_u32(e.seq).add(" waypoints=").add_u32(traj_sink_.waypoint_count()).add(" planned_ms=")
      .add_u32(traj_sink_.planned_ms()).add(traj_sink_.legacy() ? " format=legacy" : " format=ptrj");
  return COMMIT_STORED;
}

void App::upload_abort() { store_.upload_abort(); }
