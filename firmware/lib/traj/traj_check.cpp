// Trajectory safety checks and their one-line descriptions.
#include "traj_check.h"

#include "traj_geometry.h"
#include "traj_interp.h"
#include "text_buf.h"
#include "traj_units.h"

#include <string.h>

namespace {

const char* const kChannel[PERSEUS_CHANNELS] = {"R0", "R1", "R2", "gripper"};
const int32_t kMaxStep = PERSEUS_COUNTS_PER_REV / 2;   // a larger step would wrap across 0/4095
const int32_t kMaxCount = PERSEUS_COUNTS_PER_REV - 1;
const uint8_t kWholeFile = 0xFF;   // TV_RANGE channel: the waypoint count itself

// Rounds a non-negative float to int32, saturating.
int32_t round_pos(float v) {
  if (!(v < 2.0e9f)) return 2000000000;
  return (int32_t)(v + 0.5f);
}

// The same in double (the peaks): v + 0.5 truncated, as the host's checker does.
int32_t round_pos_d(double v) {
  if (!(v < 2.0e9)) return 2000000000;
  return (int32_t)(v + 0.5);
}

// The checks' own PCHIP, in IEEE double and in the order of operations that
// docs/trajectory-format.md ("Checks") spells out, so that the host's checker
// gets the same peaks to the last bit and both judge a peak that sits on a
// limit alike. (The executor's float curve, traj_interp, is within a
// thousandth of a count of it.)
// The tangent at b (counts/ms): the doc's weighted harmonic mean as an exact
// ratio of 64-bit integers, one division.
double check_tangent(const Waypoint* a, const Waypoint& b, const Waypoint* c, uint8_t ch) {
  if (a == nullptr || c == nullptr) return 0.0;
  const int64_t h0 = (int64_t)b.t_ms - (int64_t)a->t_ms;
  const int64_t h1 = (int64_t)c->t_ms - (int64_t)b.t_ms;
  const int64_t d0 = (int64_t)b.goal[ch] - (int64_t)a->goal[ch];
  const int64_t d1 = (int64_t)c->goal[ch] - (int64_t)b.goal[ch];
  if (h0 <= 0 || h1 <= 0) return 0.0;
  if (d0 == 0 || d1 == 0 || (d0 > 0) != (d1 > 0)) return 0.0;  // extremum or flat
  const int64_t w1 = 2 * h1 + h0;
  const int64_t w2 = h1 + 2 * h0;
  return (double)((w1 + w2) * d0 * d1) / (double)(w1 * d1 * h0 + w2 * d0 * h1);
}

// C(s) = C_k + c1 s + c2 s^2 + c3 s^3 of channel ch on the window's segment (w[2] not null).
struct CheckCubic {
  double base, c1, c2, c3;
};

CheckCubic check_cubic(const TrajWindow& w, uint8_t ch) {
  const Waypoint& p = *w.w[1];
  const Waypoint& q = *w.w[2];
  const double h = (double)((int64_t)q.t_ms - (int64_t)p.t_ms);
  const double d = (double)((int32_t)q.goal[ch] - (int32_t)p.goal[ch]);
  const double a = h * check_tangent(w.w[0], p, &q, ch);
  const double b = h * check_tangent(&p, q, w.w[3], ch);
  CheckCubic k;
  k.base = (double)p.goal[ch];
  k.c1 = a;
  k.c2 = 3.0 * d - 2.0 * a - b;
  k.c3 = -2.0 * d + a + b;
  return k;
}

double abs_d(double v) { return v < 0 ? -v : v; }

// Peak |C'| (counts/s) and |C''| (counts/s^2) of cubic k on a segment h_ms long.
void check_peaks(const CheckCubic& k, uint32_t h_ms, double* speed, double* accel) {
  const double h = (double)h_ms;
  // dC/ds = c1 + 2 c2 s + 3 c3 s^2: largest at s = 0, s = 1 or its vertex
  double peak = abs_d(k.c1);
  const double at1 = abs_d(k.c1 + 2.0 * k.c2 + 3.0 * k.c3);
  if (at1 > peak) peak = at1;
  if (k.c3 != 0.0) {
    const double sv = -k.c2 / (3.0 * k.c3);
    if (sv > 0.0 && sv < 1.0) {
      const double v = abs_d(k.c1 + sv * (2.0 * k.c2 + 3.0 * k.c3 * sv));
      if (v > peak) peak = v;
    }
  }
  *speed = peak * 1000.0 / h;
  // d2C/ds2 = 2 c2 + 6 c3 s: largest at an end
  const double b0 = abs_d(2.0 * k.c2);
  const double b1 = abs_d(2.0 * k.c2 + 6.0 * k.c3);
  *accel = (b0 > b1 ? b0 : b1) * 1000000.0 / (h * h);
}

// Appends a sub-segment instant: "5" or "5+0.375".
void append_instant(TextBuf* t, uint16_t waypoint, uint8_t sample, uint8_t samples) {
  t->add_u32(waypoint);
  if (sample == 0 || samples == 0) return;
  const uint32_t milli = (1000u * sample + samples / 2u) / samples;
  t->add("+0.");
  char d[3] = {(char)('0' + milli / 100 % 10), (char)('0' + milli / 10 % 10), (char)('0' + milli % 10)};
  uint8_t n = 3;
  while (n > 1 && d[n - 1] == '0') --n;   // 0.5, not 0.500
  for (uint8_t i = 0; i < n; ++i) t->add_char(d[i]);
}

// Appends the angle of a count (joints: signed, from 2048; gripper: from 1) in
// tenths of a degree rounded half away from zero, in integers (the host says
// the same): "+90", "-12.5"; the tenth only when it is not 0.
void append_deg(TextBuf* t, int32_t count, bool joint) {
  const int32_t num = (count - (joint ? PERSEUS_JOINT_ZERO_COUNT : 1)) * 3600;
  const int32_t mag = ((num < 0 ? -num : num) + PERSEUS_COUNTS_PER_REV / 2) / PERSEUS_COUNTS_PER_REV;
  if (num < 0 && mag != 0) t->add_char('-');
  else if (joint && mag != 0) t->add_char('+');
  t->add_u32((uint32_t)(mag / 10));
  if (mag % 10 != 0) {
    t->add_char('.');
    t->add_char((char)('0' + mag % 10));
  }
}

// Appends a distance in um as mm with one decimal, rounded half up, in integers.
void append_mm(TextBuf* t, int32_t um) {
  const uint32_t tenths = ((uint32_t)(um < 0 ? 0 : um) + 50u) / 100u;
  t->add_u32(tenths / 10u);
  t->add_char('.');
  t->add_char((char)('0' + tenths % 10u));
}

}  // namespace

