// PCHIP interpolation: the doc's formulas, checked by hand and by property.
#include <gtest/gtest.h>

#include <cmath>
#include <math.h>
#include <memory>
#include <string.h>
#include "traj_interp.h"
#include "traj_test_util.h"

namespace {

Trajectory g_t;

// The three-waypoint example of the format doc plus a reversal of R2.
void example(Trajectory* t) {
  traj_clear(t);
  traj_add(t, 0, 2560, 1024, 2560, 1025);
  traj_add(t, 1000, 2304, 1536, 2304, 1);
  traj_add(t, 3000, 2048, 2048, 2800, 1);
}

uint16_t sample_ch(const Trajectory& t, TrajCursor* c, uint32_t us, uint8_t ch) {
  uint16_t out[PERSEUS_CHANNELS];
  traj_sample(t, c, us, out);
  return out[ch];
}

}  // namespace

TEST(Interp, TangentsHandComputed) {
  example(&g_t);
  // R0: d0 = -256/1000, d1 = -256/2000; h0 = 1000, h1 = 2000: w1 = 5000, w2 = 4000
  // m = 9000 / (5000/-0.256 + 4000/-0.128) = 9000 / -50781.25 = -0.177230769...
  EXPECT_NEAR(traj_tangent(g_t, 1, 0), -0.17723077f, 1e-6);
  // R1: d0 = 0.512, d1 = 0.256: m = 9000 / (9765.625 + 15625) = 0.354461538
  EXPECT_NEAR(traj_tangent(g_t, 1, 1), 0.35446154f, 1e-6);
  // R2 reverses: zero tangent; gripper holds after: zero.
  EXPECT_EQ(traj_tangent(g_t, 1, 2), 0.0f);
  EXPECT_EQ(traj_tangent(g_t, 1, 3), 0.0f);
  // At rest at both ends.
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    EXPECT_EQ(traj_tangent(g_t, 0, ch), 0.0f);
    EXPECT_EQ(traj_tangent(g_t, 2, ch), 0.0f);
  }
  // Out of range indices are harmless.
  EXPECT_EQ(traj_tangent(g_t, 7, 0), 0.0f);
  EXPECT_EQ(traj_tangent(g_t, 1, 9), 0.0f);
}

TEST(Interp, HandComputedMidpoint) {
  example(&g_t);
  TrajCursor c;
  traj_cursor_reset(&c);
  // R1 on segment 0 at s = 0.5: h00 = h01 = 0.5, h10 = 0.125, h11 = -0.125
  // C = 0.5*1024 + 0.5*1536 + 0 - 0.125*1000*0.354461538 = 1280 - 44.3077 = 1235.69 -> 1236
  EXPECT_EQ(sample_ch(g_t, &c, 500000, 1), 1236);
  // R0: 0.5*2560 + 0.5*2304 - 0.125*1000*(-0.177230769) = 2432 + 22.15 = 2454.15 -> 2454
  EXPECT_EQ(sample_ch(g_t, &c, 500000, 0), 2454);
  // Gripper: 1025 -> 1 with zero tangents: smoothstep, midpoint 513 exactly.
  EXPECT_EQ(sample_ch(g_t, &c, 500000, 3), 513);
  // s = 0.25 on segment 1 (t = 1500 ms), R2 2304 -> 2800, both tangents 0:
  // h01(0.25) = -2*0.015625 + 3*0.0625 = 0.15625 -> 2304 + 496*0.15625 = 2381.5 -> 2382
  EXPECT_EQ(sample_ch(g_t, &c, 1500000, 2), 2382);
}

TEST(Interp, PassesThroughWaypointsExactly) {
  example(&g_t);
  TrajCursor c;
  traj_cursor_reset(&c);
  for (uint16_t k = 0; k < g_t.count; ++k) {
    uint16_t out[PERSEUS_CHANNELS];
    traj_sample(g_t, &c, g_t.wp[k].t_ms * 1000u, out);
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) EXPECT_EQ(out[ch], g_t.wp[k].goal[ch]) << "k " << k;
  }
}

TEST(Interp, BeyondTheEndHoldsTheLastWaypoint) {
  example(&g_t);
  TrajCursor c;
  traj_cursor_reset(&c);
  EXPECT_EQ(traj_duration_ms(g_t), 3000u);
  const uint32_t times[] = {2999999, 3000000, 3000001, 10000000, 0xFFFFFFFFu};
  for (uint32_t us : times) {
    uint16_t out[PERSEUS_CHANNELS];
    traj_sample(g_t, &c, us, out);
    EXPECT_NEAR(out[0], 2048, us < 3000000 ? 1 : 0);
    if (us >= 3000000) {
      EXPECT_EQ(out[1], 2048);
      EXPECT_EQ(out[2], 2800);
      EXPECT_EQ(out[3], 1);
    }
  }
}

