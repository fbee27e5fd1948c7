// Chain jobs from the link: torque, scan, baud and reboot, posted to the
// control side as a request, and their replies when the job ends (also the
// bring-up's event).
// Context: loop(); the job itself runs in the control cycle (chain_cycle.cpp, chain_job.cpp).
#include "app.h"

#include <string.h>

#include "link_text.h"

using hostlink::Command;
using hostlink::LinkHub;
using hostlink::Session;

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
