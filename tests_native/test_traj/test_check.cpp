// The safety checks: each violation kind, all of them reported, the bench
// maneuvers safe, a folded arm not.
#include <gtest/gtest.h>
#include <string>
#include "traj_check.h"
#include "traj_test_util.h"
#include "traj_units.h"

namespace {

Trajectory g_t;

TrajLimits defaults() {
  TrajLimits l;
  traj_default_limits(&l);
  return l;
}

// The original generator: joints linear from a to b (deg) in n states, dt apart, gripper count held.
void linear(Trajectory* t, const float a[3], const float b[3], int n, uint32_t dt_ms, uint16_t grip) {
  traj_clear(t);
  for (int k = 0; k < n; ++k) {
    uint16_t c[3];
    for (int j = 0; j < 3; ++j) c[j] = traj_joint_count(a[j] + (b[j] - a[j]) * k / (n - 1));
    traj_add(t, k * dt_ms, c[0], c[1], c[2], grip);
  }
}

std::string describe(const TrajViolation& v) {
  char buf[96];
  const size_t n = traj_describe(v, buf, sizeof(buf));
  EXPECT_EQ(n, strlen(buf));
  return buf;
}

// How many stored violations are of this kind.
int count_kind(const TrajReport& r, uint8_t kind) {
  int n = 0;
  for (uint16_t i = 0; i < r.stored; ++i) n += r.v[i].kind == kind;
  return n;
}

// A quiet two-waypoint trajectory, the arm straight out, to be spoiled by each test.
void quiet(Trajectory* t) {
  traj_clear(t);
  traj_add(t, 0, 2048, 2048, 2048, 1);
  traj_add(t, 2000, 2048, 2048, 2048, 1);
}

}  // namespace

TEST(Check, DefaultsComeFromTheConfig) {
  const TrajLimits l = defaults();
  EXPECT_EQ(l.ids[0], 1);
  EXPECT_EQ(l.ids[3], 4);
  EXPECT_EQ(l.min_count[0], 1024);
  EXPECT_EQ(l.max_count[2], 3072);
  EXPECT_EQ(l.min_count[3], 1);
  EXPECT_EQ(l.max_count[3], 1025);
  EXPECT_EQ(l.max_velocity_cps, 2389u);
  EXPECT_EQ(l.max_accel_cps2, 20000u);
  EXPECT_FLOAT_EQ(l.link_clearance_m, 0.03f);
  EXPECT_EQ(l.collision_samples, 8);
}

TEST(Check, PushManeuverIsSafe) {
  const float a[3] = {45, -90, 45}, b[3] = {0, 0, 0};
  linear(&g_t, a, b, 11, 200, 1025);
  TrajReport r;
  EXPECT_TRUE(traj_check(g_t, defaults(), &r)) << (r.stored ? describe(r.v[0]) : "");
  EXPECT_EQ(r.total, 0);
  // The doc's three-waypoint version, gripper opening over 1 s, is safe too.
  traj_clear(&g_t);
  traj_add(&g_t, 0, 2560, 1024, 2560, 1025);
  traj_add(&g_t, 1000, 2304, 1536, 2304, 1);
  traj_add(&g_t, 2000, 2048, 2048, 2048, 1);
  EXPECT_TRUE(traj_check(g_t, defaults(), &r)) << (r.stored ? describe(r.v[0]) : "");
}

TEST(Check, SwingManeuverIsSafe) {
  const float a[3] = {0, 0, 0}, b[3] = {30, 30, 30};
  linear(&g_t, a, b, 11, 150, 1025);
  TrajReport r;
  EXPECT_TRUE(traj_check(g_t, defaults(), &r)) << (r.stored ? describe(r.v[0]) : "");
}

