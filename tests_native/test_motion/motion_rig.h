// Test rig for the executor: a simulated arm (each actuator a rate- and
// acceleration-limited first-order follower of its goal), a simulated chain
// (one exchange a cycle: goals written, positions read back 1 ms later) with
// fault injection, and a fake clock. No real time passes.
#ifndef MOTION_RIG_H
#define MOTION_RIG_H

#include <math.h>
#include <stdint.h>
#include <string.h>
#include <vector>

#include "motion_executor.h"
#include "traj_interp.h"
#include "traj_types.h"

// One servo: follows its goal with time constant tau, at most vmax, amax.
struct PlantAxis {
  double pos = 2048;
  double vel = 0;
  double target = 2048;
  bool blocked = false;
};

struct Plant {
  PlantAxis ax[PERSEUS_CHANNELS];
  double tau_s = 0.03;        // position loop time constant
  double vmax_cps = 3413;     // no-load 50 rev/min
  double amax_cps2 = 80000;
  bool report_current = true; // false: Present Current reads 0 (only the position checks see a block)
  double pwm_limit = 885;     // the servo's PWM Limit (885 = 100 %)
  double p_gain = 900;        // its Position P Gain

  // Present Current (2.69 mA units) of a position-mode XH430 at 12 V: the
  // factory P gain (900/128) drives PWM = 7.03 x error of its 885 full scale;
  // at full PWM and standstill the stall current, 1.3 A = 483 units; the
  // back-EMF takes it back in proportion to the speed.
  int16_t current(int i) const {
    if (!report_current) return 0;
    const PlantAxis& a = ax[i];
    double pwm = p_gain / 128.0 * (a.target - a.pos) / 885.0;
    const double cap = pwm_limit / 885.0;
    if (pwm > cap) pwm = cap;
    if (pwm < -cap) pwm = -cap;
    double c = 483.0 * (pwm - a.vel / vmax_cps);
    if (c > 483) c = 483;
    if (c < -483) c = -483;
    return (int16_t)lround(c);
  }

  void place(const double p[PERSEUS_CHANNELS]) {
    for (int i = 0; i < PERSEUS_CHANNELS; i++) {
      ax[i].pos = p[i];
      ax[i].target = p[i];
      ax[i].vel = 0;
    }
  }
  // Integrate dt_us in 250 us steps.
  void advance(uint32_t dt_us) {
    while (dt_us > 0) {
      uint32_t h_us = dt_us < 250 ? dt_us : 250;
      double h = h_us * 1e-6;
      for (int i = 0; i < PERSEUS_CHANNELS; i++) {
        PlantAxis& a = ax[i];
        if (a.blocked) {
          a.vel = 0;
          continue;
        }
        double want = (a.target - a.pos) / tau_s;
        if (want > vmax_cps) want = vmax_cps;
        if (want < -vmax_cps) want = -vmax_cps;
        double dv = want - a.vel;
        double dvmax = amax_cps2 * h;
        if (dv > dvmax) dv = dvmax;
        if (dv < -dvmax) dv = -dvmax;
        a.vel += dv;
        a.pos += a.vel * h;
      }
      dt_us -= h_us;
    }
  }
};

// What the chain would do wrong, per channel.
struct Faults {
  bool silent[PERSEUS_CHANNELS] = {false, false, false, false};
  bool corrupt[PERSEUS_CHANNELS] = {false, false, false, false};
  uint8_t error[PERSEUS_CHANNELS] = {0, 0, 0, 0};   // error byte of the replies
  bool stale = false;                               // no exchange completes at all
};
// As chain.cpp does: a status with result code != 0 carries no position, so
// the channel is not read_ok, but its error byte is kept.

struct CycleRecord {
  uint32_t now_us;
  MotionOutput out;
  TelemetrySample sample;
  double pos[PERSEUS_CHANNELS];   // plant, at the cycle
  double vel[PERSEUS_CHANNELS];
  uint8_t phase_after;
};

struct Rig {
  Executor ex;
  Plant plant;
  Faults faults;
  ChainFeedback fb;
  uint32_t now_us = 1000000;   // not 0: catches "time since 0" mistakes
  uint32_t period_us = 10000;
  bool seen[PERSEUS_CHANNELS] = {false, false, false, false};
  std::vector<CycleRecord> log;
  std::vector<MotionEvent> events;
  uint32_t writes = 0;
  bool busy = false;           // the bus is still busy: this cycle's goals are not written

  Rig() {
    memset(&fb, 0, sizeof(fb));
    MotionSettings s;
    motion_default_settings(&s);
    ex.configure(s);
  }