void traj_default_limits(TrajLimits* l) {
  const uint8_t ids[PERSEUS_CHANNELS] = PERSEUS_DEFAULT_IDS;
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    l->ids[ch] = ids[ch];
    const bool grip = ch == PERSEUS_GRIPPER_CHANNEL;
    l->min_count[ch] = grip ? PERSEUS_GRIPPER_MIN_COUNT : PERSEUS_JOINT_MIN_COUNT;
    l->max_count[ch] = grip ? PERSEUS_GRIPPER_MAX_COUNT : PERSEUS_JOINT_MAX_COUNT;
  }
  l->max_velocity_cps = PERSEUS_MAX_VELOCITY_CPS;
  l->max_accel_cps2 = PERSEUS_MAX_ACCEL_CPS2;
  l->link_clearance_m = PERSEUS_LINK_CLEARANCE_M;
  traj_default_geometry(&l->geometry);
  l->collision_samples = PERSEUS_COLLISION_SAMPLES;
}

// Both ways of checking start from an empty report.
void TrajChecker::reset(const Trajectory* t, const TrajLimits* l, TrajReport* r) {
  traj_ = t;
  limits_ = l;
  report_ = r;
  r->total = 0;
  r->stored = 0;
  next_ = 0;
  pushed_ = 0;
  done_ = false;
}