// A zig-zag with uneven spacing: every property of the doc, sampled every ms.
TEST(Interp, MonotoneNoOvershootAndContinuous) {
  traj_clear(&g_t);
  const uint32_t ts[] = {0, 100, 130, 600, 700, 1500, 1510, 2500};
  const uint16_t vs[] = {1024, 1500, 1510, 3072, 2000, 2000, 2100, 1100};
  for (int k = 0; k < 8; ++k) traj_add(&g_t, ts[k], vs[k], (uint16_t)(3072 - vs[k] + 1024), 2048, 1);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t prev = vs[0];
  for (uint32_t ms = 0; ms <= 2500; ++ms) {
    uint16_t out[PERSEUS_CHANNELS];
    traj_sample(g_t, &c, ms * 1000u, out);
    int k = 0;
    while (k < 6 && ts[k + 1] <= ms) ++k;
    const uint16_t lo = vs[k] < vs[k + 1] ? vs[k] : vs[k + 1];
    const uint16_t hi = vs[k] < vs[k + 1] ? vs[k + 1] : vs[k];
    ASSERT_GE(out[0], lo) << ms;
    ASSERT_LE(out[0], hi) << ms;
    // Monotone within the segment: the step has the segment's direction (or is 0).
    if (ms > ts[k]) {
      if (vs[k + 1] >= vs[k]) ASSERT_GE(out[0], prev) << ms; else ASSERT_LE(out[0], prev) << ms;
    }
    // Mirror channel is the mirror image.
    ASSERT_NEAR(out[1], 3072 - out[0] + 1024, 1) << ms;
    EXPECT_EQ(out[2], 2048);   // holding holds exactly
    EXPECT_EQ(out[3], 1);
    prev = out[0];
  }
  // Zero tangent at sign changes (waypoints 3 and 4 are extrema) and flat runs.
  EXPECT_EQ(traj_tangent(g_t, 3, 0), 0.0f);
  EXPECT_EQ(traj_tangent(g_t, 4, 0), 0.0f);
  EXPECT_EQ(traj_tangent(g_t, 5, 0), 0.0f);
  EXPECT_EQ(traj_tangent(g_t, 6, 0), 0.0f);   // 2000 -> 2100 -> 1100 reverses
  EXPECT_GT(traj_tangent(g_t, 1, 0), 0.0f);
}

TEST(Interp, C1ContinuousAtWaypoints) {
  traj_clear(&g_t);
  traj_add(&g_t, 0, 1024, 2048, 2048, 1);
  traj_add(&g_t, 400, 1400, 2048, 2048, 1);
  traj_add(&g_t, 1000, 2600, 2048, 2048, 1);
  traj_add(&g_t, 1300, 2700, 2048, 2048, 1);
  for (uint16_t k = 1; k + 1 < g_t.count; ++k) {
    const float eps = 1e-3f;
    const float hl = (float)(g_t.wp[k].t_ms - g_t.wp[k - 1].t_ms);
    const float hr = (float)(g_t.wp[k + 1].t_ms - g_t.wp[k].t_ms);
    // one-sided slopes in counts/ms from the unrounded curve
    const float left = (traj_segment_value(g_t, k - 1, 0, 1.0f) - traj_segment_value(g_t, k - 1, 0, 1.0f - eps)) / (eps * hl);
    const float right = (traj_segment_value(g_t, k, 0, eps) - traj_segment_value(g_t, k, 0, 0.0f)) / (eps * hr);
    EXPECT_NEAR(left, traj_tangent(g_t, k, 0), 0.02f) << k;
    EXPECT_NEAR(right, traj_tangent(g_t, k, 0), 0.02f) << k;
    EXPECT_NEAR(traj_segment_value(g_t, k - 1, 0, 1.0f), (float)g_t.wp[k].goal[0], 1e-3f);
  }
}

TEST(Interp, CursorAcrossSegmentsJumpsAndResets) {
  traj_clear(&g_t);
  for (uint16_t k = 0; k < 200; ++k) traj_add(&g_t, k * 10u, (uint16_t)(1024 + (k % 2) * 100), 2048, 2048, 1);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  traj_sample(g_t, &c, 15000, out);        // segment 1
  EXPECT_EQ(c.seg, 1);
  traj_sample(g_t, &c, 1230000, out);      // a jump forward: waypoint 123
  EXPECT_EQ(c.seg, 123);
  EXPECT_EQ(out[0], 1124);                 // waypoint 123 is odd: 1124
  traj_sample(g_t, &c, 1240000, out);      // next segment
  EXPECT_EQ(c.seg, 124);
  EXPECT_EQ(out[0], 1024);
  // Going back without a reset still gives the right goal.
  traj_sample(g_t, &c, 20000, out);
  EXPECT_EQ(c.seg, 2);
  EXPECT_EQ(out[0], 1024);
  traj_cursor_reset(&c);
  traj_sample(g_t, &c, 1985000, out);      // last segment, middle: smoothstep 1124 -> 1024 -> 1074
  EXPECT_EQ(c.seg, 198);
  EXPECT_EQ(out[0], 1074);
  // Fresh cursor vs reused cursor agree everywhere.
  TrajCursor fresh;
  for (uint32_t us = 0; us < 2000000; us += 777) {
    uint16_t a[PERSEUS_CHANNELS], b[PERSEUS_CHANNELS];
    traj_cursor_reset(&fresh);
    traj_sample(g_t, &fresh, us, a);
    traj_sample(g_t, &c, us, b);
    ASSERT_EQ(a[0], b[0]) << us;
  }
}