TEST(Check, GripperSnappingOpenInOneLegacyStepIsTooFast) {
  // The original push opened the gripper between two 200 ms states: 1024 counts with
  // zero end tangents peak at 1.5 * 1024 / 0.2 = 7680 counts/s.
  const float a[3] = {45, -90, 45}, b[3] = {0, 0, 0};
  linear(&g_t, a, b, 11, 200, 1);
  g_t.wp[0].goal[3] = 1025;
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  ASSERT_EQ(r.total, 2);
  EXPECT_EQ(r.v[0].kind, TV_SPEED);
  EXPECT_EQ(r.v[0].channel, 3);
  EXPECT_EQ(r.v[0].value, 7680);
  EXPECT_EQ(r.v[1].kind, TV_ACCEL);
  EXPECT_EQ(r.v[1].value, 153600);   // 6 * 1024 / 0.04
  EXPECT_EQ(describe(r.v[0]), "waypoint 0-1: gripper speed peaks at 7680 counts/s (max 2389)");
  EXPECT_EQ(describe(r.v[1]), "waypoint 0-1: gripper acceleration peaks at 153600 counts/s^2 (max 20000)");
}

TEST(Check, Ids) {
  quiet(&g_t);
  g_t.ids[2] = 7;
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  ASSERT_EQ(r.total, 1);
  EXPECT_EQ(r.v[0].kind, TV_IDS);
  EXPECT_EQ(r.v[0].channel, 2);
  EXPECT_EQ(describe(r.v[0]), "actuators: R2 is ID 7 in the file, the device's is ID 3");
}

TEST(Check, RangeWithDirection) {
  quiet(&g_t);
  traj_add(&g_t, 3000, 2048, 2048, 2048, 1);
  traj_add(&g_t, 4000, 2048, 3100, 2048, 1);   // waypoint 3
  traj_add(&g_t, 6000, 1000, 2048, 2048, 0);   // waypoint 4: R0 low, gripper below open
  traj_add(&g_t, 8000, 2048, 2048, 2048, 1100);
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  ASSERT_EQ(count_kind(r, TV_RANGE), 4);
  std::string all;
  for (uint16_t i = 0; i < r.stored; ++i)
    if (r.v[i].kind == TV_RANGE) all += describe(r.v[i]) + "\n";
  EXPECT_EQ(all,
            "waypoint 3: R1 at 3100 beyond +90 deg (max 3072), CCW\n"
            "waypoint 4: R0 at 1000 beyond -90 deg (min 1024), CW\n"
            "waypoint 4: gripper at 0 beyond 0 deg (min 1), CW\n"
            "waypoint 5: gripper at 1100 beyond 90 deg (max 1025), CCW\n");
  // The values are the counts and the limits broken.
  EXPECT_EQ(r.v[0].value, 3100);
  EXPECT_EQ(r.v[0].limit, 3072);
  EXPECT_EQ(r.v[0].waypoint, 3);
  // Tightened limits are used as configured.
  TrajLimits l = defaults();
  l.max_count[1] = 2500;
  EXPECT_FALSE(traj_check(g_t, l, &r));
  EXPECT_EQ(r.v[0].limit, 2500);
}

TEST(Check, WrapAcrossZeroAsTheLegacyNegativeGripper) {
  // The original wrote -1 deg of gripper as 4086: a step of 4085 from open.
  quiet(&g_t);
  g_t.wp[1].goal[3] = traj_gripper_count(-1.0f);
  g_t.wp[1].t_ms = 60000;   // slow enough that speed is not the issue
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  ASSERT_EQ(count_kind(r, TV_WRAP), 1);
  ASSERT_EQ(count_kind(r, TV_RANGE), 1);
  const TrajViolation* w = nullptr;
  for (uint16_t i = 0; i < r.stored; ++i)
    if (r.v[i].kind == TV_WRAP) w = &r.v[i];
  EXPECT_EQ(w->channel, 3);
  EXPECT_EQ(w->value, 4085);
  EXPECT_EQ(describe(*w), "waypoint 0: gripper steps 4085 counts to the next (more than 2048: wraps across 0/4095)");
}

