// The control interrupt: control_cycle() and what only it calls.
// Context: the control timer interrupt on the Due (the native board's control
// thread), at the control rate, while loop() may be blocked anywhere. It never
// blocks, never touches the card or the link, allocates nothing: it takes the
// stop count and the request queue, drives the chain and the executor, and
// answers through the notice, job-result and telemetry queues and the status
// board. What it owns (executor_, chain_, unsent_, last_goal_, pending_run_,
// cycles_ ...) loop() does not touch once the cycle has started.
#include "app.h"

#include <string.h>

#include "app_internal.h"
#include "link_text.h"

using hostlink::TextBuf;

using namespace app_detail;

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
      if (jr.ok && executor_.start(run_traj_, static_cast<MotionMode>(pending_run_mode_), fb, t0, &reason,
                                  pending_run_tag_)) {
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
      pending_run_tag_ = r.tag;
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