void TrajChecker::begin(const Trajectory* t, const TrajLimits* l, TrajReport* r) {
  reset(t, l, r);
  if (t->count < 2 || t->count > PERSEUS_MAX_WAYPOINTS) {
    whole_file(t->count);
    done_ = true;
  }
}

// Not a trajectory the parser would give: refuse it as a whole.
void TrajChecker::whole_file(uint16_t count) {
  report_->total = 0;
  report_->stored = 0;
  add(TV_RANGE, kWholeFile, 0, count, count < 2 ? 2 : PERSEUS_MAX_WAYPOINTS);
}

void TrajChecker::add(uint8_t kind, uint8_t channel, uint16_t waypoint, int32_t value, int32_t limit, uint8_t sample) {
  if (report_->total < 0xFFFFu) ++report_->total;
  if (report_->stored >= sizeof(report_->v) / sizeof(report_->v[0])) return;
  TrajViolation& v = report_->v[report_->stored++];
  v.kind = kind;
  v.channel = channel;
  v.waypoint = waypoint;
  v.value = value;
  v.limit = limit;
  v.sample = sample;
  v.samples = limits_->collision_samples ? limits_->collision_samples : 1;
}

bool TrajChecker::step() {
  if (done_) return true;
  const uint16_t k = next_++;
  check_at(k, traj_window(*traj_, k), traj_->ids);
  if (next_ >= traj_->count) done_ = true;
  return done_;
}

void TrajChecker::begin_stream(const TrajLimits* l, TrajReport* r) {
  reset(nullptr, l, r);
  memset(ids_, 0, sizeof ids_);
}

void TrajChecker::push(const Waypoint& w, const uint8_t ids[PERSEUS_CHANNELS]) {
  if (done_ || traj_ != nullptr) return;
  if (pushed_ >= PERSEUS_MAX_WAYPOINTS) {
    if (pushed_ < 0xFFFFu) ++pushed_;  // more than a trajectory holds: end_stream refuses the whole file
    return;
  }
  memcpy(ids_, ids, sizeof ids_);
  ring_[pushed_ % 4] = w;
  ++pushed_;
  // waypoint k = pushed-3 now has all its window: k-1 .. k+2
  if (pushed_ >= 3) stream_check((uint16_t)(pushed_ - 3));
}

void TrajChecker::end_stream() {
  if (done_ || traj_ != nullptr) return;
  if (pushed_ < 2 || pushed_ > PERSEUS_MAX_WAYPOINTS) {
    whole_file(pushed_);
  } else {
    // the last two: their windows end at the file's end
    stream_check((uint16_t)(pushed_ - 2));
    stream_check((uint16_t)(pushed_ - 1));
  }
  done_ = true;
}

// The window of waypoint k from the ring (k+2 < pushed, or k near the end).
void TrajChecker::stream_check(uint16_t k) {
  TrajWindow w;
  w.w[0] = k > 0 ? &ring_[(k - 1) % 4] : nullptr;
  w.w[1] = &ring_[k % 4];
  w.w[2] = k + 1 < pushed_ ? &ring_[(k + 1) % 4] : nullptr;
  w.w[3] = k + 2 < pushed_ ? &ring_[(k + 2) % 4] : nullptr;
  check_at(k, w, ids_);
}

// Every rule at waypoint k: the IDs (once, at 0), its range, its segment.
void TrajChecker::check_at(uint16_t k, const TrajWindow& w, const uint8_t ids[PERSEUS_CHANNELS]) {
  if (k == 0) {
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
      if (ids[ch] != limits_->ids[ch]) add(TV_IDS, ch, 0, ids[ch], limits_->ids[ch]);
    }
  }
  check_waypoint(k, *w.w[1]);
  check_segment(k, w);   // the last waypoint: only its own pose
}