TEST(Interp, SegmentPeaksMatchTheCurve) {
  example(&g_t);
  for (uint16_t seg = 0; seg + 1 < g_t.count; ++seg) {
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
      float vel, acc;
      traj_segment_peaks(g_t, seg, ch, &vel, &acc);
      // numerical derivative maximum, 1000 steps
      const double h = (g_t.wp[seg + 1].t_ms - g_t.wp[seg].t_ms) / 1000.0;
      double vmax = 0, amax = 0;
      const int n = 1000;
      for (int i = 0; i < n; ++i) {
        const float s0 = (float)i / n, s1 = (float)(i + 1) / n;
        const double v = (traj_segment_value(g_t, seg, ch, s1) - traj_segment_value(g_t, seg, ch, s0)) / (h / n);
        vmax = fmax(vmax, fabs(v));
      }
      for (int i = 0; i <= 10; ++i) {
        const float s = i / 10.0f, e = 1e-2f;
        const float sm = s - e < 0 ? 0 : s - e, sp = s + e > 1 ? 1 : s + e, sc = (sm + sp) / 2;
        const double a = (traj_segment_value(g_t, seg, ch, sp) - 2 * traj_segment_value(g_t, seg, ch, sc) +
                          traj_segment_value(g_t, seg, ch, sm)) / pow((sp - sc) * h, 2);
        amax = fmax(amax, fabs(a));
      }
      EXPECT_NEAR(vel, vmax, 0.01 * vmax + 0.5) << "seg " << seg << " ch " << int(ch);
      EXPECT_NEAR(acc, amax, 0.03 * amax + 5) << "seg " << seg << " ch " << int(ch);
    }
  }
  // Gripper 1025 -> 1 in 1 s with zero tangents: peak speed 1.5 * 1024 = 1536 c/s, accel 6 * 1024 = 6144.
  float vel, acc;
  traj_segment_peaks(g_t, 0, 3, &vel, &acc);
  EXPECT_NEAR(vel, 1536.0f, 0.01f);
  EXPECT_NEAR(acc, 6144.0f, 0.1f);
  traj_segment_peaks(g_t, 5, 3, &vel, &acc);   // no such segment
  EXPECT_EQ(vel, 0.0f);
  EXPECT_EQ(acc, 0.0f);
}

TEST(Interp, DegenerateTrajectoriesAreHarmless) {
  traj_clear(&g_t);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS] = {7, 7, 7, 7};
  traj_sample(g_t, &c, 1000, out);          // empty: goals untouched
  EXPECT_EQ(out[0], 7);
  EXPECT_EQ(traj_duration_ms(g_t), 0u);
  traj_add(&g_t, 0, 1500, 1600, 1700, 5);
  traj_sample(g_t, &c, 1000, out);          // one waypoint: held
  EXPECT_EQ(out[0], 1500);
  EXPECT_EQ(out[3], 5);
}

// The look-ahead spreads the next segment's work over the current one: the
// goals must be the ones a cursor computing everything at entry gives, for
// segments long enough to finish it, too short to, and any in between.
TEST(Interp, LookAheadGivesTheGoalsOfAnEntryComputedAtOnce) {
  traj_clear(&g_t);
  uint32_t t_ms = 0;
  for (uint16_t k = 0; k < 200; ++k) {
    // lengths 1..28 ms (every partial look-ahead) and some 100 ms, goals wandering with reversals and holds
    traj_add(&g_t, t_ms, (uint16_t)(2048 + (k * 37) % 301), (uint16_t)(1024 + (k % 7) * 45),
             (uint16_t)(k % 5 == 0 ? 3000 : 3000 - k), (uint16_t)(1 + (k / 3) * 2));
    t_ms += k % 29 == 28 ? 100u : (uint32_t)(k % 29 + 1);
  }
  TrajCursor run, fresh;
  traj_cursor_reset(&run);
  uint16_t full_ahead = 0;
  for (uint32_t us = 0; us <= g_t.wp[g_t.count - 1].t_ms * 1000u + 2000; us += 1000) {
    uint16_t a[PERSEUS_CHANNELS], b[PERSEUS_CHANNELS];
    traj_cursor_reset(&fresh);
    traj_sample(g_t, &fresh, us, a);
    traj_sample(g_t, &run, us, b);
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) ASSERT_EQ(a[ch], b[ch]) << us << " ch " << int(ch);
    if (run.ahead_step == TRAJ_AHEAD_STEPS) ++full_ahead;
    // the cached coefficients themselves are the same, bit for bit
    if (run.seg == fresh.seg)
      for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
        ASSERT_EQ(memcmp(&run.m1[ch], &fresh.m1[ch], sizeof(float)), 0) << us;
        ASSERT_EQ(run.flat, fresh.flat) << us;
        ASSERT_EQ(run.inv_q, fresh.inv_q) << us;
        ASSERT_EQ(run.inv_shift, fresh.inv_shift) << us;
        ASSERT_EQ(run.float_only, fresh.float_only) << us;
        if (run.flat & (1u << ch)) continue;
        for (int i = 0; i < 3; ++i) ASSERT_EQ(run.q[ch][i], fresh.q[ch][i]) << us;
      }
  }
  EXPECT_GT(full_ahead, 100u);  // the long segments did finish their look-ahead
}

