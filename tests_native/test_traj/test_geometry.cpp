// Forward kinematics (compass convention) and the segment tests.
#include <gtest/gtest.h>
#include <math.h>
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