void TrajChecker::check_waypoint(uint16_t k, const Waypoint& w) {
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    const int32_t c = w.goal[ch];
    const int32_t lo = limits_->min_count[ch];
    const int32_t hi = limits_->max_count[ch] < kMaxCount ? limits_->max_count[ch] : kMaxCount;
    if (c < lo) add(TV_RANGE, ch, k, c, lo);
    else if (c > hi) add(TV_RANGE, ch, k, c, hi);
  }
}

void TrajChecker::check_segment(uint16_t k, const TrajWindow& w) {
  const bool last = w.w[2] == nullptr;
  CheckCubic cubic[PERSEUS_CHANNELS];
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    if (last) {
      cubic[ch].base = (double)w.w[1]->goal[ch];
      cubic[ch].c1 = cubic[ch].c2 = cubic[ch].c3 = 0.0;
      continue;
    }
    cubic[ch] = check_cubic(w, ch);
    const int32_t step = (int32_t)w.w[2]->goal[ch] - (int32_t)w.w[1]->goal[ch];
    if (step > kMaxStep || step < -kMaxStep) add(TV_WRAP, ch, k, step, kMaxStep);
    if (w.w[2]->t_ms <= w.w[1]->t_ms) continue;  // not from the parser: no curve to judge
    double speed, accel;
    check_peaks(cubic[ch], w.w[2]->t_ms - w.w[1]->t_ms, &speed, &accel);
    if (speed > (double)limits_->max_velocity_cps) {
      add(TV_SPEED, ch, k, round_pos_d(speed), (int32_t)limits_->max_velocity_cps);
    }
    if (accel > (double)limits_->max_accel_cps2) {
      add(TV_ACCEL, ch, k, round_pos_d(accel), (int32_t)limits_->max_accel_cps2);
    }
  }
  // Poses: the waypoint itself, then the instants inside the segment.
  const uint8_t samples = last ? 1 : (limits_->collision_samples ? limits_->collision_samples : 1);
  bool hit[3] = {false, false, false};
  int32_t min_gap_um = 2000000000;
  uint8_t gap_sample = 0;
  // i / samples: a power of two (the default 8) makes it a product, exactly the
  // same double, without the soft-float division (about 1 400 cycles on the Due)
  const bool pow2 = (samples & (samples - 1)) == 0;
  const double step = 1.0 / (double)samples;
  for (uint8_t i = 0; i < samples; ++i) {
    const double s = pow2 ? (double)i * step : (double)i / (double)samples;
    float counts[PERSEUS_JOINTS];
    for (uint8_t j = 0; j < PERSEUS_JOINTS; ++j) {
      const CheckCubic& q = cubic[j];
      counts[j] = (float)(q.base + s * (q.c1 + s * (q.c2 + s * q.c3)));
    }
    check_pose(counts, k, i, hit, &min_gap_um, &gap_sample);
  }
  // In whole um: a gap that stays the same through the segment (in exact
  // arithmetic) has one least value and its first instant on both sides,
  // whatever the float rounding of each pose.
  const int32_t need_um = round_pos(limits_->link_clearance_m * 1.0e6f);
  if (min_gap_um < need_um) add(TV_CLEARANCE, 0, k, min_gap_um, need_um, gap_sample);
}

void TrajChecker::check_pose(const float counts[PERSEUS_JOINTS], uint16_t k, uint8_t sample, bool* hit,
                             int32_t* min_gap_um, uint8_t* gap_sample) {
  float deg[PERSEUS_JOINTS];
  for (uint8_t j = 0; j < PERSEUS_JOINTS; ++j) {
    deg[j] = (counts[j] - (float)PERSEUS_JOINT_ZERO_COUNT) * (360.0f / (float)PERSEUS_COUNTS_PER_REV);
  }
  ArmPoint p[4];
  traj_forward(limits_->geometry, deg, p);
  for (uint8_t link = 0; link < 3; ++link) {
    // One report per link and segment: the first instant it touches the body.
    if (hit[link]) continue;
    if (traj_segment_hits_body(limits_->geometry, p[link], p[link + 1])) {
      hit[link] = true;
      add(TV_COLLISION, link, k, 0, 0, sample);
    }
  }
  const float gap = traj_segment_distance(p[0], p[1], p[2], p[3]);
  const int32_t gap_um = round_pos(gap * 1.0e6f);
  if (gap_um < *min_gap_um) {
    *min_gap_um = gap_um;
    *gap_sample = sample;
  }
}

