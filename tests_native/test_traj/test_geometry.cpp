// Forward kinematics (compass convention) and the segment tests.
#include <gtest/gtest.h>
#include <math.h>
#include <string.h>
#include "traj_geometry.h"

namespace {
const float kBox[4] = {PERSEUS_BODY_XMIN_M, PERSEUS_BODY_XMAX_M, PERSEUS_BODY_YMIN_M, PERSEUS_BODY_YMAX_M};
bool hits(ArmPoint a, ArmPoint b) { return traj_segment_hits_box(a, b, kBox[0], kBox[1], kBox[2], kBox[3]); }
}  // namespace

TEST(Geometry, AllZeroPointsNorth) {
  const float th[3] = {0, 0, 0};
  ArmPoint p[4];
  traj_forward(th, p);
  EXPECT_FLOAT_EQ(p[0].x, 0.0f);
  EXPECT_FLOAT_EQ(p[0].y, 0.04f);
  EXPECT_NEAR(p[1].y, 0.14f, 1e-6);
  EXPECT_NEAR(p[2].y, 0.24f, 1e-6);
  EXPECT_NEAR(p[3].x, 0.0f, 1e-6);
  EXPECT_NEAR(p[3].y, 0.44f, 1e-6);
}

TEST(Geometry, PositiveAnglesTurnTowardPlusX) {
  const float th[3] = {90, 0, 0};
  ArmPoint p[4];
  traj_forward(th, p);
  EXPECT_NEAR(p[1].x, 0.10f, 1e-6);
  EXPECT_NEAR(p[1].y, 0.04f, 1e-6);
  EXPECT_NEAR(p[3].x, 0.40f, 1e-6);
  EXPECT_NEAR(p[3].y, 0.04f, 1e-6);
  // Angles add up along the chain: (90, -90, 45) -> L1 north, L2 at 45 deg.
  const float th2[3] = {90, -90, 45};
  traj_forward(th2, p);
  EXPECT_NEAR(p[2].x, 0.10f, 1e-6);
  EXPECT_NEAR(p[2].y, 0.14f, 1e-6);
  EXPECT_NEAR(p[3].x, 0.10f + 0.2f * sqrtf(0.5f), 1e-6);
  EXPECT_NEAR(p[3].y, 0.14f + 0.2f * sqrtf(0.5f), 1e-6);
  // The push start (45, -90, 45): the tip straight north of the root.
  const float push[3] = {45, -90, 45};
  traj_forward(push, p);
  EXPECT_NEAR(p[1].x, 0.0707107f, 1e-6);
  EXPECT_NEAR(p[2].x, 0.0f, 1e-6);
  EXPECT_NEAR(p[2].y, 0.04f + 0.141421f, 1e-5);
  EXPECT_NEAR(p[3].y, 0.04f + 0.141421f + 0.2f, 1e-5);
}

TEST(Geometry, SegmentAgainstTheBodyBox) {
  EXPECT_TRUE(hits({0.0f, -0.1f}, {0.01f, -0.1f}));       // inside
  EXPECT_TRUE(hits({-0.2f, -0.1f}, {0.2f, -0.1f}));       // crosses, both ends outside
  EXPECT_TRUE(hits({0.1f, 0.04f}, {0.1707f, -0.0307f}));  // cuts the corner, both ends outside
  EXPECT_TRUE(hits({0.15f, 0.1f}, {0.15f, -0.1f}));       // runs along the edge: touching counts
  EXPECT_TRUE(hits({-0.3f, 0.15f}, {-0.15f, 0.0f}));      // touches the corner only
  EXPECT_TRUE(hits({0.0f, -0.3f}, {0.0f, -0.3f}));        // a point on the edge
  EXPECT_FALSE(hits({-0.2f, 0.001f}, {0.2f, 0.001f}));    // just above the face
  EXPECT_FALSE(hits({0.16f, 0.1f}, {0.16f, -0.5f}));      // beside it
  EXPECT_FALSE(hits({0.1f, 0.04f}, {0.2f, -0.01f}));      // misses the corner (line reaches y=0 at x=0.18)
  EXPECT_FALSE(hits({0.0f, 0.04f}, {0.0f, 0.44f}));       // the arm straight out
  EXPECT_FALSE(hits({0.0f, 0.2f}, {0.0f, 0.2f}));         // a point outside
}

