// PCHIP interpolation of the four channels (docs/trajectory-format.md).
#include "traj_interp.h"
#include <string.h>

namespace {

// The cubic of one channel on one segment, in powers of s.
struct Cubic {
  float base, c1, c2, c3;
};

// Tangent from integers: with d = D/h, the doc's weighted harmonic mean
// (w1 + w2) / (w1/d0 + w2/d1) equals (w1 + w2) D0 D1 / (w1 D1 h0 + w2 D0 h1),
// which is exact in 64-bit integers, so one float division remains.
// a, c: the neighbours of b (null at an end of the trajectory: tangent 0).
// The tangent is *num / *den; the look-ahead divides in a later cycle.
void tangent_parts(const Waypoint* a, const Waypoint& b, const Waypoint* c, uint8_t ch, float* num_f, float* den_f) {
  *num_f = 0.0f;
  *den_f = 1.0f;
  if (a == nullptr || c == nullptr || ch >= PERSEUS_CHANNELS) return;
  const int64_t h0 = (int64_t)b.t_ms - (int64_t)a->t_ms;
  const int64_t h1 = (int64_t)c->t_ms - (int64_t)b.t_ms;
  const int64_t d0 = (int64_t)b.goal[ch] - (int64_t)a->goal[ch];
  const int64_t d1 = (int64_t)c->goal[ch] - (int64_t)b.goal[ch];
  if (h0 <= 0 || h1 <= 0) return;             // not a valid trajectory: stay put
  if ((d0 > 0) != (d1 > 0) || d0 == 0 || d1 == 0) return;  // extremum or flat
  const int64_t w1 = 2 * h1 + h0;
  const int64_t w2 = h1 + 2 * h0;
  const int64_t num = (w1 + w2) * d0 * d1;
  const int64_t den = w1 * d1 * h0 + w2 * d0 * h1;  // same sign as d: never 0
  // An integer that fits 32 bits converts to the same float from either
  // width; the 32-bit conversion is a quarter of the 64-bit one's work on the M3.
  if (num >= INT32_MIN && num <= INT32_MAX && den >= INT32_MIN && den <= INT32_MAX) {
    *num_f = (float)(int32_t)num;
    *den_f = (float)(int32_t)den;
  } else {
    *num_f = (float)num;
    *den_f = (float)den;
  }
}

float tangent_w(const Waypoint* a, const Waypoint& b, const Waypoint* c, uint8_t ch) {
  float num, den;
  tangent_parts(a, b, c, ch, &num, &den);
  return num / den;
}

float tangent_of(const Trajectory& t, uint16_t k, uint8_t ch) {
  if (t.count < 2 || k == 0 || k + 1 >= t.count) return 0.0f;
  return tangent_w(&t.wp[k - 1], t.wp[k], &t.wp[k + 1], ch);
}

// The Hermite cubic of channel ch from a to b, from the tangents m0, m1 at
// its ends, in two halves (the look-ahead takes them in separate cycles):
// the products, parked in q as base, h m0, h m1, dC; then the sums, c3 then c2.
void hermite_products(const Waypoint& a, const Waypoint& b, uint8_t ch, float m0, float m1, Cubic* q) {
  const float h = (float)(b.t_ms - a.t_ms);
  q->base = (float)a.goal[ch];
  q->c1 = h * m0;
  q->c2 = h * m1;
  q->c3 = (float)((int32_t)b.goal[ch] - (int32_t)a.goal[ch]);
}

float sum_c3(const Cubic& parked) { return -2.0f * parked.c3 + parked.c1 + parked.c2; }

float sum_c2(const Cubic& parked) { return 3.0f * parked.c3 - 2.0f * parked.c1 - parked.c2; }

void hermite_sums(Cubic* q) {
  const float c3 = sum_c3(*q);
  q->c2 = sum_c2(*q);
  q->c3 = c3;
}

Cubic hermite(const Waypoint& a, const Waypoint& b, uint8_t ch, float m0, float m1) {
  Cubic q;
  hermite_products(a, b, ch, m0, m1, &q);
  hermite_sums(&q);
  return q;
}

// The Hermite cubic of channel ch on the window's segment w[1] .. w[2] (w[2] not null).
Cubic cubic_w(const TrajWindow& w, uint8_t ch) {
  const Waypoint& a = *w.w[1];
  const Waypoint& b = *w.w[2];
  return hermite(a, b, ch, tangent_w(w.w[0], a, &b, ch), tangent_w(&a, b, w.w[3], ch));
}

// The Hermite cubic of channel ch on segment seg (seg+1 < count).
Cubic cubic_of(const Trajectory& t, uint16_t seg, uint8_t ch) {
  return hermite(t.wp[seg], t.wp[seg + 1], ch, tangent_of(t, seg, ch), tangent_of(t, seg + 1, ch));
}

// The segment holding t_ms1000 (us): the last k with t_k <= t, k < count-1.
uint16_t find_segment(const Trajectory& t, uint32_t t_us, uint16_t from) {
  const uint16_t last = (uint16_t)(t.count - 2);
  if (from > last || (uint64_t)t.wp[from].t_ms * 1000u > t_us) from = 0;
  // The usual case is the same or the next segment: check those first.
  for (uint8_t i = 0; i < 2 && from < last; ++i) {
    if ((uint64_t)t.wp[from + 1].t_ms * 1000u > t_us) return from;
    ++from;
  }
  // A jump: binary search over the rest keeps the time bounded.
  uint16_t lo = from, hi = last;
  while (lo < hi) {
    const uint16_t mid = (uint16_t)((lo + hi + 1) / 2);
    if ((uint64_t)t.wp[mid].t_ms * 1000u <= t_us) lo = mid; else hi = (uint16_t)(mid - 1);
  }
  return lo;
}

// x * 2^shift rounded to nearest (halves away from zero), from the float's bits (no soft-float
// call); false for infinities, NaN and results of 2^30 or more.
bool to_fixed(float x, int shift, int32_t* out) {
  uint32_t b;
  memcpy(&b, &x, sizeof b);
  const int e = (int)((b >> 23) & 0xFF);
  if (e == 0xFF) return false;
  if (e == 0) {  // zero or subnormal: below one unit
    *out = 0;
    return true;
  }
  const uint32_t m = (b & 0x7FFFFFu) | 0x800000u;  // x = m 2^(e - 150)
  const int sh = e - 150 + shift;
  uint32_t v;
  if (sh >= 0) {
    if (sh > 6) return false;  // m 2^sh >= 2^30
    v = m << sh;
  } else {
    v = sh < -24 ? 0u : (m + (1u << (-sh - 1))) >> -sh;  // m < 2^24: below half a unit
  }
  *out = (b >> 31) ? -(int32_t)v : (int32_t)v;
  return true;
}

// The fixed-point form q (Q12 counts) of cubic cu; false: the float
// evaluation only (coefficients of 2^17 counts or more, which no checked
// trajectory has: PCHIP keeps |h m| within 3 |dC|).
// Error against the exact cubic of the float coefficients: the three
// coefficients and three products are each rounded to the nearest Q12 unit
// (half a unit each, s <= 1: under 3 units), and s is within one Q29 unit
// of dt / h (traj_sample), times |dC/ds| <= 3 (|c1| + |c2| + |c3|): under 3
// units while the coefficients stay under 2^17 counts. So the goal is that
// cubic rounded to nearest wherever its value is more than 6/4096 count from
// a half count, and one of the two counts either side of it nearer than
// that; a value the arithmetic holds exactly (a half count at s = 1/4, say)
// comes out exact. The float evaluation is no closer: its own rounding error
// is as large, and the float coefficients carry theirs in either.
bool fix_cubic(const Cubic& cu, int32_t q[3]) {
  const int32_t lim = (int32_t)1 << 29;  // |q| < 2^29: Horner's sums stay inside int32
  if (!to_fixed(cu.c1, 12, &q[0]) || !to_fixed(cu.c2, 12, &q[1]) || !to_fixed(cu.c3, 12, &q[2])) return false;
  for (int i = 0; i < 3; ++i)
    if (q[i] >= lim || -q[i] >= lim) return false;
  return true;
}

// a * sq in Q12, rounded to nearest (sq: s in Q29).
int32_t mul_s(int32_t a, int32_t sq) { return (int32_t)(((int64_t)a * sq + (1 << 28)) >> 29); }

// The goal of channel ch at sq (s in Q29), rounded to nearest, halves up.
int32_t fixed_goal(const TrajCursor* c, uint8_t ch, int32_t sq) {
  int32_t a = c->q[ch][2];
  a = c->q[ch][1] + mul_s(a, sq);
  a = c->q[ch][0] + mul_s(a, sq);
  return (((int32_t)c->start[ch] << 12) + mul_s(a, sq) + 2048) >> 12;
}

// Look-ahead steps for the next segment, one a cycle, each per channel: a
// tangent's integer part, its division, the cubic's products, its c3, its
// c2, its fixed-point form; then the scale of s in two halves. Small steps
// keep what any one cycle adds small (the worst cycle is what the CPU budget
// is judged on: docs/performance.md).
const uint8_t AHEAD_DIV = PERSEUS_CHANNELS;
const uint8_t AHEAD_CUBIC = 2 * PERSEUS_CHANNELS;
const uint8_t AHEAD_C3 = 3 * PERSEUS_CHANNELS;
const uint8_t AHEAD_C2 = 4 * PERSEUS_CHANNELS;
const uint8_t AHEAD_FIXED = 5 * PERSEUS_CHANNELS;
const uint8_t AHEAD_INV_Q = 6 * PERSEUS_CHANNELS;
static_assert(AHEAD_INV_Q + 2 == TRAJ_AHEAD_STEPS, "the header's count of look-ahead steps");

// Bits of floor(2^62 / d) (traj_s_scale), n at a time: r the remainder so far.
void scale_bits(uint32_t d, uint32_t* r, uint32_t* q, int n) {
  uint32_t rr = *r, qq = *q;
  for (int i = 0; i < n; ++i) {
    const bool carry = (rr >> 31) != 0;  // 2r >= 2^32 > d
    rr <<= 1;
    qq <<= 1;
    if (carry || rr >= d) {
      rr -= d;
      qq |= 1u;
    }
  }
  *r = rr;
  *q = qq;
}

// The divisor of traj_s_scale for h_us (above 0): h shifted up to 32 bits; b = floor(log2 h).
uint32_t scale_divisor(uint32_t h_us, uint8_t* b) {
  *b = (uint8_t)(31 - __builtin_clz(h_us));
  return h_us << (31 - *b);
}

// x == 0.0f (either zero) from its bits: no soft-float compare on the M3.
bool is_zero(float x) {
  uint32_t b;
  memcpy(&b, &x, sizeof b);
  return (b << 1) == 0;
}

// The tangent of channel ch at waypoint k as tangent_of gives it, undivided.
void tangent_parts_of(const Trajectory& t, uint16_t k, uint8_t ch, float* num, float* den) {
  if (t.count < 2 || k == 0 || k + 1 >= t.count) {
    *num = 0.0f;
    *den = 1.0f;
    return;
  }
  tangent_parts(&t.wp[k - 1], t.wp[k], &t.wp[k + 1], ch, num, den);
}

// One step of the work for segment nseg (nseg + 1 < count), with the
// tangents at its first waypoint in c->m1 (the current segment's last).
void ahead_step(const Trajectory& t, TrajCursor* c, uint16_t nseg) {
  const uint8_t step = c->ahead_step;
  if (step < AHEAD_DIV) {
    tangent_parts_of(t, (uint16_t)(nseg + 1), step, &c->ahead_m1[step], &c->ahead_den[step]);
  } else if (step < AHEAD_CUBIC) {
    const uint8_t ch = (uint8_t)(step - AHEAD_DIV);
    c->ahead_m1[ch] = c->ahead_m1[ch] / c->ahead_den[ch];
  } else if (step < AHEAD_C3) {
    const uint8_t ch = (uint8_t)(step - AHEAD_CUBIC);
    Cubic q;
    hermite_products(t.wp[nseg], t.wp[nseg + 1], ch, c->m1[ch], c->ahead_m1[ch], &q);
    c->ahead_c1[ch] = q.c1;
    c->ahead_c2[ch] = q.c2;
    c->ahead_c3[ch] = q.c3;
  } else if (step < AHEAD_FIXED) {
    // c3 parked in ahead_den (free after the division) until c2 is done
    const uint8_t ch = (uint8_t)(step - (step < AHEAD_C2 ? AHEAD_C3 : AHEAD_C2));
    Cubic q;
    q.c1 = c->ahead_c1[ch];
    q.c2 = c->ahead_c2[ch];
    q.c3 = c->ahead_c3[ch];
    if (step < AHEAD_C2) {
      c->ahead_den[ch] = sum_c3(q);
    } else {
      c->ahead_c2[ch] = sum_c2(q);
      c->ahead_c3[ch] = c->ahead_den[ch];
    }
  } else if (step < AHEAD_INV_Q) {
    const uint8_t ch = (uint8_t)(step - AHEAD_FIXED);
    Cubic q;
    q.c1 = c->ahead_c1[ch];
    q.c2 = c->ahead_c2[ch];
    q.c3 = c->ahead_c3[ch];
    if (ch == 0) c->ahead_flat = c->ahead_float_only = 0;
    const uint8_t bit = (uint8_t)(1u << ch);
    // base + s (0 + s (0 + s 0)) is base exactly: no need to evaluate it
    if (is_zero(q.c1) && is_zero(q.c2) && is_zero(q.c3)) c->ahead_flat = (uint8_t)(c->ahead_flat | bit);
    else if (!fix_cubic(q, c->ahead_q[ch])) c->ahead_float_only = (uint8_t)(c->ahead_float_only | bit);
  } else {
    uint32_t h_us = t.wp[nseg + 1].t_ms * 1000u - t.wp[nseg].t_ms * 1000u;
    if (h_us == 0) h_us = 1;
    uint8_t b;
    const uint32_t d = scale_divisor(h_us, &b);
    if (step == AHEAD_INV_Q) {  // the first 16 quotient bits
      c->ahead_scale_r = 1u << 30;
      c->ahead_inv_q = 0;
    }
    scale_bits(d, &c->ahead_scale_r, &c->ahead_inv_q, 16);
    c->ahead_inv_shift = (uint8_t)(b + 2);
  }
  c->ahead_step = (uint8_t)(step + 1);
}

// Makes seg the cursor's segment: the look-ahead's work for it, finished
// here what the last segment left undone (all of it after a jump, with
// the tangents at seg worked out first), then taken over.
// The shelf's copy of segment seg, if it has one under its tag.
const TrajSegment* shelved(const TrajShelf* shelf, uint16_t seg) {
  if (shelf == nullptr) return nullptr;
  const uint32_t key = (shelf->tag << 16) | seg;
  for (uint8_t i = 0; i < shelf->count; ++i)
    if (shelf->slots[i].key.load(std::memory_order_acquire) == key) return &shelf->slots[i];
  return nullptr;
}

// The look-ahead's results taken from a prepared segment (complete).
void take_shelved(const TrajSegment& p, TrajCursor* c, uint16_t seg) {
  c->ahead_seg = seg;
  c->ahead_step = TRAJ_AHEAD_STEPS;
  c->ahead_inv_q = p.inv_q;
  c->ahead_inv_shift = p.inv_shift;
  c->ahead_flat = p.flat;
  c->ahead_float_only = p.float_only;
  memcpy(c->ahead_m1, p.m1, sizeof c->ahead_m1);
  memcpy(c->ahead_q, p.q, sizeof c->ahead_q);
}

void enter_segment(const Trajectory& t, TrajCursor* c, uint16_t seg, const TrajShelf* shelf) {
  const bool ahead = c->ready && c->seg + 1 == seg && c->ahead_seg == seg;
  if (!(ahead && c->ahead_step >= TRAJ_AHEAD_STEPS)) {
    const TrajSegment* p = shelved(shelf, seg);
    if (p != nullptr) {
      take_shelved(*p, c, seg);
      ++c->shelved;
    } else if (!ahead) {
      for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) c->m1[ch] = tangent_of(t, seg, ch);
      c->ahead_seg = seg;
      c->ahead_step = 0;
    }
  }
  if (c->ahead_step < TRAJ_AHEAD_STEPS) ++c->worked;
  while (c->ahead_step < TRAJ_AHEAD_STEPS) ahead_step(t, c, seg);
  c->seg = seg;
  c->t0_us = t.wp[seg].t_ms * 1000u;
  c->t1_us = t.wp[seg + 1].t_ms * 1000u;
  c->inv_q = c->ahead_inv_q;
  c->inv_shift = c->ahead_inv_shift;
  c->flat = c->ahead_flat;
  c->float_only = c->ahead_float_only;
  memcpy(c->m1, c->ahead_m1, sizeof c->m1);
  memcpy(c->q, c->ahead_q, sizeof c->q);
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    const uint16_t a = t.wp[seg].goal[ch], b = t.wp[seg + 1].goal[ch];
    c->lo[ch] = a < b ? a : b;
    c->hi[ch] = a < b ? b : a;
    c->start[ch] = a;
  }
  c->ready = true;
  c->ahead_seg = (uint16_t)(seg + 1);
  c->ahead_step = 0;
}