// The last waypoint's tangent is 0 whatever lies past the end of the
// waypoints (a longer file's stale entries): the look-ahead into the last
// segment must not read them (it once did, through wp[count]).
TEST(Interp, LookAheadIntoTheLastSegmentIgnoresWhatLiesPastTheEnd) {
  traj_clear(&g_t);
  traj_add(&g_t, 0, 1000, 1000, 1000, 1000);
  traj_add(&g_t, 100, 1500, 1200, 1100, 1000);
  traj_add(&g_t, 200, 2000, 1400, 1200, 1000);
  traj_add(&g_t, 300, 2500, 1600, 1300, 1000);  // stale: cut off below
  traj_add(&g_t, 400, 3000, 1800, 1400, 1000);
  g_t.count = 3;
  TrajCursor run, fresh;
  traj_cursor_reset(&run);
  for (uint32_t us = 0; us < 200000; us += 1000) {
    uint16_t a[PERSEUS_CHANNELS], b[PERSEUS_CHANNELS];
    traj_sample(g_t, &run, us, a);
    traj_cursor_reset(&fresh);
    traj_sample(g_t, &fresh, us, b);
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) ASSERT_EQ(a[ch], b[ch]) << us << " ch " << int(ch);
    if (us >= 100000) {
      for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) ASSERT_EQ(run.m1[ch], 0.0f) << us;
    }
  }
}

namespace {

// The segment's cubic (traj_segment_cubic: the float coefficients) evaluated
// exactly, in double, at the cursor's s: the value the goal rounds.
double exact_value(const Trajectory& t, uint32_t us, uint8_t ch, uint16_t* lo, uint16_t* hi) {
  const Waypoint& last = t.wp[t.count - 1];
  if ((uint64_t)last.t_ms * 1000u <= us) {
    *lo = *hi = last.goal[ch];
    return last.goal[ch];
  }
  uint16_t seg = 0;
  while (seg + 2 < t.count && (uint64_t)t.wp[seg + 1].t_ms * 1000u <= us) ++seg;
  float k[4];
  traj_segment_cubic(t, seg, ch, k);
  const uint32_t t0 = t.wp[seg].t_ms * 1000u, t1 = t.wp[seg + 1].t_ms * 1000u;
  const double s = (double)(us - t0) / (double)(t1 - t0);
  const uint16_t a = t.wp[seg].goal[ch], b = t.wp[seg + 1].goal[ch];
  *lo = a < b ? a : b;
  *hi = a < b ? b : a;
  return (double)k[0] + s * ((double)k[1] + s * ((double)k[2] + s * (double)k[3]));
}

// The goal is that value rounded to nearest and clamped to the segment's
// span, wherever the value is further than the fixed-point error (6 Q12
// units, traj_interp.cpp fix_cubic) from a half count; nearer, either
// neighbour. Returns whether the sample was that near.
bool expect_rounded(const Trajectory& t, uint32_t us, uint8_t ch, uint16_t got, const char* where) {
  uint16_t lo, hi;
  const double v = exact_value(t, us, ch, &lo, &hi);
  const double f = v + 0.5 - std::floor(v + 0.5);  // 0 or 1: v sits on a half count
  const bool near = f < 6.0 / 4096 || f > 1 - 6.0 / 4096;
  auto clamp = [lo, hi](double x) { return x < lo ? lo : (x > hi ? hi : (uint16_t)x); };
  const uint16_t want = clamp(std::floor(v + 0.5));
  if (!near) {
    EXPECT_EQ(got, want) << where << " us " << us << " ch " << int(ch) << " value " << v;
    return false;
  }
  const uint16_t other = clamp(f < 0.5 ? std::floor(v + 0.5) - 1 : std::floor(v + 0.5) + 1);
  EXPECT_TRUE(got == want || got == other) << where << " us " << us << " ch " << int(ch) << " value " << v;
  return true;
}

}  // namespace

// The cubic is evaluated in fixed point: the goals are the curve's value
// rounded to nearest (within the fixed-point error), on smooth swings,
// full-range jumps in a few ms, long segments and holds.
TEST(Interp, GoalsAreTheCurveRoundedToNearest) {
  uint32_t seed = 12345;
  auto rnd = [&seed](uint32_t n) {
    seed = seed * 1103515245u + 12345u;
    return (seed >> 8) % n;
  };
  uint32_t samples = 0, near = 0;
  for (int trial = 0; trial < 12; ++trial) {
    traj_clear(&g_t);
    uint32_t t_ms = 0;
    uint16_t g[4] = {2048, 2048, 2048, 1};
    for (uint16_t k = 0; k < 60; ++k) {
      traj_add(&g_t, t_ms, g[0], g[1], g[2], g[3]);
      const uint32_t kind = rnd(4);
      t_ms += kind == 0 ? 1 + rnd(5) : (kind == 1 ? 100 : (kind == 2 ? 1 + rnd(300) : 2000 + rnd(30000)));
      for (int ch = 0; ch < 4; ++ch) {
        const uint32_t how = rnd(5);
        if (how == 0) continue;                                     // hold
        if (how == 1) g[ch] = (uint16_t)rnd(4096);                  // anywhere, full range
        else g[ch] = (uint16_t)((g[ch] + 4096 + (int)rnd(201) - 100) % 4096);  // a small step
      }
    }
    TrajCursor c;
    traj_cursor_reset(&c);
    const uint32_t end_us = g_t.wp[g_t.count - 1].t_ms * 1000u;
    // every 1 ms, and at odd offsets, through the whole trajectory
    for (uint32_t us = 0; us <= end_us + 1000; us += (trial & 1) ? 1000u : 997u + rnd(7)) {
      uint16_t out[PERSEUS_CHANNELS];
      traj_sample(g_t, &c, us, out);
      ASSERT_EQ(c.float_only, 0) << "a checked trajectory never needs the float cubic";
      for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
        near += expect_rounded(g_t, us, ch, out[ch], "random") ? 1 : 0;
        ++samples;
      }
      if (::testing::Test::HasFailure()) return;
    }
  }
  EXPECT_GT(samples, 1000000u);
  EXPECT_LT(near, samples / 100);  // the ambiguous band is narrow
}