TEST(Check, SpeedOnlyAndAccelOnly) {
  // 2048 counts in 1 s, smoothstep: speed 3072 c/s, acceleration 12288 c/s^2.
  quiet(&g_t);
  g_t.wp[0].goal[0] = 1024;
  g_t.wp[1].goal[0] = 3072;
  g_t.wp[1].t_ms = 1000;
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  ASSERT_EQ(r.total, 1) << describe(r.v[0]);
  EXPECT_EQ(r.v[0].kind, TV_SPEED);
  EXPECT_EQ(r.v[0].value, 3072);
  // 100 counts in 150 ms: speed 1000 c/s, acceleration 26667 c/s^2.
  quiet(&g_t);
  g_t.wp[1].goal[1] = 2148;
  g_t.wp[1].t_ms = 150;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  ASSERT_EQ(r.total, 1) << describe(r.v[0]);
  EXPECT_EQ(r.v[0].kind, TV_ACCEL);
  EXPECT_EQ(r.v[0].channel, 1);
  EXPECT_NEAR(r.v[0].value, 26667, 1);
  // Just inside the limits passes: 2048 counts in 1.3 s -> 2363 c/s.
  quiet(&g_t);
  g_t.wp[0].goal[0] = 1024;
  g_t.wp[1].goal[0] = 3072;
  g_t.wp[1].t_ms = 1300;
  EXPECT_TRUE(traj_check(g_t, defaults(), &r));
}

TEST(Check, FoldedIntoTheBodyCollides) {
  // (90, 90, 90): L1 points south from (0.1, 0.04) into the box, L2 west along y = -0.06.
  quiet(&g_t);
  for (int j = 0; j < 3; ++j) g_t.wp[1].goal[j] = 3072;
  g_t.wp[1].t_ms = 4000;
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  EXPECT_EQ(count_kind(r, TV_SPEED) + count_kind(r, TV_ACCEL), 0);
  // L1 and L2 enter during segment 0 (before waypoint 1 is reached) and at waypoint 1 itself.
  ASSERT_GE(count_kind(r, TV_COLLISION), 4);
  bool inside_segment = false, at_waypoint1 = false;
  for (uint16_t i = 0; i < r.stored; ++i) {
    const TrajViolation& v = r.v[i];
    if (v.kind != TV_COLLISION) continue;
    EXPECT_NE(v.channel, 0);   // L0 never reaches the box
    if (v.waypoint == 0 && v.sample > 0) inside_segment = true;
    if (v.waypoint == 1 && v.sample == 0) at_waypoint1 = true;
  }
  EXPECT_TRUE(inside_segment);
  EXPECT_TRUE(at_waypoint1);
  // L2 lies along y = -0.06 from x = 0.1 to -0.1, a full 0.1 m from L0: no clearance issue.
  EXPECT_EQ(count_kind(r, TV_CLEARANCE), 0);
}

TEST(Check, CollisionAndClearanceDescriptions) {
  TrajViolation v = {TV_COLLISION, 2, 5, 0, 0, 3, 8};
  EXPECT_EQ(describe(v), "waypoint 5+0.375: link L2 enters the body box");
  v.sample = 0;
  EXPECT_EQ(describe(v), "waypoint 5: link L2 enters the body box");
  v.sample = 4;
  EXPECT_EQ(describe(v), "waypoint 5+0.5: link L2 enters the body box");
  TrajViolation c = {TV_CLEARANCE, 0, 2, 21345, 30000, 1, 8};
  EXPECT_EQ(describe(c), "waypoint 2+0.125: links L0 and L2 are 21.3 mm apart (min 30.0 mm)");
  // Short buffers are cut, never overrun.
  char tiny[8];
  EXPECT_EQ(traj_describe(v, tiny, sizeof(tiny)), 7u);
  EXPECT_STREQ(tiny, "waypoin");
  TrajViolation junk = {200, 9, 0, 0, 0, 0, 0};
  EXPECT_EQ(describe(junk), "unknown violation kind 200");
}