bool traj_check(const Trajectory& t, const TrajLimits& l, TrajReport* r) {
  TrajChecker c;
  c.begin(&t, &l, r);
  while (!c.step()) {
  }
  return c.safe();
}

const char* traj_violation_name(uint8_t kind) {
  switch (kind) {
    case TV_IDS: return "ids";
    case TV_RANGE: return "range";
    case TV_WRAP: return "wrap";
    case TV_SPEED: return "speed";
    case TV_ACCEL: return "accel";
    case TV_COLLISION: return "collision";
    case TV_CLEARANCE: return "clearance";
    default: return "unknown";
  }
}

size_t traj_describe(const TrajViolation& v, char* buf, size_t cap) {
  if (cap == 0) return 0;
  TextBuf t(buf, cap);
  const char* ch = v.channel < PERSEUS_CHANNELS ? kChannel[v.channel] : "?";
  switch (v.kind) {
    case TV_IDS:
      t.add("actuators: ");
      t.add(ch);
      t.add(" is ID ");
      t.add_i32(v.value);
      t.add(" in the file, the device's is ID ");
      t.add_i32(v.limit);
      break;
    case TV_RANGE: {
      if (v.channel == kWholeFile) {
        t.add("trajectory has ");
        t.add_i32(v.value);
        t.add(" waypoints (expected 2..1024)");
        break;
      }
      const bool grip = v.channel == PERSEUS_GRIPPER_CHANNEL;
      const bool below = v.value < v.limit;
      t.add("waypoint ");
      t.add_u32(v.waypoint);
      t.add(": ");
      t.add(ch);
      t.add(" at ");
      t.add_i32(v.value);
      t.add(" beyond ");
      append_deg(&t, v.limit, !grip);
      t.add(below ? " deg (min " : " deg (max ");
      t.add_i32(v.limit);
      t.add(below ? "), CW" : "), CCW");
      break;
    }
    case TV_WRAP:
      t.add("waypoint ");
      t.add_u32(v.waypoint);
      t.add(": ");
      t.add(ch);
      t.add(" steps ");
      t.add_i32(v.value);
      t.add(" counts to the next (more than ");
      t.add_i32(v.limit);
      t.add(": wraps across 0/4095)");
      break;
    case TV_SPEED:
    case TV_ACCEL:
      t.add("waypoint ");
      t.add_u32(v.waypoint);
      t.add_char('-');
      t.add_u32((uint32_t)v.waypoint + 1);
      t.add(": ");
      t.add(ch);
      t.add(v.kind == TV_SPEED ? " speed peaks at " : " acceleration peaks at ");
      t.add_i32(v.value);
      t.add(v.kind == TV_SPEED ? " counts/s (max " : " counts/s^2 (max ");
      t.add_i32(v.limit);
      t.add_char(')');
      break;
    case TV_COLLISION:
      t.add("waypoint ");
      append_instant(&t, v.waypoint, v.sample, v.samples);
      t.add(": link L");
      t.add_u32(v.channel);
      t.add(" enters the body box");
      break;
    case TV_CLEARANCE:
      t.add("waypoint ");
      append_instant(&t, v.waypoint, v.sample, v.samples);
      t.add(": links L0 and L2 are ");
      append_mm(&t, v.value);
      t.add(" mm apart (min ");
      append_mm(&t, v.limit);
      t.add(" mm)");
      break;
    default:
      t.add("unknown violation kind ");
      t.add_u32(v.kind);
      break;
  }
  return t.length();
}