// Densely sampled, so many samples land within a few 1/4096 count of a
// half count: far from one the goal is exact, near one a neighbour.
TEST(Interp, GoalsNearAHalfCountAreANeighbour) {
  traj_clear(&g_t);
  traj_add(&g_t, 0, 2000, 2000, 2000, 1);
  traj_add(&g_t, 333, 2777, 1000, 2100, 100);
  traj_add(&g_t, 1000, 3500, 300, 2900, 3000);
  traj_add(&g_t, 1777, 3900, 100, 4000, 4000);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint32_t near = 0;
  for (uint32_t us = 0; us < 1777000; us += 3) {
    uint16_t out[PERSEUS_CHANNELS];
    traj_sample(g_t, &c, us, out);
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) near += expect_rounded(g_t, us, ch, out[ch], "dense") ? 1 : 0;
    if (::testing::Test::HasFailure()) return;
  }
  EXPECT_GT(near, 1000u);  // the near band was exercised
}

// A cubic too large for fixed point (no checked trajectory has one: a
// hand-built cursor stands in) takes the float cubic and still clamps.
TEST(Interp, FloatOnlyChannelTakesTheFloatCubic) {
  traj_clear(&g_t);
  traj_add(&g_t, 0, 1000, 1000, 1000, 1000);
  traj_add(&g_t, 100, 3000, 1000, 1000, 1000);
  traj_add(&g_t, 200, 3000, 1000, 1000, 1000);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  traj_sample(g_t, &c, 0, out);
  c.float_only = 1;          // channel 0: as if its coefficients had not fitted
  c.q[0][0] = c.q[0][1] = c.q[0][2] = 0;  // the fixed path would hold 1000
  traj_sample(g_t, &c, 50000, out);
  uint16_t lo, hi;
  const double v = exact_value(g_t, 50000, 0, &lo, &hi);
  EXPECT_NEAR(out[0], v, 0.5 + 1e-3);
  EXPECT_GT(out[0], 1500);
}

// The float cubic is the cursor's segment's and channel's: segment 2 and
// channel 1 here, so that neither stands in for the other (a mutant that
// swapped them in cubic_of's call passed the channel-0, segment-0 case above).
TEST(Interp, FloatOnlyChannelTakesItsOwnSegmentsCubic) {
  traj_clear(&g_t);
  traj_add(&g_t, 0, 1000, 1000, 1000, 1000);
  traj_add(&g_t, 100, 1000, 1100, 1000, 1000);
  traj_add(&g_t, 200, 1000, 1700, 1000, 1000);
  traj_add(&g_t, 300, 1000, 3100, 1000, 1000);
  traj_add(&g_t, 400, 1000, 3200, 1000, 1000);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  traj_sample(g_t, &c, 200000, out);  // enters segment 2
  ASSERT_EQ(c.seg, 2);
  c.float_only = 1u << 1;
  c.q[1][0] = c.q[1][1] = c.q[1][2] = 0;  // the fixed path would hold 1700
  for (uint32_t us = 210000; us < 300000; us += 20000) {
    traj_sample(g_t, &c, us, out);
    uint16_t lo, hi;
    const double v = exact_value(g_t, us, 1, &lo, &hi);
    EXPECT_NEAR(out[1], v, 0.5 + 1e-3) << us;
  }
  EXPECT_GT(out[1], 2500);
}

// The cubic of the last waypoint (no segment after it) is the constant of its goal.
TEST(Interp, SegmentCubicAtTheLastWaypointIsItsGoal) {
  example(&g_t);
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    float k[4] = {7, 7, 7, 7};
    traj_segment_cubic(g_t, 2, ch, k);
    EXPECT_EQ(k[0], (float)g_t.wp[2].goal[ch]) << int(ch);
    EXPECT_EQ(k[1], 0.0f);
    EXPECT_EQ(k[2], 0.0f);
    EXPECT_EQ(k[3], 0.0f);
  }
}

// The scale of s is the exact floor(2^(29 + shift) / h) for every length a
// segment can have, and dt * inv_q >> shift stays within 1.5 units of dt 2^29 / h.
TEST(Interp, SScaleIsTheExactQuotient) {
  std::vector<uint32_t> hs = {1, 2, 3, 999, 1000, 1001, 4095, 65535, 65536, 100000, 999999,
                              0x7FFFFFFFu, 0x80000000u, 0x80000001u, 0xFFFFFFFFu};
  uint32_t seed = 7;
  for (int i = 0; i < 20000; ++i) {
    seed = seed * 1103515245u + 12345u;
    hs.push_back((seed >> (seed % 31)) | 1u);
  }
  for (uint32_t h : hs) {
    uint32_t q;
    uint8_t shift;
    traj_s_scale(h, &q, &shift);
    const unsigned __int128 want = ((unsigned __int128)1 << (29 + shift)) / h;
    ASSERT_EQ((uint64_t)want, (uint64_t)q) << "h " << h;
    ASSERT_GE(q, 1u << 30) << "h " << h;
    for (uint32_t dt : {0u, h / 3, h / 2, h - 1}) {
      const double exact = (double)dt * 536870912.0 / (double)h;
      const double got = (double)(((uint64_t)dt * q) >> shift);
      ASSERT_LE(got, exact) << "h " << h << " dt " << dt;
      ASSERT_GT(got, exact - 1.5) << "h " << h << " dt " << dt;
    }
  }
}