  // One bus exchange: the chain's bookkeeping as chain.h describes it.
  void exchange() {
    if (faults.stale) {
      fb.fresh = false;
      return;
    }
    bool all = true;
    for (int i = 0; i < PERSEUS_CHANNELS; i++) {
      if (faults.silent[i]) {
        fb.read_ok[i] = false;
        if (fb.misses[i] < 255) fb.misses[i]++;
        fb.corrupt[i] = 0;
      } else if (faults.corrupt[i]) {
        fb.read_ok[i] = false;
        if (fb.corrupt[i] < 255) fb.corrupt[i]++;
        fb.misses[i] = 0;
      } else if (faults.error[i] & 0x7F) {
        fb.read_ok[i] = false;
        fb.error[i] = faults.error[i];
        fb.misses[i] = 0;
      } else {
        fb.read_ok[i] = true;
        fb.present[i] = (int32_t)lround(plant.ax[i].pos);
        fb.current[i] = plant.current(i);
        fb.misses[i] = 0;
        fb.corrupt[i] = 0;
        fb.error[i] = faults.error[i];
        seen[i] = true;
      }
      all = all && seen[i];
    }
    fb.valid = all;
    fb.fresh = true;
  }

  // Put the arm somewhere and read it once, as the chain does before a run.
  void place(const double p[PERSEUS_CHANNELS]) {
    plant.place(p);
    exchange();
  }
  void place_at(const Waypoint& w) {
    double p[PERSEUS_CHANNELS];
    for (int i = 0; i < PERSEUS_CHANNELS; i++) p[i] = w.goal[i];
    place(p);
  }

  // One control cycle, then dt_us of time (exchange 1 ms into it).
  CycleRecord tick(uint32_t dt_us = 0) {
    if (dt_us == 0) dt_us = period_us;
    CycleRecord r;
    r.now_us = now_us;
    for (int i = 0; i < PERSEUS_CHANNELS; i++) {
      r.pos[i] = plant.ax[i].pos;
      r.vel[i] = plant.ax[i].vel;
    }
    ex.cycle(now_us, fb, &r.out, &r.sample);
    r.phase_after = ex.phase();
    if (r.out.write_goals && !busy) {
      writes++;
      for (int i = 0; i < PERSEUS_CHANNELS; i++) plant.ax[i].target = r.out.goal[i];
      ex.goals_written();
    }
    fb.fresh = false;   // consumed by this cycle
    plant.advance(1000);
    exchange();
    plant.advance(dt_us - 1000);
    now_us += dt_us;
    MotionEvent e;
    while (ex.poll_event(&e)) events.push_back(e);
    log.push_back(r);
    return r;
  }

  // Cycles until the run ends (or max_cycles); returns the cycles run.
  int run(int max_cycles) {
    int n = 0;
    while (n < max_cycles && (n == 0 || ex.running())) {
      tick();
      n++;
    }
    return n;
  }

  // Events of one type.
  std::vector<MotionEvent> events_of(uint8_t type) const {
    std::vector<MotionEvent> v;
    for (size_t k = 0; k < events.size(); k++)
      if (events[k].type == type) v.push_back(events[k]);
    return v;
  }
};

// Joint count as the spec: trunc(deg * 4096 / 360 + 2048).
inline uint16_t joint_count(double deg) { return (uint16_t)(deg * 4096.0 / 360.0 + 2048.0); }

// Linear joint motion in n equally timed waypoints (the original generator's
// states, with time); the gripper holds `gripper`.
inline void make_linear(Trajectory* t, int n, uint32_t duration_ms, const double from_deg[3],
                        const double to_deg[3], uint16_t gripper) {
  memset(t, 0, sizeof(*t));
  t->count = (uint16_t)n;
  for (int i = 0; i < PERSEUS_CHANNELS; i++) t->ids[i] = (uint8_t)(i + 1);
  for (int k = 0; k < n; k++) {
    double f = (double)k / (n - 1);
    t->wp[k].t_ms = (uint32_t)((uint64_t)duration_ms * k / (n - 1));
    for (int j = 0; j < 3; j++) t->wp[k].goal[j] = joint_count(from_deg[j] + f * (to_deg[j] - from_deg[j]));
    t->wp[k].goal[3] = gripper;
  }
}

// The bench push maneuver: R0 45->0, R1 -90->0, R2 45->0 over 2 s, 11 waypoints.
inline void make_push(Trajectory* t) {
  const double from[3] = {45, -90, 45};
  const double to[3] = {0, 0, 0};
  make_linear(t, 11, 2000, from, to, 1025);
}

#endif