TEST(Geometry, SegmentDistance) {
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 0}, {0, 0.05f}, {1, 0.05f}), 0.05f, 1e-6);   // parallel
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 1}, {0, 1}, {1, 0}), 0.0f, 1e-6);             // crossing
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 0}, {0.5f, 0}, {0.5f, 1}), 0.0f, 1e-6);       // T touch
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 0}, {2, 0}, {3, 0}), 1.0f, 1e-6);             // collinear apart
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 0}, {0.5f, 0.3f}, {0.5f, 2}), 0.3f, 1e-6);    // end to interior
  EXPECT_NEAR(traj_segment_distance({0, 0}, {0, 0}, {3, 4}, {3, 4}), 5.0f, 1e-6);             // two points
  EXPECT_NEAR(traj_segment_distance({1, 1}, {2, 2}, {0, 0}, {0, 0}), sqrtf(2.0f), 1e-6);      // point vs segment
}

// The nearest points are both segments' second ends: each end point's foot
// lies past the far end of the other segment (clamped to it, not before the start).
TEST(Geometry, SegmentDistanceBetweenFarEnds) {
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 0}, {3, 0}, {2, 0}), 1.0f, 1e-6);             // collinear, ends facing
  EXPECT_NEAR(traj_segment_distance({0, 0}, {1, 1}, {3, 1}, {2, 1}), 1.0f, 1e-6);             // parallel rows apart
}

// A segment that runs more in y than in x: its length counts both.
TEST(Geometry, SegmentDistanceToASteepSegmentsInterior) {
  EXPECT_NEAR(traj_segment_distance({0, 0}, {0, 1}, {1, 0.5f}, {2, 0.5f}), 1.0f, 1e-6);       // vertical a-b
  EXPECT_NEAR(traj_segment_distance({0, 0}, {0.5f, 2}, {1.5f, 1}, {3, 1}), 2.5f / sqrtf(4.25f), 1e-5);  // steep a-b
}

TEST(Geometry, StraightArmIsNotACrossing) {
  // Collinear links: the cross products of the crossing test are rounding noise
  // of either sign and once read as a crossing (gap 0: a false clearance
  // violation) for some R0 angles with these lengths (issue 14).
  TrajGeometry g;
  traj_default_geometry(&g);
  g.link_m[0] = 0.3f;
  g.link_m[1] = 0.02f;
  g.link_m[2] = 0.35f;
  for (int a = -90; a <= 90; ++a) {
    const float th[3] = {(float)a, 0.0f, 0.0f};
    ArmPoint p[4];
    traj_forward(g, th, p);
    EXPECT_NEAR(traj_segment_distance(p[0], p[1], p[2], p[3]), 0.02f, 1e-5f) << "R0 at " << a << " deg";
  }
  // a real crossing still is one
  const ArmPoint a0 = {-0.1f, 0.0f}, a1 = {0.1f, 0.0f}, b0 = {0.0f, -0.1f}, b1 = {0.0f, 0.1f};
  EXPECT_EQ(traj_segment_distance(a0, a1, b0, b1), 0.0f);
}