namespace {

// The goal the cursor's own fixed-point cubic gives at its s, from an exact
// rational reference: C = start + s (q0 + s (q1 + s q2)) in Q12 with s = sq / 2^29,
// held as C 2^87 in 128-bit integers. The goal rounds C to a count, halves up:
// it changes at the boundaries B = k 4096 - 2048 (integers in Q12). The firmware
// rounds each product to the nearest Q12 unit: the first two are off by half a
// unit at most, which reaches the last product as y = a2 s within
// b = (s + s^2) / 2 of C; the last rounds y to an integer, so the goal is B's
// upper side when C >= B + b - 1/2 and its lower side when C < B - b - 1/2.
// Outside that band the goal is exact. A product truncated instead of rounded
// errs by up to s + s^2 one way, so a goal just above a boundary falls below.
// Returns 0: C within the band (not judged), 1: judged, 2: judged and above a
// boundary by less than s + s^2 (where a truncating product shows).
int expect_fixed_goal_exact(const TrajCursor& c, uint32_t us, uint8_t ch, uint16_t got) {
  const uint32_t dt = us - c.t0_us;
  const int64_t sq = (int64_t)(((uint64_t)dt * c.inv_q + ((uint64_t)1 << (c.inv_shift - 1))) >> c.inv_shift);
  const __int128 S = sq;
  const __int128 one = 1;
  const __int128 q87 = (__int128)c.start[ch] * (one << 99) + (__int128)c.q[ch][0] * S * (one << 58) +
                       (__int128)c.q[ch][1] * S * S * (one << 29) + (__int128)c.q[ch][2] * S * S * S;
  const __int128 x = q87 + (__int128)2048 * (one << 87);  // + half a count: floor gives the rounded goal
  const __int128 unit = one << 99;                          // one count
  __int128 goal = x / unit;
  if (x - goal * unit < 0) --goal;                          // floor for a negative x
  const __int128 r = x - goal * unit;                       // C - B for the boundary B below C
  const double above = (double)r / 154742504910672534362390528.0;  // 2^87: in Q12 units
  const double below = 4096.0 - above;                             // B' - C for the boundary above
  const double s = (double)sq / 536870912.0;
  const double b = 0.5 * (s + s * s);
  const double eps = 1e-6;
  if (above < b - 0.5 + eps || below <= b + 0.5 + eps) return 0;
  const int64_t g = (int64_t)goal;
  const uint16_t want = g < c.lo[ch] ? c.lo[ch] : (g > c.hi[ch] ? c.hi[ch] : (uint16_t)g);
  EXPECT_EQ(got, want) << "us " << us << " ch " << int(ch) << " seg " << c.seg << ": C is " << above
                       << " Q12 units above a half count, " << below << " below the next";
  return above < s + s * s ? 2 : 1;
}

}  // namespace

// The fixed-point cubic rounds each of its products to nearest: against the
// exact value of the cursor's own coefficients the goal is exact outside a band
// under one Q12 unit wide at a half count (expect_fixed_goal_exact; the 6/4096
// tolerance against the float curve, above, let truncated products pass).
TEST(Interp, FixedPointGoalsAreTheirCubicRoundedExactly) {
  uint32_t seed = 424242;
  auto rnd = [&seed](uint32_t n) {
    seed = seed * 1103515245u + 12345u;
    return (seed >> 8) % n;
  };
  uint32_t judged = 0, tight = 0;
  for (int trial = 0; trial < 4; ++trial) {
    traj_clear(&g_t);
    uint32_t t_ms = 0;
    uint16_t g[4] = {2048, 2048, 2048, 1};
    for (uint16_t k = 0; k < 40; ++k) {
      traj_add(&g_t, t_ms, g[0], g[1], g[2], g[3]);
      t_ms += 50 + rnd(2000);
      for (int ch = 0; ch < 4; ++ch) g[ch] = (uint16_t)((g[ch] + 4096 + (int)rnd(1601) - 800) % 4096);
    }
    TrajCursor c;
    traj_cursor_reset(&c);
    const uint32_t end_us = g_t.wp[g_t.count - 1].t_ms * 1000u;
    for (uint32_t us = 0; us < end_us; us += 701 + rnd(600)) {
      uint16_t out[PERSEUS_CHANNELS];
      traj_sample(g_t, &c, us, out);
      ASSERT_EQ(c.float_only, 0);
      for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
        if (c.flat & (1u << ch)) continue;
        const int k = expect_fixed_goal_exact(c, us, ch, out[ch]);
        judged += k > 0;
        tight += k == 2;
      }
      if (::testing::Test::HasFailure()) return;
    }
  }
  // the check had samples, and many near enough a half count that a truncating product would show
  EXPECT_GT(judged, 100000u);
  EXPECT_GT(tight, 50u);
}