// One step of the work for segment seg+1, if there is one, done while the
// cursor is in seg.
void look_ahead(const Trajectory& t, TrajCursor* c) {
  const uint16_t nseg = c->ahead_seg;
  if (c->ahead_step >= TRAJ_AHEAD_STEPS || nseg != c->seg + 1 || nseg + 1 >= t.count) return;
  ahead_step(t, c, nseg);
}

}  // namespace

void traj_cursor_reset(TrajCursor* c) {
  c->shelved = 0;
  c->worked = 0;
  c->seg = 0;
  c->ready = false;
  c->ahead_seg = 0;
  c->ahead_step = 0;
}

bool traj_prepare_segment(const Trajectory& t, uint16_t seg, uint32_t tag, TrajSegment* out) {
  out->key.store(TRAJ_NO_KEY, std::memory_order_release);
  if (t.count < 2 || t.count > PERSEUS_MAX_WAYPOINTS || seg + 1 >= t.count) return false;
  TrajCursor c;  // the look-ahead after a jump to seg, all of it at once
  memset(&c, 0, sizeof c);
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) c.m1[ch] = tangent_of(t, seg, ch);
  c.ahead_seg = seg;
  while (c.ahead_step < TRAJ_AHEAD_STEPS) ahead_step(t, &c, seg);
  out->inv_q = c.ahead_inv_q;
  out->inv_shift = c.ahead_inv_shift;
  out->flat = c.ahead_flat;
  out->float_only = c.ahead_float_only;
  memcpy(out->m1, c.ahead_m1, sizeof out->m1);
  memcpy(out->q, c.ahead_q, sizeof out->q);
  out->key.store((tag << 16) | seg, std::memory_order_release);
  return true;
}