TEST(Check, LinkClearance) {
  // (0, 90, 90) held: L1 east to (0.1, 0.14), L2 back south 0.1 m beside L0. With the default 0.03 m
  // there is no clearance violation (L2 does enter the box: not counted here); demanding 0.11 m
  // tests the gap measurement alone.
  quiet(&g_t);
  g_t.wp[0].goal[1] = traj_joint_count(90);
  g_t.wp[0].goal[2] = traj_joint_count(90);
  g_t.wp[1].goal[1] = traj_joint_count(90);
  g_t.wp[1].goal[2] = traj_joint_count(90);
  TrajLimits l = defaults();
  TrajReport r;
  traj_check(g_t, l, &r);
  // L2 runs from (0.1, 0.14) to (0.1, -0.06), L0 from (0, 0.04) to (0, 0.14): 0.1 m apart.
  EXPECT_EQ(count_kind(r, TV_CLEARANCE), 0);
  l.link_clearance_m = 0.11f;
  traj_check(g_t, l, &r);
  ASSERT_EQ(count_kind(r, TV_CLEARANCE), 2);   // segment 0 and the last waypoint
  for (uint16_t i = 0; i < r.stored; ++i)
    if (r.v[i].kind == TV_CLEARANCE) {
      EXPECT_NEAR(r.v[i].value, 100000, 5);
      EXPECT_EQ(r.v[i].limit, 110000);
    }
}

TEST(Check, EveryViolationIsCountedFirstSixteenKept) {
  // 40 waypoints, each with R1 out of range: 40 range violations, 16 stored.
  traj_clear(&g_t);
  for (int k = 0; k < 40; ++k) traj_add(&g_t, k * 1000u, 2048, 3080, 2048, 1);
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  EXPECT_EQ(r.total, 40);
  EXPECT_EQ(r.stored, 16);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(r.v[i].waypoint, i);
  // Different kinds in one file are all reported, not just the first.
  quiet(&g_t);
  g_t.ids[0] = 9;
  g_t.wp[1].goal[0] = 3100;
  g_t.wp[1].goal[1] = 1000;
  g_t.wp[1].t_ms = 300;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  EXPECT_EQ(count_kind(r, TV_IDS), 1);
  EXPECT_EQ(count_kind(r, TV_RANGE), 2);
  EXPECT_EQ(count_kind(r, TV_SPEED), 2);
  EXPECT_EQ(count_kind(r, TV_ACCEL), 2);
}

TEST(Check, IncrementalCheckerMatchesOneShot) {
  const float a[3] = {45, -90, 45}, b[3] = {90, 90, 90};
  linear(&g_t, a, b, 11, 100, 1);
  TrajLimits l = defaults();
  TrajReport one, inc;
  traj_check(g_t, l, &one);
  TrajChecker c;
  c.begin(&g_t, &l, &inc);
  int steps = 1;
  while (!c.step()) ++steps;
  EXPECT_EQ(steps, 11);   // one waypoint per step
  EXPECT_FALSE(c.safe());
  ASSERT_EQ(one.total, inc.total);
  ASSERT_GT(one.total, 0);
  for (uint16_t i = 0; i < one.stored; ++i) {
    EXPECT_EQ(one.v[i].kind, inc.v[i].kind);
    EXPECT_EQ(one.v[i].channel, inc.v[i].channel);
    EXPECT_EQ(one.v[i].waypoint, inc.v[i].waypoint);
    EXPECT_EQ(one.v[i].value, inc.v[i].value);
    EXPECT_EQ(one.v[i].sample, inc.v[i].sample);
  }
  // A trajectory no parser would give is refused, not walked.
  traj_clear(&g_t);
  traj_add(&g_t, 0, 2048, 2048, 2048, 1);
  EXPECT_FALSE(traj_check(g_t, l, &one));
  EXPECT_EQ(describe(one.v[0]), "trajectory has 1 waypoints (expected 2..1024)");
}

// --- configurable geometry (issue 14): each geometric rule where it can fire

namespace {

// The least L0-L2 gap and which links can touch the body box over a grid of
// poses inside the joint limits (-90..+90 deg in 5 deg steps).
void sweep(const TrajGeometry& g, float* min_gap, bool hits[3]) {
  *min_gap = 1e9f;
  hits[0] = hits[1] = hits[2] = false;
  for (int a = -90; a <= 90; a += 5)
    for (int b = -90; b <= 90; b += 5)
      for (int c = -90; c <= 90; c += 5) {
        const float th[3] = {(float)a, (float)b, (float)c};
        ArmPoint p[4];
        traj_forward(g, th, p);
        const float gap = traj_segment_distance(p[0], p[1], p[2], p[3]);
        if (gap < *min_gap) *min_gap = gap;
        for (int k = 0; k < 3; ++k) hits[k] = hits[k] || traj_segment_hits_body(g, p[k], p[k + 1]);
      }
}

}  // namespace