// The look-ahead in the last segment has no next segment to work on: it
// must not touch wp[count] (one past the last waypoint; here one past the
// end of the allocation, which AddressSanitizer sees). Value check: it
// takes no step there.
TEST(Interp, LookAheadInTheLastSegmentReadsNothingPastTheEnd) {
  std::unique_ptr<Trajectory> t(new Trajectory);
  traj_clear(t.get());
  for (uint32_t k = 0; k < PERSEUS_MAX_WAYPOINTS; ++k)
    traj_add(t.get(), k + 1 < PERSEUS_MAX_WAYPOINTS ? k * 2 : k * 2 + 200, (uint16_t)(1000 + (k % 3) * 300),
             (uint16_t)(1000 + k), 2048, 1);
  ASSERT_EQ(t->count, PERSEUS_MAX_WAYPOINTS);
  TrajCursor c;
  traj_cursor_reset(&c);
  const uint32_t last_seg_us = t->wp[PERSEUS_MAX_WAYPOINTS - 2].t_ms * 1000u;
  const uint32_t end_us = t->wp[PERSEUS_MAX_WAYPOINTS - 1].t_ms * 1000u;
  uint32_t in_last = 0, steps_past_end = 0;
  for (uint32_t us = last_seg_us - 20000; us < end_us; us += 1000) {
    uint16_t out[PERSEUS_CHANNELS];
    traj_sample(*t, &c, us, out);  // goes on sampling, so that ASan sees a read past the end
    if (us >= last_seg_us) {
      ASSERT_EQ(c.seg, PERSEUS_MAX_WAYPOINTS - 2);
      if (c.ahead_step != 0) ++steps_past_end;
      ++in_last;
    }
  }
  EXPECT_EQ(steps_past_end, 0u) << "look-ahead steps for a segment past the end";
  EXPECT_GT(in_last, 100u);
}

// The shelf's entry points refuse what is no trajectory to sample: one
// waypoint, more than the firmware holds, a segment past the last waypoint.
TEST(Interp, NoSegmentOfADegenerateTrajectory) {
  traj_clear(&g_t);
  traj_add(&g_t, 0, 2048, 2048, 2048, 1);
  TrajSegment slot;
  EXPECT_FALSE(traj_prepare_segment(g_t, 0, 1, &slot));
  EXPECT_EQ(TRAJ_NO_KEY, slot.key.load());
  EXPECT_EQ(TRAJ_NO_SEGMENT, traj_segment_at(g_t, 0));
  traj_add(&g_t, 100, 2100, 2048, 2048, 1);
  EXPECT_TRUE(traj_prepare_segment(g_t, 0, 1, &slot));
  EXPECT_EQ(0, traj_segment_at(g_t, 0));
  EXPECT_EQ(0, traj_segment_at(g_t, 99999));
  EXPECT_EQ(TRAJ_NO_SEGMENT, traj_segment_at(g_t, 100000));
  const uint16_t n = g_t.count;
  g_t.count = PERSEUS_MAX_WAYPOINTS + 1;  // a count no file gives: nothing is read past the table
  EXPECT_FALSE(traj_prepare_segment(g_t, 0, 1, &slot));
  EXPECT_EQ(TRAJ_NO_SEGMENT, traj_segment_at(g_t, 0));
  g_t.count = n;
}

// The tangent at the last waypoint is 0 (the arm ends at rest) whatever the
// table holds past count: a shorter file loaded over a longer one leaves
// the old waypoints behind it.
TEST(Interp, EndTangentIgnoresWaypointsLeftPastTheCount) {
  example(&g_t);
  traj_add(&g_t, 5000, 1792, 2560, 3000, 1);  // continues every channel's trend
  std::unique_ptr<Trajectory> clean(new Trajectory);
  example(clean.get());
  g_t.count = 3;
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    EXPECT_EQ(traj_tangent(g_t, 2, ch), 0.0f) << int(ch);
    for (float s = 0.0f; s <= 1.0f; s += 0.125f)
      EXPECT_EQ(traj_segment_value(g_t, 1, ch, s), traj_segment_value(*clean, 1, ch, s)) << int(ch) << " s=" << s;
  }
}

// Sampled every cycle, each segment's coefficients are worked out ahead in
// the segment before it, the last one included: only the first entry works
// its segment out in the cycle itself.
TEST(Interp, LookAheadPreparesEverySegmentIncludingTheLast) {
  example(&g_t);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  for (uint32_t us = 0; us < 3000000; us += 10000) traj_sample(g_t, &c, us, out);
  EXPECT_EQ(c.seg, 1);
  EXPECT_EQ(c.worked, 1u) << "entries that had to work out their own segment";
}

// A channel number past the last one has no cubic: all zero, also for a
// window at the last waypoint (nothing is read past goal[]).
TEST(Interp, WindowCubicOfAChannelPastTheLastIsZero) {
  Waypoint wp[2];
  memset(wp, 0, sizeof wp);
  wp[0].t_ms = 1000;
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) wp[0].goal[ch] = 2048;
  wp[1].t_ms = 0x0BCD0ABCu;  // what lies right after wp[0].goal[]
  TrajWindow w;
  w.w[0] = nullptr;
  w.w[1] = &wp[0];
  w.w[2] = nullptr;
  w.w[3] = nullptr;
  float k[4] = {7, 7, 7, 7};
  traj_window_cubic(w, PERSEUS_CHANNELS, k);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(k[i], 0.0f) << i;
  traj_window_cubic(w, 0, k);
  EXPECT_EQ(k[0], 2048.0f);
}