uint16_t traj_segment_at(const Trajectory& t, uint32_t t_us) {
  if (t.count < 2 || t.count > PERSEUS_MAX_WAYPOINTS || (uint64_t)t.wp[t.count - 1].t_ms * 1000u <= t_us)
    return TRAJ_NO_SEGMENT;
  return find_segment(t, t_us, 0);
}

void traj_sample(const Trajectory& t, TrajCursor* c, uint32_t t_us, uint16_t out[PERSEUS_CHANNELS],
                 const TrajShelf* shelf) {
  if (t.count == 0 || t.count > PERSEUS_MAX_WAYPOINTS) return;  // nothing to follow: leave goals as they were
  const Waypoint& last = t.wp[t.count - 1];
  if (t.count == 1 || (uint64_t)last.t_ms * 1000u <= t_us) {
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) out[ch] = last.goal[ch];
    return;
  }
  const bool entry = !c->ready || t_us < c->t0_us || t_us >= c->t1_us || c->seg + 1 >= t.count;
  if (entry) enter_segment(t, c, find_segment(t, t_us, c->ready ? c->seg : 0), shelf);
  const uint32_t dt = t_us - c->t0_us;  // under the segment's length
  // s in Q29, rounded to nearest: within one unit of dt 2^29 / h, and exact where that is whole
  const int32_t sq = (int32_t)(((uint64_t)dt * c->inv_q + ((uint64_t)1 << (c->inv_shift - 1))) >> c->inv_shift);
  bool slow = false;  // a channel took the float cubic (coefficients too large for fixed point)
  PERSEUS_UNROLL_CHANNELS
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    if (c->flat & (1u << ch)) {
      out[ch] = c->lo[ch];
      continue;
    }
    int32_t r;
    if (c->float_only & (1u << ch)) {  // never for a checked trajectory: the cubic is worked out again
      const Cubic q = cubic_of(t, c->seg, ch);
      const float s = (float)dt / (float)(c->t1_us - c->t0_us);
      const float v = q.base + s * (q.c1 + s * (q.c2 + s * q.c3));
      r = (int32_t)(v + 0.5f);  // round to nearest
      slow = true;
    } else {
      r = fixed_goal(c, ch, sq);
    }
    // The clamp absorbs arithmetic error so no goal leaves the segment's span.
    out[ch] = r < (int32_t)c->lo[ch] ? c->lo[ch] : (r > (int32_t)c->hi[ch] ? c->hi[ch] : (uint16_t)r);
  }
  // A step of the next segment's work, unless this cycle has paid enough
  // already: it entered a segment, or a channel took the float cubic.
  if (!entry && !slow) look_ahead(t, c);
}