namespace {
// The textbook forms, in float: the segment tests must give these to the bit
// (the upload check's verdicts and the gap it reports rest on them).
float ref_point_segment(ArmPoint p, ArmPoint a, ArmPoint b) {
  const float dx = b.x - a.x, dy = b.y - a.y;
  const float len2 = dx * dx + dy * dy;
  float u = 0.0f;
  if (len2 > 0.0f) {
    u = ((p.x - a.x) * dx + (p.y - a.y) * dy) / len2;
    if (u < 0.0f) u = 0.0f;
    if (u > 1.0f) u = 1.0f;
  }
  const float ex = a.x + u * dx - p.x, ey = a.y + u * dy - p.y;
  return sqrtf(ex * ex + ey * ey);
}
float ref_cross(ArmPoint a, ArmPoint b, ArmPoint c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }
float ref_distance(ArmPoint a, ArmPoint b, ArmPoint c, ArmPoint d) {
  const float d1 = ref_cross(a, b, c), d2 = ref_cross(a, b, d), d3 = ref_cross(c, d, a), d4 = ref_cross(c, d, b);
  const float lab = sqrtf((b.x - a.x) * (b.x - a.x) + (b.y - a.y) * (b.y - a.y));
  const float lcd = sqrtf((d.x - c.x) * (d.x - c.x) + (d.y - c.y) * (d.y - c.y));
  const float eps = 1.0e-5f * lab * lcd;
  if (((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps)))
    return 0.0f;
  const float v[4] = {ref_point_segment(a, c, d), ref_point_segment(b, c, d), ref_point_segment(c, a, b),
                      ref_point_segment(d, a, b)};
  float m = v[0];
  for (float x : v) m = x < m ? x : m;
  return m;
}
// Liang-Barsky with a division at every boundary.
bool ref_clip(float p, float q, float* t0, float* t1) {
  if (p == 0.0f) return q >= 0.0f;
  const float r = q / p;
  if (p < 0.0f) {
    if (r > *t1) return false;
    if (r > *t0) *t0 = r;
  } else {
    if (r < *t0) return false;
    if (r < *t1) *t1 = r;
  }
  return true;
}
bool ref_hits(ArmPoint a, ArmPoint b) {
  const float dx = b.x - a.x, dy = b.y - a.y;
  float t0 = 0.0f, t1 = 1.0f;
  return ref_clip(-dx, a.x - kBox[0], &t0, &t1) && ref_clip(dx, kBox[1] - a.x, &t0, &t1) &&
         ref_clip(-dy, a.y - kBox[2], &t0, &t1) && ref_clip(dy, kBox[3] - a.y, &t0, &t1);
}
uint32_t bits(float f) {
  uint32_t u;
  memcpy(&u, &f, sizeof u);
  return u;
}
}  // namespace

// Random arm poses (whole counts, as the check samples them), and random
// points with collinear, touching and zero-length segments among them.
TEST(Geometry, SegmentTestsAreTheTextbookFormsToTheBit) {
  uint32_t seed = 12345;
  auto rnd = [&seed]() {
    seed = seed * 1664525u + 1013904223u;
    return seed >> 8;
  };
  int hits_seen = 0, crossings = 0;
  for (int i = 0; i < 200000; ++i) {
    ArmPoint p[4];
    if (i % 2) {
      const float th[3] = {(float)((int)(rnd() % 4096) - 2048) * (360.0f / 4096),
                           (float)((int)(rnd() % 4096) - 2048) * (360.0f / 4096),
                           (float)((int)(rnd() % 4096) - 2048) * (360.0f / 4096)};
      traj_forward(th, p);
    } else {
      for (ArmPoint& q : p) {
        q.x = (float)((int)(rnd() % 64) - 32) / 64.0f;   // a coarse grid: collinear, equal points
        q.y = (float)((int)(rnd() % 64) - 40) / 64.0f;
      }
      if (rnd() % 8 == 0) p[1] = p[0];
    }
    const float got = traj_segment_distance(p[0], p[1], p[2], p[3]);
    ASSERT_EQ(bits(ref_distance(p[0], p[1], p[2], p[3])), bits(got)) << i;
    crossings += got == 0.0f;
    for (int l = 0; l < 3; ++l) {
      ASSERT_EQ(ref_hits(p[l], p[l + 1]), hits(p[l], p[l + 1])) << i << " link " << l;
      hits_seen += hits(p[l], p[l + 1]);
    }
  }
  EXPECT_GT(hits_seen, 10000);
  EXPECT_GT(crossings, 1000);
}