TEST(Geometry, WhichRulesCanFireInsideTheJointLimits) {
  // With the default geometry L0 never reaches the body box (its lowest point
  // is the R0 axis, 0.04 m above the box) and the L0-L2 gap never drops below
  // L1 = 0.1 m (for |R1|, |R2| <= 90 deg the gap is exactly L1: p1-p2 is L1
  // long and nothing of L2 comes nearer), so the 0.03 m clearance rule is
  // blind there. L1 and L2 can hit the box.
  TrajGeometry g;
  traj_default_geometry(&g);
  float gap;
  bool hits[3];
  sweep(g, &gap, hits);
  EXPECT_NEAR(gap, 0.1f, 1e-4f);
  EXPECT_FALSE(hits[0]);
  EXPECT_TRUE(hits[1]);
  EXPECT_TRUE(hits[2]);
  // The gap is L1 for any lengths: the clearance rule fires inside the limits
  // only when the clearance exceeds L1, and then in every pose.
  g.link_m[0] = 0.3f;
  g.link_m[1] = 0.02f;
  g.link_m[2] = 0.35f;
  sweep(g, &gap, hits);
  EXPECT_NEAR(gap, 0.02f, 1e-4f);
  // A payload box beside the root: now L0 can enter it.
  traj_default_geometry(&g);
  g.body_xmin_m = 0.05f;
  g.body_xmax_m = 0.3f;
  g.body_ymax_m = 0.06f;
  sweep(g, &gap, hits);
  EXPECT_TRUE(hits[0]);
}

TEST(Check, ClearanceFiresWhereTheGeometryLetsIt) {
  // Inside the joint limits, straight out: L0-L2 gap = L1. With L1 = 20 mm the
  // default 30 mm clearance is broken at the waypoints and inside the segment.
  quiet(&g_t);
  TrajLimits l = defaults();
  TrajReport r;
  EXPECT_TRUE(traj_check(g_t, l, &r));
  l.geometry.link_m[1] = 0.02f;
  EXPECT_FALSE(traj_check(g_t, l, &r));
  ASSERT_EQ(r.total, 2);                       // segment 0 (from its waypoint) and the last waypoint
  for (uint16_t i = 0; i < r.stored; ++i) {
    EXPECT_EQ(r.v[i].kind, TV_CLEARANCE);
    EXPECT_NEAR(r.v[i].value, 20000, 2);       // um
    EXPECT_EQ(r.v[i].limit, 30000);
  }
  // The same with the default lengths and a 120 mm clearance (above L1).
  l = defaults();
  l.link_clearance_m = 0.12f;
  EXPECT_FALSE(traj_check(g_t, l, &r));
  EXPECT_EQ(count_kind(r, TV_CLEARANCE), 2);
  EXPECT_NEAR(r.v[0].value, 100000, 5);
}

TEST(Check, BodyBoxAndRootOffsetComeFromTheLimits) {
  // R0 to +90 deg: the arm lies along y = 0.04 toward +x. The default box is
  // below it; a payload box beside the root reaching y = 0.06 is entered by
  // every link, L0 included.
  quiet(&g_t);
  g_t.wp[1].goal[0] = 3072;
  TrajLimits l = defaults();
  TrajReport r;
  EXPECT_TRUE(traj_check(g_t, l, &r));
  l.geometry.body_xmin_m = 0.05f;
  l.geometry.body_xmax_m = 0.3f;
  l.geometry.body_ymax_m = 0.06f;
  EXPECT_FALSE(traj_check(g_t, l, &r));
  bool link_hit[3] = {false, false, false};
  for (uint16_t i = 0; i < r.stored; ++i) {
    ASSERT_EQ(r.v[i].kind, TV_COLLISION);
    link_hit[r.v[i].channel] = true;
  }
  EXPECT_TRUE(link_hit[0] && link_hit[1] && link_hit[2]);
  // Lowering the root by 50 mm puts the straight-up start pose's R0 axis
  // below the default box top: L0 touches the box at once.
  l = defaults();
  l.geometry.root_offset_m = -0.01f;
  quiet(&g_t);
  EXPECT_FALSE(traj_check(g_t, l, &r));
  EXPECT_EQ(r.v[0].kind, TV_COLLISION);
  EXPECT_EQ(r.v[0].channel, 0);
}