// inv_q = floor(2^(31 + b) / h) with b = floor(log2 h), as floor(2^62 / d)
// for d = h shifted up to 32 bits: bit by bit, in 32-bit arithmetic (the
// 64-bit division of the C library is several times slower on the M3).
void traj_s_scale(uint32_t h_us, uint32_t* inv_q, uint8_t* shift) {
  if (h_us == 0) h_us = 1;
  uint8_t b;
  const uint32_t d = scale_divisor(h_us, &b);  // top bit set
  uint32_t r = 1u << 30;                       // 2^62 / 2^32: under d, no quotient bit yet
  uint32_t q = 0;
  scale_bits(d, &r, &q, 32);
  *shift = (uint8_t)(b + 2);
  *inv_q = q;
}

uint32_t traj_duration_ms(const Trajectory& t) {
  if (t.count == 0 || t.count > PERSEUS_MAX_WAYPOINTS) return 0;
  return t.wp[t.count - 1].t_ms - t.wp[0].t_ms;
}

float traj_tangent(const Trajectory& t, uint16_t k, uint8_t ch) {
  if (t.count > PERSEUS_MAX_WAYPOINTS) return 0.0f;
  return tangent_of(t, k, ch);
}

TrajWindow traj_window(const Trajectory& t, uint16_t seg) {
  TrajWindow w;
  const bool ok = t.count <= PERSEUS_MAX_WAYPOINTS && seg < t.count;
  w.w[0] = ok && seg > 0 ? &t.wp[seg - 1] : nullptr;
  w.w[1] = ok ? &t.wp[seg] : nullptr;
  w.w[2] = ok && seg + 1 < t.count ? &t.wp[seg + 1] : nullptr;
  w.w[3] = ok && seg + 2 < t.count ? &t.wp[seg + 2] : nullptr;
  return w;
}

