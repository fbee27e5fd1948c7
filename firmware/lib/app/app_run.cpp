// Runs, from the loop's side: `run` (its file loaded and checked in slices,
// then started), and the bookkeeping while one goes: the control side's
// notices and telemetry turned into events, run-log lines and `~` lines,
// and the end of a run.
// Context: loop(). It reads the control side only through the queues and
// the status board; run_traj_ is the control side's while a run is on.
#include "app.h"

#include <string.h>

#include "app_internal.h"
#include "link_text.h"
#include "traj_interp.h"
#include "traj_torque.h"

using hostlink::Command;
using hostlink::Session;

using namespace app_detail;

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
  // the check alongside an upload gives the sink and the reader up; it starts
  // over from the card once the run's check is done
  store_.upload_check_drop();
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
  if (!torque_allows(s, run_check_mode_, run_check_name_)) return;
  start_run(s, run_check_mode_, run_check_name_);
}

// A smooth run replays the file's timing: only the host can tell whether the
// servos have the torque for it (docs/trajectory-format.md), so it needs the
// host's verdict ok for these rows unless torque_check = warn. A step run is
// the servo's own profile and is not held to it.
bool App::torque_allows(Session& s, uint8_t mode, const char* name) {
  const TorqueVerdict& v = run_traj_.torque;
  if (mode != MODE_SMOOTH || v.kind == TORQUE_OK || settings_.torque_check_warn) return true;
  char why[LINK_MAX_OUT_LINE - 16];
  if (!torque_refusal(v, name, why, sizeof why)) return true;
  s.error("unsafe", why);
  return false;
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
  shelf_tag_ = shelf_next_tag(shelf_tag_);  // a new one each run
  r.tag = shelf_tag_;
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
  char torque[48];
  t.add(" torque=").add(torque_verdict_text(run_traj_.torque, torque, sizeof torque));
  if (logging) {
    t.add(" log=");
    add_log_name(t, run_log_number_);
  } else {
    t.add(" log=none (").add(log_err).add(")");
  }
  s.ok(t.c_str());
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