// --- one order, one count, the same words as the host (docs/trajectory-format.md, "Order and count")

TEST(Check, OrderIsWaypointByWaypointAndEachUnitCountsOnce) {
  // Waypoint 1 out of range on R0 and R1, segment 1-2 too fast on R0 (1.5 * 1500 / 0.6 = 3750).
  traj_clear(&g_t);
  traj_add(&g_t, 0, 2048, 2048, 2048, 1);
  traj_add(&g_t, 4000, 1000, 3100, 2048, 1);
  traj_add(&g_t, 4600, 2500, 3100, 2048, 1);
  g_t.ids[3] = 9;
  TrajReport r;
  EXPECT_FALSE(traj_check(g_t, defaults(), &r));
  std::string all;
  for (uint16_t i = 0; i < r.stored; ++i) all += describe(r.v[i]) + "\n";
  EXPECT_EQ(all,
            "actuators: gripper is ID 9 in the file, the device's is ID 4\n"
            "waypoint 1: R0 at 1000 beyond -90 deg (min 1024), CW\n"
            "waypoint 1: R1 at 3100 beyond +90 deg (max 3072), CCW\n"
            "waypoint 1-2: R0 speed peaks at 3750 counts/s (max 2389)\n"
            "waypoint 1-2: R0 acceleration peaks at 25000 counts/s^2 (max 20000)\n"
            "waypoint 2: R1 at 3100 beyond +90 deg (max 3072), CCW\n");
  EXPECT_EQ(r.total, 6);
}

TEST(Check, LimitAnglesAndClearancesAreWordedInIntegers) {
  // a tightened limit off the whole degrees: (1100 - 2048) * 360 / 4096 = -83.32 -> "-83.3";
  // 2054: +0.527 -> "+0.5"; gripper 12: 0.967 -> "1"
  TrajViolation v = {TV_RANGE, 0, 4, 1000, 1100, 0, 8};
  EXPECT_EQ(describe(v), "waypoint 4: R0 at 1000 beyond -83.3 deg (min 1100), CW");
  v.value = 2100;
  v.limit = 2054;
  EXPECT_EQ(describe(v), "waypoint 4: R0 at 2100 beyond +0.5 deg (max 2054), CCW");
  TrajViolation g = {TV_RANGE, 3, 0, 20, 12, 0, 8};
  EXPECT_EQ(describe(g), "waypoint 0: gripper at 20 beyond 1 deg (max 12), CCW");
  // 29 950 um is 29.95 mm: half up to 30.0, the host's rule (integers on both sides)
  TrajViolation c = {TV_CLEARANCE, 0, 1, 29950, 30000, 0, 8};
  EXPECT_EQ(describe(c), "waypoint 1: links L0 and L2 are 30.0 mm apart (min 30.0 mm)");
}

TEST(Check, APeakOnTheLimitIsAllowedAndOneAboveIsNot) {
  // 1000 counts in 1 s from rest to rest: peak speed exactly 1500 counts/s, acceleration 6000.
  quiet(&g_t);
  g_t.wp[1].goal[0] = 3048;
  g_t.wp[1].t_ms = 1000;
  TrajLimits l = defaults();
  l.max_velocity_cps = 1500;
  l.max_accel_cps2 = 6000;
  TrajReport r;
  EXPECT_TRUE(traj_check(g_t, l, &r));
  l.max_velocity_cps = 1499;
  l.max_accel_cps2 = 5999;
  EXPECT_FALSE(traj_check(g_t, l, &r));
  ASSERT_EQ(r.total, 2);
  EXPECT_EQ(r.v[0].value, 1500);
  EXPECT_EQ(r.v[1].value, 6000);
}