void traj_segment_peaks(const Trajectory& t, uint16_t seg, uint8_t ch, float* vel_cps, float* acc_cps2) {
  *vel_cps = 0.0f;
  *acc_cps2 = 0.0f;
  if (t.count > PERSEUS_MAX_WAYPOINTS || seg + 1 >= t.count) return;
  traj_window_peaks(traj_window(t, seg), ch, vel_cps, acc_cps2);
}

void traj_window_peaks(const TrajWindow& w, uint8_t ch, float* vel_cps, float* acc_cps2) {
  *vel_cps = 0.0f;
  *acc_cps2 = 0.0f;
  if (w.w[1] == nullptr || w.w[2] == nullptr || ch >= PERSEUS_CHANNELS) return;
  if (w.w[2]->t_ms <= w.w[1]->t_ms) return;
  const Cubic q = cubic_w(w, ch);
  const float h_s = (float)(w.w[2]->t_ms - w.w[1]->t_ms) * 0.001f;
  // dC/ds = c1 + 2 c2 s + 3 c3 s^2: largest at an end or at its vertex.
  const float at0 = q.c1;
  const float at1 = q.c1 + 2.0f * q.c2 + 3.0f * q.c3;
  float peak = at0 < 0 ? -at0 : at0;
  const float a1 = at1 < 0 ? -at1 : at1;
  if (a1 > peak) peak = a1;
  if (q.c3 != 0.0f) {
    const float sv = -q.c2 / (3.0f * q.c3);
    if (sv > 0.0f && sv < 1.0f) {
      const float v = q.c1 + sv * (2.0f * q.c2 + 3.0f * q.c3 * sv);
      const float av = v < 0 ? -v : v;
      if (av > peak) peak = av;
    }
  }
  *vel_cps = peak / h_s;
  // d2C/ds2 = 2 c2 + 6 c3 s: largest at an end.
  const float b0 = 2.0f * q.c2;
  const float b1 = 2.0f * q.c2 + 6.0f * q.c3;
  const float ab0 = b0 < 0 ? -b0 : b0;
  const float ab1 = b1 < 0 ? -b1 : b1;
  *acc_cps2 = (ab0 > ab1 ? ab0 : ab1) / (h_s * h_s);
}

