// The slow loop, the same on every board: one round of the loop side's
// work in order (what the control side told, telemetry into the run log and
// `~` lines, the card, a run's check, the link, the network).
// Context: loop(), the main loop, where a board call (WiFi, the card) may
// block; never the control interrupt. It reads the control side only
// through the notice, job-result and telemetry queues and the status board,
// and reaches it only through post() and request_stop().
#include "app.h"

#include "link_text.h"
#include "perseus_version.h"

void App::loop() {
  uint32_t now = board_.millis();
  service_shelf();
  drain_notices();
  drain_telemetry();
  run_log_.service(APP_LOG_WRITE_BUDGET);
  watch_run_log();
  service_run_check();
  service_upload_check();
  service_shelf();  // again: the card and the link may have taken a while
  hub_.service(now);
  if (banner_due_) {
    banner_due_ = false;
    say_banner();
  }
  board_.network_service(hub_);
}

// The segments a smooth run's next samples enter, worked out here so that
// the control interrupt only copies them (motion_shelf.h). Before the run
// starts (torque on takes a few cycles) the first ones, from t = 0.
void App::service_shelf() {
  if (shelf_tag_ == 0 || !run_active_) return;
  ShelfRequest req = executor_.shelf_request();
  if (req.tag == 0) {
    req.tag = shelf_tag_;
    req.seg = TRAJ_NO_SEGMENT;
    req.t_us = 0;
  } else if (req.tag != shelf_tag_) {
    return;
  }
  shelf_.service(run_traj_, req, period_us_.load(std::memory_order_relaxed));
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
