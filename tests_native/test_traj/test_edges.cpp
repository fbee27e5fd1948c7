// Edges of the trajectory code: a time field that only starts like nan, an
// acceleration peak beyond int32 reported saturated, a link that enters the
// body box from below. Native host tests (GoogleTest).
#include <gtest/gtest.h>

#include <string>

#include "traj_check.h"
#include "traj_geometry.h"
#include "traj_parse.h"
#include "traj_test_util.h"

namespace {
Trajectory g_edge_t;

std::string parse_error(const std::string& text) {
  TrajParser p;
  p.begin(&g_edge_t, 200);
  bool ok = p.feed(text.data(), text.size());
  if (ok) ok = p.finish();
  return ok ? std::string() : std::string(p.error().message);
}
}  // namespace

// "nab" is neither nan nor inf: an unknown keyword, not a bad time.
TEST(TrajEdges, AWordThatOnlyStartsLikeNanIsAKeyword) {
  const std::string head = "PTRJ 1\nactuators 1 2 3 4\nunits ms count\nwaypoints 2\n";
  const std::string e = parse_error("PTRJ 1\nnab 1\nactuators 1 2 3 4\nunits ms count\nwaypoints 2\n"
                                    "0 2048 2048 2048 1\n500 2100 2000 2048 1\nend\n");
  EXPECT_NE(std::string::npos, e.find("unknown keyword")) << e;
  EXPECT_NE(std::string::npos, e.find("'nab'")) << e;
  const std::string n = parse_error(head + "nan 2048 2048 2048 1\n500 2100 2000 2048 1\nend\n");
  EXPECT_NE(std::string::npos, n.find("time 'nan' is not a number")) << n;
}

// 1 900 counts in 1 ms: an acceleration peak of some 10^10 counts/s^2,
// reported as the saturated 2 000 000 000, not a wrapped int32.
TEST(TrajEdges, AnAccelerationPeakBeyondInt32IsReportedSaturated) {
  traj_clear(&g_edge_t);
  traj_add(&g_edge_t, 0, 2048, 2048, 2048, 1);
  traj_add(&g_edge_t, 1, 2048, 2048, 2048, 1);
  traj_add(&g_edge_t, 2, 2048, 3948, 2048, 1);
  traj_add(&g_edge_t, 3, 2048, 3948, 2048, 1);
  TrajLimits l;
  traj_default_limits(&l);
  TrajReport r;
  EXPECT_FALSE(traj_check(g_edge_t, l, &r));
  bool seen = false;
  for (uint16_t i = 0; i < r.stored; ++i) {
    if (r.v[i].kind != TV_ACCEL) continue;
    seen = true;
    EXPECT_EQ(2000000000, r.v[i].value) << "waypoint " << r.v[i].waypoint;
  }
  EXPECT_TRUE(seen);
}

// A vertical segment from below the box up through it hits it, as does the
// same segment downwards; one beside the box does not.
TEST(TrajEdges, ASegmentEnteringTheBoxFromBelowHitsIt) {
  const ArmPoint below = {0.5f, -1.0f}, above = {0.5f, 2.0f};
  EXPECT_TRUE(traj_segment_hits_box(below, above, 0.0f, 1.0f, 0.0f, 1.0f));
  EXPECT_TRUE(traj_segment_hits_box(above, below, 0.0f, 1.0f, 0.0f, 1.0f));
  const ArmPoint into = {0.5f, 0.5f};
  EXPECT_TRUE(traj_segment_hits_box(below, into, 0.0f, 1.0f, 0.0f, 1.0f));
  const ArmPoint b2 = {1.5f, -1.0f}, a2 = {1.5f, 2.0f};
  EXPECT_FALSE(traj_segment_hits_box(b2, a2, 0.0f, 1.0f, 0.0f, 1.0f));
}