void traj_segment_cubic(const Trajectory& t, uint16_t seg, uint8_t ch, float k[4]) {
  k[0] = k[1] = k[2] = k[3] = 0.0f;
  if (t.count == 0 || t.count > PERSEUS_MAX_WAYPOINTS || ch >= PERSEUS_CHANNELS) return;
  if (seg + 1 >= t.count) {
    k[0] = (float)t.wp[t.count - 1].goal[ch];
    return;
  }
  traj_window_cubic(traj_window(t, seg), ch, k);
}

void traj_window_cubic(const TrajWindow& w, uint8_t ch, float k[4]) {
  k[0] = k[1] = k[2] = k[3] = 0.0f;
  if (w.w[1] == nullptr || ch >= PERSEUS_CHANNELS) return;
  if (w.w[2] == nullptr) {
    k[0] = (float)w.w[1]->goal[ch];
    return;
  }
  const Cubic q = cubic_w(w, ch);
  k[0] = q.base;
  k[1] = q.c1;
  k[2] = q.c2;
  k[3] = q.c3;
}

float traj_segment_value(const Trajectory& t, uint16_t seg, uint8_t ch, float s) {
  if (t.count == 0 || t.count > PERSEUS_MAX_WAYPOINTS || ch >= PERSEUS_CHANNELS) return 0.0f;
  if (seg + 1 >= t.count) return (float)t.wp[t.count - 1].goal[ch];
  const Cubic q = cubic_of(t, seg, ch);
  return q.base + s * (q.c1 + s * (q.c2 + s * q.c3));
}