// Each fixed-point coefficient is its float coefficient (traj_segment_cubic)
// times 2^12 rounded to nearest, halves away from zero: not rounded up by
// more than half a unit (to_fixed's rounding term), and a zero one is zero.
TEST(Interp, FixedPointCoefficientsAreTheFloatCubicRoundedToNearest) {
  example(&g_t);
  traj_add(&g_t, 3700, 1900, 2400, 2790, 700);
  traj_add(&g_t, 4333, 1000, 3000, 1200, 900);
  uint32_t judged = 0, fractional = 0, zeros = 0;
  for (uint16_t seg = 0; seg + 1 < g_t.count; ++seg) {
    TrajSegment slot;
    ASSERT_TRUE(traj_prepare_segment(g_t, seg, 1, &slot));
    for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
      if (slot.flat & (1u << ch)) continue;
      float k[4];
      traj_segment_cubic(g_t, seg, ch, k);
      for (int i = 0; i < 3; ++i) {
        const double x = (double)k[i + 1] * 4096.0;  // exact
        EXPECT_EQ((int64_t)llround(x), (int64_t)slot.q[ch][i]) << "seg " << seg << " ch " << int(ch) << " c" << i + 1;
        ++judged;
        fractional += x != floor(x);
        zeros += x == 0.0;
      }
    }
  }
  EXPECT_EQ(judged, 45u);      // 4 segments: 15 channel cubics that move, 3 coefficients each
  EXPECT_GT(fractional, 20u);  // many coefficients are not whole Q12 units
  EXPECT_GT(zeros, 5u);        // zero tangents at the ends and at reversals
}

// issue: to_fixed's zero: the first segment starts at rest, so every moving
// channel's c1 (h m0) is 0.0f and its fixed form exactly 0.
TEST(Interp, AZeroCoefficientIsZeroInFixedPoint) {
  example(&g_t);
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  traj_sample(g_t, &c, 500000, out);
  ASSERT_EQ(c.seg, 0);
  ASSERT_EQ(c.flat, 0);
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) {
    float k[4];
    traj_segment_cubic(g_t, 0, ch, k);
    ASSERT_EQ(k[1], 0.0f);
    EXPECT_EQ(c.q[ch][0], 0) << int(ch);
  }
}

// A segment whose look-ahead finished in the segment before is entered with
// that work: a shelf holding the same segment is not consulted (it counts
// only entries that needed it).
TEST(Interp, ACompletedLookAheadIsNotReplacedByTheShelf) {
  example(&g_t);
  TrajSegment slot;
  ASSERT_TRUE(traj_prepare_segment(g_t, 1, 9, &slot));
  const TrajShelf shelf = {&slot, 1, 9};
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  for (uint32_t us = 0; us < 1000000; us += 1000) traj_sample(g_t, &c, us, out, &shelf);
  ASSERT_EQ(c.seg, 0);
  ASSERT_EQ(c.ahead_step, TRAJ_AHEAD_STEPS);  // segment 1 worked out ahead
  traj_sample(g_t, &c, 1000000, out, &shelf);
  EXPECT_EQ(c.seg, 1);
  EXPECT_EQ(c.shelved, 0u);
  EXPECT_EQ(c.worked, 1u);  // the first entry only
  for (uint8_t ch = 0; ch < PERSEUS_CHANNELS; ++ch) EXPECT_EQ(out[ch], g_t.wp[1].goal[ch]);
}

// The flat bits name exactly the channels that hold still on the segment
// (their goal is their start, no cubic evaluated): the gripper on segment 1
// of the example, and channels 1 and 3 on the segment added here.
TEST(Interp, ChannelsThatHoldStillAreMarkedFlat) {
  example(&g_t);
  traj_add(&g_t, 4000, 2000, 2048, 2700, 1);
  TrajSegment slot;
  const uint8_t want[] = {0x0, 0x8, 0xA};
  for (uint16_t seg = 0; seg < 3; ++seg) {
    ASSERT_TRUE(traj_prepare_segment(g_t, seg, 1, &slot));
    EXPECT_EQ(want[seg], slot.flat) << "seg " << seg;
  }
  TrajCursor c;
  traj_cursor_reset(&c);
  uint16_t out[PERSEUS_CHANNELS];
  for (uint32_t us = 0; us < 4000000; us += 1000) {
    traj_sample(g_t, &c, us, out);
    ASSERT_EQ(want[c.seg], c.flat) << us;
  }
  EXPECT_EQ(c.seg, 2);
}

// A table filled to PERSEUS_MAX_WAYPOINTS still has peaks on every segment,
// the window's peaks: 1024 counts in 1 s from rest to rest (the next
// waypoint reverses) peak at 1.5 * 1024 c/s and 6 * 1024 c/s^2.
TEST(Interp, SegmentPeaksOfAFullTableAreThoseOfItsWindows) {
  std::unique_ptr<Trajectory> t(new Trajectory);
  traj_clear(t.get());
  for (uint32_t k = 0; k < PERSEUS_MAX_WAYPOINTS; ++k)
    traj_add(t.get(), k * 1000u, (uint16_t)(k % 2 ? 2048 : 1024), 2048, 2048, 1);
  ASSERT_EQ(t->count, PERSEUS_MAX_WAYPOINTS);
  for (uint16_t seg : {0, 1, 511, PERSEUS_MAX_WAYPOINTS - 2}) {
    float vel, acc, wvel, wacc;
    traj_segment_peaks(*t, seg, 0, &vel, &acc);
    traj_window_peaks(traj_window(*t, seg), 0, &wvel, &wacc);
    EXPECT_NEAR(vel, 1536.0f, 0.01f) << seg;
    EXPECT_NEAR(acc, 6144.0f, 0.1f) << seg;
    EXPECT_EQ(vel, wvel) << seg;
    EXPECT_EQ(acc, wacc) << seg;
  }
}
